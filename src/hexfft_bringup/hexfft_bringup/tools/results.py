"""Measured results: run the sweep, the long run, the planning loop and the benchmarks.

``python -m hexfft_bringup.tools.results [--quick] [--only NAME ...] [--out docs/results]``
runs each measurement as its own subprocess (DDS discovery on loopback, a ROS domain reserved
for this run) and writes one markdown page per item into ``--out``, each with the exact
commands, the date (UTC), the machine (cores, load average before and after every command),
the wall time and the output, plus ``index.md`` listing the pages there. ``--quick`` runs
every item with short settings (a few minutes in all, for a test of the tool); ``--only``
rewrites only the pages named and leaves the others as they are. The soak (an hour of robot
time, more on a loaded machine) is optional: only ``--only soak`` runs it.
"""

import argparse
import dataclasses
import datetime
import json
import os
import pathlib
import platform
import subprocess
import sys
import time

from hexfft_interfaces import ensure_local_discovery

DEFAULT_OUT = pathlib.Path('docs/results')
"""Where ``make results`` writes, relative to the working directory (the repository root)."""

OUTPUT_TAIL_CHARS = 6000
"""Most of a command's output kept on its page (the end: tables are printed last)."""


@dataclasses.dataclass(frozen=True)
class Run:
    """One command as it ran.

    Attributes
    ----------
    argv : tuple of str
        The command after ``python`` (``('-m', 'module', ...)``).
    started_utc : str
        Start time, ``YYYY-MM-DD HH:MM UTC``.
    wall_s : float
        Wall time (s).
    load_before, load_after : tuple of float
        ``os.getloadavg()`` (1, 5, 15 min) just before and just after.
    returncode : int
        Exit status.
    stdout, stderr : str
        The output.
    """

    argv: tuple
    started_utc: str
    wall_s: float
    load_before: tuple
    load_after: tuple
    returncode: int
    stdout: str
    stderr: str = ''

    @property
    def command(self):
        """str: the command as a user types it (``python -m ...``)."""
        return ' '.join(['python', *self.argv])


def run_command(argv, env=None, timeout_s=None):
    """Run ``python ARGV`` with this interpreter and time it.

    Parameters
    ----------
    argv : sequence of str
        Arguments after ``python``.
    env : dict, optional
        Environment (default: this process's).
    timeout_s : float, optional
        Wall-time limit (s); a command over it is killed and recorded with status -9.

    Returns
    -------
    Run
    """
    started = datetime.datetime.now(datetime.UTC).strftime('%Y-%m-%d %H:%M UTC')
    load_before = os.getloadavg()
    t0 = time.monotonic()
    try:
        done = subprocess.run([sys.executable, *argv], capture_output=True, text=True,
                              env=env, timeout=timeout_s, check=False)
        code, out, err = done.returncode, done.stdout, done.stderr
    except subprocess.TimeoutExpired as exc:
        code = -9
        out = exc.stdout.decode() if isinstance(exc.stdout, bytes) else (exc.stdout or '')
        err = f'killed after {timeout_s:.0f} s of wall time'
    here = os.getcwd() + os.sep  # the pages show paths relative to the repository
    return Run(argv=tuple(argv), started_utc=started, wall_s=time.monotonic() - t0,
               load_before=tuple(load_before), load_after=tuple(os.getloadavg()),
               returncode=code, stdout=out.replace(here, ''), stderr=err.replace(here, ''))


def machine_line():
    """str: the machine, for the pages (cores, CPU model, Python)."""
    model = platform.processor() or platform.machine()
    try:
        with open('/proc/cpuinfo') as cpuinfo:
            for line in cpuinfo:
                if line.startswith('model name'):
                    model = line.split(':', 1)[1].strip()
                    break
    except OSError:
        pass
    return (f'{os.cpu_count()} cores ({model}), {platform.system()} {platform.release()}, '
            f'Python {platform.python_version()}')


def _load(load):
    return ' / '.join(f'{value:.2f}' for value in load)


def run_header(run):
    """Markdown lines that say how a command ran: command, date, wall time, load, status."""
    status = 'exit status 0' if run.returncode == 0 else f'**exit status {run.returncode}**'
    return [
        '```bash', run.command, '```', '',
        f'- started {run.started_utc}, wall time {run.wall_s:.0f} s, {status}',
        f'- load average (1 / 5 / 15 min) before {_load(run.load_before)}, '
        f'after {_load(run.load_after)}',
        '']


