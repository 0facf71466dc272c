"""Model against bench: measured modes beside the model's (Table 4, Figs. 10-12), predictions
at configurations the model was not fitted to, and the paper's printed tables reproduced."""

from .modal import (CONFIGURATION_TOL_M, DEFAULT_TREND_POINTS, ComparisonRow, MeasuredConfiguration, MeasuredMode,
                    ModalComparison, ModelCase, Pairing, Prediction, TrendCurve, compare_modes, error_summary,
                    pair_modes, predict_held_out, same_configuration, trend_curves)

__all__ = [
    "CONFIGURATION_TOL_M", "DEFAULT_TREND_POINTS", "ComparisonRow", "MeasuredConfiguration", "MeasuredMode",
    "ModalComparison", "ModelCase", "Pairing", "Prediction", "TrendCurve", "compare_modes", "error_summary",
    "pair_modes", "predict_held_out", "same_configuration", "trend_curves",
]
