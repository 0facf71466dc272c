"""Impact-hammer tests: corner hits, half-sine force pulses, four triaxial corner accelerometers."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..errors import InvalidInput
from ..rig import RigParameters
from ..synthesis import ModalModel, synthesize_hammer_record
from .linear import ModalSimulator
from .record import BenchRecord, modal_truth
from .sensors import accelerometer_channels

__all__ = ["hammer_test"]


def hammer_test(params: RigParameters, rng: np.random.Generator, *, hit: str = "c1.y",
                Z_g: float | None = None, X_g: float | None = None,
                sample_rate_hz: float = 2560.0, hit_interval_s: float = 1.2, n_hits: int = 5,
                pulse_duration_s: float = 1.0e-3, amplitude_n: float = 200.0, amplitude_spread: float = 0.2,
                double_hit_probability: float = 0.2, double_hit: bool | None = None,
                noise_percent: float = 1.0, clip_level: float | None = None,
                accelerometer_directions: Sequence[str] = ("x", "y", "z"), name: str | None = None) -> BenchRecord:
    """One impact record (kind ``hammer``) of the rig at one Z_g/X_g.

    Each of ``n_hits`` hits is a half-sine force pulse of ``pulse_duration_s`` (a steel tip of
    about 1 ms excites up to roughly 1 / T) whose peak is drawn uniformly from
    ``amplitude_n (1 +- amplitude_spread)``. The responses are exact closed-form modal
    responses (:func:`ddfs.science.synthesis.synthesize_hammer_record`) of the 5-DOF model
    seen at the corners (eq. 8-9), with 1 % noise. With probability ``double_hit_probability``
    (or always/never with ``double_hit``) one random hit bounces: a second pulse 1.5-3 ms later
    at 20-50 % of its peak, as a hammer does when the operator does not pull back.

    Parameters
    ----------
    hit : str
        Impact point and direction, ``"c<k>.<x|y|z>"``. The 5-DOF model has no x DOF of its own,
        so a y hit excites the axial and torsion modes and a z hit the pitch modes.
    clip_level : float, optional
        Full scale of the accelerometer amplifiers (m/s^2): responses are clipped there.

    Returns
    -------
    BenchRecord
        Channels ``time``, ``force`` (N) and ``acc_c<k>_<d>`` (m/s^2). ``truth["hits"]`` lists
        every pulse (time, peak, whether it is a bounce); ``truth["double_hit"]`` the index of
        the hit that bounced, or None.
    """
    if n_hits < 1:
        raise InvalidInput(f"n_hits must be >= 1, got {n_hits!r}")
    if not 0 <= double_hit_probability <= 1:
        raise InvalidInput(f"double_hit_probability must be in [0, 1], got {double_hit_probability!r}")
    rig = params.with_changes(Z_g=params.Z_g if Z_g is None else Z_g, X_g=params.X_g if X_g is None else X_g)
    sim = ModalSimulator.build(rig, sample_rate_hz)
    acc = accelerometer_channels(accelerometer_directions)
    rows = np.vstack([sim.location(hit)] + [sim.location(loc) for loc in acc.values()]) @ sim.shapes
    model = ModalModel(sim.frequencies_hz, sim.damping_ratios, rows)
    bounce = rng.random() < double_hit_probability if double_hit is None else bool(double_hit)
    bounce_spec = None
    if bounce:
        bounce_spec = (int(rng.integers(n_hits)), float(rng.uniform(1.5e-3, 3e-3)), float(rng.uniform(0.2, 0.5)))
    first = 0.05
    record = synthesize_hammer_record(
        model, sample_rate_hz=sample_rate_hz, duration_s=first + n_hits * hit_interval_s, input_dof=0,
        output_dofs=list(range(1, rows.shape[0])), rng=rng, n_hits=n_hits, first_hit_s=first,
        hit_interval_s=hit_interval_s, pulse_duration_s=pulse_duration_s, amplitude_n=amplitude_n,
        amplitude_spread=amplitude_spread, double_hit=bounce_spec, noise_percent=noise_percent,
        kind="acceleration", clip_levels=None if clip_level is None else {ch: clip_level for ch in acc},
        force_name="force", response_names=list(acc),
    )
    measurement = record.to_measurement()
    units = {"time": "s", "force": "N", **{ch: "m/s^2" for ch in acc}}
    measurement = type(measurement).from_arrays({c.name: c.values for c in measurement.channels}, units=units,
                                                 sample_rate=sample_rate_hz, meta={"synthetic": True})
    bounce_time = None if bounce_spec is None else first + bounce_spec[0] * hit_interval_s + bounce_spec[1]
    hits = [{"time_s": float(t), "peak_n": float(a), "bounce": bool(bounce_time is not None and abs(t - bounce_time) < 1e-12)}
            for t, a in zip(record.hit_times_s, record.hit_amplitudes_n)]
    meta = {"Z_g": rig.Z_g, "X_g": rig.X_g, "hit": hit, "response_dofs": dict(acc), "n_hits": n_hits,
            "pulse_duration_s": pulse_duration_s, "noise_percent": noise_percent}
    truth = {"rig": rig.to_dict(), **modal_truth(rig), "hits": hits,
             "double_hit": None if bounce_spec is None else bounce_spec[0], "clip_level": clip_level}
    stem = name or f"hammer_{hit.replace('.', '')}_zg{rig.Z_g * 1e3:.0f}_xg{rig.X_g * 1e3:.0f}"
    return BenchRecord(name=stem, kind="hammer", measurement=measurement, meta=meta, truth=truth)
