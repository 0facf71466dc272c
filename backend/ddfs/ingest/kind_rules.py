"""What each dataset kind checks beyond its columns, one function per kind, declared on the
kind's :class:`~ddfs.ingest.kinds.KindSpec` (``rules``). A rule gets the converted channels,
the names beyond the kind's standard columns, the metadata and the warning list; it raises an
:class:`~ddfs.ingest.errors.IngestError` naming the problem, or returns the further channels
that must be finite."""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from .errors import IngestError

Arrays = dict[str, np.ndarray]


def bad_meta(detail: str) -> IngestError:
    return IngestError("Bad metadata", detail)


def str_list(meta: Mapping[str, Any], key: str) -> list[str] | None:
    """``meta[key]`` as a list of channel names (one name is a list of one); None when absent."""
    value = meta.get(key)
    if value is None:
        return None
    if isinstance(value, str):
        return [value]
    if isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value):
        return list(value)
    raise bad_meta(f"meta.{key} must be a channel name or a list of channel names, got {value!r}")


def _unknown(key: str, missing: list[str], names: list[str]) -> IngestError:
    return IngestError("Unknown channel", f"meta.{key} names {', '.join(map(repr, missing))}, not in the file; channels: {', '.join(names)}")


def sweep_sine(arrays: Arrays, extra: list[str], meta: dict, warnings: list[str]) -> list[str]:
    names = list(arrays)
    if not extra:
        raise IngestError("Missing column", f"kind 'sweep_sine' needs excitation and response channels besides 'time'; columns found: {', '.join(names)}")
    required: list[str] = []
    for key in ("inputs", "outputs"):
        listed = str_list(meta, key)
        if listed is None:
            warnings.append(f"meta.{key} not given: name the {'excitation' if key == 'inputs' else 'response'} channels before FRF estimation")
            continue
        missing = [c for c in listed if c not in arrays]
        if missing:
            raise _unknown(key, missing, names)
        required += listed
    return required


def hammer(arrays: Arrays, extra: list[str], meta: dict, warnings: list[str]) -> list[str]:
    names = list(arrays)
    if not extra:
        raise IngestError("Missing column", f"kind 'hammer' needs at least one response channel besides 'time' and 'force'; columns found: {', '.join(names)}")
    missing = [c for c in (meta.get("response_dofs") or {}) if c not in arrays]
    if missing:
        raise _unknown("response_dofs", missing, names)
    return []


def frf(arrays: Arrays, extra: list[str], meta: dict, warnings: list[str]) -> list[str]:
    names = list(arrays)
    pairs = [n[:-3] for n in names if n.endswith("_re") and f"{n[:-3]}_im" in arrays]
    lonely = [n for n in names if (n.endswith("_re") and f"{n[:-3]}_im" not in arrays) or (n.endswith("_im") and f"{n[:-3]}_re" not in arrays)]
    if lonely:
        raise IngestError("Missing column", f"FRF channels come in <ch>_re/<ch>_im pairs; {', '.join(map(repr, lonely))} has no partner; columns found: {', '.join(names)}")
    if not pairs:
        raise IngestError("Missing column", f"kind 'frf' needs at least one <ch>_re/<ch>_im pair besides 'frequency'; columns found: {', '.join(names)}")
    if (arrays["frequency"] < 0).any():
        raise IngestError("Negative frequency", f"frequency must be >= 0 Hz, got {float(arrays['frequency'].min())!r}")
    return [f"{p}_{s}" for p in pairs for s in ("re", "im")]


def modal_table(arrays: Arrays, extra: list[str], meta: dict, warnings: list[str]) -> list[str]:
    mode = arrays["mode"]
    if not np.all(np.isfinite(mode)) or not np.all(mode == np.round(mode)) or (mode < 1).any():
        raise IngestError("Bad mode number", "column 'mode' must hold whole numbers 1, 2, ...")
    if (arrays["frequency"] <= 0).any():
        raise IngestError("Bad frequency", "natural frequencies must be > 0 Hz")
    if "damping" in arrays and (arrays["damping"] < 0).any():
        raise IngestError("Bad damping", "damping ratios must be >= 0")
    return []


def _configuration_warning(keys: tuple[str, ...]):
    def rule(arrays: Arrays, extra: list[str], meta: dict, warnings: list[str]) -> list[str]:
        absent = [k for k in keys if k not in meta]
        if absent:
            warnings.append(f"meta.{' and meta.'.join(absent)} not given (m): needed to compare with the model")
        return []
    return rule


pitch_error = _configuration_warning(("Z_g", "X_g"))
sync_error = _configuration_warning(("X_g",))