def fenced_output(text, limit=OUTPUT_TAIL_CHARS):
    """The end of a command's output as a fenced block (empty list when there is none)."""
    text = text.strip('\n')
    if not text:
        return []
    if len(text) > limit:
        text = '...\n' + text[-limit:]
    return ['```text', text, '```', '']


def markdown_tables(text):
    """The markdown table lines a command printed (rows starting with ``|``), as lines."""
    return [line for line in text.splitlines() if line.startswith('|')]


def _mm(value):
    return '-' if value is None else f'{value * 1e3:.1f}'


def _s(value):
    return '-' if value is None else f'{value:.3f}'


def summary_table(summary):
    """Markdown table of a ``hexfft_bringup.run --summary`` JSON object.

    Parameters
    ----------
    summary : dict
        The summary (keys as ``hexfft_bringup.run.summarise`` writes them).

    Returns
    -------
    list of str
    """
    periods = summary.get('estimated_periods_m') or []
    estimates = (f'{min(periods) * 1e3:.2f}-{max(periods) * 1e3:.2f} mm ({len(periods)})'
                 if periods else '-')
    truth = summary.get('true_period_m')
    rows = [
        ('outcome', f'{summary.get("outcome")}' + (f': {summary["reason"]}'
                                                   if summary.get('reason') else '')),
        ('steps', summary.get('steps')),
        ('footfalls in holes', f'{summary.get("footfalls_in_holes")} of '
                               f'{summary.get("footfalls")}'),
        ('least margin (mm)', _mm(summary.get('min_margin_m'))),
        ('true period (mm)', '-' if truth is None else f'{truth * 1e3:.1f}'),
        ('accepted estimates', estimates),
        ('blind steps', summary.get('blind_steps')),
        ('plans made ahead held / alternatives taken / searched again',
         f'{summary.get("plans_ahead_taken")} / {summary.get("alternatives_taken")} / '
         f'{summary.get("plans_ahead_refused")}'),
        ('mean photograph pause (s, first included)', _s(summary.get('mean_photograph_pause_s'))),
        ('median photograph pause (s)', _s(summary.get('median_photograph_pause_s'))),
        ('robot time (s)', _s(summary.get('robot_time_s'))),
    ]
    breakdown = summary.get('mean_pause_breakdown_s')
    if breakdown:
        rows.append(('mean pause breakdown (s)',
                     ', '.join(f'{key} {value:.3f}' for key, value in breakdown.items())))
    return ['| quantity | value |', '|---|---|', *(f'| {k} | {v} |' for k, v in rows)]


def planning_loop_table(results):
    """Markdown table of ``planning_loop`` JSON lines (one dict per walk, with ``seed``).

    Parameters
    ----------
    results : list of dict
        Each ``planning_loop`` result with the seed it ran added as ``seed``.

    Returns
    -------
    list of str
    """
    lines = ['| spacing (m) | seed | steps | footfalls in holes | least margin (mm) | '
             'blind steps | made ahead: held / alternative / searched | median pause (s) | '
             'outcome |', '|---|---|---|---|---|---|---|---|---|']
    for r in sorted(results, key=lambda r: (r['spacing_m'], r['seed'])):
        outcome = r['outcome'] + (f': {r["reason"]}' if r.get('reason') else '')
        lines.append(
            f'| {r["spacing_m"]:.3f} | {r["seed"]} | {r["steps"]} | '
            f'{r["footfalls_in_holes"]} of {r["footfalls"]} | {_mm(r.get("min_margin_m"))} | '
            f'{r.get("blind_steps", 0)} | {r.get("plans_ahead_taken", 0)} / '
            f'{r.get("alternatives_taken", 0)} / {r.get("plans_ahead_refused", 0)} | '
            f'{_s(r.get("median_photograph_pause_s"))} | {outcome} |')
    return lines


def json_lines(text):
    """The JSON objects a command printed one per line (other lines skipped)."""
    found = []
    for line in text.splitlines():
        if line.startswith('{'):
            try:
                found.append(json.loads(line))
            except ValueError:
                continue
    return found


