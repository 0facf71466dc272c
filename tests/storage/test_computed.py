"""Values computed once per installation (ddfs.storage.computed): kept in the given folder for
the next process and read back exactly; a file that does not verify is never run, only logged
and computed again; in memory only without a folder; the paper preset's fit read back by a
second real process."""

from __future__ import annotations

import hashlib
import json
import logging
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ddfs.science.friction_model import StribeckParameters
from ddfs.science.identification.updating import UpdateResult
from ddfs.storage import computed

VALUE = {"k_e": 1.113e8, "pair": (1, 2.5), "none": None, "nan": float("nan"), "friction": StribeckParameters(30.2, 117.7, 1.22e-3, 2.0, 120.0)}


def _counted(name: str, value=VALUE):
    calls = []

    def compute():
        calls.append(1)
        return value

    return compute, calls


def _path(folder: Path, name: str, compute) -> Path:
    return folder / f"{name}-{computed.value_digest(compute)}.json"


def _as_a_new_process_sees_it(folder: Path, name: str, compute) -> None:
    """Forget the value in this process's memory (what a new process starts with)."""
    computed._memo.pop((os.fspath(folder), name, computed.value_digest(compute)), None)


def _same(a, b) -> bool:
    """Equal, NaN included, of the same types all the way down."""
    return json.dumps(computed.encode(a)) == json.dumps(computed.encode(b))


def test_a_value_is_stored_once_and_read_back_exactly_by_the_next_process(tmp_path):
    compute, calls = _counted("demo-value")
    first = computed.stored("demo-value", compute, expected=dict, folder=tmp_path)
    assert first is VALUE and computed.stored("demo-value", compute, expected=dict, folder=tmp_path) is VALUE
    path = _path(tmp_path, "demo-value", compute)
    assert path.is_file() and len(calls) == 1
    _as_a_new_process_sees_it(tmp_path, "demo-value", compute)
    again = computed.stored("demo-value", compute, expected=dict, folder=tmp_path)
    assert len(calls) == 1 and again is not VALUE and _same(again, VALUE)
    assert type(again["pair"]) is tuple and type(again["friction"]) is StribeckParameters and np.isnan(again["nan"])
    assert not [p for p in tmp_path.iterdir() if p.suffix == ".tmp"]


@pytest.mark.parametrize("damage", ["cut short", "payload edited", "header of another value", "another type",
                                    "a class outside the science core", "a pickle"])
