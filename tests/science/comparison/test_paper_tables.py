"""The paper reproduced: printed cells are the stored data, computed cells the model's."""

import pytest

from ddfs.science import paper
from ddfs.science.comparison.paper_tables import reproduce_paper, zg0_prediction
from ddfs.science.dynamics import modes
from ddfs.science.presets import paper_preset, paper_preset_nut_mass
from tests.tolerances import COMPARE_PAPER_CELL_RTOL


@pytest.fixture(scope="module")
def reproduction():
    return reproduce_paper([("preset", paper_preset())], predict=False)


def test_printed_cells_are_the_papers_numbers(reproduction):
    t = {x.table: x for x in reproduction.tables}
    t3 = [c for c in t["Table 3"].cells if c.column == "Natural frequency"]
    assert [c.printed for c in t3] == [r["frequency_hz"] for r in paper.TABLE3]
    t4 = t["Table 4"].cells
    assert [c.printed for c in t4 if c.column == "Relative error"] == [r["printed_error"] for r in paper.TABLE4]
    figs = [c.printed for c in t["Figs. 10-12"].cells]
    assert figs == [f for row in paper.FIGURE_TRENDS for f in row["frequency_hz"]]
    assert [c.printed for c in t["Table 7"].cells] == [r[k] for r in paper.TABLE7 for k in ("nccsmc_um", "ccsmc_um")]


def test_computed_cells_are_the_models(reproduction):
    res = modes(paper_preset(), Z_g=0.0, X_g=0.0)
    t3 = [c for c in reproduction.tables[0].cells if c.column == "Natural frequency"]
    assert [c.computed for c in t3] == pytest.approx(res.frequencies_hz.tolist(), rel=COMPARE_PAPER_CELL_RTOL)
    for c in reproduction.tables[1].cells:
        if c.column == "Relative error":
            row = next(r for r in paper.TABLE4 if r["row"] == c.row)
            f = next(x.computed for x in reproduction.tables[1].cells if x.row == c.row and x.column != "Relative error")
            assert c.computed == pytest.approx(abs(f - row["measured_hz"]) / row["measured_hz"], rel=COMPARE_PAPER_CELL_RTOL)
            assert c.relative_difference == pytest.approx((c.computed - c.printed) / c.printed, rel=COMPARE_PAPER_CELL_RTOL)


def test_zg0_prediction_fits_zg0_exactly_and_reports_the_papers_own_error():
    # the nut-mass reading has 7.5 kg nuts: four stiffnesses can place any four frequencies
    out = zg0_prediction(paper_preset_nut_mass(), n_starts=4)
    assert max(e["relative_error"] for e in out["zg0_errors"]) < 1e-9
    by = {p["mode"]: p for p in out["points"]}
    assert by["axial and torsion"]["paper_model_error"] == pytest.approx(abs(123.7 - 112.9) / 112.9)
    assert by["pitch and torsion"]["paper_model_error"] == pytest.approx(abs(397.9 - 361.7) / 361.7)
    # J_gx is not seen at Z_g = 0: the fits with J_gx halved and doubled match Z_g = 0 as well,
    # and predict other 300 mm pitch frequencies
    for alt in out["j_gx_span"]:
        assert alt["zg0_max_error"] < 1e-9
    assert out["j_gx_span"][0]["predicted_hz"]["pitch and torsion"] != pytest.approx(
        out["j_gx_span"][1]["predicted_hz"]["pitch and torsion"], rel=1e-3)


def test_zg0_prediction_with_the_reflected_rotor_reading():
    # With 271 kg on each nut DOF and equal screws, the axial and both torsion modes share
    # k_e: the four stiffnesses reach Table 4's measured Z_g = 0 frequencies within 1.3 %, not
    # exactly; J_gx still cannot be seen at Z_g = 0 (halving or doubling it fits as well).
    out = zg0_prediction(paper_preset(), n_starts=4)
    worst = max(e["relative_error"] for e in out["zg0_errors"])
    assert 1e-3 < worst < 0.013
    for alt in out["j_gx_span"]:
        assert alt["zg0_max_error"] == pytest.approx(worst, rel=1e-6)
