"""Numbers as the views show them: rounded to what is known about them, never a float dump.

Every view that shows a number in a table or a note formats it here, so the job pages, the
reports and their CSVs agree:

- :func:`significant` rounds to a number of significant digits (trailing zeros dropped: a
  value without an uncertainty claims no precision);
- :func:`uncertain` rounds the uncertainty to one or two significant digits by the Particle
  Data Group's rule (two when its leading three digits are 100-354, one for 355-949, and 950-999
  round up to two digits of the next decade) and the value to the same decimal place, with the
  exponent written once: ``(111.26 ± 0.52)e6``;
- :func:`cell` is a table cell carrying both: the text shown and the exact value the CSV keeps
  (``frontend/static/js/views.js`` and :mod:`ddfs.pages.report` draw it); :func:`table_cell` is
  what a view's table makes of any value it is given, so that the browser never rounds a number.

Exponents are engineering ones (multiples of 3) outside 0.01 <= |x| < 1e5, so a stiffness reads
``111.26e6`` (N/m) and a Stribeck velocity ``1.224e-3`` (m/s).
"""

from __future__ import annotations

import math
from typing import Any

from ddfs.pages.figures.units import PERCENT, Scale

__all__ = ["DIGITS", "MAX_DIGITS", "cell", "interval", "percent", "scaled", "significant", "table_cell", "uncertain"]

#: Significant digits of a value shown without an uncertainty.
DIGITS = 4
#: The most significant digits a value is ever shown with: an uncertainty smaller than that
#: (a relative 1e-7 from a nearly singular fit) is shown beside the value, not rounded to.
MAX_DIGITS = 6
# Magnitudes written without an exponent: 0.01 <= |x| < 1e5.
_PLAIN_LOW, _PLAIN_HIGH = -2, 5


