"""FRFs and mode tables as Universal File Format files, written by pyuff.

- FRFs: one dataset 58 record per FRF (function type 4, complex double), ASCII (58: 12
  significant digits) or binary (58b: every bit), with response and reference DOFs (node and
  direction code, :mod:`.dofs`), the entity names, the ordinate's unit label and its specific
  data type (displacement, velocity or acceleration over excitation force).
- Mode tables: a units record (164, SI), the nodes (15: the four corners and the nuts used,
  m), the stage outline as a trace line (82: c1-c2-c3-c4-c1), and one dataset 55 record per
  mode: a normal mode (analysis type 2: frequency, modal mass, viscous damping ratio; real
  shapes) or a complex mode (type 3: the eigenvalue ``-zeta w + i w sqrt(1 - zeta^2)`` in
  rad/s; complex shapes). Dataset 55 is ASCII with 6 significant digits (``%13.5e``): the
  format has no binary or double form.

That is what Simcenter Testlab, ME'scope and sdypy read to draw and animate a mode on its
geometry. UFF has no NaN: an FRF or a shape holding one is refused (pyuff would write 0).
"""

from __future__ import annotations

import contextlib
import io
import math
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from .dofs import CORNER_NODES, Dof

__all__ = ["FrfRecord", "ModeRecord", "UffError", "frf_uff58", "modes_uff", "ENTITY_NAME_LENGTH", "QUANTITY_DATA_TYPE"]

#: Characters of a dataset 58 entity name (record 6, fields 5 and 8: ``%10s``).
ENTITY_NAME_LENGTH = 10
#: Characters of a units label (records 8-11, field 6: ``%-20s``).
UNIT_LABEL_LENGTH = 20
#: Characters of an ID line.
ID_LINE_LENGTH = 80
#: UFF specific data types (dataset 58 records 8-10, dataset 55 record 6 field 4).
QUANTITY_DATA_TYPE = {"receptance": 8, "mobility": 11, "accelerance": 12}
_FREQUENCY, _EXCITATION_FORCE, _UNKNOWN = 18, 13, 0
#: The stage outline, corner nodes in order and closed (dataset 82: a positive node draws to it).
OUTLINE = tuple(CORNER_NODES[c] for c in ("c1", "c2", "c3", "c4", "c1"))


class UffError(ValueError):
    """What cannot be written as UFF, named (a non-finite value, an uneven frequency axis)."""


@dataclass(frozen=True)
class FrfRecord:
    """One FRF ``H[response, reference]`` on the frequency axis of its file.

    ``values`` complex, in ``unit`` (the response's unit per the reference's, SI); the names are
    the product's channel names (kept whole in ID line 1, cut to 10 characters as entity names).
    """

    name: str
    values: np.ndarray
    unit: str
    response_name: str
    reference_name: str
    response: Dof
    reference: Dof


@dataclass(frozen=True)
class ModeRecord:
    """One mode: its number (1-based), frequency (Hz), viscous damping ratio and shape as
    ``{(node, direction code): value}`` (complex for a complex mode)."""

    number: int
    frequency_hz: float
    damping_ratio: float
    shape: Mapping[tuple[int, int], complex]
    modal_mass: float = 0.0


def _id(text: str) -> str:
    text = " ".join(str(text).split()) or "NONE"
    return text[:ID_LINE_LENGTH]


def _entity(name: str) -> str:
    clean = "".join(ch if ch.isalnum() or ch in "_-+.:/" else "_" for ch in name)
    return clean[:ENTITY_NAME_LENGTH] or "NONE"


def _unit_label(unit: str) -> str:
    return (unit or "NONE").replace(" ", "")[:UNIT_LABEL_LENGTH]


def _uniform_step(frequency_hz: np.ndarray) -> float:
    if frequency_hz.size < 2:
        raise UffError("UFF 58 needs at least two frequency lines")
    step = np.diff(frequency_hz)
    if np.any(step <= 0) or np.ptp(step) > 1e-9 * abs(step.mean()):
        raise UffError("UFF 58 writes FRFs on an evenly spaced frequency axis; this one is not")
    return float((frequency_hz[-1] - frequency_hz[0]) / (frequency_hz.size - 1))


