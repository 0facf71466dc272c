"""Where a channel sits on the stage: the node and direction of its UFF degree of freedom.

The nodes are the stage's four corner accelerometers and the two nuts:

    node 1-4: corners c1-c4 (:func:`ddfs.science.dynamics.default_corners`: x = -/+ L/2,
              y = -/+ a/2 about the geometric centre, in the plane of the screw axes)
    node 5, 6: the nuts of screws 1 and 2, at x = -/+ L/2, y = 0 (DOFs y1, y2 of eq. 12)

A channel's location comes, in this order, from the dataset's metadata (``meta.dofs`` or
``meta.response_dofs``: ``{channel: "c1.y"}`` or ``{channel: "3+Z"}``; ``meta.hit``: where a
hammer struck, the reference of its FRFs; the nodes and directions of an imported UFF file,
``meta.uff.records``), then from the channel's own name: the bench's corner accelerometers
``acc_c<k>_<x|y|z>``, a location ``c<k>.<d>``, the nut DOFs ``y1``/``y2`` and the drive
forces ``force_y1``/``force_y2``, or a UFF-style label ``<node><+|-><X|Y|Z|RX|RY|RZ>``. A
channel found nowhere is node 0, direction 0 ("unknown"), which UFF allows.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any, Mapping

from ddfs.science.dynamics import default_corners
from ddfs.science.rig import RigParameters

__all__ = ["Dof", "CORNER_NODES", "NUT_NODES", "UNKNOWN", "DIRECTION_CODES", "locate", "dof_hints", "node_coordinates"]

CORNER_NODES = {"c1": 1, "c2": 2, "c3": 3, "c4": 4}
NUT_NODES = {"y1": 5, "y2": 6}
#: UFF direction codes (dataset 58 record 6, dataset 55 note 3): +X +Y +Z +RX +RY +RZ = 1..6.
DIRECTION_CODES = {"x": 1, "y": 2, "z": 3, "rx": 4, "ry": 5, "rz": 6}
_DIRECTION_NAMES = {v: k.upper() for k, v in DIRECTION_CODES.items()}


@dataclass(frozen=True)
class Dof:
    """A UFF degree of freedom: ``node`` (0: unknown) and ``direction`` (UFF code, negative
    for a minus direction, 0: unknown or scalar)."""

    node: int
    direction: int

    @property
    def label(self) -> str:
        """``"3+Z"``, as UFF readers print a DOF ("" when unknown)."""
        if not self.node:
            return ""
        if not self.direction:
            return str(self.node)
        sign = "+" if self.direction > 0 else "-"
        return f"{self.node}{sign}{_DIRECTION_NAMES.get(abs(self.direction), str(abs(self.direction)))}"


UNKNOWN = Dof(0, 0)

_ACCELEROMETER = re.compile(r"^acc_(c[1-4])_([xyz])$")
_LOCATION = re.compile(r"^(c[1-4])(?:\.([xyz]))?$")
_UFF_LABEL = re.compile(r"^(\d+)([+-])(R?[XYZ])$", re.IGNORECASE)
_NUT = re.compile(r"^(?:force_|enc_|scale_)?(y[12])$")


def _parse(text: str) -> Dof | None:
    text = text.strip()
    for pattern in (_ACCELEROMETER, _LOCATION):
        m = pattern.match(text)
        if m:
            return Dof(CORNER_NODES[m.group(1)], DIRECTION_CODES[m.group(2) or "y"])  # a bare corner: its feed direction
    m = _UFF_LABEL.match(text)
    if m:
        code = DIRECTION_CODES[m.group(3).lower()]
        return Dof(int(m.group(1)), code if m.group(2) == "+" else -code)
    m = _NUT.match(text)
    if m:
        return Dof(NUT_NODES[m.group(1)], DIRECTION_CODES["y"])
    return None


def dof_hints(meta: Mapping[str, Any]) -> dict[str, Dof]:
    """What a dataset's metadata says about its channels' locations (see the module docstring):
    ``{channel: Dof}``; an FRF channel of an imported UFF file maps its response and, under
    ``"<channel>/ref"``, its reference."""
    hints: dict[str, Dof] = {}
    records = (meta.get("uff") or {}).get("records") if isinstance(meta.get("uff"), Mapping) else None
    for record in records or []:
        if not isinstance(record, Mapping) or not isinstance(record.get("channel"), str):
            continue
        for key, node, direction in (("", "rsp_node", "rsp_dir"), ("/ref", "ref_node", "ref_dir")):
            try:
                found = Dof(int(record.get(node) or 0), int(record.get(direction) or 0))
            except (TypeError, ValueError):
                continue
            if found.node:
                hints[record["channel"] + key] = found
    for key in ("response_dofs", "dofs"):
        mapping = meta.get(key)
        if isinstance(mapping, Mapping):
            for channel, where in mapping.items():
                parsed = _parse(where) if isinstance(where, str) else None
                if parsed is not None:
                    hints[str(channel)] = parsed
    hit = meta.get("hit")
    if isinstance(hit, str) and _parse(hit) is not None:
        hints["force"] = _parse(hit)  # type: ignore[assignment]
    return hints


def locate(channel: str, hints: Mapping[str, Dof] | None = None) -> Dof:
    """The DOF of ``channel``: from ``hints`` (:func:`dof_hints`), else from its name."""
    if hints and channel in hints:
        return hints[channel]
    return _parse(channel) or UNKNOWN


def node_coordinates(params: RigParameters) -> dict[int, tuple[float, float, float]]:
    """Node -> (x, y, z) in m about the stage's geometric centre: corners and nuts."""
    corners = default_corners(params)
    out = {CORNER_NODES[name]: tuple(float(v) for v in xyz) for name, xyz in corners.items()}
    half_l = params.L / 2.0
    out[NUT_NODES["y1"]] = (-half_l, 0.0, 0.0)
    out[NUT_NODES["y2"]] = (half_l, 0.0, 0.0)
    return out  # type: ignore[return-value]
