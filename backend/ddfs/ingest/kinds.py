"""The dataset kinds and the columns each one needs (SI units).

A kind fixes which channels a dataset must have for the analyses that consume it
(friction and mass identification, FRF estimation, modal comparison, pitch and
synchronous error). Files may name their columns differently: ``meta["columns"]`` maps
file names to the standard names below, and a file column that equals a standard name up
to case (``Time`` for ``time``) is taken as that column.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from . import kind_rules


@dataclass(frozen=True)
class ColumnSpec:
    """One standard column of a kind.

    Attributes
    ----------
    name : str
        Standard channel name.
    unit : str
        SI unit the channel is stored in (``""`` dimensionless).
    description : str
        What the column holds.
    aliases : tuple of str
        Lower-case names other labs' files give the column (a friction rig's ``Friction`` is
        the friction kind's ``force``); the layout step takes a column so named as this one when
        no column has the standard name.
    """

    name: str
    unit: str
    description: str
    aliases: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, object]:
        return {"name": self.name, "unit": self.unit, "description": self.description, "aliases": list(self.aliases)}


@dataclass(frozen=True)
class KindSpec:
    """What a dataset of one kind must contain.

    Attributes
    ----------
    name : str
        Kind identifier used by the API (``"friction"``).
    description : str
        One sentence for users.
    layouts : tuple of tuple of str
        Accepted sets of required columns; the first is the default layout. A file is
        accepted when it holds every column of at least one layout.
    optional : tuple of str
        Standard columns that may be present (validated and unit-converted when they are).
    columns : dict of str to ColumnSpec
        Every standard column the kind knows, required or optional.
    abscissa : str or None
        ``"time"`` or ``"frequency"``: the channel that must be finite and strictly
        increasing; None when rows are independent points.
    extra_channels : str
        What the channels beyond the standard ones are (``""`` when none are expected).
    meta_keys : dict of str to str
        Metadata keys the kind reads, with their meaning.
    rules : callable or None
        The kind's own checks beyond its columns (:mod:`ddfs.ingest.kind_rules`):
        ``(arrays, extra channel names, meta, warnings) -> further channels that must be finite``.
    views : tuple of str
        The dataset page's figures, as modules of ``ddfs.pages.figures.datasets`` (each has
        ``build(data, request) -> Views``), drawn in this order: named here, as a job kind names
        its views, so a new kind's plots are one module and one word.
    """

    name: str
    description: str
    layouts: tuple[tuple[str, ...], ...]
    optional: tuple[str, ...]
    columns: dict[str, ColumnSpec]
    abscissa: str | None
    extra_channels: str = ""
    meta_keys: dict[str, str] | None = None
    rules: Callable[..., list[str]] | None = None
    views: tuple[str, ...] = ("time_series",)

    @property
    def required(self) -> tuple[str, ...]:
        """The default layout's columns."""
        return self.layouts[0]

    def to_dict(self) -> dict[str, object]:
        return {
            "name": self.name,
            "description": self.description,
            "required": list(self.required),
            "layouts": [list(layout) for layout in self.layouts],
            "optional": list(self.optional),
            "columns": {n: c.to_dict() for n, c in self.columns.items()},
            "abscissa": self.abscissa,
            "extra_channels": self.extra_channels,
            "meta_keys": dict(self.meta_keys or {}),
            "views": list(self.views),
        }


def _cols(*specs: tuple) -> dict[str, ColumnSpec]:
    return {spec[0]: ColumnSpec(*spec) for spec in specs}


_TIME = ("time", "s", "sample time")
_AXIS = ("axis", "", "drive axis: 1.0 for y1, 2.0 for y2 (text y1/y2 or 1/2 in files)")
_VELOCITY = ("velocity", "m/s", "axis velocity")
_FORCE = ("force", "N", "drive or friction force")

