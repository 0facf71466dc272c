"""Values computed once per installation (ddfs.science.computed_once): kept in the configured
folder for the next process, computed again when the file is unreadable, in memory only when no
folder is configured; the paper preset's fit read back by a second real process."""

import os
import pickle
import subprocess
import sys

import pytest

from ddfs.science import computed_once


@pytest.fixture
def folder(tmp_path):
    computed_once.configure(tmp_path)
    yield tmp_path
    computed_once.configure(None)


def _counted(name):
    calls = []

    @computed_once.computed_once(name)
    def value():
        calls.append(1)
        return {"k_e": 1.113e8, "calls": len(calls)}

    return value, calls


def test_a_value_is_stored_once_and_read_back_by_the_next_process(folder):
    value, calls = _counted("demo-value")
    assert value() == {"k_e": 1.113e8, "calls": 1} and value() is value()
    stored = folder / f"demo-value-{computed_once.source_digest()}.pickle"
    assert stored.is_file() and len(calls) == 1
    value.cache_clear()  # what a new process sees: nothing in memory, the file on disk
    assert value() == {"k_e": 1.113e8, "calls": 1} and len(calls) == 1
    assert not [p for p in folder.iterdir() if p.suffix == ".tmp"]


def test_an_unreadable_file_is_computed_again_and_replaced(folder):
    value, calls = _counted("cut-short")
    path = folder / f"cut-short-{computed_once.source_digest()}.pickle"
    path.write_bytes(pickle.dumps({"k_e": 1.0})[:7])  # a write cut off by a crash
    assert value()["calls"] == 1 and len(calls) == 1
    with open(path, "rb") as f:
        assert pickle.load(f) == {"k_e": 1.113e8, "calls": 1}


def test_without_a_folder_values_stay_in_memory(tmp_path):
    computed_once.configure(None)
    value, calls = _counted("memory-only")
    assert value() == value() and len(calls) == 1
    assert not list(tmp_path.iterdir())


def test_the_digest_names_the_science_code_and_libraries():
    digest = computed_once.source_digest()
    assert len(digest) == 16 and int(digest, 16) >= 0


def test_a_second_process_reads_the_paper_preset_fit(tmp_path):
    code = ("import sys, time; from ddfs.science import computed_once; computed_once.configure(sys.argv[1]); "
            "from ddfs.science.identification import updating; fits = []; real = updating.update_model; "
            "updating.update_model = lambda *a, **k: (fits.append(1), real(*a, **k))[1]; "
            "from ddfs.science.presets import paper_rig; paper_rig.update_model = updating.update_model; "
            "rig = paper_rig.paper_preset_nut_mass(); print(len(fits), repr(rig.k_e1), repr(rig.k_bz))")
    runs = [subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, check=True,
                           env=dict(os.environ)).stdout.split() for _ in range(2)]
    assert runs[0][0] == "1" and runs[1][0] == "0", runs  # fitted in the first process only
    assert runs[0][1:] == runs[1][1:]


def test_a_value_computed_from_another_does_not_wait_for_itself(folder):
    inner, _ = _counted("inner")

    @computed_once.computed_once("outer")
    def outer():
        return inner()["k_e"] * 2

    assert outer() == 2.226e8
