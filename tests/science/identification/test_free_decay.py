"""The free-decay estimator (``free_decay.py``: zoom and matrix pencil) against analytic decays, and
its insensitivity to its choices on the real hits, before it is trusted as a second truth of
the five real hits' damping (``test_real_impact_sets.py``)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.science.identification import free_decay as fd
from tests.science.identification import identification_cases as cases
from tests.tolerances import (
    FREE_DECAY_CLOSE_PAIR_RTOL,
    FREE_DECAY_DAMPING_RTOL,
    FREE_DECAY_EXACT_RTOL,
    FREE_DECAY_VARIANT_RTOL,
    FREE_DECAY_WEAK_RTOL,
)

SAMPLE_RATE_HZ = 25_600.0
#: The hit's sample (argmax |force|) in the real records.
HIT_SAMPLE = 22
#: The real records' accelerometer noise, rms m/s^2 of white noise at 25.6 kHz: their Welch PSD's median
#: over 50-4000 Hz gives 0.083-0.107, over 8-12 kHz (no mode) 0.069-0.094, and the zooms' median singular
#: values above 1.5 kHz put it at 0.06-0.07; the highest is taken.
NOISE_RMS = 0.1
#: Decaying components (natural frequency Hz, damping ratio, amplitude m/s^2 at the hit) as the real
#: hits' decays read (hit 3): modes 13-40 Hz apart about 810-900 Hz with weaker neighbours 2-8 Hz
#: from the strongest, a pair 1 Hz apart at 2067 Hz (amplitude 2:1) and one 1.2 Hz apart at 3690 Hz,
#: a weak mode (3109 Hz, below the noise's rms), strong modes above the 4 kHz band.
COMPONENTS = np.array([
    (810.3, 0.00122, 23.5), (823.5, 0.0012, 1.5), (831.0, 0.0004, 0.4), (851.6, 0.00113, 6.0), (894.6, 0.00177, 3.5),
    (898.2, 0.0022, 20.0), (899.9, 0.00153, 130.0), (906.5, 0.00176, 6.7), (1518.1, 0.00032, 0.43), (1520.15, 0.00034, 0.23),
    (2066.7, 0.00047, 0.30), (2067.7, 0.00026, 0.15), (2599.9, 0.00047, 0.55), (2629.4, 0.00046, 1.2), (2640.3, 0.00025, 22.7),
    (3007.6, 0.00107, 6.4), (3035.3, 0.00021, 1.9), (3109.2, 0.00043, 0.068), (3664.8, 0.00075, 54.0), (3668.9, 0.00024, 132.0),
    (3689.7, 0.00031, 68.0), (3690.9, 0.00022, 18.0), (4127.6, 0.00059, 188.0), (4128.7, 0.00047, 106.0), (4163.3, 0.0002, 45.0),
])
#: Where the modes are looked for: the real hits' expert truth (its frequencies 0.1-0.3 Hz from the
#: decays', as on the real hits) and the 824 Hz peak it rejects.
LOOKED_AT_HZ = (810.4, 823.6, 851.5, 900.0, 1518.0, 2066.8, 2640.3, 3007.3, 3035.2, 3108.8, 3668.8, 3689.6)
WINDOW = dict(window_rtol=cases.EXPERT_POLE_RTOL, max_damping=cases.EXPERT_MAX_DAMPING)


def synthetic_hit(rng: np.random.Generator, components: np.ndarray = COMPONENTS, *, noise_rms: float = NOISE_RMS,
                  pulse_s: float = 3e-4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A 1 s record at 25.6 kHz of one hammer hit: a half-sine force pulse (``pulse_s``) at sample
    :data:`HIT_SAMPLE` convolved with the impulse response of ``components`` (random phases, the
    amplitude the response's after the pulse: divided by the pulse's spectrum at each frequency,
    as a hammer tip's roll-off would be measured), plus white noise of ``noise_rms``.
    Returns ``(time_s, force, acceleration)``, each shape ``(25600,)``."""
    n = int(SAMPLE_RATE_HZ)
    t = np.arange(n) / SAMPLE_RATE_HZ
    f, zeta, amplitude = components.T
    w = 2 * np.pi * f
    k = int(round(pulse_s * SAMPLE_RATE_HZ))
    pulse = np.sin(np.pi * (np.arange(k) + 0.5) / k)
    pulse /= pulse.sum()
    gain = np.abs(np.exp(-1j * np.outer(w, np.arange(k)) / SAMPLE_RATE_HZ) @ pulse)
    phase = rng.uniform(0, 2 * np.pi, f.size)
    tau = t[: n - HIT_SAMPLE]
    h = np.sum((amplitude / gain)[:, None] * np.exp(-(zeta * w)[:, None] * tau)
               * np.cos((w * np.sqrt(1 - zeta**2))[:, None] * tau + phase[:, None]), axis=0)
    acc = np.zeros(n)
    acc[HIT_SAMPLE:] = np.convolve(h, pulse)[: n - HIT_SAMPLE]
    force = np.zeros(n)
    force[HIT_SAMPLE : HIT_SAMPLE + k] = 80.0 * pulse / pulse.max()
    return t, force, acc + noise_rms * rng.standard_normal(n)


