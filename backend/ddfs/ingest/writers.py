"""Measurement -> files in the formats the importers read: CSV, NI TDMS, UFF 58 / 58b.

Used by the virtual test bench and the demo campaign (and by tests) so that generated data goes
through exactly the parsing path of a user's upload. Each writer is the inverse of its reader:
``parse_file`` of the output gives back the same channels and numbers (UFF ASCII keeps 6
significant digits, so time records are written as binary 58b in double precision by default).
"""

from __future__ import annotations

import contextlib
import io
import pathlib
import warnings

import numpy as np

from ddfs.science.measurement import Measurement

from .export import measurement_to_csv

__all__ = ["write_csv", "write_tdms", "write_uff", "write_measurement", "FORMATS", "UFF_NAME_LENGTH"]

FORMATS = {"csv": ".csv", "tdms": ".tdms", "uff": ".uff"}
#: A UFF 58 response entity name holds 10 characters (record 6).
UFF_NAME_LENGTH = 10


def write_csv(measurement: Measurement, path: pathlib.Path) -> pathlib.Path:
    """CSV with ``name [unit]`` headers (:func:`ddfs.ingest.measurement_to_csv`)."""
    path = pathlib.Path(path)
    path.write_bytes(measurement_to_csv(measurement))
    return path


def write_tdms(measurement: Measurement, path: pathlib.Path, *, group: str = "ddfs",
               properties: dict | None = None) -> pathlib.Path:
    """One TDMS group, one channel per measurement channel, ``unit_string`` per channel.

    Uniformly sampled records also get ``wf_increment``/``wf_start_offset`` on every channel,
    as NI DAQ software writes them; the time channel is kept too, so the importer reads it.
    """
    from nptdms import ChannelObject, GroupObject, RootObject, TdmsWriter

    path = pathlib.Path(path)
    props = {}
    if measurement.sample_rate:
        t0 = float(measurement["time"][0]) if "time" in measurement else 0.0
        props = {"wf_increment": 1.0 / measurement.sample_rate, "wf_start_offset": t0}
    objects = [RootObject(properties={"title": path.stem, **{k: str(v) for k, v in (properties or {}).items()}}),
               GroupObject(group)]
    for c in measurement.channels:
        objects.append(ChannelObject(group, c.name, np.asarray(c.values, dtype=np.float64),
                                     properties={"unit_string": c.unit, **props}))
    with TdmsWriter(str(path)) as writer:
        writer.write_segment(objects)
    return path


_UFF58_COMMON = dict(
    ver_num=0, load_case_id=0, z_axis_value=0.0, abscissa_len_unit_exp=0, abscissa_force_unit_exp=0,
    abscissa_temp_unit_exp=0, ordinate_len_unit_exp=0, ordinate_force_unit_exp=0, ordinate_temp_unit_exp=0,
    orddenom_spec_data_type=0, orddenom_len_unit_exp=0, orddenom_force_unit_exp=0, orddenom_temp_unit_exp=0,
    orddenom_axis_units_lab="NONE", z_axis_spec_data_type=0, z_axis_len_unit_exp=0, z_axis_force_unit_exp=0,
    z_axis_temp_unit_exp=0, z_axis_axis_units_lab="NONE", id2="NONE", id3="NONE", id4="NONE", id5="NONE",
)


def _check_uff_name(name: str) -> None:
    if not name or len(name) > UFF_NAME_LENGTH or "," in name:
        raise ValueError(f"channel name {name!r} cannot be a UFF 58 response entity name "
                         f"(1-{UFF_NAME_LENGTH} characters, no comma)")


def _uniform_increment(x: np.ndarray, what: str) -> float:
    step = np.diff(x)
    if x.size < 2 or np.any(step <= 0) or np.ptp(step) > 1e-9 * abs(step.mean()):
        raise ValueError(f"UFF 58 needs a uniformly spaced {what} axis")
    return float((x[-1] - x[0]) / (x.size - 1))