def page(title, about, runs, body, machine):
    """A result page: title, what it measures, the machine, then per command its header.

    Parameters
    ----------
    title, about : str
        Heading and a paragraph that says what the page measures.
    runs : list of Run
    body : list of str
        The lines made from the runs' output (tables, fenced output).
    machine : str
        :func:`machine_line`.

    Returns
    -------
    str
    """
    lines = [f'# {title}', '', about, '',
             'Written by `python -m hexfft_bringup.tools.results` (`make results`); figures '
             'vary with the machine and its load, which is recorded with every command.', '',
             f'Machine: {machine}.', '', '## Commands', '']
    for run in runs:
        lines += run_header(run)
        if run.returncode != 0 and run.stderr.strip():
            lines += fenced_output(run.stderr, 2000)
    lines += ['## Results', '', *body]
    return '\n'.join(lines).rstrip('\n') + '\n'


# ---------------------------------------------------------------------------------------------
# The items. Each returns (runs, body lines); settings: full (make results) or quick (a test).

SWEEP = {'full': ['--spacings', '0.09', '0.105', '0.12', '--steps', '30', '--open-steps', '8'],
         'quick': ['--spacings', '0.105', '--steps', '2', '--open-steps', '1']}
LONG_RUN = {'full': ['--spacing', '0.105', '--holes', '130', '--steps', '100'],
            'quick': ['--spacing', '0.105', '--holes', '20', '--steps', '2']}
PLANNING = {'full': (['0.09', '0.105', '0.12'], [1, 2, 3], '40'),
            'quick': (['0.105'], [1], '4')}
BENCHES = {
    'full': [['-m', 'hexfft_interfaces.bench'],
             ['-m', 'hexfft_perception.bench', '--frames', '100', '--node'],
             ['-m', 'hexfft_bringup.tools.bench_cpg', '--seconds', '10'],
             ['-m', 'hexfft_bringup.tools.bench_fake_robot', '--seconds', '10'],
             ['-m', 'hexfft_bringup.tools.bench_hexa']],
    'quick': [['-m', 'hexfft_interfaces.bench', '--repeats', '20', '--baseline-repeats', '2'],
              ['-m', 'hexfft_perception.bench', '--frames', '5'],
              ['-m', 'hexfft_bringup.tools.bench_cpg', '--seconds', '1',
               '--only', 'bare'],
              ['-m', 'hexfft_bringup.tools.bench_fake_robot', '--seconds', '1'],
              ['-m', 'hexfft_bringup.tools.bench_hexa', '--commands', '50', '--frames', '5']]}


def sweep(setting, out, env):
    run = run_command(['-m', 'hexfft_bringup.tools.bench_closed_loop', *SWEEP[setting]],
                      env=env, timeout_s=3600)
    table = markdown_tables(run.stdout)
    progress = [line for line in run.stdout.splitlines() if not line.startswith('|')]
    return [run], [*table, '', *fenced_output('\n'.join(progress))]


def long_run(setting, out, env):
    summary_path = out / 'long_run_summary.json'
    plot_path = out / 'long_run_footfalls.png'
    run = run_command(['-m', 'hexfft_bringup.run', *LONG_RUN[setting], '--quiet',
                       '--summary', str(summary_path), '--plot', str(plot_path)],
                      env=env, timeout_s=3600)
    body = []
    if summary_path.exists():
        body += summary_table(json.loads(summary_path.read_text()))
        body += ['', f'The whole summary: [{summary_path.name}]({summary_path.name}).', '']
    if plot_path.exists():
        body += [f'![Footfall map of the long run]({plot_path.name})', '']
    # The run prints its summary as JSON after its progress lines: the table above holds it.
    progress = run.stdout.split('\n{', 1)[0]
    return [run], body + fenced_output(progress)


def planning_loop(setting, out, env):
    spacings, seeds, steps = PLANNING[setting]
    runs, results = [], []
    for seed in seeds:
        run = run_command(['-m', 'hexfft_bringup.tools.planning_loop', '--spacing', *spacings,
                           '--steps', steps, '--seed', str(seed)], env=env, timeout_s=3600)
        runs.append(run)
        results += [{**r, 'seed': seed} for r in json_lines(run.stdout)]
    return runs, planning_loop_table(results) + ['']


def robustness(setting, out, env):
    from hexfft_bringup.tools.robustness import robustness as rows

    return rows(setting, out, env, run_command)


def mujoco(setting, out, env):
    from hexfft_bringup.tools.robustness import mujoco as walks

    return walks(setting, out, env, run_command)


SOAK = {'full': ['--minutes', '60', '--interval', '300'],
        'quick': ['--minutes', '2', '--interval', '30']}


