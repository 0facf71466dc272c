"""Model answers for a stored rig: modes, sweeps and FRFs, computed live (they take
milliseconds), always at a named rig revision."""

from __future__ import annotations

from typing import Any

import numpy as np
from sqlalchemy.orm import Session

from ddfs.jobs.kinds.modal_analysis import Table3Row, table3_rows
from ddfs.science import paper
from ddfs.science.dynamics import MODELS, QUANTITIES, frf, modes, sweep
from ddfs.science.rig import RigValidationError
from ddfs.services import rigs as rig_service
from ddfs.services.errors import Invalid

MAX_SWEEP_POINTS = 250_000
MAX_FRF_POINTS = 100_000
UNITS = {"receptance": "m/N", "mobility": "m/(N s)", "accelerance": "m/(N s^2)"}


def _check_model(model: str) -> None:
    if model not in MODELS:
        raise Invalid(f"model must be one of {', '.join(MODELS)}, got {model!r}")


def _science(call):
    """The science core says what is wrong with a ValueError; here that is a 422."""
    try:
        return call()
    except RigValidationError:
        raise
    except ValueError as exc:
        raise Invalid(str(exc)) from None


def rig_modes(*, session: Session, rig_id: int, model: str, Z_g: float | None, X_g: float | None, revision: int | None) -> dict[str, Any]:
    _check_model(model)
    params, number = rig_service.parameters_of(session=session, rig_id=rig_id, revision=revision)
    result = _science(lambda: modes(params, model=model, Z_g=Z_g, X_g=X_g)).to_dict()
    result["rig_revision"] = number
    # The paper's printed Table 3 beside every modes table (data, not our numbers), and this
    # rig's modes in Table 3's configuration (Z_g = X_g = 0) against Table 3 and Table 4.
    result["paper_table3"] = [dict(row) for row in paper.TABLE3]
    if model == "paper":  # the same typed rows as a modal_analysis result's table3
        result["table3"] = [row.model_dump(mode="json") for row in _science(lambda: table3_rows(params))]
    return result


def rig_table3(*, session: Session, rig_id: int, revision: int | None = None) -> list[Table3Row]:
    """The rig's model at Table 3's configuration beside Table 3 and Table 4 (typed rows)."""
    params, _ = rig_service.parameters_of(session=session, rig_id=rig_id, revision=revision)
    return _science(lambda: table3_rows(params))


def rig_sweep(
    *, session: Session, rig_id: int, model: str, axes: list[tuple[str, float, float, int]], revision: int | None
) -> dict[str, Any]:
    _check_model(model)
    total = int(np.prod([n for *_, n in axes]))
    if total > MAX_SWEEP_POINTS:
        raise Invalid(f"the grid has {total} points; at most {MAX_SWEEP_POINTS} are solved per request")
    if len({name for name, *_ in axes}) != len(axes):
        raise Invalid("the two sweep parameters must differ")
    params, number = rig_service.parameters_of(session=session, rig_id=rig_id, revision=revision)
    grid = {name: np.linspace(start, stop, num) for name, start, stop, num in axes}
    result = _science(lambda: sweep(params, grid, model=model)).to_dict()
    result["rig_revision"] = number
    return result


def rig_frf(
    *, session: Session, rig_id: int, model: str, input: str, output: str, quantity: str, f_min: float, f_max: float, num: int,
    Z_g: float | None, X_g: float | None, revision: int | None,
) -> dict[str, Any]:
    _check_model(model)
    if quantity not in QUANTITIES:
        raise Invalid(f"quantity must be one of {', '.join(QUANTITIES)}, got {quantity!r}")
    if not (0 <= f_min < f_max):
        raise Invalid(f"need 0 <= f_min < f_max (Hz), got f_min={f_min}, f_max={f_max}")
    if not 2 <= num <= MAX_FRF_POINTS:
        raise Invalid(f"num must be between 2 and {MAX_FRF_POINTS}, got {num}")
    params, number = rig_service.parameters_of(session=session, rig_id=rig_id, revision=revision)
    f = np.linspace(f_min, f_max, num)
    h = _science(lambda: frf(params, input=input, output=output, frequency_hz=f, quantity=quantity, model=model, Z_g=Z_g, X_g=X_g))
    return {
        "input": input, "output": output, "quantity": quantity, "unit": UNITS.get(quantity, ""), "model": model,
        "frequency_hz": f.tolist(), "re": h.real.tolist(), "im": h.imag.tolist(), "rig_revision": number,
    }
