"""The bad-file corpus: every file is refused with its status and a message naming the problem."""

from __future__ import annotations

import json
import pathlib

import pytest

from ddfs.ingest import IngestError, parse_file

CORPUS = pathlib.Path(__file__).parent / "bad_files"
CASES = json.loads((CORPUS / "expected.json").read_text(encoding="utf-8"))


def test_corpus_is_large_enough() -> None:
    assert len(CASES) >= 25
    assert all((CORPUS / c["file"]).exists() for c in CASES)


@pytest.mark.parametrize("case", CASES, ids=[c["file"] for c in CASES])
def test_bad_file_is_refused_with_a_clear_message(case: dict) -> None:
    with pytest.raises(IngestError) as info:
        parse_file(CORPUS / case["file"], filename=case["file"], kind=case["kind"], meta=case["meta"])
    err = info.value
    assert err.status == case["status"], err
    assert case["contains"] in err.detail, f"{err.title}: {err.detail}"
    assert err.title and err.to_dict() == {"title": err.title, "status": err.status, "detail": err.detail}