def _component(frequency_hz: float) -> np.ndarray:
    return COMPONENTS[int(np.argmin(np.abs(COMPONENTS[:, 0] - frequency_hz)))]


def _kind(component: np.ndarray) -> str:
    """close: another component within two lines of the 1 s record and at least CLOSE_COMPONENT_FRACTION
    of this one's amplitude; weak: below the noise's rms."""
    apart = np.abs(COMPONENTS[:, 0] - component[0])
    if np.any((apart > 0) & (apart <= fd.CLOSE_COMPONENT_LINES) & (COMPONENTS[:, 2] >= fd.CLOSE_COMPONENT_FRACTION * component[2])):
        return "close"
    return "weak" if component[2] < NOISE_RMS else "isolated"


RTOL = {"isolated": FREE_DECAY_DAMPING_RTOL, "close": FREE_DECAY_CLOSE_PAIR_RTOL, "weak": FREE_DECAY_WEAK_RTOL}


def test_a_noise_free_decay_gives_its_poles_exactly():
    """Three modes 13-28 Hz apart, no noise, looked for 0.1 Hz off: each pole is the analytic one."""
    components = np.array([(810.3, 0.0012, 20.0), (823.5, 0.0013, 6.0), (851.6, 0.0011, 10.0)])
    t, force, x = synthetic_hit(np.random.default_rng(1), components, noise_rms=0.0)
    for (f, zeta, _), f0 in zip(components, (810.4, 823.6, 851.5)):
        mode = fd.mode_decay(t, x, f0, hit_s=fd.hit_time_s(t, force), **WINDOW)
        assert mode is not None and not mode.close
        np.testing.assert_allclose([mode.frequency_hz, mode.damping_ratio], [f, zeta], rtol=FREE_DECAY_EXACT_RTOL)


def test_a_pole_off_the_mixing_frequency_keeps_its_side():
    """A mode above and one below the mixing frequency are read at their own frequencies (a pencil
    built on the conjugated singular vectors mirrors them about the mixing frequency)."""
    components = np.array([(812.0, 0.001, 10.0), (830.0, 0.002, 3.0)])
    t, force, x = synthetic_hit(np.random.default_rng(2), components, noise_rms=0.0)
    fit = fd.decay_fit(t, x, 820.0, hit_s=fd.hit_time_s(t, force), n_poles=2)
    np.testing.assert_allclose(sorted(p.frequency_hz for p in fit.poles), components[:, 0], rtol=FREE_DECAY_EXACT_RTOL)


