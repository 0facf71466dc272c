"""Impact processing: issue-4 accuracy goal on 5-hit records, FRF vs truth, double hits and overloads."""

import numpy as np
import pytest

from ddfs.science.identification.hammer import HammerError, process_hammer_records
from ddfs.science.identification.modal_extract import extract_modes
from ddfs.science.identification.spectra import SAMPLE_RATE_RTOL, SpectraError, common_sample_rate
from ddfs.science.synthesis import modal_model_from_mk, synthesize_frf, synthesize_hammer_record
from tests.tolerances import ROUND_OFF_RTOL, FRF_NOISY_RTOL, MODAL_HAMMER_DAMPING_RTOL, MODAL_HAMMER_FREQUENCY_RTOL

FS = 4096.0  # >= 8 samples per 2 ms pulse: the sampled force must represent the continuous one
BLOCK_S = 2.0


def _rig_like_5dof(zeta=0.02):
    """A 5-DOF grounded spring-mass chain (frequencies 25-144 Hz), 2 % modal damping."""
    k = [4e5, 3e5, 3.2e5, 2e5, 2.5e5]
    K = np.zeros((5, 5))
    K[0, 0] = k[0]
    for i in range(1, 5):
        K[i - 1 : i + 1, i - 1 : i + 1] += k[i] * np.array([[1, -1], [-1, 1]])
    return modal_model_from_mk(np.diag([2.0, 1.5, 1.0, 1.2, 0.8]), K, zeta)


def _record(model, seed, **kw):
    args = dict(sample_rate_hz=FS, duration_s=12.5, input_dof=0, output_dofs=range(5), n_hits=5,
                first_hit_s=0.1, pulse_duration_s=2e-3, noise_percent=1.0)
    args.update(kw)
    return synthesize_hammer_record(model, rng=np.random.default_rng(seed), **args)


@pytest.mark.parametrize("tau_s", [None, 0.5])
def test_accuracy_goal_five_hits_two_percent_damping_one_percent_noise(tau_s):
    """Issue 4: frequencies within 0.5 %, damping within 15 % (after the exponential-window correction)."""
    model = _rig_like_5dof()
    rec = _record(model, seed=11)
    result = process_hammer_records(
        [rec.to_measurement()], force_channel="force", response_channels=list(rec.response_names),
        block_length_s=BLOCK_S, exponential_tau_s=tau_s,
    )
    assert result.n_accepted == 5 and result.frf.n_averages == 5
    modes = extract_modes(result.frf.frequency_hz, result.frf.H, f_min=5, f_max=200, max_order=40, window_tau_s=tau_s)
    np.testing.assert_allclose(modes.frequencies_hz, model.natural_frequencies_hz, rtol=MODAL_HAMMER_FREQUENCY_RTOL)
    np.testing.assert_allclose(modes.damping_ratios, model.damping_ratios, rtol=MODAL_HAMMER_DAMPING_RTOL)
    if tau_s is not None:
        # Without the correction the window's damping (1 / (w tau), 0.6 % at 25 Hz) would break the goal.
        uncorrected = extract_modes(result.frf.frequency_hz, result.frf.H, f_min=5, f_max=200, max_order=40)
        assert uncorrected.damping_ratios[0] > model.damping_ratios[0] * (1 + MODAL_HAMMER_DAMPING_RTOL)
        assert result.added_damping_ratio(25.0) == pytest.approx(1 / (2 * np.pi * 25.0 * tau_s), rel=ROUND_OFF_RTOL)


def test_averaging_over_records_gives_true_accelerance():
    model = _rig_like_5dof()
    records = [_record(model, seed=s, n_hits=3, duration_s=7.5).to_measurement() for s in (1, 2)]
    result = process_hammer_records(records, force_channel="force", response_channels=["acc0", "acc3"], block_length_s=BLOCK_S)
    assert result.frf.n_averages == 6 and {h.record_index for h in result.hits} == {0, 1}
    f = result.frf.frequency_hz
    band = (f > 10) & (f < 150)
    true = synthesize_frf(model, f[band], outputs=[0, 3], inputs=[0], kind="accelerance")
    good = result.frf.coherence[:, :, band] > 0.99  # away from anti-resonances, where noise dominates
    err = np.abs(result.frf.H[:, :, band] - true)[good] / np.abs(true)[good]
    assert np.median(err) < FRF_NOISY_RTOL