KINDS: dict[str, KindSpec] = {
    "friction": KindSpec(
        name="friction",
        description="Friction force against velocity per axis: steady-state points, or raw "
        "constant-velocity runs (with velocity or with position) for Stribeck identification (eq. 20).",
        layouts=(
            ("axis", "velocity", "force"),
            ("time", "axis", "velocity", "force"),
            ("time", "axis", "position", "force"),
        ),
        optional=("normal",),
        columns=_cols(_TIME, _AXIS, (*_VELOCITY, ("speed", "vel", "sliding velocity", "geschwindigkeit")),
                      ("position", "m", "axis position (velocity to be derived)", ("pos",)),
                      (*_FORCE, ("friction", "friction force", "reibkraft", "reibung")),
                      ("normal", "N", "normal load", ("normal force", "normal load", "normalkraft"))),
        abscissa=None,  # "time" when the run layout is used; checked in validate
        extra_channels="kept as recorded",
        meta_keys={"axis": "'y1' or 'y2' for a file without an axis column"},
        views=("friction",),
    ),
    "sweep_sine": KindSpec(
        name="sweep_sine",
        description="Sweep-sine (chirp) excitation and responses, for FRF estimation.",
        layouts=(("time",),),
        optional=(),
        columns=_cols(_TIME),
        abscissa="time",
        extra_channels="excitation and response channels (at least one)",
        meta_keys={"inputs": "excitation channel names", "outputs": "response channel names"},
        rules=kind_rules.sweep_sine,
    ),
    "hammer": KindSpec(
        name="hammer",
        description="One impact-hammer record (one or several hits): hammer force and responses.",
        layouts=(("time", "force"),),
        optional=(),
        columns=_cols(_TIME, ("force", "N", "hammer force")),
        abscissa="time",
        extra_channels="response channels (at least one)",
        meta_keys={"response_dofs": "channel -> corner/direction"},
        rules=kind_rules.hammer,
    ),
    "accel_run": KindSpec(
        name="accel_run",
        description="Constant-acceleration cycles for equivalent-mass identification (eq. 21).",
        layouts=(("time", "axis", "acceleration", "velocity", "force"),),
        optional=(),
        columns=_cols(_TIME, _AXIS, ("acceleration", "m/s^2", "axis acceleration"), _VELOCITY, _FORCE),
        abscissa="time",
        extra_channels="kept as recorded",
    ),
    "frf": KindSpec(
        name="frf",
        description="Measured frequency response functions as <ch>_re / <ch>_im pairs over frequency.",
        layouts=(("frequency",),),
        optional=(),
        columns=_cols(("frequency", "Hz", "frequency")),
        abscissa="frequency",
        extra_channels="<ch>_re and <ch>_im pairs (at least one), other real channels such as coherence",
        meta_keys={"frequency_start": "Hz, text FRF files (default 0)",
                   "frequency_step": "Hz, text FRF files (required)", "channel": "FRF name, text FRF files"},
        rules=kind_rules.frf,
        views=("frf",),
    ),
    "modal_table": KindSpec(
        name="modal_table",
        description="Measured natural frequencies (and damping), optionally per Z_g/X_g setting.",
        layouts=(("mode", "frequency"),),
        optional=("damping", "Z_g", "X_g"),
        columns=_cols(("mode", "", "mode number (1, 2, ...)"), ("frequency", "Hz", "natural frequency"),
                      ("damping", "", "damping ratio"), ("Z_g", "m", "height of the centre of gravity"),
                      ("X_g", "m", "centre of gravity offset along x")),
        abscissa=None,
        extra_channels="kept as recorded",
        rules=kind_rules.modal_table,
        views=("modal_table",),
    ),
    "pitch_error": KindSpec(
        name="pitch_error",
        description="Laser-interferometer pitch runs: stage position and pitch angle theta_gx.",
        layouts=(("time", "position", "theta_gx"),),
        optional=(),
        columns=_cols(_TIME, ("position", "m", "stage position along y"), ("theta_gx", "rad", "pitch angle about x")),
        abscissa="time",
        extra_channels="kept as recorded",
        meta_keys={"Z_g": "m", "X_g": "m"},
        rules=kind_rules.pitch_error,
        views=("pitch_error",),
    ),
    "sync_error": KindSpec(
        name="sync_error",
        description="Grating-scale runs of both drives against their references (synchronous error y2 - y1).",
        layouts=(("time", "y1_ref", "y1", "y2_ref", "y2"),),
        optional=(),
        columns=_cols(_TIME, ("y1_ref", "m", "axis 1 reference position"), ("y1", "m", "axis 1 position"),
                      ("y2_ref", "m", "axis 2 reference position"), ("y2", "m", "axis 2 position")),
        abscissa="time",
        extra_channels="kept as recorded",
        meta_keys={"X_g": "m", "controller": "controller name (e.g. CCSMC, NCCSMC)"},
        rules=kind_rules.sync_error,
        views=("sync_error",),
    ),
}

# Kinds whose axis channel is text or 1/2 in files and 1.0/2.0 in a Measurement.
AXIS_KINDS = frozenset(k for k, spec in KINDS.items() if "axis" in spec.columns)
