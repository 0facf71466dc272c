"""The one number formatter of the views (ddfs.pages.figures.numbers): values rounded to their
uncertainty by the PDG rule, engineering exponents, never a float dump; and the rounded cells
kept exact in the report's CSV."""

from __future__ import annotations

import csv
import io

import pytest

import numpy as np

from ddfs.pages.figures.numbers import cell, interval, percent, scaled, significant, table_cell, uncertain
from ddfs.pages.figures.spec import FOLD_AFTER, SUMMARY_ROWS, Column, Table
from ddfs.pages.figures.units import DEG, MM, PERCENT, UM, decibels, phase_deg
from ddfs.pages.report import table_csv, table_html
from tests.tolerances import ROUND_OFF_RTOL, UNIT_SCALING_RTOL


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
    assert percent(0.0638) == {"value": pytest.approx(6.38, rel=UNIT_SCALING_RTOL), "text": "6.38"}
    assert percent(1.76e-7)["text"] == "< 0.01" and percent(None) is None
    assert cell(1.0 / 3.0) == {"value": 1.0 / 3.0, "text": "0.3333"}


def test_report_shows_the_text_and_its_csv_keeps_the_exact_value():
    exact = 526.1612345678
    table = {"id": "masses", "title": "Masses", "columns": [{"key": "mass", "label": "Mass", "unit": "kg"}],
             "rows": [{"mass": cell(exact, uncertain(exact, 0.235))}]}
    assert "526.16 ± 0.23" in table_html(table)
    rows = list(csv.reader(io.StringIO(table_csv(table))))
    assert rows == [["Mass (kg)"], [repr(exact)]]


def test_a_table_sends_every_number_as_the_text_the_page_shows():
    table = Table(id="t", title="T", columns=[Column(key="id", label="Dataset"), Column(key="f", label="f", unit="Hz", digits=4),
                                              Column(key="n", label="Count", unit=""), Column(key="ok", label="Fitted"),
                                              Column(key="xs", label="Values", digits=3), Column(key="name", label="Name")],
                  rows=[{"id": 123456, "f": 1234567.0, "n": 1234567, "ok": True, "xs": [1.23456, None, 2], "name": "y1",
                         "hidden": 0.123456789}])
    (row,) = table.rows
    # an id is written whole; a quantity (even an integer one) as the server rounds it, 1.235e6
    assert row["id"] == {"value": 123456, "text": "123456"}
    assert row["f"] == {"value": 1234567.0, "text": "1.235e6"} and row["n"]["text"] == "1.235e6"
    assert row["ok"] == {"value": True, "text": "yes"} and row["xs"] == {"value": [1.23456, None, 2], "text": "1.23, –, 2"}
    assert row["name"] == "y1" and row["hidden"] == 0.123456789  # not a column: left as it is
    assert table.summary_rows is None
    # a cell already rounded by its view is kept, and a re-validation changes nothing
    again = Table.model_validate(table.model_dump(mode="json"))
    assert again.rows == [{**row, "hidden": 0.123456789}]
    long = Table(id="l", title="L", columns=[Column(key="i", label="i")], rows=[{"i": i} for i in range(FOLD_AFTER + 1)])
    assert long.summary_rows == SUMMARY_ROWS
    assert table_cell(2.5, digits=2) == {"value": 2.5, "text": "2.5"} and table_cell(None) is None


def test_units_scale_in_one_place_and_decibels_leave_a_gap_at_zero():
    assert MM(0.15) == pytest.approx(150.0, rel=UNIT_SCALING_RTOL) and MM.unit == "mm" and UM.unit == "µm" and PERCENT(0.25) == pytest.approx(25.0, rel=UNIT_SCALING_RTOL)
    assert MM([0.1, None]) == [pytest.approx(100.0, rel=UNIT_SCALING_RTOL), None] and MM(None) is None
    assert DEG(np.pi) == pytest.approx(180.0, rel=UNIT_SCALING_RTOL)
    assert scaled(0.15, MM) == "150 mm" and scaled(2.5e-6, UM) == "2.5 µm"
    h = np.array([1.0, 10.0j, 0.0, 1e-3])
    db = decibels(h)
    assert db[:2].tolist() == [0.0, 20.0] and np.isnan(db[2]) and db[3] == pytest.approx(-60.0, rel=ROUND_OFF_RTOL)
    assert phase_deg(np.array([1j, -1.0])).tolist() == [90.0, 180.0]
