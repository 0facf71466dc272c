"""The importers over the test files of the libraries they rely on (pyuff's vendor UFF files,
npTDMS's real files and the files npTDMS's own suite builds): every file is stored with the
values the peer library itself reads, or refused with a message naming the dataset type or the
feature it lacks; never another error."""

from __future__ import annotations

import numpy as np
import pytest

from ddfs.ingest import IngestError, parse_file
from ddfs.ingest.units import parse_unit
from tests.real_data import peer_files
from tests.tolerances import ROUND_OFF_RTOL

#: What a refusal names: the dataset or function type, or the feature the file lacks.
REFUSALS = ("dataset types present:", "function type", "declares", "same length", "no data rows", "not numeric",
            "truncated", "groups")

UFF_FILES = peer_files("pyuff", "*.uff")
#: The files that hold records the kinds store, and which kind.
UFF_STORED = {"MPSTD#Set001_2024_10_08_10_27_07.uff": "sweep_sine", "MPSTD#Set001_2024_10_08_10_27_07_fixed_test.uff": "sweep_sine",
              "Sample_UFF58_ascii.uff": "sweep_sine", "Sample_UFF58b_bin.uff": "sweep_sine", "binary8byte.uff": "sweep_sine",
              "time-history-not-all-columns-filled.uff": "sweep_sine", "non_ascii_header.uff": "frf"}


def _refused_for_a_named_reason(exc: IngestError) -> None:
    assert exc.status in (413, 415, 422), exc
    assert any(r in exc.detail for r in REFUSALS), f"{exc.title}: {exc.detail}"


def _uff_records(path):
    import pyuff

    uff = pyuff.UFF(str(path))
    types = list(np.atleast_1d(uff.get_set_types()))
    sets = uff.read_sets([i for i, t in enumerate(types) if t == 58])
    return [sets] if isinstance(sets, dict) else list(sets)


@pytest.mark.parametrize("path", UFF_FILES, ids=[p.name for p in UFF_FILES])
@pytest.mark.parametrize("kind", ["sweep_sine", "frf"])
def test_every_pyuff_file_is_stored_as_pyuff_reads_it_or_refused_for_a_named_reason(path, kind) -> None:
    try:
        parsed = parse_file(path, filename=path.name, kind=kind)
    except IngestError as exc:
        assert UFF_STORED.get(path.name) != kind, f"{path.name} should be stored as {kind}: {exc}"
        _refused_for_a_named_reason(exc)
        return
    assert UFF_STORED.get(path.name) == kind
    m = parsed.measurement
    original = parsed.meta.get("original_units", {})
    for record, theirs in zip(parsed.meta["uff"]["records"], _uff_records(path)):
        name = record["channel"]
        # in SI: a record in g is stored in m/s^2, as the unit table converts it
        data = np.asarray(theirs["data"]) * (parse_unit(original[name]).factor if name in original else 1.0)
        if np.iscomplexobj(data):
            np.testing.assert_array_equal(m[f"{name}_re"], data.real)
            np.testing.assert_array_equal(m[f"{name}_im"], data.imag)
        else:
            np.testing.assert_array_equal(m[name], data)
    axis = "frequency" if kind == "frf" else "time"
    np.testing.assert_allclose(m[axis], np.asarray(_uff_records(path)[0]["x"], dtype=float), rtol=ROUND_OFF_RTOL, atol=0)


TDMS_FILES = peer_files("nptdms", "*.tdms")


@pytest.mark.parametrize("path", TDMS_FILES, ids=[p.name for p in TDMS_FILES])
def test_every_nptdms_file_is_stored_as_nptdms_reads_it(path) -> None:
    from nptdms import TdmsFile

    theirs = TdmsFile.read(str(path))
    for group in theirs.groups():
        parsed = parse_file(path, filename=path.name, kind="sweep_sine", settings={"group": group.name})
        m = parsed.measurement
        for ch in group.channels():
            np.testing.assert_array_equal(m[ch.name], ch[:].astype(np.float64))
        increment = group.channels()[0].properties.get("wf_increment")
        if increment:
            assert m.sample_rate == pytest.approx(1.0 / increment, rel=ROUND_OFF_RTOL)


def _scenarios():
    from nptdms.test import scenarios

    return [s() for s in scenarios._scenarios]


def _as_stored(values: np.ndarray) -> dict[str, np.ndarray]:
    values = np.asarray(values)
    if values.dtype.kind == "c":
        return {"_re": values.real, "_im": values.imag}
    if values.dtype.kind == "M":
        return {"": (values - values[0]) / np.timedelta64(1, "ns") * 1e-9}
    return {"": values.astype(np.float64)}


@pytest.mark.parametrize("generated, expected", _scenarios())  # each a pytest.param named after its builder
def test_nptdms_scenarios_are_stored_as_nptdms_reads_them_or_refused_for_a_named_reason(tmp_path, generated, expected) -> None:
    path = tmp_path / "scenario.tdms"
    path.write_bytes(generated.get_bytes_io_file().getvalue())
    for group in sorted({g for g, _ in expected}) or ["group"]:
        try:
            # these files carry no waveform clock: a sample rate makes them a time record
            parsed = parse_file(path, filename=path.name, kind="sweep_sine", settings={"group": group, "sample_rate": 1.0})
        except IngestError as exc:
            _refused_for_a_named_reason(exc)
            continue
        m = parsed.measurement
        renamed = parsed.meta.get("column_map", {})
        for (g, channel), values in expected.items():
            if g != group:
                continue
            for suffix, stored in _as_stored(values).items():
                name = renamed.get(channel + suffix, channel + suffix)
                np.testing.assert_array_equal(m[name], stored)