def test_double_hit_and_overload_are_rejected_with_reasons():
    model = _rig_like_5dof()
    rec = _record(model, seed=3, double_hit=(1, 0.004, 0.4))
    clean_peak = np.abs(_record(model, seed=4, noise_percent=0.0).responses[2]).max()
    clipped = _record(model, seed=4, clip_levels={"acc2": 0.5 * clean_peak})
    result = process_hammer_records(
        [rec.to_measurement(), clipped.to_measurement()], force_channel="force",
        response_channels=list(rec.response_names), block_length_s=BLOCK_S,
    )
    first = [h for h in result.hits if h.record_index == 0]
    assert [h.accepted for h in first] == [True, False, False, True, True, True]
    assert first[1].reason.startswith("double hit")
    assert "inside the block" in first[2].reason
    second = [h for h in result.hits if h.record_index == 1]
    assert all(not h.accepted and h.reason.startswith("overload: acc2") for h in second if h.peak_force_n > 0)
    assert result.frf.n_averages == 4
    # An explicit full-scale level is honoured too.
    with pytest.raises(HammerError, match="no accepted hit"):
        process_hammer_records([rec.to_measurement()], force_channel="force", response_channels=["acc0"],
                               block_length_s=BLOCK_S, overload_levels={"force": 1.0})
    d = result.to_dict()
    assert d["n_accepted"] == 4 and d["hits"][1]["reason"].startswith("double hit")


def test_truncated_block_and_bad_parameters():
    model = _rig_like_5dof()
    rec = _record(model, seed=5, n_hits=2, duration_s=3.0, first_hit_s=0.1, hit_interval_s=2.5)
    result = process_hammer_records([rec.to_measurement()], force_channel="force", response_channels=["acc0"], block_length_s=BLOCK_S)
    assert result.hits[0].reason == "" and result.hits[1].reason.startswith("record ends before the block")
    with pytest.raises(HammerError, match="exponential_tau_s"):
        process_hammer_records([rec.to_measurement()], force_channel="force", response_channels=["acc0"],
                               block_length_s=BLOCK_S, exponential_tau_s=-1.0)
    with pytest.raises(HammerError, match="exceeds the block"):
        process_hammer_records([rec.to_measurement()], force_channel="force", response_channels=["acc0"],
                               block_length_s=0.01)


def test_one_rate_within_the_named_tolerance_only():
    assert common_sample_rate([25599.999999999476, 25600.000000000204]) == 25599.999999999476
    assert common_sample_rate([1000.0, 1000.0 * (1 + 0.5 * SAMPLE_RATE_RTOL)]) == 1000.0
    with pytest.raises(SpectraError, match="1000.0 Hz.*1000.000002 Hz"):
        common_sample_rate([1000.0, 1000.0 * (1 + 2 * SAMPLE_RATE_RTOL)])
    with pytest.raises(SpectraError, match="no sample rate"):
        common_sample_rate([1000.0, None])


def test_records_whose_rates_differ_at_the_14th_digit_are_averaged():
    """Rates derived from time stamps (25599.999999999476 and 25600.000000000204 Hz) are one rate; a
    real mismatch is refused with both rates named."""
    model = _rig_like_5dof()
    base = _record(model, seed=1, n_hits=2, duration_s=5.0).to_measurement()
    other = _record(model, seed=2, n_hits=2, duration_s=5.0).to_measurement()
    fs = base.sample_rate
    near = [type(base)(channels=m.channels, sample_rate=fs * (1 + d), meta=m.meta) for m, d in ((base, -2.05e-14), (other, 0.8e-14))]
    result = process_hammer_records(near, force_channel="force", response_channels=["acc0"], block_length_s=BLOCK_S)
    assert result.frf.n_averages == 4 and result.sample_rate_hz == near[0].sample_rate
    far = type(base)(channels=other.channels, sample_rate=fs * 0.98, meta=other.meta)
    with pytest.raises(HammerError, match=f"{fs!r} Hz.*{fs * 0.98!r} Hz"):
        process_hammer_records([base, far], force_channel="force", response_channels=["acc0"], block_length_s=BLOCK_S)