def write_uff(measurement: Measurement, path: pathlib.Path, *, binary: bool = True) -> pathlib.Path:
    """UFF dataset 58 (``binary=False``) or 58b: one record per channel.

    A time record (``time`` channel) gives function type 1 records, one per other channel,
    named by the response entity name; an FRF (``frequency`` + ``<ch>_re``/``<ch>_im``) gives
    function type 4 records in double-precision complex. Other real channels of an FRF
    (coherence ...) are not written: a UFF 58 file holds one function type.

    Raises
    ------
    ValueError
        Non-uniform abscissa, or a channel name that does not fit a UFF entity name.
    """
    import pyuff

    path = pathlib.Path(path)
    records = []
    if "time" in measurement:
        t = measurement["time"]
        dt = _uniform_increment(t, "time")
        if measurement.sample_rate:
            dt = 1.0 / measurement.sample_rate
        for c in measurement.channels:
            if c.name == "time":
                continue
            _check_uff_name(c.name)
            records.append(pyuff.prepare_58(
                binary=int(binary), id1=f"{c.name} time record", func_type=1, rsp_ent_name=c.name, rsp_node=0, rsp_dir=0,
                ref_ent_name="NONE", ref_node=0, ref_dir=0, ord_data_type=4, num_pts=c.length, abscissa_spacing=1,
                abscissa_min=float(t[0]), abscissa_inc=dt, abscissa_spec_data_type=17, abscissa_axis_units_lab="s",
                ordinate_spec_data_type=0, ordinate_axis_units_lab=c.unit or "NONE", data=c.values.copy(),
                x=t.copy(), **_UFF58_COMMON))
    elif "frequency" in measurement:
        f = measurement["frequency"]
        df = _uniform_increment(f, "frequency")
        for name in measurement.complex_names():
            _check_uff_name(name)
            unit = measurement.channel(f"{name}_re").unit
            records.append(pyuff.prepare_58(
                binary=int(binary), id1=f"FRF {name}", func_type=4, rsp_ent_name=name, rsp_node=0, rsp_dir=0,
                ref_ent_name="NONE", ref_node=0, ref_dir=0, ord_data_type=6, num_pts=f.size, abscissa_spacing=1,
                abscissa_min=float(f[0]), abscissa_inc=df, abscissa_spec_data_type=18, abscissa_axis_units_lab="Hz",
                ordinate_spec_data_type=12, ordinate_axis_units_lab=unit or "NONE",
                data=measurement.complex(name).astype(np.complex128), x=f.copy(), **_UFF58_COMMON))
        if not records:
            raise ValueError("an FRF measurement needs <ch>_re/<ch>_im channel pairs to write UFF 58")
    else:
        raise ValueError(f"UFF 58 needs a 'time' or 'frequency' channel; channels: {', '.join(measurement.names)}")
    # pyuff's 58b writer truncates the file it has just written in overwrite mode: append to a fresh file.
    path.unlink(missing_ok=True)
    with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        uff = pyuff.UFF(str(path))
        for record in records:
            uff.write_sets(record, mode="add")
    return path


def write_measurement(measurement: Measurement, path: pathlib.Path, fmt: str | None = None) -> pathlib.Path:
    """Write in ``fmt`` (``"csv"``, ``"tdms"``, ``"uff"``) or the format of ``path``'s extension."""
    path = pathlib.Path(path)
    fmt = fmt or {v: k for k, v in FORMATS.items()}.get(path.suffix.lower())
    if fmt == "csv":
        return write_csv(measurement, path)
    if fmt == "tdms":
        return write_tdms(measurement, path)
    if fmt == "uff":
        return write_uff(measurement, path)
    raise ValueError(f"format must be one of {list(FORMATS)} (or a path ending in one of {list(FORMATS.values())}), got {fmt!r} / {path.name!r}")
