"""Realistic synthetic identification cases with a known answer (issue 12), shared by the tests
and by ``bench/bench_identification.py`` (which measures them before and after a change).

Each case reproduces one way the identification failed on real records from other labs:

* :func:`roving_hammer_frfs`: a roving-hammer set, receptance at 1 Hz lines, four modes of
  unequal strength with 2-4 % damping in the kHz range and one broad (6 %) mode, 1 % noise;
* :func:`wide_band_frfs`: three lightly damped modes of unequal strength over a band 15 times
  as wide as its lower edge, 1 Hz lines;
* :func:`early_impact_record`: a 1 s impact record at tens of kHz whose hit comes within the
  first 20 samples (a triggered acquisition with a short pre-trigger);
* :func:`heavily_damped_frf`, :func:`out_of_band_frf`: records with no identifiable mode in
  the band, which must give a reason instead of an empty result;

and each way the selection reported modes that were not there, or missed ones that were (issue 24):

* :func:`dominant_mode_frfs`: a roving set whose dominant mode is loaded differently at each
  point (its frequency spread over 0.6 %) under 2 % H1 noise, which breeds neighbouring poles;
* :func:`weak_beside_strong_frfs`: a weak, lightly damped mode on the flank of a strong one;
* :func:`five_hit_records`: five single-hit records whose time-stamp sample rates differ at the
  14th digit, three modes and one above 3 kHz, averaged into FRFs with coherence;
* :func:`low_coherence_frfs`: FRFs with regions where noise dominates (coherence low) below and
  above the excited band, analysed with or without a band given.
* :func:`local_damper_frfs`: a twin-drive gantry whose damper on one side (non-proportional
  damping) makes its two close nut modes complex (MPC 0.32 and 0.34): the shape test's
  (``min_mpc``) counter-case.

Every function takes a ``numpy.random.Generator`` and returns the truth beside the data.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ddfs.science.synthesis import ModalModel, synthesize_frf, synthesize_hammer_record
from tests.tolerances import IDENT_DAMPED_ABOVE, IDENT_DAMPING_RTOL, IDENT_FREQUENCY_RTOL, IDENT_FREQUENCY_RTOL_DAMPED

#: The issue's goal as :func:`frequency_matches`' keywords: 0.5 % in frequency (1 % above 3 %
#: damping) and 30 % in damping (the tests and bench/bench_modes_vs_sdypy.py grade by it).
GOAL = dict(frequency_rtol=IDENT_FREQUENCY_RTOL, frequency_rtol_damped=IDENT_FREQUENCY_RTOL_DAMPED,
            damped_above=IDENT_DAMPED_ABOVE, damping_rtol=IDENT_DAMPING_RTOL)


@dataclass(frozen=True)
class FrfCase:
    """FRFs with the modes that made them.

    Attributes
    ----------
    name : str
    frequency_hz : numpy.ndarray
        Shape ``(n_f,)``, Hz.
    H : numpy.ndarray
        Complex, shape ``(n_frf, n_f)``.
    kind : str
        receptance, mobility or accelerance.
    f_min, f_max : float
        The band a user would give, Hz.
    truth : ModalModel
        The modes inside the band (frequencies, damping, shapes on the FRF points).
    """

    name: str
    frequency_hz: np.ndarray
    H: np.ndarray
    kind: str
    f_min: float
    f_max: float
    truth: ModalModel


def _noisy(H: np.ndarray, rng: np.random.Generator, percent: float, floor_percent: float | None = None) -> np.ndarray:
    """Measured-FRF noise: ``percent`` of the local magnitude (the H1 random error, which scales with
    ``|H|``) plus a floor of ``floor_percent`` (default a tenth of ``percent``) of each FRF's RMS
    magnitude (sensor noise, which buries weak modes)."""
    rms = np.sqrt(np.mean(np.abs(H) ** 2, axis=-1, keepdims=True))

    def unit():
        return (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape)) / np.sqrt(2)

    floor = 0.1 * percent if floor_percent is None else floor_percent
    return H + np.abs(H) * unit() * (percent / 100.0) + rms * unit() * (floor / 100.0)


def roving_hammer_frfs(rng: np.random.Generator, *, noise_percent: float = 1.0) -> FrfCase:
    """Roving-hammer receptances on 12 points, 1 Hz lines, modes 2-4 % damped between 1 and 3.3 kHz.

    The modes have unequal strength (modal mass ratio up to 10) and one of them is broad (6 %);
    an out-of-band mode below and one above the band leave residual terms, as on a real part.
    """
    f_hz = np.array([600.0, 1069.0, 1950.0, 2300.0, 2610.0, 3300.0, 4700.0])
    zeta = np.array([0.02, 0.025, 0.03, 0.06, 0.02, 0.04, 0.03])
    strength = np.array([1.0, 1.0, 0.6, 0.5, 0.3, 0.15, 1.0])  # participation relative to mode 1
    n_points = 12
    x = np.linspace(0.05, 0.95, n_points)
    shapes = np.stack([np.sin((r + 1) * np.pi * x) + 0.1 * rng.standard_normal(n_points) for r in range(f_hz.size)], axis=1)
    shapes *= np.sqrt(strength)[None, :]
    model = ModalModel(f_hz, zeta, shapes)
    f = np.arange(0.0, 5001.0, 1.0)
    H = synthesize_frf(model, f, inputs=[2], kind="receptance")[:, 0, :]
    inside = (f_hz > 800) & (f_hz < 4000)
    truth = ModalModel(f_hz[inside], zeta[inside], shapes[:, inside])
    return FrfCase("roving hammer, receptance, 2-6 % damping", f, _noisy(H, rng, noise_percent), "receptance", 800.0, 4000.0, truth)


def wide_band_frfs(rng: np.random.Generator, *, noise_percent: float = 0.5) -> FrfCase:
    """Three lightly damped modes (0.2-0.3 %) of unequal strength (50:1) in a 100-1500 Hz band, 1 Hz lines."""
    f_hz = np.array([110.0, 700.0, 1450.0])
    zeta = np.array([0.003, 0.002, 0.002])
    shapes = np.array([[1.0, 0.2, 0.02], [0.6, -0.15, 0.03]])
    model = ModalModel(f_hz, zeta, shapes)
    f = np.arange(0.0, 2001.0, 1.0)
    H = synthesize_frf(model, f, inputs=[0], kind="accelerance")[:, 0, :]
    return FrfCase("three modes over a band 15x its lower edge", f, _noisy(H, rng, 0.0, noise_percent), "accelerance", 100.0, 1500.0, model)


def heavily_damped_frf(rng: np.random.Generator) -> FrfCase:
    """One resonance at 300 Hz with 35 % damping (a rubber mount): no lightly damped mode in the band."""
    model = ModalModel(np.array([300.0]), np.array([0.35]), np.array([[1.0], [0.7]]))
    f = np.arange(0.0, 1001.0, 1.0)
    H = synthesize_frf(model, f, inputs=[0], kind="accelerance")[:, 0, :]
    empty = ModalModel(np.zeros(0), np.zeros(0), np.zeros((2, 0)))  # no mode to report: a reason instead
    return FrfCase("only resonance 35 % damped", f, _noisy(H, rng, 0.5), "accelerance", 20.0, 1000.0, empty)


def out_of_band_frf(rng: np.random.Generator) -> FrfCase:
    """The only resonance (1200 Hz) lies above the 20-800 Hz band given: the band shows its flank."""
    model = ModalModel(np.array([1200.0]), np.array([0.01]), np.array([[1.0], [0.5]]))
    f = np.arange(0.0, 2001.0, 1.0)
    H = synthesize_frf(model, f, inputs=[0], kind="accelerance")[:, 0, :]
    empty = ModalModel(np.zeros(0), np.zeros(0), np.zeros((2, 0)))
    return FrfCase("only resonance above the band", f, _noisy(H, rng, 0.5), "accelerance", 20.0, 800.0, empty)


@dataclass(frozen=True)
class ImpactCase:
    """A raw impact record and the structure that made it."""

    name: str
    record: object  # ddfs.science.synthesis.HammerRecord
    model: ModalModel
    f_min: float
    f_max: float


def impact_model() -> ModalModel:
    """Three modes between 400 Hz and 2.6 kHz, 1-2 % damped, seen by two accelerometers."""
    return ModalModel(np.array([420.0, 1310.0, 2580.0]), np.array([0.02, 0.012, 0.015]),
                      np.array([[1.0, 0.6, 0.4], [0.5, -0.9, 0.7]]) * 1e-1)


def early_impact_record(rng: np.random.Generator, *, sample_rate_hz: float = 51_200.0, hit_sample: int = 10,
                        noise_percent: float = 0.0, force_windowed: bool = False, force_offset_n: float = 0.0,
                        pulse_duration_s: float = 3e-4) -> ImpactCase:
    """1 s record at ``sample_rate_hz`` with one hit (0.3 ms by default) starting at sample ``hit_sample``.

    ``force_windowed`` zeroes the force after the pulse exactly, as an acquisition's force window
    does; ``force_offset_n`` adds a constant (an uncompensated charge amplifier) to the force.
    """
    model = impact_model()
    duration_s = 1.0
    start = hit_sample / sample_rate_hz
    rec = synthesize_hammer_record(model, sample_rate_hz=sample_rate_hz, duration_s=duration_s, input_dof=0,
                                   output_dofs=[0, 1], rng=rng, n_hits=1, first_hit_s=start, pulse_duration_s=pulse_duration_s,
                                   amplitude_n=200.0, amplitude_spread=0.0, noise_percent=noise_percent)
    force = rec.force_n + force_offset_n
    if force_windowed:
        end = int(np.ceil((start + pulse_duration_s) * sample_rate_hz)) + 2
        force = force.copy()
        force[end:] = 0.0
    rec = type(rec)(rec.sample_rate_hz, force, rec.responses, rec.hit_times_s, rec.hit_amplitudes_n, rec.force_name, rec.response_names)
    label = f"hit at sample {hit_sample} of a 1 s record at {sample_rate_hz / 1e3:g} kHz"
    if force_windowed:
        label += ", force windowed by the acquisition"
    return ImpactCase(label, rec, model, 200.0, 3000.0)


def plain_h1(force: np.ndarray, responses: np.ndarray) -> np.ndarray:
    """``conj(F) Y / |F|^2`` of one block, no window, no offset removal: the reference H1.

    Shapes: ``force (n_t,)``, ``responses (n_out, n_t)`` -> ``(n_out, n_t // 2 + 1)``.
    """
    F = np.fft.rfft(force)
    Y = np.fft.rfft(responses, axis=-1)
    return np.conj(F)[None, :] * Y / (np.abs(F) ** 2)[None, :]


def pair_modes(found_hz: np.ndarray, truth_hz: np.ndarray, *, frequency_rtol: float = IDENT_FREQUENCY_RTOL_DAMPED) -> np.ndarray:
    """One found mode per true mode at most, and one true mode per found mode: for each true mode the
    index of the found mode paired with it (-1: none), shape ``(n_true,)``.

    Pairs are made greedily by relative frequency distance, nearest first, among those within
    ``frequency_rtol`` (the goal's widest tolerance): one found mode never counts for two true ones
    (3007/3035 Hz of the real hits are 0.9 % apart), and a second found mode beside a true one is
    left unpaired, i.e. reported outside the truth (:func:`unpaired_modes`).
    """
    found_hz, truth_hz = np.asarray(found_hz, dtype=float).ravel(), np.asarray(truth_hz, dtype=float).ravel()
    paired = np.full(truth_hz.shape[0], -1, dtype=int)
    if not found_hz.size or not truth_hz.size:
        return paired
    distance = np.abs(found_hz[None, :] - truth_hz[:, None]) / truth_hz[:, None]
    taken = np.zeros(found_hz.shape[0], dtype=bool)
    for flat in np.argsort(distance, axis=None, kind="stable"):
        r, k = divmod(int(flat), found_hz.shape[0])
        if distance[r, k] > frequency_rtol:
            break
        if paired[r] < 0 and not taken[k]:
            paired[r], taken[k] = k, True
    return paired


def unpaired_modes(found_hz: np.ndarray, truth_hz: np.ndarray) -> list[float]:
    """Found frequencies that :func:`pair_modes` pairs with no true mode: farther than the goal's
    widest tolerance from every true mode, or a duplicate beside one already paired."""
    paired = set(int(k) for k in pair_modes(found_hz, truth_hz) if k >= 0)
    return [float(f) for k, f in enumerate(np.asarray(found_hz, dtype=float).ravel()) if k not in paired]


def merged_into_rejected(candidates) -> list[tuple[float, float]]:
    """The merged candidates whose stronger resonance ("part of the stronger resonance at X Hz") is a
    rejected candidate, a column that is no mode, as (merged candidate's Hz, X); each rejected one
    named as the reason names it (4 significant digits, its frequency as the diagram's pole: no
    exponential window)."""
    rejected = {f"{c.frequency_hz:.4g}" for c in candidates if c.verdict == "rejected"}
    out = []
    for c in candidates:
        if c.verdict == "merged":
            into = c.reasons[0].split("stronger resonance at ", 1)[1].split(" Hz", 1)[0]
            if into in rejected:
                out.append((float(c.frequency_hz), float(into)))
    return out


def frequency_matches(found_hz: np.ndarray, found_zeta: np.ndarray, truth: ModalModel, *,
                      frequency_rtol: float, frequency_rtol_damped: float, damped_above: float,
                      damping_rtol: float) -> np.ndarray:
    """Per true mode: was it found within the issue-12 tolerances (bool, shape ``(n_true,)``)?

    A true mode is judged by the found mode :func:`pair_modes` pairs with it (one-to-one); it counts
    when that frequency is within ``frequency_rtol`` (``frequency_rtol_damped`` for modes damped
    above ``damped_above``) and the damping ratio within ``damping_rtol`` of the truth.
    """
    found_hz, found_zeta = np.asarray(found_hz, dtype=float), np.asarray(found_zeta, dtype=float)
    paired = pair_modes(found_hz, truth.natural_frequencies_hz, frequency_rtol=max(frequency_rtol, frequency_rtol_damped))
    hits = np.zeros(truth.natural_frequencies_hz.shape[0], dtype=bool)
    for r, (fr, zr) in enumerate(zip(truth.natural_frequencies_hz, truth.damping_ratios)):
        k = paired[r]
        if k < 0:
            continue
        tol = frequency_rtol_damped if zr > damped_above else frequency_rtol
        hits[r] = abs(found_hz[k] - fr) <= tol * fr and abs(found_zeta[k] - zr) <= damping_rtol * zr
    return hits


def dominant_mode_frfs(rng: np.random.Generator) -> FrfCase:
    """A roving set (10 points, accelerance, 1 Hz lines) whose dominant mode (1069 Hz, 2.5 %) is
    shifted by the roving mass at each point by up to +-0.3 %, beside two weaker modes, under 2 %
    H1 noise (a few averages) and a floor: the common-denominator fit splits the dominant resonance
    over neighbouring poles at high orders. The truth is the unloaded structure."""
    f_hz = np.array([1069.0, 1950.0, 2610.0])
    zeta = np.array([0.025, 0.03, 0.02])
    n_points = 10
    x = np.linspace(0.05, 0.95, n_points)
    shapes = np.stack([np.sin((r + 1) * np.pi * x) for r in range(f_hz.size)], axis=1) * np.sqrt([1.0, 0.4, 0.25])[None, :]
    f = np.arange(0.0, 4001.0, 1.0)
    H = np.zeros((n_points, f.size), dtype=np.complex128)
    for o in range(n_points):
        loaded = f_hz * np.r_[1 + 0.003 * np.sin(2.1 * o + 0.4), 1.0, 1.0]
        H[o] = synthesize_frf(ModalModel(loaded, zeta, shapes), f, outputs=[o], inputs=[3], kind="accelerance")[0, 0, :]
    truth = ModalModel(f_hz, zeta, shapes)
    return FrfCase("dominant mode loaded at each roving point, 2 % H1 noise", f, _noisy(H, rng, 2.0, 0.2), "accelerance",
                   800.0, 3000.0, truth)


def weak_beside_strong_frfs(rng: np.random.Generator) -> FrfCase:
    """A strong mode (500 Hz, 1 %) with a weak one on its flank (532 Hz, 0.5 %: at its resonance
    a quarter of the strong one's flank there), a third mode at 700 Hz; 4 points, accelerance,
    0.5 Hz lines, 0.5 % noise: the weak mode shows as a bump of the summed FRF, not a peak."""
    f_hz = np.array([500.0, 532.0, 700.0])
    zeta = np.array([0.01, 0.005, 0.015])
    shapes = np.array([[1.0, 0.25, 0.5], [0.8, -0.2, -0.4], [0.5, 0.22, 0.7], [0.3, -0.25, -0.6]])
    shapes[:, 1] *= 1 / np.sqrt(3)
    model = ModalModel(f_hz, zeta, shapes)
    f = np.arange(0.0, 1000.5, 0.5)
    H = synthesize_frf(model, f, inputs=[0], kind="accelerance")[:, 0, :]
    return FrfCase("weak mode on a strong one's flank", f, _noisy(H, rng, 0.5, 0.05), "accelerance", 300.0, 900.0, model)


def eleven_light_modes_one_frf(rng: np.random.Generator) -> FrfCase:
    """One accelerance (1 Hz lines) of a structure with the real hits' eleven modes (810-3690 Hz,
    0.02-0.14 % damping, two pairs 0.6-0.9 % apart), their strengths spread by 30 %, under 2 % H1
    noise and a floor of 0.2 %: the shape of ``pyfrf_hits_case`` with a known truth, band 50-4000 Hz.
    The modes settle by order 64; at each order from 96 the diagram shows a new near miss the data
    would confirm by its share alone (no peak of its own), as the real hits without hit 3 did at
    3381.6 Hz."""
    f_hz = np.array([810.0, 852.0, 900.0, 1518.0, 2067.0, 2640.0, 3007.0, 3035.0, 3109.0, 3669.0, 3690.0])
    zeta = np.array([0.0013, 0.0011, 0.0014, 0.0003, 0.0003, 0.00025, 0.0012, 0.0002, 0.0004, 0.00025, 0.0002])
    strength = np.array([1.0, 0.8, 1.5, 0.3, 0.15, 0.6, 0.5, 0.7, 0.1, 0.4, 0.4]) * (1 + 0.3 * rng.standard_normal(f_hz.size))
    model = ModalModel(f_hz, zeta, strength[None, :])
    f = np.arange(0.0, 4501.0, 1.0)
    H = synthesize_frf(model, f, inputs=[0], kind="accelerance")[:, 0, :]
    return FrfCase("eleven light modes on one FRF, 2 % H1 noise", f, _noisy(H, rng, 2.0), "accelerance", 50.0, 4000.0, model)


#: The twin-drive gantry of :func:`local_damper_frfs`: y1 nut, beam centre, y2 nut (kg); each nut on
#: its screw (N/m), the beam between them (N/m), the beam centre's own support (N/m); proportional
#: damping ``beta K`` (s) and the local damper at the y2 nut (N s/m).
LOCAL_DAMPER_MASSES_KG = (2.0, 1.0, 2.0)
LOCAL_DAMPER_SCREW_N_PER_M = 2e7
LOCAL_DAMPER_BEAM_N_PER_M = 1e6
LOCAL_DAMPER_CENTRE_N_PER_M = 3e6
LOCAL_DAMPER_BETA_S = 2e-6
LOCAL_DAMPER_N_S_PER_M = 90.0


def local_damper_structure() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M, C, K (SI, 3 x 3) of a twin-drive gantry with a local damper on one side: two nuts of 2 kg,
    each on a screw of 2e7 N/m, joined through a beam (1e6 N/m to its centre, 1 kg, held by 3e6 N/m);
    light proportional damping (``2e-6 K``) and a 90 N s/m damper (a damped guide carriage) at the y2
    nut only. The two nut modes (in phase and in opposition) lie 2.5 Hz apart at 517 Hz; the damper,
    on one side only, couples them: non-proportional damping, complex modes."""
    m = np.diag(LOCAL_DAMPER_MASSES_KG)
    ks, kb, kc = LOCAL_DAMPER_SCREW_N_PER_M, LOCAL_DAMPER_BEAM_N_PER_M, LOCAL_DAMPER_CENTRE_N_PER_M
    k = np.array([[ks + kb, -kb, 0.0], [-kb, 2 * kb + kc, -kb], [0.0, -kb, ks + kb]])
    c = LOCAL_DAMPER_BETA_S * k
    c[2, 2] += LOCAL_DAMPER_N_S_PER_M
    return m, c, k


def complex_modes(m: np.ndarray, c: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The damped modes of ``M x'' + C x' + K x = f``: poles (rad/s, upper half plane, by frequency),
    shape ``(n_modes,)``, and their complex shapes, ``(n_dof, n_modes)``, from the first-order form."""
    n = m.shape[0]
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(m, k), -np.linalg.solve(m, c)]])
    poles, vectors = np.linalg.eig(a)
    upper = np.flatnonzero(poles.imag > 0)
    upper = upper[np.argsort(poles[upper].imag)]
    return poles[upper], vectors[:n, upper]


def local_damper_frfs(rng: np.random.Generator) -> FrfCase:
    """Accelerances of :func:`local_damper_structure`, hammer at the y1 nut, the three DOFs measured
    (3 FRFs: the shape test applies), 0.5 Hz lines, 1 % noise, band 200-800 Hz.

    The FRFs are the exact ``-w^2 (K - w^2 M + j w C)^-1`` (no modal truncation). The truth's
    frequencies and damping are the damped modes' (:func:`complex_modes`: ``|s| / 2 pi``,
    ``-Re s / |s|``); its ``mode_shapes`` are the undamped structure's normal modes, for reference
    only: the damped shapes are complex (MPC of :func:`complex_modes`' shapes: 1.0, 0.32, 0.34).
    """
    m, c, k = local_damper_structure()
    poles, _ = complex_modes(m, c, k)
    _, vectors = scipy.linalg.eigh(k, m)  # mass-normalised normal modes of the undamped structure
    truth = ModalModel(np.abs(poles) / (2 * np.pi), -poles.real / np.abs(poles), vectors)
    f = np.arange(0.0, 1000.5, 0.5)
    w = 2 * np.pi * f
    hit = np.eye(3)[:, 0]
    H = np.stack([-wi**2 * np.linalg.solve(k - wi**2 * m + 1j * wi * c, hit) for wi in w], axis=1)
    return FrfCase("twin-drive gantry with a damper on one side: complex modes 2.5 Hz apart", f, _noisy(H, rng, 1.0),
                   "accelerance", 200.0, 800.0, truth)


@dataclass(frozen=True)
class HitsCase:
    """Impact records of one structure and the modes in the band analysed."""

    name: str
    records: tuple  # Measurement
    truth: ModalModel
    f_min: float
    f_max: float


def five_hit_records(rng: np.random.Generator, *, rate_offsets: tuple[float, ...] = (-2.05e-14, 0.8e-14, 0.0, 1.2e-14, -0.4e-14)) -> HitsCase:
    """Five single-hit records at 25.6 kHz (0.25 ms pulses, 1 % sensor noise, two accelerometers),
    each stored with the sample rate its time stamps give: 25600 (1 + offset) Hz, the offsets at the
    14th digit as real exports have them. Four modes between 420 Hz and 3.04 kHz; band 50-4000 Hz."""
    model = ModalModel(np.array([420.0, 1310.0, 2580.0, 3035.0]), np.array([0.02, 0.012, 0.015, 0.01]),
                       np.array([[1.0, 0.6, 0.4, 0.35], [0.5, -0.9, 0.7, -0.5]]) * 1e-1)
    fs = 25_600.0
    records = []
    for offset in rate_offsets:
        rec = synthesize_hammer_record(model, sample_rate_hz=fs, duration_s=0.5, input_dof=0, output_dofs=[0, 1], rng=rng,
                                       n_hits=1, first_hit_s=0.01, pulse_duration_s=2.5e-4, amplitude_n=150.0,
                                       amplitude_spread=0.2, noise_percent=1.0)
        m = rec.to_measurement()
        records.append(type(m)(channels=m.channels, sample_rate=fs * (1 + offset), meta=m.meta))
    return HitsCase("five hits, rates differing at the 14th digit", tuple(records), model, 50.0, 4000.0)


@dataclass(frozen=True)
class CoherentFrfCase:
    """FRFs with their coherence and averages, and the modes that made them."""

    name: str
    frequency_hz: np.ndarray
    H: np.ndarray
    coherence: np.ndarray
    n_averages: int
    truth: ModalModel
    f_min: float
    f_max: float


def low_coherence_frfs(rng: np.random.Generator) -> CoherentFrfCase:
    """A band-limited random excitation (80-400 Hz) of three modes (120, 210, 330 Hz, 2 %), 3
    velocity sensors (mobility FRFs), 1 % sensor noise, Welch H1 over 20 segments of 1 s: outside 80-400 Hz the
    response is noise and the coherence low, where a fit of the whole band breeds poles. The band a
    user gives (20-600 Hz) reaches into both regions."""
    from ddfs.science.identification.frf_estimate import estimate_frf
    from ddfs.science.synthesis import impulse_response

    model = ModalModel(np.array([120.0, 210.0, 330.0]), np.array([0.02, 0.02, 0.02]),
                       np.array([[1.0, 0.7, 0.5], [0.6, -0.8, 0.4], [0.3, 0.5, -0.9]]))
    fs, n_seg = 2048.0, 2048
    n = 21 * n_seg // 2 + n_seg
    spectrum = np.fft.rfft(rng.standard_normal(n + 4096))
    fr = np.fft.rfftfreq(n + 4096, 1 / fs)
    spectrum[(fr < 80) | (fr > 400)] = 0.0
    force = np.fft.irfft(spectrum, n + 4096)
    force *= 100.0 / force.std()
    h = impulse_response(model, np.arange(4096) / fs, inputs=[0], outputs=[0, 1, 2], kind="velocity")[:, 0, :]
    response = np.stack([np.convolve(force, h[o] / fs)[4096 : 4096 + n] for o in range(3)])
    force = force[4096 : 4096 + n]
    response += rng.standard_normal(response.shape) * response.std(axis=1, keepdims=True) * 0.01
    est = estimate_frf(force, response, fs, nperseg=n_seg, noverlap=n_seg // 2)
    coherence = est.multiple_coherence
    return CoherentFrfCase("excited 80-400 Hz, low coherence outside", est.frequency_hz, est.H[:, 0, :], coherence,
                           est.n_averages, model, 20.0, 600.0)


def hits_frfs(case: HitsCase):
    """The five hits' FRF (H1 over the hits) as the product computes it, with the default settings."""
    from ddfs.science.identification.hammer import process_hammer_records

    return process_hammer_records(list(case.records), force_channel="force", response_channels=["acc0", "acc1"]).frf


#: The real beam's modes as a peer implementation reads them: the README's six resonance peaks and
#: a seventh, weaker one at 901 Hz (a 4 dB step of the third FRF between 900 and 902 Hz).
BEAM_PEAKS_HZ = (52, 142, 279, 460, 687, 901, 959)


def beam_frfs() -> tuple[np.ndarray, np.ndarray]:
    """The real free-free beam accelerances (``tests/data/real/beam-frf``): 0-1000 Hz at 1 Hz, 3 FRFs."""
    from tests.real_data import real_file

    frf = np.array([[complex(line) for line in real_file(f"beam-frf/meas_point_{i}.txt").read_text().split()] for i in (1, 2, 3)])
    return np.arange(frf.shape[1], dtype=float), frf


@functools.lru_cache(maxsize=1)
def beam_case() -> FrfCase:
    """The real beam with a truth the product did not compute: sdypy-EMA's LSCF (orders up to 60)
    and its ``select_closest_poles`` at :data:`BEAM_PEAKS_HZ` (the peer's pole nearest each peak). Its damping of the 901 Hz mode (0.054 %) fits the FRFs in that mode's
    window five times worse, by sdypy-EMA's own LSFD, than the 0.11 % the product reports, and is
    not converged in the peer's order (0.035, 0.054, 0.057, 0.064, 0.074, 0.066, 0.077, 0.081 % at its
    orders 50, 60, 70, 80, 100, 120, 150, 200); the product's refinement and local rational fits
    with a sloped background put it at 0.11-0.12 % (window +-4 to 15 lines), a circle fit of the
    third FRF at 0.08-0.11 % (medians over point pairs), and a 0.054 % mode at these lines and this noise would be read within 10 %
    (``test_real_records::test_beam_901_hz_damping_is_fixed_by_its_frfs...``,
    ``bench/beam_901_damping.py``). The modes' half-power bands (0.05-2 Hz) are at or below the
    1 Hz line spacing, so damping is the loosest number here."""
    import warnings

    from sdypy import EMA

    f, H = beam_frfs()
    peer = EMA.Model(frf=H, freq=f, lower=20, upper=1000, pol_order_high=60, frf_form="accelerance")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        peer.get_poles(show_progress=False)
        peer.select_closest_poles(list(BEAM_PEAKS_HZ))
    truth = ModalModel(np.asarray(peer.nat_freq, dtype=float), np.asarray(peer.nat_xi, dtype=float), np.zeros((3, len(BEAM_PEAKS_HZ))))
    return FrfCase("real beam FRFs (3 points, accelerance), sdypy-EMA's reading", f, H, "accelerance", 20.0, 1000.0, truth)


# --- real impact sets the selection was not tuned on (issue 24's goal on unseen real data) ------

#: The expert's rule that builds the truth of a real set without a published one (each threshold
#: named once; ``tests/data/real/README.md`` states the rule): a peak of the summed |FRF| in the
#: band standing this many dB above its surroundings (``scipy.signal.peak_prominences`` on dB) ...
EXPERT_PEAK_PROMINENCE_DB = 6.0
#: ... with the coherence at the peak line at least this (where the set has one) ...
EXPERT_MIN_COHERENCE = 0.95
#: ... held by sdypy-EMA's LSCF (orders up to EXPERT_MAX_ORDER): a physical pole (damping in
#: (0, EXPERT_MAX_DAMPING)) within EXPERT_POLE_RTOL of the peak, from an order no later than
#: EXPERT_LAST_FIRST_ORDER, at this fraction at least of the orders from its first to the last.
EXPERT_STABLE_FRACTION = 0.75
EXPERT_POLE_RTOL = 0.003
EXPERT_MAX_DAMPING = 0.1
EXPERT_MAX_ORDER = 100
EXPERT_LAST_FIRST_ORDER = 80


def expert_modes(f: np.ndarray, H: np.ndarray, *, f_min: float, f_max: float, kind: str,
                 coherence: np.ndarray | None = None) -> ModalModel:
    """The modes an expert keeps in a real set, by the rule of the ``EXPERT_*`` constants.

    Each kept mode's frequency and damping are the medians of sdypy-EMA's pole over the orders
    that hold it (sdypy-EMA's damping wobbles from order to order on lightly damped modes at 1-2
    lines per half-power band; one order's pole would carry that wobble). Two peaks whose medians
    lie within ``EXPERT_POLE_RTOL`` are one mode (a side lobe of a peak). Shapes are not part of
    the truth (zeros). Shapes: ``f (n_f,)``, ``H (n_frf, n_f)``, ``coherence (n_frf, n_f)``.
    """
    import contextlib
    import io
    import warnings

    from scipy.signal import find_peaks, peak_prominences
    from sdypy import EMA

    H = np.atleast_2d(H)
    peer = EMA.Model(frf=H, freq=f, lower=f_min, upper=f_max, pol_order_high=EXPERT_MAX_ORDER, frf_form=kind)
    with warnings.catch_warnings(), contextlib.redirect_stderr(io.StringIO()):
        warnings.simplefilter("ignore")
        peer.get_poles(show_progress=False)
    level_db = 20 * np.log10(np.sum(np.abs(H), axis=0))
    peaks, _ = find_peaks(level_db)
    prominence = peak_prominences(level_db, peaks)[0]
    coh = None if coherence is None else np.min(np.atleast_2d(coherence), axis=0)
    kept_f: list[float] = []
    kept_z: list[float] = []
    for p, prom in zip(peaks, prominence):
        if not f_min <= f[p] <= f_max or prom < EXPERT_PEAK_PROMINENCE_DB or (coh is not None and coh[p] < EXPERT_MIN_COHERENCE):
            continue
        held = []
        for order, (pf, pz) in enumerate(zip(peer.pole_freq, peer.pole_xi)):
            pf, pz = np.asarray(pf, dtype=float), np.asarray(pz, dtype=float)
            k = int(np.argmin(np.abs(pf - f[p]))) if pf.size else -1
            if k >= 0 and abs(pf[k] - f[p]) <= EXPERT_POLE_RTOL * f[p] and 0 < pz[k] < EXPERT_MAX_DAMPING:
                held.append((order, pf[k], pz[k]))
        if not held or held[0][0] > EXPERT_LAST_FIRST_ORDER:
            continue
        if len(held) < EXPERT_STABLE_FRACTION * (len(peer.pole_freq) - held[0][0]):
            continue
        fr, zr = float(np.median([h[1] for h in held])), float(np.median([h[2] for h in held]))
        if any(abs(fr - g) <= EXPERT_POLE_RTOL * g for g in kept_f):
            continue
        kept_f.append(fr)
        kept_z.append(zr)
    return ModalModel(np.array(kept_f), np.array(kept_z), np.zeros((H.shape[0], len(kept_f))))


def pyfrf_hit_records() -> tuple:
    """The five real hammer hits of ``tests/data/real/impact-hits`` as an importer gives them: force
    (N) and acceleration (m/s^2) channels, each record's sample rate from its time stamps
    ((n - 1) / (t[-1] - t[0]): 25599.999999999476 or 25600.000000000204 Hz, as the issue met them)."""
    from ddfs.science.measurement import Measurement
    from tests.real_data import real_files

    records = []
    for path in real_files("impact-hits", "measurements_*.npy"):
        t, force, response = np.load(path)
        rate = (t.size - 1) / (t[-1] - t[0])
        records.append(Measurement.from_arrays({"force": force, "acc": response}, units={"force": "N", "acc": "m/s^2"},
                                               sample_rate=rate, meta={"source": path.name}))
    return tuple(records)


#: The band a user gives for the five hits (the issue's).
PYFRF_BAND_HZ = (50.0, 4000.0)


@functools.lru_cache(maxsize=1)
def pyfrf_hits_frf():
    """The five hits' FRF (H1 over the hits, the product's hammer processing at its defaults)."""
    from ddfs.science.identification.hammer import process_hammer_records

    return process_hammer_records(list(pyfrf_hit_records()), force_channel="force", response_channels=["acc"]).frf


@functools.lru_cache(maxsize=1)
def pyfrf_hits_case() -> FrfCase:
    """The five real hits as an FRF case whose truth is :func:`expert_modes` over the issue's band."""
    frf = pyfrf_hits_frf()
    f, H = frf.frequency_hz, frf.H[:, 0, :]
    truth = expert_modes(f, H, f_min=PYFRF_BAND_HZ[0], f_max=PYFRF_BAND_HZ[1], kind="accelerance", coherence=frf.multiple_coherence)
    return FrfCase("five real hits on a lab structure (pyFRF), H1 over the hits", f, H, "accelerance", *PYFRF_BAND_HZ, truth)


def pyfrf_hit_arrays() -> tuple:
    """The five real hits as stored: ``(time_s, force, acceleration)`` arrays, each shape ``(25600,)``."""
    from tests.real_data import real_files

    return tuple(tuple(np.load(path)) for path in real_files("impact-hits", "measurements_*.npy"))


@functools.lru_cache(maxsize=1)
def pyfrf_hits_decay() -> tuple:
    """The free decay (``free_decay.hits_decay``: zoom, matrix pencil) of each of the five real hits
    at each mode of the expert's truth, with the truth's own pole window and damping bound."""
    from tests.science.identification.free_decay import hits_decay

    return hits_decay(pyfrf_hit_arrays(), pyfrf_hits_case().truth.natural_frequencies_hz, window_rtol=EXPERT_POLE_RTOL,
                      max_damping=EXPERT_MAX_DAMPING)


@functools.lru_cache(maxsize=1)
def pyfrf_hits_decay_case() -> FrfCase:
    """The five real hits with the second truth: the expert's modes and frequencies (:func:`expert_modes`),
    each damping the median over the hits of its free decay's (:func:`pyfrf_hits_decay`; NaN where no
    hit holds a pole near the mode, which no found mode then matches)."""
    case = pyfrf_hits_case()
    zeta = np.array([d.damping_ratio for d in pyfrf_hits_decay()])
    truth = ModalModel(case.truth.natural_frequencies_hz, zeta, case.truth.mode_shapes)
    return FrfCase("five real hits on a lab structure (pyFRF), damping from the free decays", case.frequency_hz, case.H,
                   case.kind, case.f_min, case.f_max, truth)


def sdypy_window_misfit(peer, r: int, pole: complex, f_lower: float, f_upper: float) -> float:
    """sdypy-EMA's own LSFD misfit (sum of |H - fit|^2 over ``[f_lower, f_upper]``) of its model ``peer``
    (after ``get_poles`` and ``select_closest_poles``) with its selected pole ``r`` replaced by ``pole``
    (rad/s, upper half plane), its other poles its own; the pole is put back after."""
    import warnings

    a, b = (int(v) for v in peer.pole_ind[r])
    own = peer.all_poles[a][b]
    band = (peer.freq >= f_lower) & (peer.freq <= f_upper)
    peer.all_poles[a][b] = pole if own.imag > 0 else np.conj(pole)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fit, _ = peer.get_constants(whose_poles="own", f_lower=f_lower, f_upper=f_upper)
    finally:
        peer.all_poles[a][b] = own
    return float(np.sum(np.abs(peer.frf[:, band] - fit[:, band]) ** 2))


def sdypy_own_pole(peer, r: int) -> complex:
    """sdypy-EMA's selected pole ``r`` (rad/s), in the upper half plane."""
    a, b = (int(v) for v in peer.pole_ind[r])
    own = peer.all_poles[a][b]
    return complex(own if own.imag > 0 else np.conj(own))


# --- a hold-out real set: a ruler's accelerances (pydvma), truth by the same rule ------------------

#: The band a user gives for the ruler (fixed, with the truth, before the product was first run on it).
RULER_BAND_HZ = (20.0, 2000.0)


def ruler_frfs() -> tuple[np.ndarray, np.ndarray]:
    """The ten measured accelerance TFs of a ruler (``tests/data/real/ruler-tf``), read as pydvma reads
    Jim Woodhouse's logger files: ``freq`` is the sample rate (20 kHz), ``npts`` the FFT length (32768),
    each column of ``yspec`` one TF on ``rfftfreq(npts, 1 / freq)`` (0-10 kHz at 0.6104 Hz; the DC row is
    a copy of the first line). Shapes: ``f (n_f,)``, ``H (10, n_f)``."""
    import scipy.io

    from tests.real_data import real_file

    d = scipy.io.loadmat(real_file("ruler-tf/ruler_grid_acc_3.mat"))
    fs, n = float(np.ravel(d["freq"])[0]), int(np.ravel(d["npts"])[0])
    return np.fft.rfftfreq(n, 1.0 / fs), np.asarray(d["yspec"]).T


@functools.lru_cache(maxsize=1)
def ruler_case() -> FrfCase:
    """The ruler as an FRF case whose truth is :func:`expert_modes` over :data:`RULER_BAND_HZ` (the file
    has no coherence, so the rule's coherence test does not apply)."""
    f, H = ruler_frfs()
    truth = expert_modes(f, H, f_min=RULER_BAND_HZ[0], f_max=RULER_BAND_HZ[1], kind="accelerance")
    return FrfCase("ruler accelerances, 10 points (pydvma), no coherence", f, H, "accelerance", *RULER_BAND_HZ, truth)
