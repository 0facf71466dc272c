"""Model updating (issue 4): recover known stiffnesses from noise-free frequencies."""

import json

import numpy as np
import pytest

from ddfs.science.dynamics import location_vector, modes
from ddfs.science.identification.updating import UNIDENTIFIABLE_RATIO, WEAK_PER_PERCENT, Target, TargetMode, update_model
from ddfs.science.rig import RigParameters
from tests.tolerances import DYN_SHAPE_ATOL, UPDATE_FREQ_RTOL, UPDATE_STIFFNESS_RTOL

TRUE = dict(m_y1=7.53, m_y2=7.61, m_s=510.0, J_gz=78.0, J_gx=51.0, k_e1=3.1e7, k_e2=2.6e7,
            k_bx=3.0e8, k_bz=1.5e8, L=0.8, a=0.45)
CONFIGS = [(0.0, 0.0), (0.15, 0.1), (0.3, -0.2)]  # (Z_g, X_g), m
STIFF = ("k_e1", "k_e2", "k_bx", "k_bz")


def _targets(rig, *, shapes=False, names=False, corners=("c1.y", "c2.y", "c3.z", "c4.z", "c1.x")):
    out = []
    for Z, X in CONFIGS:
        res = modes(rig, Z_g=Z, X_g=X)
        ms = []
        for m in res.modes[1:]:
            shape = None
            if shapes:
                phi = np.array([m.shape[d] for d in res.dofs])
                shape = {c: float(location_vector(rig, c, X_g=X, Z_g=Z) @ phi) for c in corners}
            ms.append(TargetMode(m.frequency_hz, m.name if names else None, shape))
        out.append(Target(modes=tuple(ms), Z_g=Z, X_g=X, label=f"Z_g={Z}, X_g={X}"))
    return out


def _start(rig):
    # every stiffness off by a factor between 0.4 and 2.5
    return rig.with_changes(k_e1=rig.k_e1 * 2.5, k_e2=rig.k_e2 * 0.4, k_bx=rig.k_bx * 0.5, k_bz=rig.k_bz * 2.0)


def _check_recovered(result, true):
    for name in STIFF:
        assert result.parameters[name] == pytest.approx(getattr(true, name), rel=UPDATE_STIFFNESS_RTOL), name
    for row in result.after:
        assert row["relative_error"] < UPDATE_FREQ_RTOL


def test_recovers_stiffness_from_frequencies_of_several_configurations():
    true = RigParameters.from_dict(TRUE)
    result = update_model(_start(true), _targets(true), n_starts=12, rng=np.random.default_rng(3))
    _check_recovered(result, true)
    assert result.pairing == ["order"] * 3
    assert result.unidentifiable == []
    assert max(r["relative_error"] for r in result.before) > 0.1
    assert result.updated.k_e1 == result.parameters["k_e1"]


def test_recovers_stiffness_with_corner_shapes_paired_by_mac():
    true = RigParameters.from_dict(TRUE)
    result = update_model(_start(true), _targets(true, shapes=True), n_starts=3, rng=np.random.default_rng(4))
    _check_recovered(result, true)
    assert result.pairing == ["mac"] * 3


def test_pairs_by_name_when_names_are_given():
    true = RigParameters.from_dict(TRUE)
    result = update_model(_start(true), _targets(true, names=True), n_starts=4, rng=np.random.default_rng(5))
    _check_recovered(result, true)
    assert set(result.pairing) == {"name"}


def test_reports_what_the_data_cannot_determine():
    # at Z_g = 0 the pitch mode is sqrt(a^2 k_bz / J_gx): only the ratio k_bz / J_gx is known
    true = RigParameters.from_dict(TRUE)
    target = Target(modes=tuple(TargetMode(m.frequency_hz) for m in modes(true).modes[1:]), Z_g=0.0, X_g=0.0)
    result = update_model(true.with_changes(k_bz=2e8), [target], parameters=("k_bz", "J_gx"), n_starts=2)
    flagged = {u["parameter"] for u in result.unidentifiable}
    assert flagged == {"k_bz", "J_gx"}
    assert result.parameters["k_bz"] / result.parameters["J_gx"] == pytest.approx(true.k_bz / true.J_gx, rel=UPDATE_FREQ_RTOL)
    json.dumps(result.to_dict())


def test_argument_errors():
    true = RigParameters.from_dict(TRUE)
    tg = _targets(true)
    with pytest.raises(ValueError, match="cannot fit"):
        update_model(true, tg, parameters=("L",))
    with pytest.raises(ValueError, match="at least one"):
        update_model(true, [Target(modes=(TargetMode(0.0),))])
    with pytest.raises(ValueError, match="frequency_hz"):
        TargetMode(-3.0)


