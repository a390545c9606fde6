"""The robustness page of the results tool: the fake robot and the MuJoCo plant off the
planner's model.

Each row walks the whole ROS graph (``python -m hexfft_bringup.run``) with the fake robot of the
shipped, realistic profile (``config/world.yaml``: servo play, no read-back, kinematics 1-2 mm
off; the first row) made worse in one way (or all at once): servo lag and slew, no joint
read-back, the camera pitched and raised after calibration, foot slip with a bias, a start
turned and offset, plant kinematics off the model. The MuJoCo rows (``--robot mujoco``, its
shipped ``config/mujoco_robot.yaml``: 30 ms servos with play and deadband, no read-back) take
the settings that plant has: its servos slower, the camera error, the turned start, the
kinematics off the model (its slip is its contacts' own, its read-back is off already); they
walk fewer spacings than the fake robot's rows, as each takes about five minutes. The row's
world and parameter files are written next to the page from ``config/world.yaml`` with the
row's changes, so the page says exactly what ran. Where the servos lag, the gait manager's twin
is told the servo model it would be configured with on such a robot (``twin_servo_*``).
Columns: footfalls in holes, least margin, mean photograph pause, outcome (with the stop
reason).
"""

import dataclasses
import json
import math

import yaml

from hexfft_interfaces.config import config_path


@dataclasses.dataclass(frozen=True)
class Row:
    """One setting of the table.

    Attributes
    ----------
    name : str
    noise : dict
        ``noise`` entries of the world file changed (world.yaml's names).
    start : dict
        ``start`` entries changed.
    servo : (float, float) or None
        The robot's servo time constant (s) and slew limit (rad/s), also configured as
        the twin's servo model; None: the shipped ones, unmodelled.
    robot : str
        ``run --robot``: ``fake`` or ``mujoco``.
    spacings : tuple of str or None
        Hole spacings (m) this row walks; None: those of its setting.
    """

    name: str
    noise: dict = dataclasses.field(default_factory=dict)
    start: dict = dataclasses.field(default_factory=dict)
    servo: tuple | None = None
    robot: str = 'fake'
    spacings: tuple | None = None

    @property
    def node(self):
        """The robot node's parameter key."""
        return {'fake': 'fake_robot', 'mujoco': 'mujoco_robot'}[self.robot]


_SERVO = (0.1, 4.0)
# The mount moved after calibration (the in-loop calibration does not see a shift).
_CAMERA = {'camera_pitch_shift_rad': math.radians(0.5), 'camera_height_shift_m': 0.003}
_SLIP = {'foot_slip_sigma_m': 0.003, 'foot_slip_bias_m': 0.001}
_MODEL = {'plant_femur_length_error_m': 0.002, 'plant_tibia_length_error_m': 0.002,
          'plant_hip_radius_error_m': 0.003}
_START = {'yaw_rad': math.radians(3.0), 'gap_offset_m': 0.01}

ROWS = (
    Row('shipped world (noise on)'),
    Row('servo 60 ms, 8 rad/s', servo=(0.06, 8.0)),
    Row('servo 100 ms, 4 rad/s', servo=_SERVO),
    Row('servo 100 ms, 4 rad/s, no read-back', noise={'joint_readback': False}, servo=_SERVO),
    Row('camera pitch +0.5 deg, height +3 mm after calibration', noise=_CAMERA),
    Row('slip 3 mm, bias 1 mm per touchdown', noise=_SLIP),
    Row('start yaw 3 deg, 1 cm into the gap', start=_START),
    Row('plant links +2 mm, hips +3 mm', noise=_MODEL),
    Row('all of the above', noise={'joint_readback': False, **_CAMERA, **_SLIP, **_MODEL},
        start=_START, servo=_SERVO),
)
"""The fake robot's rows of the full table."""

MUJOCO_ROWS = (
    Row('MuJoCo: shipped plant (noise on)', robot='mujoco'),
    Row('MuJoCo: servo 100 ms, 4 rad/s', servo=_SERVO, robot='mujoco', spacings=('0.095',)),
    Row('MuJoCo: camera pitch +0.5 deg, height +3 mm after calibration', noise=_CAMERA,
        robot='mujoco', spacings=('0.095',)),
    Row('MuJoCo: start yaw 3 deg, 1 cm into the gap, plant links +2 mm, hips +3 mm',
        noise=_MODEL, start=_START, robot='mujoco', spacings=('0.095',)),
)
"""The MuJoCo plant's rows: the shipped plant at both spacings, each change at 9.5 cm."""

SETTINGS = {'full': (ROWS + MUJOCO_ROWS, ('0.095', '0.12'), '30'),
            'quick': ((ROWS[0], ROWS[-1]), ('0.095',), '2')}
"""setting -> (rows, spacings in m, steps)."""


def row_files(row, directory, index):
    """Write the row's world and parameter files; returns their paths.

    Parameters
    ----------
    row : Row
    directory : pathlib.Path
        Where to write (made if missing).
    index : int
        Row number, for the file names.

    Returns
    -------
    (pathlib.Path, pathlib.Path)
        World YAML, ``ros__parameters`` YAML.
    """
    directory.mkdir(parents=True, exist_ok=True)
    world = yaml.safe_load(config_path('world.yaml').read_text())
    world['noise'].update(row.noise)
    world['start'].update(row.start)
    params = {}
    if row.servo is not None:
        tau, slew = row.servo
        params = {row.node: {'ros__parameters': {
                      'servo_time_constant_s': tau, 'servo_slew_rate_rad_s': slew}},
                  'gait_manager': {'ros__parameters': {
                      'twin_servo_time_constant_s': tau, 'twin_servo_slew_rate_rad_s': slew}}}
    world_path = directory / f'row{index}_world.yaml'
    params_path = directory / f'row{index}_params.yaml'
    world_path.write_text(f'# robustness row {index}: {row.name}\n' +
                          yaml.safe_dump(world, sort_keys=False))
    params_path.write_text(f'# robustness row {index}: {row.name}\n' +
                           (yaml.safe_dump(params, sort_keys=False) if params else '{}\n'))
    return world_path, params_path


