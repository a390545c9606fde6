"""Identify the twin's servo model (time constant, slew limit) from commands and read-back.

The touchdown prediction (:mod:`hexfft_cpg.touchdown_prediction`) can model the robot's
servos as a first-order lag with a slew limit (:func:`servo_response`). Its two numbers should
come from the robot, not from a guess: given the joint commands the robot was sent and the
joint angles it reported, :func:`identify_servo` finds the time constant and slew limit whose
simulated response to those commands best matches the reports.

It can only do so where the read-back is a measurement. A robot that echoes its commands (a
HEXA skill: the MIND SDK has no joint getter) reports angles that equal the commands: the fit
then says so (:attr:`ServoFit.echo`) and identifies nothing.

The model is the twin's, the commands are held between their stamps (zero-order hold) and the
response is simulated on the command grid, so the figures mean exactly what the twin's
``twin_servo_time_constant_s`` and ``twin_servo_slew_rate_rad_s`` mean.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.optimize import minimize

__all__ = ['ServoFit', 'identify_servo', 'simulate_servo']

#: Read-back within this RMS of the commands (rad) is taken as an echo of them.
ECHO_RMS_RAD = 5e-4
#: Searched ranges: time constant (s) and slew limit (rad/s).
TIME_CONSTANT_RANGE_S = (0.002, 0.5)
SLEW_RANGE_RAD_S = (0.5, 50.0)
#: Longest delay searched between a command's stamp and its taking effect (s).
MAX_DELAY_S = 0.06


@dataclasses.dataclass(frozen=True)
class ServoFit:
    """What :func:`identify_servo` found.

    Attributes
    ----------
    time_constant_s : float
        First-order time constant (s); nan when nothing was identified.
    slew_rate_rad_s : float
        Slew limit (rad/s); ``inf`` when the data never reach it (no limit is seen), nan when
        nothing was identified.
    rms_rad : float
        RMS of measured minus simulated angles with the fit (rad).
    rms_ideal_rad : float
        RMS of measured angles minus the commands themselves (rad): the error of a twin
        without a servo model.
    samples : int
        Measured samples compared (per joint).
    echo : bool
        The read-back equals the commands (within :data:`ECHO_RMS_RAD`, at some delay up to
        :data:`MAX_DELAY_S`): it is no measurement, and the fit is nan.
    delay_s : float
        Time from a command's stamp to its taking effect (s: transport, the plant's update
        period). The twin needs no delay term: a delay of the whole robot moves its
        touchdowns in time, not on the ground.
    """

    time_constant_s: float
    slew_rate_rad_s: float
    rms_rad: float
    rms_ideal_rad: float
    samples: int
    echo: bool
    delay_s: float

    def describe(self):
        """One line for a person."""
        if self.echo:
            return (f'the read-back equals the commands (RMS {self.rms_ideal_rad * 1e3:.2f} '
                    f'mrad over {self.samples} samples): it echoes them, so no servo model '
                    f'can be identified from it')
        slew = ('no slew limit reached' if math.isinf(self.slew_rate_rad_s)
                else f'slew limit {self.slew_rate_rad_s:.2f} rad/s')
        return (f'time constant {self.time_constant_s * 1e3:.1f} ms, {slew}, delay '
                f'{self.delay_s * 1e3:.1f} ms; read-back RMS '
                f'{self.rms_rad * 1e3:.2f} mrad from the model against '
                f'{self.rms_ideal_rad * 1e3:.2f} mrad from the commands alone '
                f'({self.samples} samples)')


def simulate_servo(command_t, command_q, q0, time_constant_s, slew_rate_rad_s):
    """The twin's servo response to commands held between their stamps.

    Parameters
    ----------
    command_t : numpy.ndarray, shape (n,)
        Command stamps (s), strictly increasing.
    command_q : numpy.ndarray, shape (n, J)
        Commanded angles (rad).
    q0 : numpy.ndarray, shape (J,)
        Joint angles at ``command_t[0]`` (rad).
    time_constant_s : float or numpy.ndarray, shape (J,)
        > 0 (s), one or one per column.
    slew_rate_rad_s : float or numpy.ndarray, shape (J,)
        > 0 (rad/s; ``inf`` for none), one or one per column.

    Returns
    -------
    numpy.ndarray, shape (n, J)
        Joint angles at each command stamp, before that command acts.
    """
    t = np.asarray(command_t, dtype=np.float64)
    cmd = np.asarray(command_q, dtype=np.float64)
    tau = np.broadcast_to(np.asarray(time_constant_s, dtype=np.float64), cmd.shape[1:])
    slew = np.broadcast_to(np.asarray(slew_rate_rad_s, dtype=np.float64), cmd.shape[1:])
    out = np.empty_like(cmd)
    q = np.asarray(q0, dtype=np.float64).copy()
    out[0] = q
    # servo_response's step, with a time constant and slew limit per column (the fit
    # simulates many candidates at once).
    for i in range(1, t.size):
        dt = t[i] - t[i - 1]
        target = cmd[i - 1] + (q - cmd[i - 1]) * np.exp(-dt / tau)
        q = q + np.clip(target - q, -slew * dt, slew * dt)
        out[i] = q
    return out


def _check(t, q, what):
    t = np.asarray(t, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    if t.ndim != 1 or q.ndim != 2 or q.shape[0] != t.size:
        raise ValueError(f'{what}: stamps shape (n,) and angles shape (n, J) needed, got '
                         f'{t.shape} and {q.shape}')
    if t.size < 10 or not np.all(np.diff(t) > 0):
        raise ValueError(f'{what}: at least 10 samples with increasing stamps needed, got '
                         f'{t.size}')
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
        raise ValueError(f'{what}: non-finite stamps or angles')
    return t, q


def _echo_delay(ct, cq, mt, mq):
    """The median delay (s) at which the reports repeat commands, or None when they do not.

    A report echoes when it equals (within :data:`ECHO_RMS_RAD` on every joint) one of the
    commands stamped up to :data:`MAX_DELAY_S` before it: the plant echoes each command when
    it takes it, after a transport delay that varies from message to message. Nine reports in
    ten must echo.
    """
    first = np.searchsorted(ct, mt - MAX_DELAY_S - 0.01, side='left')
    last = np.searchsorted(ct, mt + 1e-3, side='right')
    delays = []
    for i in range(mt.size):
        window = cq[first[i]:last[i]]
        if window.size == 0:
            continue
        error = np.abs(window - mq[i]).max(axis=1)
        k = int(np.argmin(error))
        if error[k] <= ECHO_RMS_RAD:
            delays.append(mt[i] - ct[first[i] + k])
    if len(delays) < 0.9 * mt.size:
        return None
    return float(np.median(delays))


def identify_servo(command_t, command_q, measured_t, measured_q):
    """Fit the twin's servo model to commands and the angles the robot reported.

    Parameters
    ----------
    command_t : array_like, shape (n,)
        Command stamps (s), increasing (the CPG's 100 Hz grid).
    command_q : array_like, shape (n, J)
        Commanded joint angles (rad).
    measured_t : array_like, shape (m,)
        Read-back stamps (s, same clock), increasing.
    measured_q : array_like, shape (m, J)
        Reported joint angles (rad), the same J joints in the same order.

    Returns
    -------
    ServoFit

    Raises
    ------
    ValueError
        For mismatched shapes, fewer than 10 samples, non-increasing stamps, or read-back that
        does not overlap the commands.
    """
    ct, cq = _check(command_t, command_q, 'commands')
    mt, mq = _check(measured_t, measured_q, 'read-back')
    if cq.shape[1] != mq.shape[1]:
        raise ValueError(f'{cq.shape[1]} commanded joints but {mq.shape[1]} reported')
    inside = (mt > ct[0]) & (mt < ct[-1])
    if inside.sum() < 10:
        raise ValueError('the read-back does not overlap the commands (fewer than 10 samples '
                         'between the first and the last command)')
    mt, mq = mt[inside], mq[inside]
    # The command in force at each measurement (zero-order hold) and the start state.
    def held_rms(delay):
        held = cq[np.clip(np.searchsorted(ct, mt - delay, side='right') - 1, 0, None)]
        return float(np.sqrt(np.mean((mq - held) ** 2)))

    rms_ideal = held_rms(0.0)
    echo_delay = _echo_delay(ct, cq, mt, mq)
    if echo_delay is not None:
        return ServoFit(math.nan, math.nan, math.nan, rms_ideal, int(mt.size), True,
                        echo_delay)
    q0 = np.array([np.interp(ct[0], mt, mq[:, j]) for j in range(mq.shape[1])])

    def rms_at(sim, delay):
        # A command stamped t acts from t + delay: the response at a measurement time m is
        # the simulated one at m - delay (between grid stamps, interpolated).
        at = np.column_stack([np.interp(mt - delay, ct, sim[:, j])
                              for j in range(sim.shape[1])])
        return float(np.sqrt(np.mean((mq - at) ** 2)))

    # A coarse grid over (time constant, slew limit), all simulated at once, each at every
    # delay of the grid, picks the basin; Nelder-Mead refines the three in log space.
    taus, slews = np.meshgrid(np.geomspace(0.005, 0.3, 12), np.geomspace(1.0, 40.0, 12))
    sims = simulate_servo(ct, np.repeat(cq[:, None, :], taus.size, axis=1).reshape(ct.size, -1),
                          np.tile(q0, taus.size), np.repeat(taus.ravel(), q0.size),
                          np.repeat(slews.ravel(), q0.size)).reshape(ct.size, taus.size, -1)
    delays = np.arange(0.0, MAX_DELAY_S + 1e-9, 0.005)
    scores = [(rms_at(sims[:, k], d), k, d) for k in range(taus.size) for d in delays]
    _, k, d = min(scores)
    lo, hi = np.log(TIME_CONSTANT_RANGE_S), np.log(SLEW_RANGE_RAD_S)

    def params(x):
        return (float(np.clip(x[0], 0.0, MAX_DELAY_S)), math.exp(float(np.clip(x[1], *lo))),
                math.exp(float(np.clip(x[2], *hi))))

    def cost(x):
        delay, tau, slew = params(x)
        return rms_at(simulate_servo(ct, cq, q0, tau, slew), delay)

    best = minimize(cost, np.array([d, math.log(taus.ravel()[k]), math.log(slews.ravel()[k])]),
                    method='Nelder-Mead', options={'xatol': 1e-4, 'fatol': 1e-7,
                                                   'maxiter': 300})
    delay, tau, slew = params(best.x)
    unlimited = rms_at(simulate_servo(ct, cq, q0, tau, math.inf), delay)
    # A slew limit that changes the fit by under 1 % was never reached: say so.
    if unlimited <= float(best.fun) * 1.01:
        return ServoFit(tau, math.inf, unlimited, rms_ideal, int(mt.size), False, delay)
    return ServoFit(tau, slew, float(best.fun), rms_ideal, int(mt.size), False, delay)
