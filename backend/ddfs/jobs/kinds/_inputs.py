"""Turning stored datasets into the arrays the identification functions take."""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from ddfs.jobs.context import InputDataset, JobInputError
from ddfs.science.measurement import Measurement

ABSCISSAE = ("time", "frequency")


def response_channels(m: Measurement, *, exclude: Sequence[str]) -> list[str]:
    return response_names(m.names, exclude=exclude)


def response_names(names: Sequence[str], *, exclude: Sequence[str]) -> list[str]:
    """Every name but ``exclude`` and the time or frequency."""
    return [n for n in names if n not in ABSCISSAE and n not in exclude]


def _names(value, *, what: str) -> list[str]:
    """A channel name or a list of them (meta may hold either); anything else is refused, naming
    ``what`` (a dataset's meta stored before PATCH checked these keys may hold a number)."""
    if value is None or isinstance(value, str):
        return [value] if value else []
    if isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value):
        return list(value)
    raise JobInputError(f"{what} must be a channel name or a list of them, got {value!r}")


def sweep_channel_names(names: Sequence[str], meta: Mapping[str, Any], inputs: Sequence[str] | None,
                        outputs: Sequence[str] | None) -> tuple[list[str], list[str]]:
    """Excitation and response channel names, not yet looked up in the dataset: the job's params,
    else the dataset's meta; the responses default to every channel but the excitations and the
    time or frequency."""
    ins = list(inputs) if inputs else _names(meta.get("inputs"), what="the dataset's meta.inputs")
    outs = (list(outputs) if outputs else _names(meta.get("outputs"), what="the dataset's meta.outputs")) \
        or response_names(names, exclude=ins)
    return ins, outs


def sweep_channels(ds: InputDataset, inputs: Sequence[str] | None, outputs: Sequence[str] | None) -> tuple[list[str], list[str]]:
    """Excitation and response channels (:func:`sweep_channel_names`), each one in the dataset."""
    ins, outs = sweep_channel_names(ds.measurement.names, ds.meta, inputs, outputs)
    if not ins:
        raise JobInputError(f"dataset {ds.id} ({ds.name}) names no excitation channel: set meta.inputs or the job's inputs")
    missing = [c for c in ins + outs if c not in ds.measurement]
    if missing:
        raise JobInputError(f"dataset {ds.id} has no channel(s) {', '.join(missing)}; it has {', '.join(ds.measurement.names)}")
    return ins, outs


def frf_matrix(ds: InputDataset) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """(frequency_hz, H (n_frf, n_f), names) from an ``frf`` dataset's re/im channel pairs."""
    m = ds.measurement
    if "frequency" not in m:
        raise JobInputError(f"dataset {ds.id} has no frequency channel")
    names = [n for n in m.complex_names() if not n.endswith("__coh")]
    if not names:
        raise JobInputError(f"dataset {ds.id} holds no FRF (no <name>_re / <name>_im channel pairs)")
    return m["frequency"], np.vstack([m.complex(n) for n in names]), names


def same_grid(frequencies: list[np.ndarray]) -> np.ndarray:
    first = frequencies[0]
    for f in frequencies[1:]:
        if f.shape != first.shape or not np.allclose(f, first, rtol=1e-9, atol=1e-12):
            raise JobInputError("the FRF datasets have different frequency lines; extract them separately")
    return first
