"""How a file is read: the import settings.

The browser's import step shows every one of them as a form field, a recipe stores them under a
name, and an upload that sends none has them detected from the file. Each setting is either
*given* (by the user, a recipe or a script) or *detected*; a given setting is never second-guessed,
even when it is ``None`` (``"time_column": null`` says there is no time column, which is not the
same as leaving the time column to detection). :class:`ImportSettings` keeps that distinction in
``given``; the readers resolve the rest and report what they detected.

Which settings a format uses:

- delimited text (CSV, TSV, vendor text exports): ``encoding``, ``delimiter``, ``decimal``,
  ``skip_lines`` (preamble lines before the header, or before the data when there is no header),
  ``comment_prefix``, ``header``, ``units_row``;
- every format, on the table the reader made: ``columns`` (name and unit of each column, in file
  order), ``time_column`` (which column is the time) or else ``sample_rate`` (Hz) and
  ``time_start`` (s) to build one, and for FRFs ``frf_layout`` (``re_im``: ``<ch>_re``/``<ch>_im``
  pairs, or ``mag_phase``: ``<ch>_mag``/``<ch>_phase`` pairs), ``magnitude`` (``linear`` or ``db``,
  20 log10 of the linear value), ``phase_unit`` (``deg`` or ``rad``), and ``frequency_start`` /
  ``frequency_step`` (Hz) for a frequency grid when no column holds the frequency, and for the
  kinds with a drive axis (friction) ``axis`` (``y1`` or ``y2``): the axis of every row of a file
  that has no axis column;
- TDMS: ``group``.
"""

from __future__ import annotations

import codecs
import math
from dataclasses import dataclass, field, fields, replace
from typing import Any, Mapping

from .errors import IngestError

#: Delimiters of text tables, by the name the import step shows.
DELIMITERS = {",": "comma", ";": "semicolon", "\t": "tab", "|": "vertical bar", " ": "spaces"}
FRF_LAYOUTS = ("re_im", "mag_phase")
MAGNITUDES = ("linear", "db")
PHASE_UNITS = ("deg", "rad")
AXES = ("y1", "y2")
MAX_COLUMN_NAME = 200
MAX_SKIP_LINES = 100_000


def _bad(detail: str) -> IngestError:
    return IngestError("Bad import settings", detail)


@dataclass(frozen=True)
class ColumnSetting:
    """One column of the table: the channel name it becomes and the unit its values are in."""

    name: str
    unit: str = ""

    def to_dict(self) -> dict[str, str]:
        return {"name": self.name, "unit": self.unit}


