"""Is the real beam's ~901 Hz damping determined by its FRFs? (issue 24, the beam's seventh mode)

Estimates the mode's damping ratio by independent methods on ``tests/data/real/beam-frf`` (1 Hz
lines) and prints their scatter: sdypy-EMA's LSCF at several orders (its ``select_closest_poles``,
and every stable pole of its diagram within 1 Hz), sdypy-EMA's LSFD misfit on the mode's window as a
function of the damping, a circle fit on the third FRF (the only one the mode shows in), the
half-power bound, a local SDOF/2-pole rational fit (residues and a linear background solved
linearly, frequency and damping by least squares) on several windows and backgrounds with its
profile-likelihood interval, and the product's own LSCF at several orders and its automatic selection.

Run: ``.venv/bin/python bench/beam_901_damping.py`` (no timing: figures only; about 10 s).
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np
import scipy.optimize

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ddfs.science.identification.lscf import LscfEstimator, pole_frequency_damping
from ddfs.science.identification.modal_extract import extract_modes
from tests.science.identification import identification_cases as cases

F_MODE = 901.0
TRUTH_ZETA = None


def _pole(f, z):
    w = 2 * np.pi * f
    return -z * w + 1j * w * np.sqrt(1 - z * z)


def sdypy_rows(f, H):
    from sdypy import EMA

    rows = []
    for order in (40, 50, 60, 70, 80, 100, 120, 150, 200):
        m = EMA.Model(frf=H, freq=f, lower=20, upper=1000, pol_order_high=order, frf_form="accelerance")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            m.get_poles(show_progress=False)
            m.select_closest_poles(list(cases.BEAM_PEAKS_HZ))
        i = list(cases.BEAM_PEAKS_HZ).index(901)
        # every stable pole of the diagram within 1 Hz of the mode
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            from sdypy.EMA import stabilization
            fn_t, xi_t, tf, tx = stabilization._stabilization(m.all_poles, m.n_bands * order, err_fn=0.001, err_xi=0.05)
        sel = (tf > 0) & (tx > 0) & (xi_t > 0) & (np.abs(fn_t - F_MODE - 0.5) < 1.5)
        xs = xi_t[sel]
        rows.append((order, m.nat_freq[i], m.nat_xi[i], xs, m))
    return rows


def sdypy_lsfd_profile(m, zetas, f_lo=891, f_hi=911):
    """sdypy-EMA's own LSFD on the window [f_lo, f_hi] (its residual terms on), with the 901 Hz pole
    replaced by one of damping zeta and the frequency that fits best there: misfit of its reconstruction."""
    i = list(cases.BEAM_PEAKS_HZ).index(901)
    a, b = (int(v) for v in m.pole_ind[i])
    original = m.all_poles[a][b]
    band = (m.freq >= f_lo) & (m.freq <= f_hi)
    sign = 1 if original.imag > 0 else -1

    def misfit(fr, z):
        wn = 2 * np.pi * fr
        m.all_poles[a][b] = -z * wn + sign * 1j * wn * np.sqrt(1 - z * z)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            Hr, _ = m.get_constants(whose_poles="own", f_lower=f_lo, f_upper=f_hi)
        return float(np.sum(np.abs(m.frf[:, band] - Hr[:, band]) ** 2))

    out = []
    for z in zetas:
        g = scipy.optimize.minimize_scalar(lambda fr: misfit(fr, z), bounds=(900.0, 901.6), method="bounded", options=dict(xatol=1e-4))
        out.append((g.x, g.fun))
    fn0 = abs(original) / 2 / np.pi
    at_truth = misfit(fn0, -original.real / abs(original))
    m.all_poles[a][b] = original
    return fn0, at_truth, out


def synthetic_check(f, sigma_component, zeta, fr=900.7, diameter=0.27, seed=0):
    """A mode of damping ``zeta`` sampled at the beam's 1 Hz lines with the beam's modal circle diameter
    (FRF 3), a sloped background and white noise of the level the beam's local fit leaves: the local fit's
    damping over 20 draws (can 1 Hz lines carry a 0.05 % mode?)."""
    rng = np.random.default_rng(seed)
    w, wr = 2 * np.pi * f, 2 * np.pi * fr
    h = diameter * 2j * zeta * wr * w / (wr**2 - w**2 + 2j * zeta * wr * w) - 0.5 + 0.01 * (f - fr)
    out = []
    for _ in range(20):
        hn = h + sigma_component * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size))
        out.append(local_fit(f, hn[None, :], fr, 0.001, half=10, background=2, frfs=(0,), interval=False)[1])
    return np.array(out)


def circle_fit(f, h):
    """Kasa circle fit of the points around the resonance; damping from pairs of points on either side
    of the resonance (Ewins 1984, sec. 4.3): zeta = (wb^2 - wa^2) / (2 wr (wa tan(ta/2) + wb tan(tb/2)))."""
    x, y = h.real, h.imag
    A = np.column_stack([x, y, np.ones_like(x)])
    c, *_ = np.linalg.lstsq(A, x * x + y * y, rcond=None)
    xc, yc = c[0] / 2, c[1] / 2
    R = np.sqrt(c[2] + xc * xc + yc * yc)
    theta = np.unwrap(np.angle((x - xc) + 1j * (y - yc)))
    # resonance: largest angular spacing per Hz
    dth = np.abs(np.diff(theta))
    k = int(np.argmax(dth))
    # interpolate the resonance between lines k, k+1 as the midpoint of the angle sweep
    fr = 0.5 * (f[k] + f[k + 1])
    th_r = 0.5 * (theta[k] + theta[k + 1])
    zs = []
    for ia in range(0, k + 1):
        for ib in range(k + 1, len(f)):
            ta, tb = abs(theta[ia] - th_r), abs(theta[ib] - th_r)
            wa, wb, wr = f[ia], f[ib], fr
            if 0 < ta < np.pi * 0.95 and 0 < tb < np.pi * 0.95:
                zs.append((wb**2 - wa**2) / (2 * wr * (wa * np.tan(ta / 2) + wb * np.tan(tb / 2))))
    return fr, R, np.array(zs), np.degrees(theta[-1] - theta[0])


def local_fit(f, H, f0, z0, *, half=10, background=2, frfs=(0, 1, 2), interval=True):
    """A local rational fit: one pole (and its conjugate) with (jw)^2 per FRF and a polynomial background of
    ``background`` complex terms per FRF, on lines within ``half`` of f0; pole by least squares."""
    band = np.abs(f - f0) <= half
    fw, Hw = f[band], H[list(frfs)][:, band]
    jw = 2j * np.pi * fw
    x = (fw - f0) / half
    rhs = np.vstack([Hw.real.T, Hw.imag.T])

    def system(fr, z):
        s = _pole(fr, z)
        a, b = jw**2 / (jw - s), jw**2 / (jw - np.conj(s))
        cols = [a + b, 1j * (a - b)]
        for p in range(background):
            cols += [x**p + 0j, 1j * x**p]
        blk = np.column_stack(cols)
        return np.vstack([blk.real, blk.imag])

    def res(p):
        S = system(f0 + p[0], z0 * np.exp(p[1]))
        S = S / np.linalg.norm(S, axis=0)
        c, *_ = np.linalg.lstsq(S, rhs, rcond=None)
        return (rhs - S @ c).ravel()

    sol = scipy.optimize.least_squares(res, [0.0, 0.0], x_scale=[0.1, 0.1], xtol=1e-12, ftol=1e-14)
    fr, zr = f0 + sol.x[0], z0 * np.exp(sol.x[1])
    chi2 = float(np.sum(sol.fun**2))
    n_data = rhs.size
    n_par = 2 + 2 * (1 + background) * len(frfs)
    sigma2 = chi2 / (n_data - n_par)

    def profile(z):
        g = scipy.optimize.minimize_scalar(lambda d: float(np.sum(res([d, np.log(z / z0)]) ** 2)), bounds=(fr - f0 - 1, fr - f0 + 1),
                                           method="bounded", options=dict(xatol=1e-6))
        return g.fun

    if not interval:
        return fr, zr, None, chi2, sigma2, None
    # profile-likelihood 68 % interval: delta chi2 = sigma2 (one parameter)
    grid = zr * np.exp(np.linspace(-np.log(8), np.log(8), 161))
    prof = np.array([profile(z) for z in grid])
    inside = grid[prof - chi2 <= sigma2]
    return fr, zr, (inside.min(), inside.max()), chi2, sigma2, (lambda z: profile(z))


def main():
    f, H = cases.beam_frfs()
    print("Real beam FRFs, mode near 901 Hz: damping ratio by method (%)\n")

    rows = sdypy_rows(f, H)
    print("sdypy-EMA LSCF (select_closest_poles at the 7 peaks) by pol_order_high:")
    for order, fn, xi, xs, _ in rows:
        spread = f"stable poles within 1.5 Hz: n={xs.size}, zeta {100*xs.min():.3f}..{100*xs.max():.3f} %, median {100*np.median(xs):.3f} %" if xs.size else "no stable pole"
        print(f"  order {order:3d}: {fn:8.3f} Hz, zeta {100*xi:.4f} %   ({spread})")
    truth_m = rows[2][4]
    global TRUTH_ZETA
    TRUTH_ZETA = rows[2][2]

    zetas = np.array([0.0003, 0.0004, 0.00054, 0.0007, 0.0009, 0.00112, 0.0014, 0.0018, 0.0025])
    fn, at_truth, prof = sdypy_lsfd_profile(truth_m, zetas)
    print(f"\nsdypy-EMA's own LSFD (get_constants, residual terms on) on 891-911 Hz: misfit sum |H - H_lsfd|^2 there; "
          f"with its own pole ({fn:.3f} Hz, {100*TRUTH_ZETA:.4f} %): {at_truth:.4g}; with the 901 Hz pole at zeta and its best frequency:")
    for z, (fr, p) in zip(zetas, prof):
        print(f"  zeta {100*z:.3f} %: {fr:8.3f} Hz, misfit {p:.4g}")

    k = (f >= 898) & (f <= 905)
    fr, R, zs, sweep = circle_fit(f[k], H[2, k])
    print(f"\nCircle fit, FRF 3, lines 898-905 Hz: resonance ~{fr:.1f} Hz, radius {R:.3g}, swept {sweep:.0f} deg; "
          f"zeta from {zs.size} point pairs: median {100*np.median(zs):.3f} %, range {100*zs.min():.3f}..{100*zs.max():.3f} %")
    for lo, hi in ((899, 904), (897, 907), (895, 910)):
        k = (f >= lo) & (f <= hi)
        fr, R, zs, sweep = circle_fit(f[k], H[2, k])
        print(f"  lines {lo}-{hi}: median {100*np.median(zs):.3f} %, range {100*zs.min():.3f}..{100*zs.max():.3f} % (swept {sweep:.0f} deg)")
    print(f"Half-power: the mode's step is between two lines; a half-power band of one line (1 Hz) at 901 Hz is "
          f"zeta = {100*0.5/901:.3f} %; a narrower band is not resolved, so half-power gives only zeta <~ {100*1.0/901:.2f} %")

    print("\nLocal SDOF rational fit (pole + linear/const background per FRF), profile-likelihood 68 % interval:")
    for half in (4, 6, 10, 15):
        for bg in (1, 2, 3):
            for frfs in ((0, 1, 2), (2,)):
                if half <= 4 and bg == 3:
                    continue
                fr, zr, (lo, hi), chi2, s2, _ = local_fit(f, H, 901.0, 0.001, half=half, background=bg, frfs=frfs)
                print(f"  +-{half:2d} lines, {bg} bg terms, FRFs {''.join(str(i+1) for i in frfs):3s}: {fr:8.3f} Hz, zeta {100*zr:.4f} %  "
                      f"68 %: {100*lo:.3f}..{100*hi:.3f} %")
    fr, zr, ci, chi2, s2, prof = local_fit(f, H, 901.0, 0.001, half=10, background=2)
    print(f"  misfit at the truth's {100*TRUTH_ZETA:.4f} %: {(prof(TRUTH_ZETA)-chi2)/s2:.1f} sigma^2 above the best; "
          f"at 0.112 %: {(prof(0.00112)-chi2)/s2:.1f}")

    print(f"  noise the fit leaves: {np.sqrt(s2):.3g} per real component against a modal circle of diameter ~0.27 (FRF 3)")
    for z in (TRUTH_ZETA, 0.00112):
        zs = synthetic_check(f, np.sqrt(s2), z)
        print(f"  synthetic {100*z:.4f} % mode at 1 Hz lines, the beam's noise level, 20 draws: local fit "
              f"{100*np.median(zs):.4f} % median, {100*zs.min():.4f}..{100*zs.max():.4f} %")

    print("\nThe product's LSCF (20-1000 Hz), pole nearest 901 Hz by order:")
    est = LscfEstimator(f, H, f_min=20.0, f_max=1000.0, max_order=160)
    zs_p = []
    for o in range(20, est.max_order + 1, 10 if est.max_order >= 40 else 2):
        if o % 2:
            continue
        oe = est.order(o)
        fnp, zp = pole_frequency_damping(oe.poles)
        if fnp.size == 0:
            continue
        j = int(np.argmin(np.abs(fnp - F_MODE - 0.5)))
        if abs(fnp[j] - 901.5) < 1.5:
            zs_p.append(zp[j])
            print(f"  order {o:3d}: {fnp[j]:8.3f} Hz, zeta {100*zp[j]:.4f} %")
        else:
            print(f"  order {o:3d}: no pole within 1.5 Hz (nearest {fnp[j]:.2f} Hz)")
    ex = extract_modes(f, H, f_min=20.0, f_max=1000.0, frf_kind="accelerance")
    j = int(np.argmin(np.abs(ex.frequencies_hz - F_MODE)))
    m = ex.modes[j]
    print(f"\nThe product's automatic selection: {m.frequency_hz:.3f} Hz, zeta {100*m.damping_ratio:.4f} % "
          f"(spread over its stable orders {m.damping_std}); truth (sdypy order 60) {100*TRUTH_ZETA:.4f} %")


if __name__ == "__main__":
    main()