@pytest.mark.parametrize("seed", [100, 101, 102])
def test_five_synthetic_hits_give_each_modes_damping(seed):
    """Five hits at the real records' amplitudes and noise, the median over them against the analytic
    damping: isolated modes within FREE_DECAY_DAMPING_RTOL, each component of a close pair (both are
    reported) and the weakest mode within their looser tolerances."""
    rng = np.random.default_rng(seed)
    decays = fd.hits_decay([synthetic_hit(rng) for _ in range(5)], LOOKED_AT_HZ, **WINDOW)
    for d in decays:
        truth = _component(d.frequency_hz)
        assert abs(d.decay_frequency_hz - truth[0]) < fd.CLOSE_COMPONENT_LINES / 2, (d.frequency_hz, d.decay_frequency_hz)
        kind = _kind(truth)
        assert abs(d.damping_ratio - truth[1]) <= RTOL[kind] * truth[1], (d.frequency_hz, kind, d.damping_ratio, truth)
        if kind == "close":
            # flagged: at this noise the 2067 Hz pair merges into one pole in up to 3 of the 5 hits (the
            # real hits flag it in all 5)
            assert d.close_hits >= 1, d
            second = [c for m in d.per_hit if m is not None and m.close for c in m.components[1:]
                      if abs(c.frequency_hz - m.frequency_hz) <= fd.CLOSE_COMPONENT_LINES]
            other = _component(np.median([c.frequency_hz for c in second]))
            assert other[0] != truth[0]
            assert abs(np.median([c.damping_ratio for c in second]) - other[1]) <= FREE_DECAY_CLOSE_PAIR_RTOL * other[1]


def _truth_hz() -> np.ndarray:
    return cases.pyfrf_hits_case().truth.natural_frequencies_hz


def _real_decay_damping(**fit_kw) -> np.ndarray:
    return np.array([d.damping_ratio for d in fd.hits_decay(cases.pyfrf_hit_arrays(), _truth_hz(), **WINDOW, **fit_kw)])


def _with_more_poles(extra: int) -> np.ndarray:
    """The median over the real hits with M the rule's plus ``extra`` in each hit and mode."""
    out = []
    for f0 in _truth_hz():
        zeta = []
        for t, force, x in cases.pyfrf_hit_arrays():
            hit = fd.hit_time_s(t, force)
            m = fd.decay_fit(t, x, f0, hit_s=hit).n_poles
            mode = fd.mode_decay(t, x, f0, hit_s=hit, n_poles=m + extra, **WINDOW)
            zeta += [] if mode is None else [mode.damping_ratio]
        out.append(np.median(zeta))
    return np.array(out)


def test_the_real_hits_decay_damping_is_insensitive_to_the_estimators_choices():
    """M + 1..3 poles, the span's start 50 ms later or its end at 0.7 s, 100 Hz after decimation in
    place of 200 Hz: the median over the five hits moves by less than FREE_DECAY_VARIANT_RTOL at every
    truth mode not flagged close (2066.8 and 3689.6 Hz are; the 824 Hz peak, not in the truth, moves by
    up to 24 %). 400 Hz after decimation (the 3035 Hz mode, 30 times stronger, then inside the zoom) moves
    the weak 3108.8 Hz mode by 20 %: stated, not asserted."""
    base = cases.pyfrf_hits_decay()
    zeta = np.array([d.damping_ratio for d in base])
    settle = fd.settling_s(SAMPLE_RATE_HZ)
    variants = {
        "M+1": _with_more_poles(1), "M+2": _with_more_poles(2), "M+3": _with_more_poles(3),
        "start +50 ms": _real_decay_damping(t_start_s=settle + 0.05), "end at 0.7 s": _real_decay_damping(t_end_s=0.7),
        "100 Hz": _real_decay_damping(stages=(8, 8, 4)),
    }
    checked = np.array([d.close_hits == 0 for d in base])
    assert checked.sum() == 9  # the 11 truth modes but the two close ones
    for name, z in variants.items():
        moved = np.abs(z / zeta - 1)[checked]
        assert np.all(moved <= FREE_DECAY_VARIANT_RTOL), (name, dict(zip(_truth_hz()[checked].round(1), moved.round(3))))
