"""The paper presets (issue 15): the reflected-rotor reading reproduces Table 3, its clear
printed vector and the Z_g end points of Figs. 10-12; the old reading stays available."""

import json

import numpy as np
import pytest

from ddfs.science import paper
from ddfs.science.dynamics import modes, system_matrices
from ddfs.science.presets import (PRESETS, TABLE3_SHAPE_USE, paper_preset, paper_preset_fit, paper_preset_nut_mass,
                                  paper_preset_nut_mass_fit, paper_preset_provenance, preset, table3_comparison,
                                  zg_trend_comparison)
from ddfs.science.rig import reflected_rotor_mass
from tests.tolerances import (PRESET_FIGURE_END_RTOL, PRESET_FIT_ABOVE_FLOOR, PRESET_SHAPE_MAC_MIN, PRESET_TABLE3_RTOL,
                              PRINTED_1DP_ABS, PRINTED_2DP_ABS, PRINTED_3DP_ABS, PRINTED_4DP_ABS, ROUND_OFF_RTOL,
                              UPDATE_FREQ_RTOL)


def test_preset_reproduces_table3_within_one_percent():
    rows = table3_comparison()
    assert [r["paper_hz"] for r in rows] == [0.0, 48.4, 147.5, 317.2, 341.6]
    assert rows[0]["model_hz"] == 0.0
    for r in rows[1:]:
        assert r["frequency_error"] < PRESET_TABLE3_RTOL, r


def test_preset_reproduces_figures_10_to_12_end_points_within_one_percent():
    rows = [r for r in zg_trend_comparison() if r["source"] == "model"]
    assert {(r["mode"], r["Z_g_m"]) for r in rows} == {
        ("axial and torsion", 0.0), ("axial and torsion", 0.3), ("pitch and torsion", 0.0), ("pitch and torsion", 0.3)}
    for r in rows:
        assert r["error"] < PRESET_FIGURE_END_RTOL, r
    # the two torsion modes stay where they are, as the text of section 3.2 says
    low, high = (modes(paper_preset(), Z_g=z).frequencies_hz for z in (0.0, 0.3))
    np.testing.assert_allclose(high[[1, 3]], low[[1, 3]], rtol=PRESET_FIGURE_END_RTOL)


def test_preset_matches_table3s_clear_printed_vectors():
    rows = {r["row"]: r for r in table3_comparison()}
    clear = [row for row, use in TABLE3_SHAPE_USE.items() if use["clear"]]
    assert clear == ["w_4"]
    for row in clear:
        assert rows[row]["mac"] >= PRESET_SHAPE_MAC_MIN, rows[row]
    # w_5 cannot come from eq. 15 at Z_g = 0 (pitch is decoupled): the preset reaches the bound
    assert rows["w_5"]["mac"] == pytest.approx(1.0 / (1.0 + 0.42**2), rel=ROUND_OFF_RTOL)
    # the torsion modes have the paper's names, in the paper's order
    assert [rows[r]["model_name"] for r in ("w_2", "w_4")] == ["low-order torsion", "high-order torsion"]


def test_preset_values_and_provenance():
    p = paper_preset()
    assert (p.m_y1, p.m_y2, p.m_s, p.L, p.a) == (7.53, 7.61, 510.0, 0.8, 0.45)
    assert p.drive_inertia == "rotor_and_lead" and p.lead == pytest.approx(5e-3, rel=ROUND_OFF_RTOL)
    assert p.m_r1_effective == pytest.approx(reflected_rotor_mass(0.000167, 5e-3), rel=ROUND_OFF_RTOL) == pytest.approx(263.7, abs=PRINTED_1DP_ABS)
    assert p.m_r2_effective == pytest.approx(260.6, abs=PRINTED_1DP_ABS)
    assert p.k_e1 == p.k_e2  # eq. 15's single k_e
    prov = paper_preset_provenance()
    json.dumps(prov)
    assert {prov[f]["provenance"] for f in ("m_y1", "m_s", "L", "a", "lead")} == {"printed"}
    assert prov["m_r1"]["provenance"] == "derived" and "Table 2" in prov["m_r1"]["source"]
    for f in ("k_e1", "k_e2", "k_bx", "k_bz", "J_gz", "J_gx"):
        assert prov[f]["provenance"] == "fitted" and "Figs. 10-12" in prov[f]["source"], f
    assert prov["J_gz"]["printed"] == "78.0 kg m^2" and prov["J_gz"]["eq22_value"] == pytest.approx(28.01, abs=PRINTED_2DP_ABS)
    assert prov["_fit"]["unidentifiable"] == [] and prov["_fit"]["weakly_determined"] == []


