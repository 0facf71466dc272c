import json

import numpy as np
import pytest

from ddfs.science import paper
from ddfs.science.dynamics import modes, paper_preset, paper_preset_fit, paper_preset_provenance, table3_comparison
from tests.tolerances import UPDATE_FREQ_RTOL


def test_preset_reproduces_table3_frequencies_by_computation():
    res = modes(paper_preset())
    np.testing.assert_allclose(res.frequencies_hz[1:], [r["frequency_hz"] for r in paper.TABLE3[1:]], rtol=UPDATE_FREQ_RTOL)
    fit = paper_preset_fit()
    assert fit.cost < 1e-12


def test_preset_values_and_provenance():
    p = paper_preset()
    assert (p.m_y1, p.m_y2, p.m_s, p.J_gz, p.J_gx, p.L, p.a) == (7.53, 7.61, 510.0, 78.0, 51.0, 0.8, 0.45)
    assert p.lead == pytest.approx(5e-3)
    assert p.friction["y1"].v_s == pytest.approx(73.2533e-3 / 60)
    prov = paper_preset_provenance()
    json.dumps(prov)
    assert "fitted" in prov["k_e1"]["source"] and "N m/rad" in prov["k_e1"]["printed"]
    assert prov["J_gz"]["eq22_value"] == pytest.approx(28.01, abs=0.01)
    assert prov["J_gx"]["eq22_value"] == pytest.approx(8.86, abs=0.01)


def test_table3_comparison_against_table4():
    rows = table3_comparison()
    assert [r["paper_hz"] for r in rows] == [0.0, 48.4, 147.5, 317.2, 341.6]
    for r in rows[1:]:
        # the preset reproduces Table 3, so its error against Table 4 is the paper's own
        assert r["model_error_vs_measured"] == pytest.approx(r["paper_error_vs_measured"], abs=1e-3)