def test_reports_weakly_determined_parameters_not_only_null_directions():
    # Z_g = 0 and 0.01 m: the pitch frequency moves by (0.01)^2 (k_e1 + k_e2) / J_gx only, so
    # k_bz and J_gx are determined in principle but barely (issue 15's example)
    true = RigParameters.from_dict(TRUE)
    targets = [Target(modes=tuple(TargetMode(m.frequency_hz) for m in modes(true, Z_g=z).modes[1:]), Z_g=z, X_g=0.0)
               for z in (0.0, 0.01)]
    result = update_model(true.with_changes(k_bz=2e8), targets, parameters=("k_bz", "J_gx"), n_starts=2)
    assert result.unidentifiable == []  # no exact null direction ...
    weak = {w["parameter"]: w for w in result.weakly_determined}
    assert set(weak) == {"k_bz", "J_gx"}  # ... but both are weak
    for w in weak.values():
        assert w["relative_per_percent"] > WEAK_PER_PERCENT
        assert set(w["direction"]) == {"k_bz", "J_gx"}
        assert w["singular_value_ratio"] < 1e-3
    assert result.identifiability["singular_value_ratios"][-1] > UNIDENTIFIABLE_RATIO
    json.dumps(result.to_dict())


def test_a_well_determined_pair_is_not_flagged():
    # k_e1 and k_bx from Z_g = 0 and 0.15 m: yaw, axial and torsion modes all depend on them
    true = RigParameters.from_dict(TRUE)
    targets = [Target(modes=tuple(TargetMode(m.frequency_hz) for m in modes(true, Z_g=z).modes[1:]), Z_g=z, X_g=0.0)
               for z in (0.0, 0.15)]
    result = update_model(true.with_changes(k_e1=2e7, k_bx=4e8), targets, parameters=("k_e1", "k_bx"), n_starts=2)
    assert result.unidentifiable == [] and result.weakly_determined == []
    for name in ("k_e1", "k_bx"):
        assert result.uncertainty[name]["relative_per_percent"] < WEAK_PER_PERCENT
        assert result.parameters[name] == pytest.approx(getattr(true, name), rel=UPDATE_STIFFNESS_RTOL)


def test_ties_and_shape_residuals():
    true = RigParameters.from_dict(dict(TRUE, k_e2=TRUE["k_e1"]))
    res = modes(true, Z_g=0.1)
    shape = {d: res.modes[3].shape[d] for d in res.dofs}
    target = Target(modes=tuple(TargetMode(m.frequency_hz, None, shape if m.index == 3 else None)
                                for m in res.modes[1:]), Z_g=0.1, X_g=0.0, pairing="order")
    result = update_model(true.with_changes(k_e1=2e7, k_e2=2e7), [target], parameters=("k_e1", "k_bx", "k_bz"),
                          ties={"k_e2": "k_e1"}, shape_weight=0.1, n_starts=2)
    assert result.updated.k_e2 == result.updated.k_e1 == pytest.approx(true.k_e1, rel=UPDATE_STIFFNESS_RTOL)
    assert result.shapes[0]["mac"] == pytest.approx(1.0, abs=DYN_SHAPE_ATOL)
    with pytest.raises(ValueError, match="cannot tie"):
        update_model(true, [target], parameters=("k_e1",), ties={"k_e2": "k_bx"})
    with pytest.raises(ValueError, match="pairing"):
        Target(modes=(TargetMode(10.0),), pairing="nearest")


def test_a_look_alike_several_times_away_does_not_steal_a_measured_mode():
    """The demo's corner at Z_g = 300 mm, X_g = 400 mm: one configuration's second measured mode
    carries the shape of the model's highest mode (a look-alike several times away at the corner
    sensors). Pairing inside COMPARISON_MAX_RATIO first keeps it with the mode near it in
    frequency, and the update still recovers the stiffnesses."""
    true = RigParameters.from_dict(TRUE)
    targets = _targets(true, shapes=True)
    last = targets[-1]
    ms = list(last.modes)
    assert ms[-1].frequency_hz > 2.2 * ms[1].frequency_hz
    ms[1] = TargetMode(ms[1].frequency_hz, None, ms[-1].shape)
    targets[-1] = Target(modes=tuple(ms[:-1]), Z_g=last.Z_g, X_g=last.X_g, label=last.label)
    result = update_model(_start(true), targets, n_starts=3, rng=np.random.default_rng(4))
    _check_recovered(result, true)
