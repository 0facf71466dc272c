"""The measured noise a candidate is judged against (the H1 random error its coherence states) and the
refinement of a pole whose diagram damping lies far above the resonance the lines show."""

from __future__ import annotations

import numpy as np

from ddfs.science.identification.mode_confirmation import h1_random_error_power
from ddfs.science.identification.pole_refinement import pole_from_frequency_damping, refine_pole
from ddfs.science.identification.lscf import pole_frequency_damping
from ddfs.science.synthesis import ModalModel, synthesize_frf
from tests.tolerances import H1_RANDOM_ERROR_RTOL, REFINED_FROM_ABOVE_DAMPING_RTOL, ROUND_OFF_RTOL


def test_h1_random_error_power_is_the_scatter_of_h1_over_its_averages():
    """H1 of one line over n averages of a Gaussian input with output noise: E|H1 - H|^2 is
    (1 - g2) / (n g2) |H|^2 (Bendat & Piersol's large-n form)."""
    rng = np.random.default_rng(24)
    n, trials, H, noise = 50, 20_000, 0.8 - 0.3j, 0.5

    def gauss(*shape):
        return (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)) / np.sqrt(2)

    x = gauss(trials, n)
    y = H * x + noise * gauss(trials, n)
    h1 = np.sum(np.conj(x) * y, axis=1) / np.sum(np.abs(x) ** 2, axis=1)
    g2 = abs(H) ** 2 / (abs(H) ** 2 + noise**2)  # the true coherence of this input and noise
    stated = h1_random_error_power(np.array([[H]]), np.array([[g2]]), n)[0]
    scatter = float(np.mean(np.abs(h1 - H) ** 2))
    assert abs(scatter / stated - 1) < H1_RANDOM_ERROR_RTOL, (scatter, stated)
    # A line nothing excites (coherence and FRF 0) states nothing; coherence 0 beside an FRF is all noise.
    lines = h1_random_error_power(np.array([[0.0, 1.0]]), np.array([[0.0, 0.0]]), n)
    assert np.isnan(lines[0]) and np.isinf(lines[1])


def test_a_lightly_damped_mode_is_located_from_a_diagram_damping_far_above_it():
    """A 0.05 % mode at 851.5 Hz (1 Hz lines: 0.4 lines per half-power half-width) between two
    neighbours, refined from 858 Hz and 0.9 % (the real hits' column): its damping comes from the
    lines, not from a factor of the start."""
    rng = np.random.default_rng(12)
    model = ModalModel(np.array([810.0, 851.5, 900.0]), np.array([0.0014, 0.0005, 0.0014]), np.array([[1.0, 0.5, 1.0]]))
    f = np.arange(0.0, 1001.0, 1.0)
    H = synthesize_frf(model, f, inputs=[0], kind="accelerance")[:, 0, :]
    H = H + 0.002 * np.abs(H) * (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape))
    window = np.abs(f - 858.0) <= 40
    others = pole_from_frequency_damping(np.array([810.0, 900.0]), np.array([0.0014, 0.0014]))
    refined = refine_pole(f[window], H[:, window], complex(pole_from_frequency_damping(858.0, 0.009)), others,
                          kind="accelerance", max_damping=0.2)
    assert refined.refined and not refined.bounded, refined.note
    fn, zeta = pole_frequency_damping(np.array([refined.pole]))
    assert abs(fn[0] - 851.5) < 0.1 and abs(zeta[0] / 0.0005 - 1) < REFINED_FROM_ABOVE_DAMPING_RTOL, (fn, zeta)


def _three_close_modes(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Three FRFs of three modes (two of them 5 % apart) with 0.2 % noise, and the modes' poles."""
    model = ModalModel(np.array([810.0, 851.5, 900.0]), np.array([0.0014, 0.0005, 0.0014]),
                       np.array([[1.0, 0.5, 1.0], [0.7, -1.0, 0.3], [0.2, 0.8, -0.9]]))
    f = np.arange(1.0, 1001.0, 1.0)
    H = synthesize_frf(model, f, inputs=[0], kind="accelerance")[:, 0, :]
    H = H + 0.002 * np.abs(H) * (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape))
    return f, H, pole_from_frequency_damping(model.natural_frequencies_hz, model.damping_ratios)


def test_the_refinements_projected_residual_is_the_full_least_squares_residual():
    """The residual the refinement's optimiser sees (the held columns factored once, the trial pole's
    projected off them) is the least squares of the trial pole, the held ones and the background
    solved whole, to rounding (bench: the ruler's extraction made 56,000 of them)."""
    from ddfs.science.identification.local_lsfd import local_system
    from ddfs.science.identification.pole_refinement import _projected_residual

    f, H, poles = _three_close_modes(np.random.default_rng(7))
    window = np.abs(f - 851.5) <= 40
    rhs = np.vstack([H[:, window].real.T, H[:, window].imag.T])
    for trial in (complex(pole_from_frequency_damping(858.0, 0.009)), complex(poles[1])):
        residual = _projected_residual(f[window], rhs, poles[[0, 2]], "accelerance", lambda x: trial)(np.zeros(2))
        system = local_system(f[window], np.concatenate([[trial], poles[[0, 2]]]), "accelerance")
        system = system / np.linalg.norm(system, axis=0)
        coef, *_ = np.linalg.lstsq(system, rhs, rcond=None)
        whole = (rhs - system @ coef).ravel()
        assert np.max(np.abs(residual - whole)) <= ROUND_OFF_RTOL * np.max(np.abs(rhs)), np.max(np.abs(residual - whole))


def test_the_band_model_a_mode_is_refined_beside_is_the_band_lsfd():
    """What the refinement among the modes subtracts from a mode's window (the band's LSFD of the modes
    less the mode's own term) is LsfdProblem's fit, to rounding, with the columns kept between calls."""
    from ddfs.science.identification.lscf import LsfdProblem
    from ddfs.science.identification.mode_confirmation import _Data

    f, H, poles = _three_close_modes(np.random.default_rng(7))
    data = _Data.on_band(f, H, 700.0, 1000.0, None, "accelerance")
    window = np.abs(data.f - 851.5) <= 40
    for moved in (poles, poles * (1 + 1e-4), poles):  # one set, a moved one, the first again (columns kept)
        problem = LsfdProblem(data.f, data.H, moved, f_min=float(data.f[0]), f_max=float(data.f[-1]), kind="accelerance")
        fit = problem.fit()
        expected = fit.reconstruction[:, window] - problem.term(1, fit.residues[:, 1])[:, window]
        model = data.band_model_less(moved, [1], window)
        assert np.max(np.abs(model - expected)) <= ROUND_OFF_RTOL * np.max(np.abs(data.H)), np.max(np.abs(model - expected))