def soak(setting, out, env):
    run = run_command(['-m', 'hexfft_bringup.tools.soak', *SOAK[setting]], env=env,
                      timeout_s=6 * 3600)
    # Its two tables (samples, verdict) and its verdict lines, blank lines kept between them.
    return [run], [line for line in run.stdout.splitlines()
                   if not line or line.startswith(('|', 'soak: the run', 'soak: no', 'soak: m'))]


def benchmarks(setting, out, env):
    runs, body = [], []
    for argv in BENCHES[setting]:
        run = run_command(argv, env=env, timeout_s=1800)
        runs.append(run)
        body += [f'### `{argv[1]}`', '', *fenced_output(run.stdout)]
    return runs, body


ITEMS = {
    'sweep': ('Closed-loop sweep', sweep,
              'The whole ROS graph with the fake robot (noise on), closed loop and open loop '
              "(the paper's fixed 10 cm step), a fresh graph per spacing and mode."),
    'long_run': ('Long run', long_run,
                 'One long closed-loop walk through the ROS graph with the fake robot (noise '
                 'on), with its footfall map.'),
    'planning_loop': ('Planning loop', planning_loop,
                      'The fake robot, the CPG and the gait manager with its footfall planner '
                      'in one thread without ROS; perception is replaced by the true holes '
                      'with small noise, and each plan takes a fixed 0.3 s of robot time.'),
    'robustness': ('Robustness', robustness,
                   'The fake robot off the planner\'s model (servo lag and slew, no read-back, '
                   'camera error after calibration, biased slip, a turned start, plant '
                   'kinematics off the model), one setting per row and all at once; and the '
                   'MuJoCo plant, shipped and with the settings it has.'),
    'mujoco': ('MuJoCo', mujoco,
               'The MuJoCo plant (`--robot mujoco`, realistic servos, no read-back) on the '
               "paper's 9.5 cm holes, closed loop and the paper's open loop, and its real-time "
               'factor.'),
    'benchmarks': ('Benchmarks', benchmarks,
                   'Speed of the image conversion, the perception pipeline, the CPG tick, the '
                   'fake robot and the HEXA bridge.'),
    'soak': ('Soak', soak,
             'An hour of robot time walking through the whole graph (fake robot, noise on): '
             'memory and CPU of every process against the first minute\'s.'),
}
"""name -> (title, function, what the page measures)."""

OPTIONAL_ITEMS = ('soak',)
"""Run only when named with ``--only``."""


def index_page(out):
    """``index.md``: the result pages present in ``out`` with their titles."""
    lines = ['# Results', '',
             'Regenerate with `make results` (20-40 minutes on 2 cores, with the load, and '
             'about 80 minutes more for the robustness page: 23 walks of 30 steps, 5 of them in '
             'MuJoCo) or '
             'one page with `python -m hexfft_bringup.tools.results --only NAME`. Each page '
             'holds its '
             'commands, the date, the machine and its load.', '']
    for name, (title, _, about) in ITEMS.items():
        if (out / f'{name}.md').exists():
            lines.append(f'- [{title}]({name}.md): {about}')
    return '\n'.join(lines) + '\n'


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true',
                        help='short settings for every item (a test of the tool)')
    parser.add_argument('--only', nargs='+', choices=list(ITEMS), metavar='NAME',
                        help=f'run only these ({", ".join(ITEMS)})')
    parser.add_argument('--out', type=pathlib.Path, default=DEFAULT_OUT,
                        help=f'output directory (default {DEFAULT_OUT})')
    args = parser.parse_args(argv)
    ensure_local_discovery()
    from hexfft_interfaces.network import reserve_domain_id

    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    lock = None
    if not env.get('ROS_DOMAIN_ID'):
        domain, lock = reserve_domain_id()
        env['ROS_DOMAIN_ID'] = str(domain)
    args.out.mkdir(parents=True, exist_ok=True)
    setting = 'quick' if args.quick else 'full'
    machine = machine_line()
    failed = []
    for name in args.only or [name for name in ITEMS if name not in OPTIONAL_ITEMS]:
        title, function, about = ITEMS[name]
        print(f'results: {name} ...', flush=True)
        t0 = time.monotonic()
        runs, body = function(setting, args.out, env)
        (args.out / f'{name}.md').write_text(page(title, about, runs, body, machine))
        print(f'results: {name} written in {time.monotonic() - t0:.0f} s', flush=True)
        failed += [run.command for run in runs if run.returncode != 0]
    (args.out / 'index.md').write_text(index_page(args.out))
    if lock is not None:
        lock.close()
    for command in failed:
        print(f'results: failed: {command}', file=sys.stderr)
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
