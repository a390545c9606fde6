"""Leg-to-leg clearance of a stroke (``GaitKinematics.min_neighbour_clearance``)."""

import math

import numpy as np
import pytest

from hexfft_cpg.controller import GaitController
from hexfft_cpg.controller_config import ControllerConfig
from hexfft_cpg.gait import NEIGHBOUR_PAIRS
from hexfft_cpg.kinematics import load_hexa_model


@pytest.fixture(scope='module')
def controller():
    return GaitController(load_hexa_model(), ControllerConfig())


def pair_by_pair(kinematics, a, b, phase_offsets, samples, offsets):
    """The definition, one pair of legs at a time: the least distance between the sampled
    femur and tibia points of two neighbouring legs over the cycle."""
    t = np.linspace(0.0, 2.0 * math.pi, samples, endpoint=False)[:, None]
    phase = t + np.asarray(phase_offsets)
    q = kinematics.joint_angles(kinematics.c_x + a * np.cos(phase),
                                kinematics.c_y + b * np.sin(phase), offsets).q
    pts = kinematics.model.leg_points(q)[..., 1:, :]
    w = np.linspace(0.0, 1.0, 9)[:, None]
    poly = np.concatenate([pts[..., 0:1, :] + w * (pts[..., 1:2, :] - pts[..., 0:1, :]),
                           pts[..., 1:2, :] + w * (pts[..., 2:3, :] - pts[..., 1:2, :])],
                          axis=-2)
    best, pair = np.inf, None
    for i, j in NEIGHBOUR_PAIRS:
        diff = poly[:, i, :, None, :] - poly[:, j, None, :, :]
        distance = float(np.sqrt((diff ** 2).sum(-1)).min())
        if distance < best:
            best, pair = distance, (i, j)
    return best, pair


def test_all_pairs_at_once_give_the_same_figures_as_pair_by_pair(controller):
    # Exactly the same: the shipped offset-limits table was made with these checks.
    kinematics = controller.kinematics
    b = controller.network.params.b
    rng = np.random.default_rng(5)
    pairs = set()
    for step in (0.08, 0.095, 0.11, 0.13):
        a = controller.kinematics.amplitude_for(step)
        for _ in range(6):
            offsets = rng.uniform(-0.02, 0.02, 6)
            got = kinematics.min_neighbour_clearance(a, b, controller.phase_offsets, 73,
                                                     offsets=offsets, return_pair=True)
            want = pair_by_pair(kinematics, a, b, controller.phase_offsets, 73, offsets)
            assert got == want
            pairs.add(got[1])
    assert len(pairs) > 1  # the cases reach more than one closest pair


def test_an_unreachable_stroke_has_no_clearance(controller):
    kinematics = controller.kinematics
    a = kinematics.amplitude_for(0.1)
    clearance = kinematics.min_neighbour_clearance(a, controller.network.params.b,
                                                   controller.phase_offsets,
                                                   offsets=np.full(6, 0.5))
    assert math.isnan(clearance)
