"""The footfall map of a walk: the holes, every footfall safe or in a hole, the body path."""

import math

PLOT_ROW_M = 4.0
"""Length of field (m) per row of the footfall map: a long walk wraps into several rows."""


def plot_footfalls(path, world, footfalls, body_path, title=''):
    """Footfall map: holes, every footfall safe (green) or in a hole (red), the body path.

    Walks longer than :data:`PLOT_ROW_M` wrap into rows, so every footfall stays visible.
    """
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.patches as patches
    import matplotlib.pyplot as plt
    import numpy as np

    xs = [0.0]
    if len(footfalls):
        xs += list(footfalls[:, 2])
    if len(body_path):
        xs += list(body_path[:, 0])
    x_lo, x_hi = min(xs) - 0.15, max(xs) + 0.25
    rows = max(1, math.ceil((x_hi - x_lo) / PLOT_ROW_M - 1e-9))
    row_m = (x_hi - x_lo) / rows if rows == 1 else PLOT_ROW_M
    fig, axes = plt.subplots(rows, 1, figsize=(12, 0.9 + 2.0 * rows), squeeze=False)
    half = world.lateral_extent_m / 2
    bad = footfalls[:, 5] > 0.5 if len(footfalls) else np.zeros(0, dtype=bool)
    for row, ax in enumerate(axes[:, 0]):
        lo, hi = x_lo + row * row_m, x_lo + (row + 1) * row_m
        for centre, width in zip(world.centres_x, world.widths, strict=True):
            if lo - width < centre < hi + width:
                ax.add_patch(patches.Rectangle((centre - width / 2, -half), width, 2 * half,
                                               color=(1.0, 0.55, 0.1), alpha=0.55, lw=0))
        if len(body_path):
            ax.plot(body_path[:, 0], body_path[:, 1], 'k-', lw=1.2, label='body path')
        if len(footfalls):
            ax.scatter(footfalls[~bad, 2], footfalls[~bad, 3], s=14, c='tab:green',
                       label=f'safe footfall ({np.count_nonzero(~bad)})', zorder=3)
            ax.scatter(footfalls[bad, 2], footfalls[bad, 3], s=30, c='tab:red', marker='x',
                       label=f'in a hole ({np.count_nonzero(bad)})', zorder=4)
        ax.set_xlim(lo, hi)
        ax.set_ylim(-0.3, 0.3)
        ax.set_aspect('equal')
        ax.set_ylabel('y (m)')
    axes[-1, 0].set_xlabel('x, walking direction (m, world)')
    axes[0, 0].set_title(title or 'hexfft footfall map (orange: holes)')
    handles, labels = axes[0, 0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc='lower center', ncol=3, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.05 if rows > 1 else 0.1, 1, 1))
    fig.savefig(path, dpi=120)
    plt.close(fig)
