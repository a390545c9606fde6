"""The run's time line per step: estimated period, step length, least margin and pause (PNG).

:func:`step_table` groups what the run monitor collected by step (pure numpy);
:func:`plot_timeline` draws it, written by ``python -m hexfft_bringup.run --plot`` next to the
footfall map.
"""

import numpy as np


def step_table(step_times_s, step_lengths_m, footfalls, pauses_s=()):
    """One row per requested step.

    Parameters
    ----------
    step_times_s : array_like, shape (S,)
        Robot time (s) of each ``step_length`` request, increasing.
    step_lengths_m : array_like, shape (S,)
        The requested step lengths (m).
    footfalls : array_like, shape (F, 7)
        Footfall rows (:data:`hexfft_interfaces.footfalls.FOOTFALL_COLUMNS`; column 0 time,
        column 6 margin).
    pauses_s : sequence of float
        Photograph pauses (s) in order, one before each of the first steps (fewer in a blind
        or open-loop walk: the rest are NaN).

    Returns
    -------
    dict of numpy.ndarray, each shape (S,)
        ``t_s``, ``step_m``, ``least_margin_m`` (of the footfalls from this request to the
        next; NaN without any) and ``pause_s``.

    Raises
    ------
    ValueError
        For lengths that differ or times that decrease.
    """
    t = np.asarray(step_times_s, dtype=float).ravel()
    step = np.asarray(step_lengths_m, dtype=float).ravel()
    if t.shape != step.shape:
        raise ValueError(f'{t.size} step times but {step.size} step lengths')
    if np.any(np.diff(t) < 0):
        raise ValueError('step times must not decrease')
    rows = np.asarray(footfalls, dtype=float)
    rows = rows.reshape(-1, 7) if rows.size else np.zeros((0, 7))
    ends = np.append(t[1:], np.inf)
    margin = np.full(t.size, np.nan)
    for k in range(t.size):
        inside = (rows[:, 0] >= t[k]) & (rows[:, 0] < ends[k])
        if np.any(inside):
            margin[k] = rows[inside, 6].min()
    pause = np.full(t.size, np.nan)
    given = np.asarray(list(pauses_s), dtype=float)[:t.size]
    pause[:given.size] = given
    return {'t_s': t, 'step_m': step, 'least_margin_m': margin, 'pause_s': pause}


def plot_timeline(path, table, period_times_s=(), periods_m=(), true_period_m=None, title=''):
    """Four panels against robot time: period estimates, step length, least margin, pause.

    Parameters
    ----------
    path : str
        PNG to write.
    table : dict
        From :func:`step_table`.
    period_times_s, periods_m : array_like, shape (E,)
        Every ``hole_period`` estimate and when it arrived (s, m).
    true_period_m : float, optional
        The fake world's period, drawn as a line.
    title : str
    """
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    t = table['t_s']
    fig, axes = plt.subplots(4, 1, figsize=(10, 8), sharex=True)
    ax = axes[0]
    ax.plot(np.asarray(period_times_s), np.asarray(periods_m) * 100, '.', ms=4,
            color='tab:blue', label='hole_period estimates')
    if true_period_m is not None:
        ax.axhline(true_period_m * 100, color='k', lw=0.8, ls='--', label='true period')
    ax.set_ylabel('period (cm)')
    ax.legend(fontsize=8, loc='lower right')
    axes[1].step(t, table['step_m'] * 100, 'o-', where='post', ms=3, color='tab:purple')
    axes[1].set_ylabel('step length (cm)')
    margin = table['least_margin_m'] * 1000
    axes[2].bar(t, margin, width=0.3, color=np.where(margin < 0, 'tab:red', 'tab:green'))
    axes[2].axhline(0, color='k', lw=0.8)
    axes[2].set_ylabel('least margin (mm)')
    axes[3].bar(t, table['pause_s'], width=0.3, color='tab:gray')
    axes[3].set_ylabel('pause (s)')
    axes[3].set_xlabel('robot time (s); one bar per step, at its request')
    axes[0].set_title(title or 'hexfft run, per step')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def timeline_path(footfall_png):
    """``out/x.png`` -> ``out/x_timeline.png``."""
    text = str(footfall_png)
    stem = text[:-4] if text.lower().endswith('.png') else text
    return stem + '_timeline.png'
