"""HEXA kinematics: FK/IK round trips, reachability reports, limits, HEXA degrees, loading."""

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hexfft_cpg.kinematics import HexaModel, hexa_model_from_dict, load_hexa_model

RNG_SEED = 20240604


@pytest.fixture(scope='module')
def model():
    return load_hexa_model()


def random_joint_angles(model, rng, n, knee_up=True):
    lower = model.joint_lower.copy()
    if knee_up:
        lower[2] = 0.0
    return rng.uniform(lower, model.joint_upper, size=(n, 6, 3))


def test_config_values_match_hexa_documentation(model):
    assert (model.coxa_length, model.femur_length, model.tibia_length) == (0.059, 0.047, 0.088)
    assert_allclose(np.degrees(model.joint_lower), [-55.0, -80.0, -35.0])
    assert_allclose(np.degrees(model.joint_upper), [55.0, 80.0, 115.0])
    assert_allclose(np.diff(np.degrees(model.hip_yaw)[[0, 2, 4]]), [60.0, 60.0])
    assert_allclose(np.degrees(model.hip_yaw)[[1, 3, 5]], -np.degrees(model.hip_yaw)[[0, 2, 4]])


def test_straight_horizontal_leg_reaches_full_length(model):
    feet = model.forward_kinematics(np.zeros((6, 3)))
    reach = model.coxa_length + model.femur_length + model.tibia_length
    radial = feet - model.hip_positions
    assert_allclose(np.linalg.norm(radial, axis=-1), reach, atol=1e-15)
    assert_allclose(np.arctan2(radial[:, 1], radial[:, 0]), model.hip_yaw, atol=1e-12)


def test_joint_signs_follow_the_convention(model):
    base = np.zeros((6, 3))
    base[:, 2] = 0.5
    feet0 = model.forward_kinematics(base)
    ccw = base.copy()
    ccw[:, 0] = 0.1
    moved = model.forward_kinematics(ccw) - model.hip_positions
    still = feet0 - model.hip_positions
    cross = still[:, 0] * moved[:, 1] - still[:, 1] * moved[:, 0]
    assert np.all(cross > 0), 'positive coxa must turn the leg counter-clockwise'
    up = base.copy()
    up[:, 1] = 0.2
    assert np.all(model.forward_kinematics(up)[:, 2] > feet0[:, 2]), 'positive femur lifts'
    bent = base.copy()
    bent[:, 2] = 0.9
    assert np.all(model.forward_kinematics(bent)[:, 2] < feet0[:, 2]), 'positive tibia bends down'


def test_fk_ik_round_trip_over_the_workspace(model):
    rng = np.random.default_rng(RNG_SEED)
    q = random_joint_angles(model, rng, 4000, knee_up=False)
    feet = model.forward_kinematics(q)
    solution = model.inverse_kinematics(feet)
    assert solution.reachable.all()
    assert_allclose(model.forward_kinematics(solution.q), feet, atol=1e-9, rtol=0)


def test_ik_recovers_knee_up_angles_exactly(model):
    rng = np.random.default_rng(RNG_SEED + 1)
    q = random_joint_angles(model, rng, 2000, knee_up=True)
    q[..., 2] = np.maximum(q[..., 2], 0.05)  # away from the straight-leg singularity
    # IK is unique for feet outward of the coxa axis; folded-back feet get the yaw-flipped
    # solution (flagged as outside the limits), so keep the outward ones.
    radial = (model.coxa_length + model.femur_length * np.cos(q[..., 1])
              + model.tibia_length * np.cos(q[..., 1] - q[..., 2]))
    q = q[np.all(radial > 1e-3, axis=-1)]
    assert len(q) > 1000
    solution = model.inverse_kinematics(model.forward_kinematics(q))
    assert solution.ok
    assert_allclose(solution.q, q, atol=1e-9, rtol=0)


def test_unreachable_targets_are_reported_not_solved(model):
    feet = model.forward_kinematics(np.zeros((6, 3)))
    hips = model.hip_positions
    too_far = hips + 1.05 * (feet - hips)
    too_close = hips.copy()
    too_close[:, :2] += 0.061 * np.stack([np.cos(model.hip_yaw), np.sin(model.hip_yaw)], -1)
    on_axis = hips.copy()
    on_axis[:, 2] -= 0.05
    mixed = feet.copy()
    mixed[2] = too_far[2]
    for target, bad_legs in ((too_far, range(6)), (too_close, range(6)), (on_axis, range(6)),
                             (mixed, [2])):
        solution = model.inverse_kinematics(target)
        expected = np.zeros(6, dtype=bool)
        expected[list(bad_legs)] = True
        assert_allclose(~solution.reachable, expected)
        assert np.isnan(solution.q[expected]).all(), 'no angles for an unreachable leg'
        assert np.isfinite(solution.q[~expected]).all()
        assert not solution.ok
        with pytest.raises(ValueError, match='unreachable'):
            solution.raise_if_invalid()


