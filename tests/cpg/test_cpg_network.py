"""The CPG network (Eqs. 11-15): limit cycles, tripod structure, antiphase locking, accuracy."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from hexfft_cpg.cpg import (
    GAITS,
    PAPER_A,
    PAPER_CX,
    TRIPOD_COUPLING,
    CpgNetwork,
    CpgParameters,
    coupling_matrix,
    nominal_phase_offsets,
    superellipse_period_factor,
)

SEED = 7
LEGS = ('lf', 'rf', 'lm', 'rm', 'lr', 'rr')
SIDE = {'l': 1, 'r': -1}
POSITION = {'f': 'front', 'm': 'middle', 'r': 'rear'}


def wrap(angle):
    return np.angle(np.exp(1j * np.asarray(angle)))


def random_states(params, rng, n):
    u = rng.uniform(-2.0, 2.0, size=(n, 6))
    v = rng.uniform(-2.0, 2.0, size=(n, 6))
    return np.stack([params.c_x + params.a * u, params.c_y + params.b * v], axis=-1)


def test_paper_vectors_in_canonical_order():
    # Middle legs (lm, rm: indices 2, 3) get the wider cycle and no axial offset; front legs
    # point forward (negative x), rear legs backward.
    assert_allclose(PAPER_A, [0.22, 0.22, 0.32, 0.32, 0.22, 0.22])
    assert_allclose(PAPER_CX, np.array([-1, -1, 0, 0, 1, 1]) * math.pi / 4)
    assert_allclose(TRIPOD_COUPLING, TRIPOD_COUPLING.T)


@pytest.mark.parametrize('d', [2.0, 3.0, 4.0])
def test_uncoupled_oscillators_converge_to_their_limit_cycle(d):
    params = CpgParameters(coupling_strength=0.0, d=d)
    network = CpgNetwork(params)
    rng = np.random.default_rng(SEED)
    states = random_states(params, rng, 50)
    assert np.abs(network.shape_function(states) - 1).max() > 0.5
    final = network.simulate(states, 0.01, 500)[-1]  # 5 cycles
    assert_allclose(network.shape_function(final), 1.0, atol=1e-4)


def test_equalised_periods_match_omega():
    params = CpgParameters(coupling_strength=0.0, omega=5.0)
    assert_allclose(params.periods, 2 * math.pi / 5.0)
    network = CpgNetwork(params)
    state = network.state_at_phase(np.zeros(6))
    steps = 1000
    dt = 2 * math.pi / 5.0 / steps
    final = network.simulate(state, dt, steps)[-1]
    assert_allclose(final, state, atol=1e-6)  # one full turn after one period


def test_literal_eq12_detunes_end_and_middle_legs():
    params = CpgParameters(equalise_periods=False, omega=1.0)
    periods = params.periods
    assert_allclose(periods[2] / periods[0], 0.32 / 0.22)


def test_superellipse_period_factor():
    assert superellipse_period_factor(2.0) == pytest.approx(math.pi)
    # Numerically: period of u' = -dH/dv, v' = dH/du on |u|^4 + |v|^4 = 1.
    params = CpgParameters(a=np.ones(6), b=np.ones(6), c_x=np.zeros(6), d=4.0, gamma=0.0,
                           coupling_strength=0.0, equalise_periods=False, omega=1.0)
    network = CpgNetwork(params)
    state = network.state_at_phase(np.zeros(6))
    period = superellipse_period_factor(4.0)
    steps = 4000
    final = network.simulate(state, period / steps, steps, substeps=1)[-1]
    assert_allclose(final, state, atol=1e-8)


def test_tripods_are_front_middle_rear_on_alternating_sides():
    K = coupling_matrix('tripod')
    # Legs coupled positively to leg 0 (plus leg 0) form tripod A, the others tripod B.
    tripod_a = [0] + [j for j in range(6) if K[0, j] > 0]
    tripod_b = [j for j in range(6) if j not in tripod_a]
    for tripod in (tripod_a, tripod_b):
        names = [LEGS[i] for i in tripod]
        assert sorted(POSITION[n[1]] for n in names) == ['front', 'middle', 'rear']
        sides = {n[1]: SIDE[n[0]] for n in names}
        assert sides['f'] == sides['r'] == -sides['m'], names
        # Within a tripod, +1; across, -1.
        for i in tripod:
            for j in range(6):
                if i != j:
                    assert K[i, j] == (1 if j in tripod else -1)
    assert sorted(tripod_a) == [0, 3, 4] and sorted(tripod_b) == [1, 2, 5]


def test_tripods_lock_in_antiphase_within_a_few_cycles():
    params = CpgParameters.for_gait('tripod')
    network = CpgNetwork(params)
    rng = np.random.default_rng(SEED + 1)
    states = random_states(params, rng, 40)
    # From arbitrary states (|u|, |v| up to 2) the slowest of 40 locks in about 10 one-second
    # cycles with lambda = 0.3 (most within 6); the controller itself starts locked.
    cycles = 11
    traj = network.simulate(states, 0.01, cycles * 100)
    phase = network.phase(traj[-100:])  # the last cycle
    # Same-kind legs of the two tripods: front with front, middle with middle, rear with rear.
    for leg_a, leg_b in ((0, 1), (3, 2), (4, 5)):
        error = np.abs(wrap(phase[..., leg_b] - phase[..., leg_a] - math.pi))
        assert error.max() < 0.05, (LEGS[leg_a], LEGS[leg_b], error.max())
    # Legs of one tripod move together: front and rear exactly; the middle legs (wider a, so a
    # differently shaped coupled cycle) keep a fixed small lead.
    assert np.abs(wrap(phase[..., 4] - phase[..., 0])).max() < 0.05
    lift_off_lead = wrap(phase[..., 3] - phase[..., 0])
    assert np.abs(lift_off_lead).max() < 0.35


def test_coupled_cycle_keeps_axial_amplitude():
    params = CpgParameters.for_gait('tripod')
    network = CpgNetwork(params)
    start = network.state_at_phase(nominal_phase_offsets('tripod'))
    traj = network.simulate(start, 0.01, 600)[300:]
    half_width = (traj[..., 0].max(0) - traj[..., 0].min(0)) / 2
    assert_allclose(half_width / params.a, 1.0, atol=0.005)
    # Eq. 12's coupling adds lambda * 5 * y at lock, which makes the cycle taller than b.
    half_height = (traj[..., 1].max(0) - traj[..., 1].min(0)) / 2
    assert np.all((half_height / params.b > 1.0) & (half_height / params.b < 1.15))


@pytest.mark.parametrize('gait', GAITS)
def test_each_gait_holds_its_phase_pattern(gait):
    params = CpgParameters.for_gait(gait)
    network = CpgNetwork(params)
    rng = np.random.default_rng(SEED + 2)
    offsets = nominal_phase_offsets(gait)
    start = network.state_at_phase(offsets + rng.normal(0, 0.15, 6))
    final_phase = network.phase(network.simulate(start, 0.01, 1500)[-200:])
    relative = wrap(final_phase - final_phase[..., :1] - offsets)
    # End legs lock exactly; middle legs keep the small lead seen in the tripod test.
    assert np.abs(relative).max() < 0.4
    spread = relative.max(axis=0) - relative.min(axis=0)
    assert spread.max() < 0.2  # locked: the pattern no longer drifts


def test_wave_and_ripple_offsets():
    wave = nominal_phase_offsets('wave')
    ripple = nominal_phase_offsets('ripple')
    sixth = 2 * math.pi / 6
    # Wave: left side back to front, then right side back to front, a sixth apart.
    assert_allclose(wrap(wave[[4, 2, 0, 5, 3, 1]] - wave[4]),
                    wrap(-np.arange(6) * sixth), atol=1e-12)
    # Ripple: the two sides in antiphase, each side a third apart.
    assert_allclose(wrap(ripple[[1, 3, 5]] - ripple[[0, 2, 4]]), math.pi * np.ones(3) *
                    np.sign(wrap(ripple[[1, 3, 5]] - ripple[[0, 2, 4]])), atol=1e-12)
    assert_allclose(np.abs(wrap(ripple[0] - ripple[2])), 2 * sixth, atol=1e-12)


def _independent_rhs(params):
    """Eq. 12 written out leg by leg, independent of the vectorised implementation."""
    a, b, cx, cy, d = params.a, params.b, params.c_x, params.c_y, params.d
    w = params.omega * a * b * math.pi / (2 * math.pi)  # equalised, d = 2
    K, lam, gamma = params.coupling, params.coupling_strength, params.gamma

    def rhs(_t, flat):
        x, y = flat[:6], flat[6:]
        dx, dy = np.empty(6), np.empty(6)
        for i in range(6):
            H = abs((x[i] - cx[i]) / a[i]) ** d + abs((y[i] - cy[i]) / b[i]) ** d
            hx = d * (x[i] - cx[i]) / a[i] ** 2
            hy = d * (y[i] - cy[i]) / b[i] ** 2
            coupling = sum(K[i, j] * (y[j] - cy[j]) for j in range(6))
            dx[i] = -w[i] * hy + gamma * (1 - H) * hx
            dy[i] = w[i] * hx + gamma * (1 - H) * hy + lam * coupling
        return np.concatenate([dx, dy])

    return rhs


def test_rk4_matches_solve_ivp():
    params = CpgParameters.for_gait('tripod')
    network = CpgNetwork(params)
    rng = np.random.default_rng(SEED + 3)
    start = random_states(params, rng, 1)[0] * 0.5 + 0.5 * network.state_at_phase(
        nominal_phase_offsets('tripod'))
    duration, dt = 3.0, 0.01
    ours = network.simulate(start, dt, int(round(duration / dt)))
    t_eval = np.arange(len(ours)) * dt
    ref = solve_ivp(_independent_rhs(params), (0, t_eval[-1]),
                    np.concatenate([start[:, 0], start[:, 1]]), method='DOP853',
                    t_eval=t_eval, rtol=1e-11, atol=1e-12)
    assert ref.success
    ref_states = np.stack([ref.y[:6].T, ref.y[6:].T], axis=-1)
    # Stated tolerance: 1e-5 rad over 3 s at the node's 100 Hz with automatic sub-steps.
    assert np.abs(ours - ref_states).max() < 1e-5


def test_parameter_validation():
    with pytest.raises(ValueError, match='a and b must be positive'):
        CpgParameters(a=-np.ones(6))
    with pytest.raises(ValueError, match='d must be >= 2'):
        CpgParameters(d=1.5)
    with pytest.raises(ValueError, match='zero diagonal'):
        CpgParameters(coupling=np.eye(6))
    with pytest.raises(ValueError, match='unknown gait'):
        coupling_matrix('gallop')
    network = CpgNetwork(CpgParameters())
    with pytest.raises(ValueError, match=r'\(\.\.\., 6, 2\)'):
        network.step(np.zeros((6, 3)), 0.01)
    with pytest.raises(ValueError, match='dt must be positive'):
        network.step(np.zeros((6, 2)), 0.0)