def _written(records: Sequence[dict]) -> bytes:
    """The bytes pyuff writes for ``records``, in order (it writes only to a named file)."""
    import pyuff

    with tempfile.TemporaryDirectory(prefix="ddfs-uff-") as tmp:
        path = Path(tmp) / "export.uff"
        # pyuff prints and warns as it writes; each record is appended ('overwrite' truncates
        # a 58b file it has just written)
        with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            uff = pyuff.UFF(str(path))
            for record in records:
                uff.write_sets(record, mode="add")
        return path.read_bytes()


def units_record() -> dict:
    """Dataset 164: SI units (metre, newton, kelvin): the file's numbers need no conversion."""
    import pyuff

    return pyuff.prepare_164(units_code=1, units_description="SI", temp_mode=1, length=1.0, force=1.0, temp=1.0, temp_offset=273.15)


def frf_uff58(frequency_hz: np.ndarray, frfs: Sequence[FrfRecord], *, binary: bool = True, quantity: str | None = None,
              title: str = "") -> bytes:
    """The FRFs as a UFF file of dataset 58 (``binary=False``) or 58b records.

    Parameters
    ----------
    frequency_hz : numpy.ndarray
        Shape (n,), evenly spaced, Hz.
    frfs : sequence of FrfRecord
        Each with ``values`` of shape (n,).
    quantity : {"receptance", "mobility", "accelerance"}, optional
        What the FRFs are: the ordinate's specific data type (else "unknown").
    title : str
        ID line 2 of every record (the dataset's name).

    Raises
    ------
    UffError
        No FRF, an uneven axis, or a non-finite value (named by FRF and line).
    """
    import pyuff

    f = np.asarray(frequency_hz, dtype=np.float64)
    if not frfs:
        raise UffError("there is no FRF to write (no <name>_re / <name>_im channel pair)")
    step = _uniform_step(f)
    ordinate = QUANTITY_DATA_TYPE.get(quantity or "", _UNKNOWN)
    records = []
    for frf in frfs:
        values = np.asarray(frf.values, dtype=np.complex128)
        if values.shape != f.shape:
            raise UffError(f"FRF {frf.name!r} has {values.size} values for {f.size} frequency lines")
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise UffError(f"FRF {frf.name!r} is not finite at {bad.size} line(s), the first at {f[bad[0]]:g} Hz; UFF has no NaN")
        record = pyuff.prepare_58(
            binary=int(binary), id1=_id(f"H {frf.response_name} / {frf.reference_name}"), id2=_id(title), id3="NONE",
            id4=_id(f"DOF {frf.response.label or '?'} / {frf.reference.label or '?'}"), id5="NONE",
            func_type=4, ver_num=0, load_case_id=0,
            rsp_ent_name=_entity(frf.response_name), rsp_node=frf.response.node, rsp_dir=frf.response.direction,
            ref_ent_name=_entity(frf.reference_name), ref_node=frf.reference.node, ref_dir=frf.reference.direction,
            ord_data_type=6, num_pts=f.size, abscissa_spacing=1, abscissa_min=float(f[0]), abscissa_inc=step, z_axis_value=0.0,
            abscissa_spec_data_type=_FREQUENCY, abscissa_len_unit_exp=0, abscissa_force_unit_exp=0, abscissa_temp_unit_exp=0,
            abscissa_axis_units_lab="Hz",
            ordinate_spec_data_type=ordinate, ordinate_len_unit_exp=0, ordinate_force_unit_exp=0, ordinate_temp_unit_exp=0,
            ordinate_axis_units_lab=_unit_label(frf.unit),
            orddenom_spec_data_type=_EXCITATION_FORCE if ordinate else _UNKNOWN, orddenom_len_unit_exp=0, orddenom_force_unit_exp=0,
            orddenom_temp_unit_exp=0, orddenom_axis_units_lab="NONE",
            z_axis_spec_data_type=0, z_axis_len_unit_exp=0, z_axis_force_unit_exp=0, z_axis_temp_unit_exp=0,
            z_axis_axis_units_lab="NONE", data=values, x=f.copy(),
        )
        # the axis labels (records 8 and 9, field 5) are not parameters of prepare_58
        record.update(abscissa_axis_lab="Frequency", ordinate_axis_lab=(quantity or "FRF")[:UNIT_LABEL_LENGTH])
        records.append(record)
    return _written([units_record(), *records])


def complex_eigenvalue(frequency_hz: float, damping_ratio: float) -> complex:
    """The pole ``-zeta w_n + i w_n sqrt(1 - zeta^2)`` (rad/s) of an undamped natural frequency
    ``frequency_hz`` and viscous damping ratio ``damping_ratio`` (dataset 55, analysis type 3)."""
    w = 2.0 * math.pi * frequency_hz
    return complex(-damping_ratio * w, w * math.sqrt(max(0.0, 1.0 - damping_ratio**2)))


