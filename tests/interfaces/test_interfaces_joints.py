"""Joint table and JointState helpers."""

import numpy as np
import numpy.testing as npt
import pytest
from sensor_msgs.msg import JointState

from hexfft_interfaces import joints


def test_names_are_canonical_and_unique():
    assert len(joints.JOINT_NAMES) == 18
    assert len(set(joints.JOINT_NAMES)) == 18
    assert joints.JOINT_NAMES[:3] == ('lf_coxa', 'lf_femur', 'lf_tibia')
    assert joints.JOINT_NAMES[-1] == 'rr_tibia'


def test_tripods_are_front_middle_rear_on_alternating_sides():
    for tripod in (joints.TRIPOD_A, joints.TRIPOD_B):
        positions = sorted(joints.LEGS[i][1] for i in tripod)
        assert positions == ['f', 'm', 'r']
        sides = [joints.LEG_SIDE[i] for i in sorted(tripod, key=lambda i: 'fmr'.index(
            joints.LEGS[i][1]))]
        assert sides[0] == -sides[1] == sides[2]
    assert sorted(joints.TRIPOD_A + joints.TRIPOD_B) == list(range(6))


def test_paper_tripod_matrix_matches_our_tripods():
    # Eq. 14: +1 couples legs of the same tripod, -1 legs of opposite tripods.
    k = np.array([[0, -1, -1, 1, 1, -1], [-1, 0, 1, -1, -1, 1], [-1, 1, 0, -1, -1, 1],
                  [1, -1, -1, 0, 1, -1], [1, -1, -1, 1, 0, -1], [-1, 1, 1, -1, -1, 0]])
    paper_to_canonical = {p - 1: i for i, p in enumerate(joints.PAPER_LEG_NUMBER)}
    group = {i: 'A' if i in joints.TRIPOD_A else 'B' for i in range(6)}
    for a in range(6):
        for b in range(6):
            if a != b:
                same = group[paper_to_canonical[a]] == group[paper_to_canonical[b]]
                assert k[a, b] == (1 if same else -1)


def test_hexa_leg_index_is_a_permutation_matching_the_sdk_sides():
    assert sorted(joints.HEXA_LEG_INDEX) == list(range(6))
    hexa_names = {0: 'lf', 1: 'rf', 2: 'rm', 3: 'rr', 4: 'lr', 5: 'lm'}
    for i, leg in enumerate(joints.LEGS):
        assert hexa_names[joints.HEXA_LEG_INDEX[i]] == leg


def test_joint_state_round_trip_and_reordering():
    q = np.random.default_rng(1).uniform(-1, 1, (6, 3))
    msg = joints.joint_state_from_array(q, velocities=q * 2)
    assert tuple(msg.name) == joints.JOINT_NAMES
    npt.assert_array_equal(joints.array_from_joint_state(msg), q)
    npt.assert_array_equal(joints.array_from_joint_state(msg, 'velocity'), q * 2)
    shuffled = JointState()
    order = np.random.default_rng(2).permutation(18)
    shuffled.name = [joints.JOINT_NAMES[i] for i in order]
    shuffled.position = q.ravel()[order].tolist()
    npt.assert_array_equal(joints.array_from_joint_state(shuffled), q)


@pytest.mark.parametrize('mutate, message', [
    (lambda m: setattr(m, 'name', list(m.name[:-1]) + ['lf_coxa']), 'duplicated'),
    (lambda m: setattr(m, 'name', list(m.name[:-1]) + ['rr_ankle']), 'unknown joint names'),
    (lambda m: (setattr(m, 'name', list(m.name[:-1])), setattr(m, 'position', m.position[:-1])),
     'missing joints'),
    (lambda m: setattr(m, 'position', m.position[:-1]), '18 names but 17 position'),
])
def test_bad_joint_states_are_rejected(mutate, message):
    msg = joints.joint_state_from_array(np.zeros(18))
    mutate(msg)
    with pytest.raises(ValueError, match=message):
        joints.array_from_joint_state(msg)


def test_non_finite_positions_are_rejected_unless_allowed():
    q = np.zeros(18)
    q[4] = np.nan
    msg = joints.joint_state_from_array(q)
    with pytest.raises(ValueError, match='rf_femur'):
        joints.array_from_joint_state(msg)
    assert np.isnan(joints.array_from_joint_state(msg, allow_nonfinite=True)[1, 1])


def test_wrong_shape_is_rejected():
    with pytest.raises(ValueError, match='shape'):
        joints.joint_state_from_array(np.zeros(17))
