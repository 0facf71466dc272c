"""Unit strings found in test-bench files, and their conversion to SI.

Only conversions that are unambiguous are known: a plain scale factor to the SI unit the
project uses (see CONTRIBUTING.md: SI everywhere). Units with an offset (degC, degF) or
that depend on context (``g`` as a mass) are not in the table; ``g`` is read as standard
gravity because every kind that carries it is an acceleration.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

STANDARD_GRAVITY = 9.80665  # m/s^2, CGPM 1901 (exact by definition)


@dataclass(frozen=True)
class UnitConversion:
    """How to bring a column to SI: ``si_value = factor * file_value``.

    Attributes
    ----------
    original : str
        The unit as the file spelled it.
    si_unit : str
        The SI unit symbol the values are converted to (``""`` for dimensionless).
    factor : float
        Multiplier from the file's unit to ``si_unit``.
    """

    original: str
    si_unit: str
    factor: float


# SI unit -> {spelling: factor}. Spellings are matched after normalisation (see _normalise).
_TABLE: dict[str, dict[str, float]] = {
    "s": {"s": 1.0, "sec": 1.0, "seconds": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9, "min": 60.0, "h": 3600.0},
    "m": {"m": 1.0, "meters": 1.0, "metres": 1.0, "mm": 1e-3, "um": 1e-6, "micron": 1e-6, "nm": 1e-9, "cm": 1e-2, "in": 0.0254},
    "m/s": {"m/s": 1.0, "mm/s": 1e-3, "um/s": 1e-6, "cm/s": 1e-2, "m/min": 1.0 / 60.0, "mm/min": 1e-3 / 60.0},
    "m/s^2": {"m/s^2": 1.0, "mm/s^2": 1e-3, "um/s^2": 1e-6, "g": STANDARD_GRAVITY, "gn": STANDARD_GRAVITY},
    "N": {"N": 1.0, "kN": 1e3, "mN": 1e-3, "uN": 1e-6, "lbf": 4.4482216152605, "newton": 1.0, "newtons": 1.0},
    "N*m": {"N*m": 1.0, "N.m": 1.0, "kN*m": 1e3, "mN*m": 1e-3},
    "rad": {"rad": 1.0, "mrad": 1e-3, "urad": 1e-6, "nrad": 1e-9, "deg": math.pi / 180.0, "°": math.pi / 180.0,
            "arcmin": math.pi / 10800.0, "arcsec": math.pi / 648000.0},
    "rad/s": {"rad/s": 1.0, "deg/s": math.pi / 180.0, "rpm": 2.0 * math.pi / 60.0},
    "Hz": {"Hz": 1.0, "kHz": 1e3, "1/s": 1.0},
    "Pa": {"Pa": 1.0, "kPa": 1e3, "bar": 1e5},
    # NI's DAQmx and LabVIEW write units out in words ("Volts", "Newtons", "Amps").
    "V": {"V": 1.0, "mV": 1e-3, "uV": 1e-6, "volt": 1.0, "volts": 1.0, "millivolts": 1e-3},
    "A": {"A": 1.0, "mA": 1e-3, "amp": 1.0, "amps": 1.0, "ampere": 1.0, "amperes": 1.0},
    "kg": {"kg": 1.0},
    "": {"": 1.0, "-": 1.0, "1": 1.0, "none": 1.0, "%": 1e-2},
}

# Spellings whose lower-case forms collide (mN/MN, nm/Nm, mHz/MHz, mPa/MPa) are matched
# exactly, before the case-insensitive table.
_CASE_SENSITIVE: dict[str, tuple[str, float]] = {
    "MN": ("N", 1e6), "mN": ("N", 1e-3), "MHz": ("Hz", 1e6), "mHz": ("Hz", 1e-3),
    "MPa": ("Pa", 1e6), "mPa": ("Pa", 1e-3), "Nm": ("N*m", 1.0), "nm": ("m", 1e-9),
}

_LOOKUP: dict[str, tuple[str, float]] = {
    spelling.lower(): (si, factor) for si, spellings in _TABLE.items() for spelling, factor in spellings.items()
}

_SUPERSCRIPTS = {"²": "^2", "³": "^3"}


def _normalise(unit: str) -> str:
    text = unit.strip()
    for micro in ("µ", "μ"):
        text = text.replace(micro, "u")
    for sup, plain in _SUPERSCRIPTS.items():
        text = text.replace(sup, plain)
    text = text.replace("**", "^").replace(" ", "").replace("·", "*")
    # "m/s2", "m/s^2", "m s^-2" all mean the same thing.
    text = re.sub(r"/s2$", "/s^2", text)
    text = text.replace("s^-2", "/s^2").replace("ms^-1", "m/s")
    return text


def _simple(text: str) -> tuple[str, float] | None:
    if text in _CASE_SENSITIVE:
        return _CASE_SENSITIVE[text]
    return _LOOKUP.get(text.lower())


_FACTOR = re.compile(r"^(?P<base>[^^]+?)(?:\^(?P<exp>-?[1-9]))?$")


def _compound(text: str) -> tuple[str, float] | None:
    """Products and quotients of known units (``m/N``, ``(m/s^2)/N``, ``(1/N)*(m/s^2)``, ``g/N``),
    read left to right: ``(SI spelling, factor)``, or None when a part is not known.

    A group in parentheses after ``/`` (``m/(s*N)``) would need the signs inside it turned
    round; such spellings are left unknown rather than read wrong."""
    if "/(" in text or ("/" not in text and "*" not in text):
        return None
    tokens = [t for t in re.split(r"([/*])", text.replace("(", "").replace(")", "")) if t]
    numerator: list[str] = []
    denominator: list[str] = []
    factor, op = 1.0, "*"
    for token in tokens:
        if token in "/*":
            op = token
            continue
        m = _FACTOR.match(token)
        hit = _simple(m.group("base")) if m else None
        if hit is None:
            return None
        si, f = hit
        exp = int(m.group("exp") or 1)
        factor = factor * f**exp if op == "*" else factor / f**exp
        if si:
            (numerator if op == "*" else denominator).append(si + (f"^{exp}" if exp != 1 else ""))
    spelled = "*".join(numerator) or "1"
    return spelled + "".join(f"/{d}" for d in denominator), factor


def parse_unit(unit: str) -> UnitConversion | None:
    """The SI conversion for ``unit``, or None when the spelling is not known.

    A compound unit (``m/N``, ``(1/N)*(m/s²)``) is known when each of its parts is; with a
    factor of 1 it keeps the file's spelling (it needs no conversion), else it is spelled in
    its SI parts (``mm/N`` -> ``m/N``, ``g/N`` -> ``m/s^2/N``).

    Parameters
    ----------
    unit : str
        As written in a file header (``"mm/min"``, ``"µm"``, ``"m/s2"``, ``"kN"``, ``"g"``).

    Returns
    -------
    UnitConversion or None
    """
    text = _normalise(unit)
    hit = _simple(text)
    if hit is not None:
        return UnitConversion(unit, hit[0], hit[1])
    hit = _compound(text)
    if hit is None:
        return None
    si, factor = hit
    return UnitConversion(unit, unit.strip() if factor == 1.0 else si, factor)


# Units that are not a scale of an SI unit (an offset or a logarithm) but name what a column
# holds as surely: a row of them is a units row.
_OTHER_UNITS = {"db", "degc", "°c", "degf", "°f", "k", "dbv", "dbfs", "db re 1"}


def looks_like_unit(text: str) -> bool:
    """Whether ``text`` (a header or units-row cell, brackets stripped) is a unit."""
    text = text.strip()
    return bool(text) and (parse_unit(text) is not None or text.lower() in _OTHER_UNITS)


def known_spellings(si_unit: str) -> list[str]:
    """Spellings accepted for ``si_unit``, for error messages."""
    return list(_TABLE.get(si_unit, {}))