def _node_values(shape: Mapping[tuple[int, int], complex], nodes: Sequence[int], complex_shape: bool) -> dict[str, np.ndarray]:
    """r1, r2, r3 (x, y, z) per node; a minus direction code flips the sign."""
    dtype = np.complex128 if complex_shape else np.float64
    out = {key: np.zeros(len(nodes), dtype=dtype) for key in ("r1", "r2", "r3")}
    row = {node: k for k, node in enumerate(nodes)}
    for (node, direction), value in shape.items():
        if node in row and 1 <= abs(direction) <= 3:
            out[f"r{abs(direction)}"][row[node]] = (value if complex_shape else float(np.real(value))) * (1 if direction > 0 else -1)
    return out


def modes_uff(modes: Sequence[ModeRecord], *, geometry: Mapping[int, tuple[float, float, float]] | None,
              complex_shapes: bool, spec_data_type: int = 8, title: str = "", description: str = "") -> bytes:
    """Mode shapes on the stage as one UFF file: units (164), nodes (15) and outline (82) when
    ``geometry`` is given, then one dataset 55 per mode.

    Parameters
    ----------
    modes : sequence of ModeRecord
    geometry : mapping of int to (x, y, z), optional
        Node coordinates, m (:func:`ddfs.export.dofs.node_coordinates`); only the nodes that a
        shape uses, and the corners of the outline, are written.
    complex_shapes : bool
        Complex modes (analysis type 3, identified shapes) or normal modes (type 2, real shapes).
    spec_data_type : int
        What a shape's components are (8 displacement, 11 velocity, 12 acceleration).
    title, description : str
        ID lines 1 and 2 of every mode record (the job, and where the numbers come from).

    Raises
    ------
    UffError
        No mode, a shape on no known node, or a non-finite value.
    """
    import pyuff

    if not modes:
        raise UffError("there is no mode to write")
    nodes = sorted({node for m in modes for (node, direction) in m.shape if node > 0 and 1 <= abs(direction) <= 3})
    if not nodes:
        raise UffError("no shape component sits on a known node and translation direction; "
                       "name the channels' locations in the dataset's meta.dofs ({channel: 'c1.y'})")
    records: list[dict] = [units_record()]
    if geometry is not None:
        written = sorted(set(nodes) | set(OUTLINE) if all(n in geometry for n in OUTLINE) else set(nodes))
        missing = [n for n in written if n not in geometry]
        if missing:
            raise UffError(f"node(s) {missing} have no coordinates in the geometry")
        records.append(pyuff.prepare_15(node_nums=written, def_cs=[0] * len(written), disp_cs=[0] * len(written),
                                        color=[1] * len(written), x=[geometry[n][0] for n in written],
                                        y=[geometry[n][1] for n in written], z=[geometry[n][2] for n in written]))
        if set(OUTLINE) <= set(written):
            records.append(pyuff.prepare_82(trace_num=1, n_nodes=len(OUTLINE), color=2, id="stage outline c1-c2-c3-c4",
                                            nodes=np.array(OUTLINE)))
    for m in modes:
        values = list(m.shape.values())
        if not np.all(np.isfinite(np.asarray(values, dtype=np.complex128))) or not math.isfinite(m.frequency_hz):
            raise UffError(f"mode {m.number} is not finite; UFF has no NaN")
        common = dict(id1=_id(title), id2=_id(description), id3="NONE", id4=_id(f"mode {m.number}"),
                      id5=_id(f"{m.frequency_hz:.6g} Hz, damping ratio {m.damping_ratio:.4g}"),
                      model_type=1, data_ch=2, spec_data_type=spec_data_type, n_data_per_node=3,
                      node_nums=np.array(nodes), load_case=1, mode_n=int(m.number), **_node_values(m.shape, nodes, complex_shapes))
        if complex_shapes:
            records.append(pyuff.prepare_55(analysis_type=3, data_type=5, eig=complex_eigenvalue(m.frequency_hz, m.damping_ratio),
                                            modal_a=0j, modal_b=0j, **common))
        else:
            records.append(pyuff.prepare_55(analysis_type=2, data_type=2, freq=float(m.frequency_hz), modal_m=float(m.modal_mass),
                                            modal_damp_vis=float(m.damping_ratio), modal_damp_his=0.0, **common))
    return _written(records)
