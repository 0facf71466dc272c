"""Parsing an upload while it arrives (ddfs.ingest.received): a file written block by block
by another thread, the request sent as a hint when the file starts and for certain when it
ends, gives exactly the dataset that parsing the whole file gives, whichever request the
hint was; and a bad file the same error."""

from __future__ import annotations

import multiprocessing
import threading
import time

import numpy as np
import pytest

from ddfs.ingest import IngestError, ReceivedFile, checked_request, parse_file, parse_received
from tests.api.helpers import sweep_csv

SWEEP_META = {"inputs": ["u1"], "outputs": ["y1", "y2"]}
FRICTION = "Axis,v [mm/s],Friction [N]\n" + "y1,5,10\ny2,5,11\n2,10,12\n1.0,10,9\n" * 2000
FRICTION_META = {"columns": {"v": "velocity", "Friction": "force"}}


def _parse_while_writing(path, data: bytes, *, kind, meta, hint, block: int = 4096):
    """parse_received of ``data`` written to ``path`` in blocks by a thread that sends
    ``hint`` (None: no fields before the file) first and (kind, meta) at the end."""
    path.write_bytes(b"")
    theirs, ours = multiprocessing.Pipe(duplex=False)

    def server():
        if hint is not None:
            ours.send(("hint", *hint))
        with path.open("ab") as fh:
            for i in range(0, len(data), block):
                fh.write(data[i:i + block])
                fh.flush()
                time.sleep(0.0005)
        ours.send(("complete", len(data)))
        ours.send(("request", kind, meta))

    writer = threading.Thread(target=server)
    writer.start()
    try:
        return parse_received(ReceivedFile(path, theirs, check=checked_request), filename=path.name)
    finally:
        writer.join()


def _same(a, b) -> None:
    assert (a.format, a.meta, a.warnings, a.measurement.sample_rate) == (b.format, b.meta, b.warnings, b.measurement.sample_rate)
    assert [(c.name, c.unit) for c in a.measurement.channels] == [(c.name, c.unit) for c in b.measurement.channels]
    for x, y in zip(a.measurement.channels, b.measurement.channels):
        np.testing.assert_array_equal(x.values, y.values)  # the same bytes parsed: bit-identical


@pytest.mark.parametrize("hint", ["same", "none", "other kind"])
def test_a_csv_parsed_as_it_arrives_is_the_whole_files_dataset(tmp_path, hint):
    data = b"# a comment line\n" + sweep_csv(n=5000)[0]
    whole = tmp_path / "whole.csv"
    whole.write_bytes(data)
    expected = parse_file(whole, filename="run.csv", kind="sweep_sine", meta=SWEEP_META)
    hints = {"same": ("sweep_sine", SWEEP_META), "none": None, "other kind": ("hammer", {})}
    got = _parse_while_writing(tmp_path / "run.csv", data, kind="sweep_sine", meta=SWEEP_META, hint=hints[hint])
    _same(got, expected)


@pytest.mark.parametrize("hint", [None, ("friction", {"columns": {"nope": "force"}})])
def test_fields_after_the_file_that_read_it_otherwise_read_it_again(tmp_path, hint):
    # Without the kind, the axis column is tokenized as numbers ("y1" fails); the final
    # request reads it as text. A hint naming a column the file lacks is no request at all.
    whole = tmp_path / "whole.csv"
    whole.write_text(FRICTION)
    expected = parse_file(whole, filename="f.csv", kind="friction", meta=FRICTION_META)
    got = _parse_while_writing(tmp_path / "f.csv", FRICTION.encode(), kind="friction", meta=FRICTION_META, hint=hint)
    _same(got, expected)
    np.testing.assert_array_equal(got.measurement["axis"][:4], [1.0, 2.0, 2.0, 1.0])


def test_an_encoding_given_after_the_file_is_applied(tmp_path):
    data = "time [s],force [N],acc [m/s²]\n".encode("cp1252") + "".join(f"{k * 1e-3:.3f},1,{k}\n" for k in range(2000)).encode()
    got = _parse_while_writing(tmp_path / "legacy.csv", data, kind="hammer", meta={"encoding": "cp1252"}, hint=None)
    assert [c.unit for c in got.measurement.channels][2] == "m/s^2"


def test_a_bad_file_gives_the_whole_files_error(tmp_path):
    data = sweep_csv(n=3000)[0] + b"0.5,1,2\n"  # a short last row
    whole = tmp_path / "whole.csv"
    whole.write_bytes(data)
    with pytest.raises(IngestError) as expected:
        parse_file(whole, filename="run.csv", kind="sweep_sine", meta=SWEEP_META)
    for hint in (None, ("sweep_sine", SWEEP_META)):
        with pytest.raises(IngestError) as got:
            _parse_while_writing(tmp_path / "run.csv", data, kind="sweep_sine", meta=SWEEP_META, hint=hint)
        assert (got.value.title, got.value.detail) == (expected.value.title, expected.value.detail)


def test_a_binary_format_waits_for_the_whole_file(tmp_path):
    from tests.ingest.writers import write_mat5

    t = np.arange(2000) * 1e-3
    write_mat5(tmp_path / "whole.mat", {"time": t, "force": np.sin(t), "acc": np.cos(t)})
    data = (tmp_path / "whole.mat").read_bytes()
    expected = parse_file(tmp_path / "whole.mat", filename="r.mat", kind="hammer")
    _same(_parse_while_writing(tmp_path / "r.mat", data, kind="hammer", meta={}, hint=None, block=512), expected)
