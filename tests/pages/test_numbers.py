"""The one number formatter of the views (ddfs.pages.figures.numbers): values rounded to their
uncertainty by the PDG rule, engineering exponents, never a float dump; and the rounded cells
kept exact in the report's CSV."""

from __future__ import annotations

import csv
import io

import pytest

from ddfs.pages.figures.numbers import cell, interval, percent, significant, uncertain
from ddfs.pages.report import table_csv, table_html


@pytest.mark.parametrize("value, u, text", [
    (30.1234, 0.0856, "30.12 ± 0.09"),        # leading digits 856: one digit
    (526.16, 0.235, "526.16 ± 0.23"),         # 235: two digits
    (522.9, 0.277, "522.90 ± 0.28"),          # the value keeps the uncertainty's last place
    (3.2129e-21, 0.974, "0.0 ± 1.0"),         # 974 rounds up to 1.0 (two digits); a value below its uncertainty
    (0.0012242, 6.53e-6, "(1.224 ± 0.007)e-3"),       # 653: one digit
    (111256022.4, 5.2e5, "(111.3 ± 0.5)e6"),  # a stiffness in N/m, exponent written once
    (-1.5, 0.6, "-1.5 ± 0.6"),
    (36223073.64, 0.525, "36.2231e6 ± 0.5"),  # a 1e-8 relative error is not rounded to (at most 6 digits)
    (30.0, None, "30"), (30.0, 0.0, "30"), (30.0, float("nan"), "30"),
])
def test_uncertain_rounds_the_value_to_its_uncertainty(value, u, text):
    assert uncertain(value, u) == text


@pytest.mark.parametrize("value, text", [
    (111256022.421, "111.3e6"), (0.0012212, "1.221e-3"), (30.204, "30.2"), (2.0, "2"), (999.96, "1000"),
    (5, "5"), (1234567, "1.235e6"), (None, "–"), ("y1", "y1"), (0.0, "0"), (-0.00004, "-40e-6"),
])
def test_significant(value, text):
    assert significant(value) == text


def test_interval_percent_and_cell():
    assert interval(29.949, 30.297, uncertainty=0.0856) == "[29.95, 30.30]"
    assert interval(-1.9762, 1.9762, uncertainty=0.974) == "[-2.0, 2.0]"
    assert interval(None, 1.0) == "–"
    assert percent(0.0638) == {"value": pytest.approx(6.38), "text": "6.38"}
    assert percent(1.76e-7)["text"] == "< 0.01" and percent(None) is None
    assert cell(1.0 / 3.0) == {"value": 1.0 / 3.0, "text": "0.3333"}


def test_report_shows_the_text_and_its_csv_keeps_the_exact_value():
    exact = 526.1612345678
    table = {"id": "masses", "title": "Masses", "columns": [{"key": "mass", "label": "Mass", "unit": "kg"}],
             "rows": [{"mass": cell(exact, uncertain(exact, 0.235))}]}
    assert "526.16 ± 0.23" in table_html(table)
    rows = list(csv.reader(io.StringIO(table_csv(table))))
    assert rows == [["Mass (kg)"], [repr(exact)]]
