"""Write test files with the real writer libraries (npTDMS, pyuff, scipy.io, h5py).

Shared by the format tests and the bad-file corpus script, so both build files the same way.
"""

from __future__ import annotations

import pathlib
import time

import h5py
import numpy as np
import pyuff
import scipy.io
from nptdms import ChannelObject, GroupObject, RootObject, TdmsWriter


def write_tdms(path: pathlib.Path, groups: dict[str, dict[str, tuple[np.ndarray, dict]]]) -> None:
    """``groups``: group -> channel -> (values, properties)."""
    with TdmsWriter(str(path)) as writer:
        objects = [RootObject(properties={"title": "ddfs test"})]
        for group, channels in groups.items():
            objects.append(GroupObject(group, properties={"rig": "bench 1"}))
            for name, (values, props) in channels.items():
                objects.append(ChannelObject(group, name, values, properties=props))
        writer.write_segment(objects)


# Fields pyuff's writer requires that these tests do not vary.
_UFF58_COMMON = dict(
    ver_num=0, load_case_id=0, z_axis_value=0.0, abscissa_len_unit_exp=0, abscissa_force_unit_exp=0,
    abscissa_temp_unit_exp=0, ordinate_len_unit_exp=0, ordinate_force_unit_exp=0, ordinate_temp_unit_exp=0,
    orddenom_spec_data_type=0, orddenom_len_unit_exp=0, orddenom_force_unit_exp=0, orddenom_temp_unit_exp=0,
    orddenom_axis_units_lab="NONE", z_axis_spec_data_type=0, z_axis_len_unit_exp=0, z_axis_force_unit_exp=0,
    z_axis_temp_unit_exp=0, z_axis_axis_units_lab="NONE",
)


def uff58_time_record(name: str, node: int, direction: int, values: np.ndarray, dt: float, unit: str, *, binary: bool) -> dict:
    return pyuff.prepare_58(
        binary=int(binary), id1=f"{name} time record", id2="NONE", id3="NONE", id4="NONE", id5="NONE",
        func_type=1, rsp_ent_name=name, rsp_node=node, rsp_dir=direction, ref_ent_name="NONE", ref_node=0, ref_dir=0,
        ord_data_type=4, num_pts=len(values), abscissa_spacing=1, abscissa_min=0.0, abscissa_inc=dt,
        abscissa_spec_data_type=17, abscissa_axis_units_lab="s", ordinate_spec_data_type=12,
        ordinate_axis_units_lab=unit, data=np.asarray(values, dtype=np.float64), x=np.arange(len(values)) * dt,
        **_UFF58_COMMON,
    )


def uff58_frf_record(rsp_node: int, ref_node: int, frequency: np.ndarray, h: np.ndarray, *, binary: bool, func_type: int = 4) -> dict:
    return pyuff.prepare_58(
        binary=int(binary), id1=f"H {rsp_node}/{ref_node}", id2="NONE", id3="NONE", id4="NONE", id5="NONE",
        func_type=func_type, rsp_ent_name="NONE", rsp_node=rsp_node, rsp_dir=3, ref_ent_name="NONE", ref_node=ref_node, ref_dir=3,
        ord_data_type=6, num_pts=len(h), abscissa_spacing=1, abscissa_min=float(frequency[0]),
        abscissa_inc=float(frequency[1] - frequency[0]), abscissa_spec_data_type=18, abscissa_axis_units_lab="Hz",
        ordinate_spec_data_type=12, ordinate_axis_units_lab="m/s^2/N", data=np.asarray(h, dtype=np.complex128), x=frequency,
        **_UFF58_COMMON,
    )


def write_uff(path: pathlib.Path, records: list[dict]) -> None:
    # pyuff 2.5's binary 58b writer reopens the file with "wb" in overwrite mode, which
    # truncates the header it has just written; appending to a fresh file avoids that.
    path.unlink(missing_ok=True)
    uff = pyuff.UFF(str(path))
    for record in records:
        uff.write_sets(record, mode="add")


def write_mat5(path: pathlib.Path, variables: dict) -> None:
    scipy.io.savemat(str(path), variables)


def write_mat73(path: pathlib.Path, variables: dict[str, np.ndarray], *, struct: str | None = None, chars: dict[str, str] | None = None) -> None:
    """A v7.3-style .mat: HDF5 with MATLAB's 512-byte text header in the user block.

    scipy cannot write v7.3, so this follows MATLAB's layout: each variable a dataset with a
    ``MATLAB_class`` attribute, stored transposed (column-major), structs as groups,
    complex as a compound of ``real``/``imag``, char as uint16 codes.
    """
    with h5py.File(str(path), "w", userblock_size=512) as fh:
        target = fh.create_group(struct) if struct else fh
        if struct:
            target.attrs["MATLAB_class"] = np.bytes_("struct")
        for name, value in variables.items():
            value = np.asarray(value)
            if value.ndim == 1:
                value = value.reshape(-1, 1)  # MATLAB column vector N x 1
            stored = value.T
            if np.iscomplexobj(stored):
                compound = np.dtype([("real", "<f8"), ("imag", "<f8")])
                arr = np.empty(stored.shape, dtype=compound)
                arr["real"], arr["imag"] = stored.real, stored.imag
                stored = arr
            ds = target.create_dataset(name, data=stored)
            ds.attrs["MATLAB_class"] = np.bytes_("double")
        for name, text in (chars or {}).items():
            ds = fh.create_dataset(name, data=np.array([[ord(c)] for c in text], dtype=np.uint16).T)
            ds.attrs["MATLAB_class"] = np.bytes_("char")
    header = f"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: {time.strftime('%a %b %d %H:%M:%S %Y')} HDF5 schema 1.00 .".encode()
    with open(path, "r+b") as fh:
        fh.write(header.ljust(116, b" ") + b"\x00" * 8 + b"\x00\x02" + b"IM" + b"\x00" * (512 - 128))