def _finite(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _exponent(x: float) -> int:
    """The engineering exponent (a multiple of 3) that ``x`` is written with; 0 when plain."""
    if x == 0:
        return 0
    e = math.floor(math.log10(abs(x)))
    return 0 if _PLAIN_LOW <= e < _PLAIN_HIGH else 3 * math.floor(e / 3)


def _suffix(e: int) -> str:
    return f"e{e}" if e else ""


def _fixed(x: float, decimals: int) -> str:
    text = f"{x:.{max(decimals, 0)}f}"
    return "0" + text[2:] if text.startswith("-0") and float(text) == 0 else text  # no "-0.0"


def significant(value: Any, digits: int = DIGITS, *, strip: bool = True) -> str:
    """``value`` with ``digits`` significant digits: ``30.2``, ``111.3e6``, ``1.224e-3``; ``–`` for
    None, text as it is, integers whole. ``strip=False`` keeps trailing zeros (they are known)."""
    if value is None:
        return "–"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return str(value)
    if isinstance(value, int) and abs(value) < 10**_PLAIN_HIGH:
        return str(value)
    if not math.isfinite(value):
        return str(value)
    if value == 0:
        return "0"
    # Round first: 999.96 at 4 digits is 1000, which may change the exponent.
    rounded = float(f"{value:.{digits - 1}e}")
    e = _exponent(rounded)
    mantissa = rounded / 10**e
    decimals = digits - 1 - math.floor(math.log10(abs(mantissa)))
    text = _fixed(mantissa, decimals)
    if strip and "." in text:
        text = text.rstrip("0").rstrip(".")
    return text + _suffix(e)


def _rounded_uncertainty(u: float) -> tuple[float, int]:
    """(the uncertainty rounded by the PDG rule, the decimal place it ends at: 10**place)."""
    e = math.floor(math.log10(u))
    leading = int(round(u / 10 ** (e - 2)))  # three leading digits, 100..1000
    if leading >= 950:
        return 10.0 ** (e + 1), e + 1 - 1  # 0.96 -> 1.0: two digits of the next decade
    place = e - 1 if leading <= 354 else e
    return round(u / 10**place) * 10.0**place, place


def uncertain(value: Any, uncertainty: Any, *, digits: int = DIGITS) -> str:
    """``value ± uncertainty`` rounded to the uncertainty: ``30.12 ± 0.09``, ``(1.2242 ±
    0.0065)e-3``, ``0.0 ± 1.0`` (a value smaller than its uncertainty). Without a usable
    uncertainty (None, 0, not finite) it is :func:`significant`."""
    if not _finite(value):
        return significant(value, digits)
    if not _finite(uncertainty) or uncertainty <= 0:
        return significant(value, digits)
    u, place = _rounded_uncertainty(abs(float(uncertainty)))
    if value != 0 and math.floor(math.log10(abs(value))) - place + 1 > MAX_DIGITS:
        return f"{significant(value, MAX_DIGITS, strip=False)} ± {significant(u, 2)}"
    e = _exponent(max(abs(float(value)), u))
    decimals = e - place
    body = f"{_fixed(value / 10**e, decimals)} ± {_fixed(u / 10**e, decimals)}"
    return f"({body}){_suffix(e)}" if e else body


def interval(low: Any, high: Any, *, uncertainty: Any = None, digits: int = DIGITS) -> str:
    """An interval ``[29.95, 30.30]`` rounded as :func:`uncertain` rounds a value with
    ``uncertainty`` (to :func:`significant` digits without one); ``–`` when either end is missing."""
    if not (_finite(low) and _finite(high)):
        return "–"
    if not _finite(uncertainty) or uncertainty <= 0:
        return f"[{significant(low, digits)}, {significant(high, digits)}]"
    u, place = _rounded_uncertainty(abs(float(uncertainty)))
    e = _exponent(max(abs(float(low)), abs(float(high)), u))
    decimals = e - place
    body = f"[{_fixed(low / 10**e, decimals)}, {_fixed(high / 10**e, decimals)}]"
    return body + _suffix(e)


def cell(value: Any, text: str | None = None, *, digits: int = DIGITS) -> dict[str, Any] | None:
    """A table cell: ``{"value": exact, "text": shown}`` (the CSV keeps the exact value, the page
    shows the text); None stays None. ``text`` defaults to :func:`significant`."""
    if value is None and text is None:
        return None
    return {"value": value, "text": significant(value, digits) if text is None else text}


#: Below this (in %), a relative error is shown as "< 0.01" (frequencies are not measured better).
PERCENT_FLOOR = 0.01


def percent(fraction: Any, *, digits: int = 3) -> dict[str, Any] | None:
    """A fraction as a cell in %: ``0.0638 -> 6.38``; ``< 0.01`` for a smaller one (a preset fitted
    to the printed value is not 1.76e-5 % off in any sense that matters); None stays None."""
    if not _finite(fraction):
        return None if fraction is None else cell(fraction)
    value = PERCENT(float(fraction))
    if value != 0 and abs(value) < PERCENT_FLOOR:
        return cell(value, f"{'-' if value < 0 else ''}< {PERCENT_FLOOR}")
    return cell(value, significant(value, digits))


def scaled(value: Any, scale: Scale, digits: int = DIGITS) -> str:
    """An SI value as text in a page's unit: ``scaled(0.15, MM)`` is ``150 mm``."""
    return f"{significant(scale(value), digits)} {scale.unit}"


def _is_cell(value: Any) -> bool:
    return isinstance(value, dict) and "text" in value


def table_cell(value: Any, *, digits: int | None = None, quantity: bool = True) -> Any:
    """Any value of a table row as the page shows it: a number becomes a :func:`cell` with
    ``digits`` significant digits (an integer of a column that is not a quantity, an id or a
    count, is written whole), a yes/no a cell of its words, a list of numbers one cell of their
    texts; a string, None and a cell stay as they are."""
    if value is None or isinstance(value, str) or _is_cell(value):
        return value
    if isinstance(value, bool):
        return cell(value, "yes" if value else "no")
    if isinstance(value, int) and not quantity:
        return cell(value, str(value))
    if isinstance(value, (int, float)):
        return cell(value, significant(value, digits or DIGITS))
    if isinstance(value, (list, tuple)):
        texts = [table_cell(v, digits=digits, quantity=quantity) for v in value]
        return cell(list(value), ", ".join("–" if t is None else t["text"] if _is_cell(t) else str(t) for t in texts))
    return value