def test_limit_violations_are_reported(model):
    q = np.tile([0.0, 0.2, 1.0], (6, 1))
    q[4, 0] = math.radians(70.0)  # coxa beyond 55 degrees: reachable but outside the limits
    solution = model.inverse_kinematics(model.forward_kinematics(q))
    assert solution.reachable.all()
    assert not solution.within_limits[4, 0]
    assert solution.within_limits.sum() == 17
    assert_allclose(solution.leg_ok, [True, True, True, True, False, True])
    with pytest.raises(ValueError, match='lr_coxa outside its limits'):
        solution.raise_if_invalid()


def test_batched_shapes(model):
    rng = np.random.default_rng(RNG_SEED + 2)
    q = random_joint_angles(model, rng, 12).reshape(3, 4, 6, 3)
    feet = model.forward_kinematics(q)
    assert feet.shape == (3, 4, 6, 3)
    assert_allclose(feet[1, 2], model.forward_kinematics(q[1, 2]))
    assert model.leg_points(q).shape == (3, 4, 6, 4, 3)
    assert model.is_reachable(feet).shape == (3, 4, 6)


def test_bad_shapes_and_values_raise(model):
    with pytest.raises(ValueError, match=r'\(\.\.\., 6, 3\)'):
        model.forward_kinematics(np.zeros(18))
    with pytest.raises(ValueError, match='finite'):
        model.inverse_kinematics(np.full((6, 3), np.nan))
    with pytest.raises(ValueError, match='finite'):
        model.clamp(np.full((6, 3), np.inf))


def test_clamp_counts(model):
    q = np.zeros((6, 3))
    q[0, 0] = 2.0
    q[5, 2] = -1.0
    clamped, was = model.clamp(q)
    assert was.sum() == 2 and was[0, 0] and was[5, 2]
    assert clamped[0, 0] == model.joint_upper[0] and clamped[5, 2] == model.joint_lower[2]
    assert model.within_limits(clamped).all()


def test_hexa_degrees_round_trip_and_documented_points(model):
    # HEXA (90, 90, 45) is the straight horizontal leg: our zero.
    assert_allclose(model.to_hexa_degrees(np.zeros(3)), [90.0, 90.0, 45.0])
    # Femur up is HEXA 0 (our +90 deg); tibia bent down increases the HEXA angle.
    assert_allclose(model.to_hexa_degrees([0.0, math.pi / 2, 0.5])[1:],
                    [0.0, 45.0 + math.degrees(0.5)])
    rng = np.random.default_rng(RNG_SEED + 3)
    q = random_joint_angles(model, rng, 50)
    assert_allclose(model.from_hexa_degrees(model.to_hexa_degrees(q)), q, atol=1e-12)
    hexa_lo = model.to_hexa_degrees(model.joint_lower)
    hexa_hi = model.to_hexa_degrees(model.joint_upper)
    assert_allclose(np.minimum(hexa_lo, hexa_hi), [35.0, 10.0, 10.0])
    assert_allclose(np.maximum(hexa_lo, hexa_hi), [145.0, 170.0, 160.0])


def _config_dict():
    import yaml

    from hexfft_interfaces.config import config_path
    with open(config_path('hexa.yaml')) as stream:
        return yaml.safe_load(stream)


def test_config_validation_names_the_key():
    data = _config_dict()
    bad = dict(data, hip_radius=-0.1)
    with pytest.raises(ValueError, match='hip_radius'):
        hexa_model_from_dict(bad)
    with pytest.raises(ValueError, match='unknown keys'):
        hexa_model_from_dict(dict(data, hip_radiuss=0.1))
    missing = dict(data)
    del missing['tibia_length']
    with pytest.raises(ValueError, match='tibia_length'):
        hexa_model_from_dict(missing)
    with pytest.raises(ValueError, match='hexa_sign'):
        hexa_model_from_dict(dict(data, hexa_sign=[1, 2, 1]))


def test_load_from_env_dir(tmp_path, monkeypatch):
    import yaml
    data = dict(_config_dict(), standing_height=0.07)
    (tmp_path / 'hexa.yaml').write_text(yaml.safe_dump(data))
    monkeypatch.setenv('HEXFFT_CONFIG_DIR', str(tmp_path))
    assert load_hexa_model().standing_height == 0.07


def test_model_is_immutable(model):
    with pytest.raises(dataclasses.FrozenInstanceError):
        model.hip_radius = 1.0
    with pytest.raises(ValueError):
        model.hip_yaw[0] = 1.0
    assert isinstance(model, HexaModel)