@dataclass(frozen=True)
class ImportSettings:
    """Every setting of an import; see the module docstring for what each one means.

    ``given`` names the settings that were given; the others hold a detected value (or their
    default before detection)."""

    encoding: str | None = None
    delimiter: str | None = None
    decimal: str | None = None
    skip_lines: int | None = None
    comment_prefix: str | None = None
    header: bool | None = None
    units_row: bool | None = None
    columns: tuple[ColumnSetting, ...] | None = None
    time_column: int | None = None
    sample_rate: float | None = None
    time_start: float | None = None
    frf_layout: str | None = None
    magnitude: str | None = None
    phase_unit: str | None = None
    frequency_start: float | None = None
    frequency_step: float | None = None
    group: str | None = None
    axis: str | None = None
    given: frozenset[str] = field(default_factory=frozenset)

    # -- JSON -------------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: Any, *, what: str = "settings") -> "ImportSettings":
        """Settings from their JSON form (``to_dict``); the keys present are the given ones.

        Raises
        ------
        IngestError
            Naming the setting and the value when one is not valid.
        """
        if data is None:
            return cls()
        if isinstance(data, ImportSettings):
            return data
        if not isinstance(data, Mapping):
            raise _bad(f"{what} must be a JSON object, got {type(data).__name__}")
        known = {f.name for f in fields(cls)} - {"given"}
        unknown = sorted(set(data) - known)
        if unknown:
            raise _bad(f"{what} has no setting {', '.join(map(repr, unknown))}; the settings are: {', '.join(sorted(known))}")
        values = {key: _CHECKS[key](data[key], f"{what}.{key}") for key in data}
        return cls(**values, given=frozenset(values))

    def to_dict(self) -> dict[str, Any]:
        """Every setting, JSON-serialisable (``columns`` as a list of ``{name, unit}``)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            if f.name == "given":
                continue
            value = getattr(self, f.name)
            out[f.name] = [c.to_dict() for c in value] if f.name == "columns" and value is not None else value
        return out

    def given_dict(self) -> dict[str, Any]:
        """Only the given settings, in JSON form (what a recipe stores)."""
        return {k: v for k, v in self.to_dict().items() if k in self.given}

    # -- resolution -------------------------------------------------------------------------
    def is_given(self, name: str) -> bool:
        return name in self.given

    def value(self, name: str, detect):
        """The given value of ``name``, else ``detect()`` (a callable, so that nothing is
        detected that was given)."""
        return getattr(self, name) if name in self.given else detect()

    def over(self, other: "ImportSettings") -> "ImportSettings":
        """These settings where given, ``other``'s elsewhere (a form's edits over a recipe)."""
        values = {f.name: getattr(self if f.name in self.given else other, f.name) for f in fields(self) if f.name != "given"}
        return ImportSettings(**values, given=self.given | other.given)

    def with_detected(self, **values: Any) -> "ImportSettings":
        """A copy with detected values for settings not given (given ones are kept)."""
        return replace(self, **{k: v for k, v in values.items() if k not in self.given})

    def detected(self, names) -> tuple[str, ...]:
        """The ones of ``names`` that were not given, in order."""
        return tuple(n for n in names if n not in self.given)


# -- checks, one per setting -----------------------------------------------------------------
def _optional(check):
    def run(value, where):
        return None if value is None else check(value, where)
    return run


def _text(value, where, *, longest: int = 100) -> str:
    if not isinstance(value, str):
        raise _bad(f"{where} must be a string, got {value!r}"[:200])
    if len(value) > longest:
        raise _bad(f"{where} is longer than {longest} characters")
    return value


def _encoding(value, where) -> str:
    name = _text(value, where)
    try:
        codecs.lookup(name)
    except LookupError:
        raise _bad(f"{where} {name!r} is not a known text encoding (e.g. 'utf-8', 'cp1252', 'latin-1', 'utf-16')") from None
    return name


def _choice(options, *, names: Mapping[str, str] | None = None):
    def check(value, where):
        if value not in options:
            shown = ", ".join(f"{o!r} ({names[o]})" if names else repr(o) for o in options)
            raise _bad(f"{where} must be one of {shown}; got {value!r}"[:300])
        return value
    return check


def _flag(value, where) -> bool:
    if not isinstance(value, bool):
        raise _bad(f"{where} must be true or false, got {value!r}"[:200])
    return value


def _count(value, where, *, most: int = MAX_SKIP_LINES) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= most:
        raise _bad(f"{where} must be a whole number from 0 to {most}, got {value!r}"[:200])
    return value


def _number(value, where, *, positive: bool = False) -> float:
    finite = not isinstance(value, bool) and isinstance(value, (int, float))
    try:
        finite = finite and math.isfinite(value)
    except OverflowError:
        finite = False
    if not finite or (positive and value <= 0):
        raise _bad(f"{where} must be a {'positive' if positive else 'finite'} number, got {str(value)[:40]!r}")
    return float(value)


def _prefix(value, where) -> str:
    text = _text(value, where, longest=4)
    if text.strip() != text:
        raise _bad(f"{where} must not start or end with spaces, got {text!r}")
    return text


def _columns(value, where) -> tuple[ColumnSetting, ...]:
    if not isinstance(value, (list, tuple)) or not value:
        raise _bad(f"{where} must be a non-empty list of {{name, unit}}, got {str(value)[:60]!r}")
    out = []
    for j, item in enumerate(value):
        if isinstance(item, str):
            item = {"name": item}
        if not isinstance(item, Mapping) or set(item) - {"name", "unit"} or "name" not in item:
            raise _bad(f"{where}[{j}] must be {{\"name\": ..., \"unit\": ...}}, got {str(item)[:60]!r}")
        name = _text(item["name"], f"{where}[{j}].name", longest=MAX_COLUMN_NAME).strip()
        if not name:
            raise _bad(f"{where}[{j}].name is empty: every column needs a name")
        out.append(ColumnSetting(name, _text(item.get("unit", "") or "", f"{where}[{j}].unit", longest=50).strip()))
    names = [c.name for c in out]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise _bad(f"{where} names {', '.join(map(repr, twice))} more than once; each column needs its own name")
    return tuple(out)


_CHECKS = {
    "encoding": _encoding,
    "delimiter": _choice(tuple(DELIMITERS), names=DELIMITERS),
    "decimal": _choice((".", ",")),
    "skip_lines": _count,
    "comment_prefix": _prefix,
    "header": _flag,
    "units_row": _flag,
    "columns": _optional(_columns),
    "time_column": _optional(lambda v, w: _count(v, w, most=10_000)),
    "sample_rate": _optional(lambda v, w: _number(v, w, positive=True)),
    "time_start": _optional(_number),
    "frf_layout": _choice(FRF_LAYOUTS),
    "magnitude": _choice(MAGNITUDES),
    "phase_unit": _choice(PHASE_UNITS),
    "frequency_start": _optional(_number),
    "frequency_step": _optional(lambda v, w: _number(v, w, positive=True)),
    "group": _optional(lambda v, w: _text(v, w, longest=500)),
    "axis": _optional(_choice(AXES)),
}

#: Settings the caller's metadata gave before there were import settings, and their names here.
LEGACY_META = {"encoding": "encoding", "group": "group", "frequency_step": "frequency_step", "frequency_start": "frequency_start"}


def from_request(settings: Any, meta: Mapping[str, Any]) -> ImportSettings:
    """The settings of one request: ``settings`` (JSON form or :class:`ImportSettings`), with
    the older metadata keys (``meta.encoding``, ``meta.group``, ``meta.frequency_step``,
    ``meta.frequency_start``) taken as given settings where ``settings`` does not give them."""
    given = ImportSettings.from_dict(settings)
    legacy = {new: meta[old] for old, new in LEGACY_META.items() if meta.get(old) is not None and new not in given.given}
    if not legacy:
        return given
    return given.over(ImportSettings.from_dict(legacy, what="meta"))