def row_robot_arguments(row):
    """``run`` arguments that choose the row's robot (none for the fake robot, the default)."""
    return () if row.robot == 'fake' else ('--robot', row.robot)


def _mm(value):
    return '-' if value is None else f'{value * 1e3:+.1f}'


def robustness_table(results):
    """Markdown table of the rows' summaries.

    Parameters
    ----------
    results : list of (str, str, dict or None)
        Row name, spacing (m, as given) and the run's summary (None: it wrote none).

    Returns
    -------
    list of str
    """
    lines = ['| setting | spacing (m) | steps | footfalls in holes | least margin (mm) | '
             'mean photograph pause (s) | outcome |', '|---|---|---|---|---|---|---|']
    for name, spacing, summary in results:
        if summary is None:
            lines.append(f'| {name} | {spacing} | - | - | - | - | no summary |')
            continue
        pause = summary.get('mean_photograph_pause_s')
        outcome = str(summary.get('outcome'))
        if summary.get('outcome') != 'done' and summary.get('reason'):
            outcome += f': {summary["reason"]}'
        lines.append(
            f'| {name} | {spacing} | {summary.get("steps")} | '
            f'{summary.get("footfalls_in_holes")} of {summary.get("footfalls")} | '
            f'{_mm(summary.get("min_margin_m"))} | '
            f'{"-" if pause is None else f"{pause:.2f}"} | {outcome.replace("|", "/")} |')
    return lines


def robustness(setting, out, env, run_command):
    """Run the rows (see the module text); returns (runs, body lines) for the page."""
    rows, spacings, steps = SETTINGS[setting]
    directory = out / 'robustness'
    runs, results = [], []
    for index, row in enumerate(rows):
        world, params = row_files(row, directory, index)
        for spacing in spacings if row.spacings is None else row.spacings:
            summary_path = directory / f'row{index}_{spacing}_summary.json'
            summary_path.unlink(missing_ok=True)
            run = run_command(['-m', 'hexfft_bringup.run', *row_robot_arguments(row),
                               '--steps', steps, '--spacing', spacing, '--world', str(world),
                               '--params', str(params), '--quiet', '--summary',
                               str(summary_path)],
                              env=env, timeout_s=1800)
            runs.append(run)
            summary = json.loads(summary_path.read_text()) if summary_path.exists() else None
            results.append((row.name, spacing, summary))
    body = robustness_table(results)
    body += ['', f'Each row\'s world and parameter files are in `{directory.name}/` '
             '(`row<N>_world.yaml`, `row<N>_params.yaml`), its summaries beside them.', '']
    return runs, body


MUJOCO_WALKS = {
    'full': (('closed loop', ('--steps', '30')),
             ("the paper's open loop (fixed 10 cm step)", ('--open-loop', '--steps', '30'))),
    'quick': (('closed loop', ('--steps', '2')),
              ("the paper's open loop (fixed 10 cm step)", ('--open-loop', '--steps', '2')))}
"""setting -> the MuJoCo walks (name, ``run`` arguments), at :data:`MUJOCO_SPACING`."""

MUJOCO_SPACING = '0.095'
"""The paper's spacing (m), for the MuJoCo walks."""

MUJOCO_BENCH_SECONDS = {'full': '10', 'quick': '1'}
"""Simulated seconds per measurement of ``bench_mujoco``."""


def mujoco(setting, out, env, run_command):
    """The MuJoCo page: the plant (``--robot mujoco``, shipped configuration) walking the
    paper's holes closed loop and open loop, and its real-time factor
    (:mod:`hexfft_bringup.tools.bench_mujoco`); returns (runs, body lines)."""
    directory = out / 'mujoco'
    directory.mkdir(parents=True, exist_ok=True)
    runs, results = [], []
    for index, (name, argv) in enumerate(MUJOCO_WALKS[setting]):
        summary_path = directory / f'walk{index}_summary.json'
        summary_path.unlink(missing_ok=True)
        run = run_command(['-m', 'hexfft_bringup.run', '--robot', 'mujoco', *argv, '--spacing',
                           MUJOCO_SPACING, '--quiet', '--summary', str(summary_path)],
                          env=env, timeout_s=3600)
        runs.append(run)
        summary = json.loads(summary_path.read_text()) if summary_path.exists() else None
        results.append((name, MUJOCO_SPACING, summary))
    bench = run_command(['-m', 'hexfft_bringup.tools.bench_mujoco', '--seconds',
                         MUJOCO_BENCH_SECONDS[setting]], env=env, timeout_s=1800)
    runs.append(bench)
    body = robustness_table(results)
    body += ['', f'The walks\' summaries are in `{directory.name}/`. Simulated seconds per wall '
             'second (at least real time where walking is >= 1):', '', '```text',
             *bench.stdout.strip().splitlines(), '```', '']
    return runs, body
