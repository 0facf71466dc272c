"""The export's steps one by one (ddfs.storage.backup): a table's rows as entries of at most the
entry limit, and the byte budget a restore accepts. The whole export and restore are tested
through ``ddfs export`` / ``ddfs restore`` (tests/cli/test_backup_limits.py)."""

from __future__ import annotations

import io
import zipfile

import pytest

from ddfs.storage.backup import ExportError, _Budget, _RowEntries


def test_rows_go_on_in_further_parts_before_an_entry_would_pass_the_limit():
    lines = [f'{{"id":{k},"x":"{"a" * k}"}}\n'.encode() for k in range(12)]
    limit = 60
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as zf:
        entries = _RowEntries(zf, "rigs", limit)
        try:
            for line in lines:
                entries.write(line)
            entries.flush()
        finally:
            entries.close()
    with zipfile.ZipFile(buffer) as zf:
        names = zf.namelist()
        parts = [zf.read(n) for n in names]
    # the first part is the table's own name, the next ones numbered from 1, in order
    assert names == entries.names == ["tables/rigs.jsonl"] + [f"tables/rigs.{k}.jsonl" for k in range(1, len(names))]
    assert b"".join(parts) == b"".join(lines)  # every row once, in order, none cut
    assert all(len(p) <= limit for p in parts)
    # each part holds as many whole rows as fit: the next row would have passed the limit
    rows = [p.splitlines(keepends=True) for p in parts]
    assert all(len(p) + len(nxt[0]) > limit for p, nxt in zip(parts, rows[1:]))


def test_an_empty_table_is_one_empty_entry():
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as zf:
        entries = _RowEntries(zf, "jobs", 100)
        entries.flush()
        entries.close()
    with zipfile.ZipFile(buffer) as zf:
        assert zf.namelist() == ["tables/jobs.jsonl"] and zf.read("tables/jobs.jsonl") == b""


def test_the_budget_refuses_the_byte_past_the_total_naming_where():
    budget = _Budget(100)
    budget.count(60, "a row of rigs")
    budget.count(40, "a row of rigs")  # exactly the total: accepted
    with pytest.raises(ExportError, match="at binary/blobs/3.data: a restore would refuse it"):
        budget.count(1, "binary/blobs/3.data")