def test_a_file_that_does_not_verify_is_computed_again_and_replaced(tmp_path, caplog, damage):
    name = "damaged"
    compute, calls = _counted(name)
    path = _path(tmp_path, name, compute)
    computed.stored(name, compute, expected=dict, folder=tmp_path)
    _as_a_new_process_sees_it(tmp_path, name, compute)
    whole = path.read_bytes()
    head, payload = whole.split(b"\n", 1)
    header = json.loads(head)

    def rewritten(data) -> bytes:  # a well-formed file whose header matches its payload
        body = json.dumps(data).encode()
        return json.dumps({**header, "sha256": hashlib.sha256(body).hexdigest()}).encode() + b"\n" + body

    ran = tmp_path / "ran"
    damaged = {
        "cut short": whole[: len(whole) // 2],
        "payload edited": head + b"\n" + payload.replace(b"1.113e8", b"2.226e8").replace(b"111300000.0", b"222600000.0"),
        "header of another value": json.dumps({**header, "name": "other"}).encode() + b"\n" + payload,
        "another type": rewritten({"list": [1.0]}),
        "a class outside the science core": rewritten({"dataclass": ["pathlib:Path", {}]}),
        "a pickle": b"cos\nsystem\n(S'touch " + str(ran).encode() + b"'\ntR.",
    }[damage]
    assert damaged != whole
    path.write_bytes(damaged)
    with caplog.at_level(logging.WARNING, logger="ddfs.storage.computed"):
        value = computed.stored(name, compute, expected=dict, folder=tmp_path)
    assert value is VALUE and len(calls) == 2  # computed again ...
    assert path.read_bytes() == whole  # ... and stored whole again
    assert [r.getMessage() for r in caplog.records if r.name == "ddfs.storage.computed"][0].startswith(
        f"computing {name} again: {path} cannot be used (")
    assert not ran.exists()


def test_what_cannot_be_stored_stays_in_memory_with_a_warning(tmp_path, caplog):
    compute, calls = _counted("array", {"samples": np.arange(3.0)})
    with caplog.at_level(logging.WARNING, logger="ddfs.storage.computed"):
        value = computed.stored("array", compute, expected=dict, folder=tmp_path)
    assert computed.stored("array", compute, expected=dict, folder=tmp_path) is value and len(calls) == 1
    assert not list(tmp_path.iterdir())
    assert "array is kept in memory only" in caplog.text and "numpy.ndarray" in caplog.text


def test_without_a_folder_values_stay_in_memory(tmp_path):
    compute, calls = _counted("memory-only")
    assert computed.stored("memory-only", compute, expected=dict, folder=None) is VALUE
    assert computed.stored("memory-only", compute, expected=dict, folder=None) is VALUE and len(calls) == 1
    assert not list(tmp_path.iterdir())


def test_the_codec_refuses_what_it_cannot_give_back():
    for value in (np.float64(1.0), {1: "a"}, {"a"}, Path("/tmp"), [np.ones(2)]):
        with pytest.raises(TypeError, match="cannot store"):
            computed.encode(value)
    for data in ({"dataclass": ["ddfs.science.rig:NoSuchClass", {}]}, {"dataclass": ["ddfs.science.rig:AXES", {}]},
                 {"dataclass": ["ddfs.science.friction_model:StribeckParameters", {"F_C": 1.0, "surprise": 2}]},
                 {"set": [1]}, [1, 2], {"list": [1], "tuple": [2]}):
        with pytest.raises(computed.StoredValueError):
            computed.decode(data)


def test_the_digest_is_sha256_of_the_versions_and_each_file_path_and_bytes(tmp_path):
    root = tmp_path / "pkg"
    (root / "sub").mkdir(parents=True)
    files = [root / "b.py", root / "sub" / "a.py"]
    files[0].write_bytes(b"x = 1\n")
    files[1].write_bytes(b"y = 2\n")
    oracle = hashlib.sha256(b"numpy 2.0 scipy 1.14" + b"b.py" + b"x = 1\n" + b"sub/a.py" + b"y = 2\n").hexdigest()[:16]
    assert computed.source_digest(root, files[::-1], "numpy 2.0 scipy 1.14") == oracle
    files[1].write_bytes(b"y = 3\n")  # one byte of one file
    assert computed.source_digest(root, files, "numpy 2.0 scipy 1.14") != oracle
    files[1].write_bytes(b"y = 2\n")
    assert computed.source_digest(root, files, "numpy 2.1 scipy 1.14") != oracle
    # the installed digest covers the science core and the module that computes the value
    science = sorted((Path(computed.__file__).parents[1] / "science").rglob("*.py"))
    assert len(science) > 50
    this = Path(__file__).resolve()
    ours = computed.value_digest(_counted)
    import numpy
    import scipy
    assert ours == computed.source_digest(Path(computed.__file__).parents[1], science,
                                          f"numpy {numpy.__version__} scipy {scipy.__version__}")
    assert not this.is_relative_to(Path(computed.__file__).parents[1])  # a test module is not hashed


def test_a_value_computed_from_another_does_not_wait_for_itself(tmp_path):
    inner, _ = _counted("inner")

    def outer():
        return computed.stored("inner", inner, expected=dict, folder=tmp_path)["k_e"] * 2

    assert computed.stored("outer", outer, expected=float, folder=tmp_path) == 2.226e8


def test_a_second_process_reads_the_paper_preset_fit_and_gets_the_same_rig(tmp_path):
    code = ("import sys; from ddfs.science.identification import updating; fits = []; real = updating.update_model; "
            "updating.update_model = lambda *a, **k: (fits.append(1), real(*a, **k))[1]; "
            "from ddfs.science.presets import paper_rig; paper_rig.update_model = updating.update_model; "
            "from ddfs.services.rigs import preset_parameters; "
            "rig = preset_parameters('paper_nut_mass', computed_dir=sys.argv[1]); print(len(fits), repr(rig.to_dict()))")
    runs = [subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, check=True,
                           env=dict(os.environ)).stdout.split(" ", 1) for _ in range(2)]
    assert runs[0][0] == "1" and runs[1][0] == "0", runs  # fitted in the first process only
    assert runs[0][1] == runs[1][1]  # every field to the last digit
    (stored,) = tmp_path.iterdir()
    assert stored.name.startswith("preset-fit-paper_nut_mass-") and stored.suffix == ".json"
    head = json.loads(stored.read_bytes().split(b"\n", 1)[0])
    assert head["type"] == f"{UpdateResult.__module__}:UpdateResult" and head["format"] == computed.FORMAT
