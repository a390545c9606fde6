"""Position servos of the simulated HEXA: lag, slew limit, deadband, backlash (pure, no rclpy).

Each joint follows its command like a hobby servo with a position loop: the motor angle
approaches the command exponentially with time constant ``tau``, and never moves faster than
the slew limit. Over a step ``dt`` the exact solution of ``dq/dt = (q_cmd - q) / tau`` is taken
and the change is then clipped to ``slew * dt``, so the response does not depend on the step
size for small commands, and a large command produces a ramp at the slew rate followed by the
exponential tail. Joint limits clip the command (a servo cannot be told to go past its end
stops).

Two imperfections of real servos are optional (zero by default):

- deadband (full width ``deadband_rad``): the electronics do not drive the motor while the error
  is within half the deadband, so the motor stops up to ``deadband_rad / 2`` short of the
  command (the lag acts on the error beyond the band);
- backlash (full width ``backlash_rad``): play in the gear train between motor and output. The
  output (:attr:`ServoBank.position_rad`) stays put until the motor has taken up the play, then
  is dragged ``backlash_rad / 2`` behind it (the classic backlash operator of an unloaded
  joint); :attr:`ServoBank.motor_rad` is the motor side.
"""

import numpy as np

SHAPE = (6, 3)


def _per_joint(name, value, positive=True):
    arr = np.broadcast_to(np.asarray(value, dtype=np.float64), SHAPE).copy()
    if not np.all(np.isfinite(arr)) or (positive and np.any(arr <= 0)):
        raise ValueError(f'{name} must be finite{" and > 0" if positive else ""}, '
                         f'a scalar or shape (6, 3)')
    return arr


class ServoBank:
    """The 18 position servos.

    Parameters
    ----------
    time_constant_s : float or array_like, shape (6, 3)
        First-order time constant per joint (s), > 0.
    slew_rate_rad_s : float or array_like, shape (6, 3)
        Maximum joint speed (rad/s), > 0; ``numpy.inf`` for none.
    lower_rad, upper_rad : array_like, shape (6, 3), optional
        Joint limits (rad); commands are clipped to them. None for no limits.
    initial_rad : array_like, shape (6, 3)
        Initial joint angles (rad); also the initial command.
    deadband_rad, backlash_rad : float or array_like, shape (6, 3)
        Full widths (rad, >= 0) of the deadband and of the gear play (module docstring).

    Raises
    ------
    ValueError
        On non-positive time constants or slew rates, negative deadband or backlash, limits
        with lower > upper, or a bad shape.
    """

    def __init__(self, time_constant_s, slew_rate_rad_s, initial_rad, lower_rad=None,
                 upper_rad=None, deadband_rad=0.0, backlash_rad=0.0):
        self.time_constant_s = _per_joint('time_constant_s', time_constant_s)
        slew = np.broadcast_to(np.asarray(slew_rate_rad_s, dtype=np.float64), SHAPE).copy()
        if np.any(np.isnan(slew)) or np.any(slew <= 0):
            raise ValueError('slew_rate_rad_s must be > 0 (inf allowed), a scalar or (6, 3)')
        self.slew_rate_rad_s = slew
        self.lower_rad = (np.full(SHAPE, -np.inf) if lower_rad is None
                          else _per_joint('lower_rad', lower_rad, positive=False))
        self.upper_rad = (np.full(SHAPE, np.inf) if upper_rad is None
                          else _per_joint('upper_rad', upper_rad, positive=False))
        if np.any(self.lower_rad > self.upper_rad):
            raise ValueError('joint limits: lower_rad > upper_rad for some joint')
        q0 = np.asarray(initial_rad, dtype=np.float64)
        if q0.shape != SHAPE or not np.all(np.isfinite(q0)):
            raise ValueError(f'initial_rad must be a finite (6, 3) array, got {q0.shape}')
        self.deadband_rad = _per_joint('deadband_rad', deadband_rad, positive=False)
        self.backlash_rad = _per_joint('backlash_rad', backlash_rad, positive=False)
        if np.any(self.deadband_rad < 0) or np.any(self.backlash_rad < 0):
            raise ValueError('deadband_rad and backlash_rad must be >= 0')
        self.position_rad = np.clip(q0, self.lower_rad, self.upper_rad)
        self.motor_rad = self.position_rad.copy()
        """Motor-side angles (6, 3) rad: the output lags them by up to half the backlash."""
        self.velocity_rad_s = np.zeros(SHAPE)
        self.command_rad = self.position_rad.copy()
        self.clipped_commands = 0
        """Number of commands that had at least one joint clipped to its limits."""

    def set_command(self, command_rad):
        """Set the target angles (rad), shape (6, 3); clipped to the joint limits.

        Returns
        -------
        bool
            True if some joint had to be clipped.

        Raises
        ------
        ValueError
            For a wrong shape or non-finite values (the previous command is kept).
        """
        cmd = np.asarray(command_rad, dtype=np.float64)
        if cmd.shape != SHAPE:
            raise ValueError(f'joint command must have shape (6, 3), got {cmd.shape}')
        if not np.all(np.isfinite(cmd)):
            raise ValueError('joint command must be finite')
        clipped = np.clip(cmd, self.lower_rad, self.upper_rad)
        was_clipped = bool(np.any(clipped != cmd))
        self.clipped_commands += was_clipped
        self.command_rad = clipped
        return was_clipped

    def step(self, dt_s):
        """Advance the servos by ``dt_s`` seconds (> 0) and return the output angles (6, 3) rad."""
        if not dt_s > 0:
            raise ValueError(f'dt_s must be > 0, got {dt_s!r}')
        m = self.motor_rad
        error = self.command_rad - m
        half_band = 0.5 * self.deadband_rad
        # Only the error beyond the deadband drives the motor.
        goal = m + np.sign(error) * np.maximum(np.abs(error) - half_band, 0.0)
        target = goal + (m - goal) * np.exp(-dt_s / self.time_constant_s)
        max_step = self.slew_rate_rad_s * dt_s
        # minimum(maximum()) is np.clip's result without its wrapper, a third of the step's
        # cost on (6, 3) arrays at the MuJoCo plant's 500 steps a second.
        self.motor_rad = m + np.minimum(np.maximum(target - m, -max_step), max_step)
        half_play = 0.5 * self.backlash_rad
        new = np.minimum(np.maximum(self.position_rad, self.motor_rad - half_play),
                         self.motor_rad + half_play)
        self.velocity_rad_s = (new - self.position_rad) / dt_s
        self.position_rad = new
        return new
