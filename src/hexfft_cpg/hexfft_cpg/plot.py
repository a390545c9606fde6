"""Pictures of the gait: ``python -m hexfft_cpg.plot --out DIR`` (matplotlib, Agg, no rclpy).

Writes

- ``cpg_limit_cycle.png``: x-y of the six oscillators of the running controller from a
  perturbed start converging to their superellipses (like the paper's Fig. 2),
- ``cpg_joint_trajectories.png``: coxa, femur and tibia of every leg over a few cycles,
- ``cpg_foot_paths.png``: the feet in ``base_link`` seen from above, and their height (FK of the
  commanded joints).
"""

import argparse
import pathlib
import sys

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hexfft_interfaces.joints import LEGS  # noqa: E402

from .controller import GaitController  # noqa: E402
from .controller_config import ControllerConfig  # noqa: E402
from .kinematics import load_hexa_model  # noqa: E402

COLOURS = ('tab:blue', 'tab:orange', 'tab:green', 'tab:red', 'tab:purple', 'tab:brown')


def walk_joints(controller, cycles):
    """Walk ``cycles`` gait cycles after the start blend.

    Returns
    -------
    t : numpy.ndarray, shape (n,)
        Time (s).
    q : numpy.ndarray, shape (n, 6, 3)
        Commanded joints (rad).
    states : numpy.ndarray, shape (m, 6, 2)
        CPG states while the CPG runs (rad).
    """
    controller.command('walk')
    period = 2.0 * np.pi / controller.config.omega
    n = int(round((cycles * period + controller.config.start_time) / controller.dt))
    q, states = [], []
    for _ in range(n):
        q.append(controller.tick())
        if controller._cpg_state is not None:
            states.append(controller._cpg_state.copy())
    return np.arange(n) * controller.dt, np.array(q), np.array(states)


def plot_limit_cycle(controller, path, seed=0, cycles=4):
    """x-y of each oscillator from a random start (grey) to the locked cycle (colour)."""
    net = controller.network
    rng = np.random.default_rng(seed)
    p = net.params
    start = np.stack([p.c_x + rng.uniform(-2, 2, 6) * p.a,
                      p.c_y + rng.uniform(-2, 2, 6) * p.b], axis=-1)
    period = 2.0 * np.pi / controller.config.omega
    n = int(cycles * period / controller.dt)
    traj = net.simulate(start, controller.dt, n)
    fig, axes = plt.subplots(2, 3, figsize=(11, 6.5), sharex=False, sharey=True)
    theta = np.linspace(0, 2 * np.pi, 361)
    for leg, ax in zip(range(6), axes.T.ravel(), strict=True):
        ax.plot(traj[:, leg, 0], traj[:, leg, 1], color='0.7', lw=0.8, label='transient')
        tail = traj[-int(period / controller.dt):, leg]
        ax.plot(tail[:, 0], tail[:, 1], color=COLOURS[leg], lw=2, label='coupled cycle')
        ax.plot(p.c_x[leg] + p.a[leg] * np.cos(theta), p.c_y[leg] + p.b[leg] * np.sin(theta),
                'k--', lw=0.8, label='H = 1')
        ax.plot(*start[leg], 'kx')
        ax.set_title(f'{LEGS[leg]}  a = {p.a[leg]:.3f} rad')
        ax.set_xlabel('x (rad)')
        ax.set_ylabel('y (rad)')
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, loc='upper right')
    fig.suptitle(f'{controller.config.gait} CPG limit cycles (Eqs. 11-12), step length '
                 f'{controller.step_length:.3f} m')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_joints(t, q, path, title):
    fig, axes = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True)
    for joint, name in enumerate(('coxa', 'femur', 'tibia')):
        for leg in range(6):
            axes[joint].plot(t, q[:, leg, joint], color=COLOURS[leg], label=LEGS[leg])
        axes[joint].set_ylabel(f'{name} (rad)')
        axes[joint].grid(alpha=0.3)
    axes[0].legend(ncol=6, fontsize=8, loc='upper right')
    axes[-1].set_xlabel('time (s)')
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_feet(model, q, path, title):
    feet = model.forward_kinematics(q)  # (n, 6, 3) in base_link
    fig, (top, side) = plt.subplots(1, 2, figsize=(11, 5.5), width_ratios=(1, 1.3))
    for leg in range(6):
        top.plot(feet[:, leg, 1], feet[:, leg, 0], color=COLOURS[leg], label=LEGS[leg])
        side.plot(feet[:, leg, 0], feet[:, leg, 2], color=COLOURS[leg])
    top.plot(0, 0, 'k+', ms=12)
    top.set_xlabel('y (m, left +)')
    top.set_ylabel('x (m, forward)')
    top.invert_xaxis()
    top.set_aspect('equal')
    top.set_title('feet seen from above (base_link)')
    top.legend(fontsize=8)
    side.set_xlabel('x (m)')
    side.set_ylabel('z (m)')
    side.set_title('foot height along x')
    for ax in (top, side):
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    parser = argparse.ArgumentParser(description='Plot the CPG limit cycles, joint '
                                                 'trajectories and foot paths as PNGs.')
    parser.add_argument('--out', default='.', help='output directory (created)')
    parser.add_argument('--step-length', type=float, default=ControllerConfig.step_length,
                        help='step length in m (default %(default)s)')
    parser.add_argument('--gait', default='tripod', help='tripod, wave or ripple')
    parser.add_argument('--cycles', type=int, default=3, help='gait cycles to plot')
    parser.add_argument('--hexa', default=None, help='HEXA model YAML (default config)')
    args = parser.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    model = load_hexa_model(args.hexa)
    try:
        controller = GaitController(model, ControllerConfig(step_length=args.step_length,
                                                            gait=args.gait))
    except ValueError as exc:
        print(f'hexfft_cpg.plot: {exc}', file=sys.stderr)
        return 2
    written = []
    path = out / 'cpg_limit_cycle.png'
    plot_limit_cycle(controller, path)
    written.append(path)
    t, q, _states = walk_joints(controller, args.cycles)
    title = (f'{args.gait} gait, step length {controller.step_length:.3f} m, '
             f'{args.cycles} cycles after a {controller.config.start_time:g} s start blend')
    path = out / 'cpg_joint_trajectories.png'
    plot_joints(t, q, path, 'joint commands: ' + title)
    written.append(path)
    path = out / 'cpg_foot_paths.png'
    plot_feet(model, q, path, 'foot paths (FK of the commands): ' + title)
    written.append(path)
    for p in written:
        print(p)
    return 0


if __name__ == '__main__':
    sys.exit(main())
