"""The one CSV writer: formula cells neutralised (OWASP), numbers kept exact, read back by the
csv module and by the product's own CSV reader as what was written."""

from __future__ import annotations

import csv
import io

import numpy as np

from ddfs.ingest import parse_file
from ddfs.ingest.csv_writer import columns_csv, neutralise_formula, rows_csv
from ddfs.ingest.export import measurement_to_csv

HOSTILE = ['=HYPERLINK("http://x","y")', "@SUM(1+1)*cmd", "+cmd|' /C calc'!A0", "-2+3", "\t=1", "\r=1", "\n=1"]


def test_every_formula_start_is_neutralised_and_numbers_are_not():
    for text in HOSTILE:
        assert neutralise_formula(text) == "'" + text
    for plain in ("-1.5", "+2", "1e-3", "-.5E+2", "time [s]", "", "a=b"):
        assert neutralise_formula(plain) == plain


def test_rows_keep_exact_numbers_and_neutralise_text_whoever_wrote_it():
    out = rows_csv(["=name", "value"], [[text, 1.0 / 3.0] for text in HOSTILE] + [[None, -0.1], ["-1.5", np.float64(2.5)], [3, True]])
    rows = list(csv.reader(io.StringIO(out, newline="")))
    assert rows[0] == ["'=name", "value"]
    assert [r[0] for r in rows[1:len(HOSTILE) + 1]] == ["'" + t for t in HOSTILE]
    assert rows[1][1] == repr(1.0 / 3.0) and float(rows[1][1]) == 1.0 / 3.0
    assert rows[-3:] == [["", "-0.1"], ["-1.5", "2.5"], ["3", "True"]]
    assert out.endswith("3,True\r\n")  # RFC 4180 line ends, as the dataset CSV's


def test_columns_round_trip_through_the_csv_reader(tmp_path):
    values = np.array([0.1, -1.5e-300, 1.0 / 3.0, 12345678.901234567])
    out = columns_csv(["time [s]", "@SUM(1+1)*cmd [m]"], [np.arange(4) * 1e-3, values])
    assert out.splitlines()[0] == b"time [s],'@SUM(1+1)*cmd [m]"
    path = tmp_path / "out.csv"
    path.write_bytes(out)
    parsed = parse_file(path, filename="out.csv", kind="sweep_sine", meta={"inputs": ["'@SUM(1+1)*cmd"], "outputs": []})
    assert parsed.measurement.channel("'@SUM(1+1)*cmd").values.tolist() == values.tolist()
    assert measurement_to_csv(parsed.measurement).splitlines()[1:] == out.splitlines()[1:]