def test_fit_residual_is_the_floor_the_zg_identities_allow():
    fit = paper_preset_fit()
    errors = np.array([row["relative_error"] for row in fit.after if row["relative_error"] is not None])
    rms = float(np.sqrt(np.mean(errors**2)))
    # the printed end points change the product of the frequencies by -2.3 %, which no
    # parameter set can (docs/paper-notes.md section 8): the frequencies miss by ~0.4 % rms
    t3 = {r["row"]: r["frequency_hz"] for r in paper.TABLE3}
    end = {t["mode"]: t["frequency_hz"] for t in paper.FIGURE_TRENDS if t["source"] == "model"}
    change = end["axial and torsion"][1] * end["pitch and torsion"][1] / (t3["w_3"] * t3["w_5"]) - 1.0
    assert change == pytest.approx(-0.023, abs=PRINTED_3DP_ABS)
    # The floor, in closed form: the model keeps f_3 f_5 at 0 and 300 mm, so with relative
    # errors -y at Z_g = 0 and +z at 300 mm on both modes, (1 - y) = s (1 + z), s = sqrt(1 + change);
    # the least sum of squares 2 y^2 + 2 z^2 on that line is at z = s (1 - s) / (1 + s^2). The other
    # four frequencies (48.4 and 317.2 Hz at both heights) can be met: over all eight rows
    s = np.sqrt(1.0 + change)
    z = s * (1.0 - s) / (1.0 + s**2)
    y = 1.0 - s - s * z
    floor = np.sqrt((2 * y**2 + 2 * z**2) / errors.size)
    assert errors.size == 8 and floor == pytest.approx(0.0041, abs=PRINTED_4DP_ABS)  # the ~0.4 % above
    # no parameter set beats the floor; the fit reaches it (to 2e-5: the w_4 shape term's share)
    assert floor * (1 - UPDATE_FREQ_RTOL) <= rms <= floor * (1 + PRESET_FIT_ABOVE_FLOOR)


def test_old_reading_stays_available_as_a_named_preset():
    assert set(PRESETS) == {"paper", "paper_nut_mass"}
    old = preset("paper_nut_mass")
    assert old == paper_preset_nut_mass()
    assert old.drive_inertia == "nut_only" and (old.J_gz, old.J_gx) == (78.0, 51.0)
    # it reproduces Table 3's frequencies exactly, as before ...
    np.testing.assert_allclose(modes(old).frequencies_hz[1:], [r["frequency_hz"] for r in paper.TABLE3[1:]],
                               rtol=UPDATE_FREQ_RTOL)
    assert paper_preset_nut_mass_fit().cost < 1e-12
    # ... with nine exact solutions, and misses the Z_g trend of Figs. 10-12 by far
    assert len(paper_preset_nut_mass_fit().alternatives) >= 5
    worst = max(r["error"] for r in zg_trend_comparison(old) if r["source"] == "model")
    assert worst > 0.1
    # its masses are those of eq. 14 as printed
    M, _ = system_matrices(old)
    np.testing.assert_array_equal(np.diag(M), [7.53, 7.61, 510.0, 78.0, 51.0])
    with pytest.raises(ValueError, match="unknown preset"):
        preset("nope")


def test_table3_comparison_against_table4():
    for r in table3_comparison()[1:]:
        measured = r["table4_measured_hz"]
        assert r["model_error_vs_measured"] == pytest.approx(abs(r["model_hz"] - measured) / measured, rel=ROUND_OFF_RTOL)
        # within 1 % of Table 3, so within 1 % x paper / measured of the paper's own error against
        # Table 4, and half a unit of the last decimal it prints that error with (0.063, 0.13)
        printed = r["paper_error_vs_measured"]
        half_unit = 0.5 * 10.0 ** -len(repr(printed).split(".")[1])
        bound = PRESET_TABLE3_RTOL * r["paper_hz"] / measured + half_unit
        assert r["model_error_vs_measured"] == pytest.approx(r["paper_error_vs_measured"], abs=bound)
