"""Pictures of a result: the annotated bird's-eye crop (debug image) and the spectrum plot."""

from __future__ import annotations

import cv2
import numpy as np

from .period import amplitude_spectrum

__all__ = ['annotate_crop', 'save_spectrum_plot']


def annotate_crop(result):
    """The cropped bird's-eye view with the holes and the period drawn on it (paper Fig. 6).

    Parameters
    ----------
    result : hexfft_perception.pipeline.HoleEstimate
        Made with ``keep_images=True``.

    Returns
    -------
    numpy.ndarray, shape (h, w, 3), uint8
        BGR; the whole bird's-eye view when no crop exists.
    """
    if result.birdseye is None:
        raise ValueError('annotate_crop needs a result made with keep_images=True')
    view = result.birdseye.copy()
    seg = result.segmentation
    if seg is not None:
        contours, _ = cv2.findContours(seg.holes_mask, cv2.RETR_EXTERNAL,
                                       cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(view, contours, -1, (255, 255, 0), 1)
        for blob in seg.holes:
            colour = (128, 128, 128) if blob.partial else (0, 255, 0)
            v = int(round(blob.centre_v))
            cv2.line(view, (blob.col_left, v), (blob.col_right, v), colour, 1)
    if result.crop is not None:
        top, bottom, left, right = result.crop
        view = view[top:bottom + 1, left:right + 1]
    if result.ok:
        scale = 2 if view.shape[1] < 200 else 1
        view = cv2.resize(view, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
        text = f'T {result.period_m * 1000:.1f} mm  conf {result.confidence:.2f}'
        banner = np.zeros((18, view.shape[1], 3), np.uint8)
        cv2.putText(banner, text, (3, 13), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1,
                    cv2.LINE_AA)
        view = np.vstack([banner, view])
    return view


def save_spectrum_plot(result, path, title=''):
    """Single-sided amplitude spectrum of the hole profile, like the paper's Fig. 4 (PNG)."""
    if result.profile is None:
        raise ValueError('save_spectrum_plot needs a result made with keep_images=True')
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    freq, amp = amplitude_spectrum(result.profile)
    fig, (ax_profile, ax_spec) = plt.subplots(2, 1, figsize=(6, 5))
    rows = np.arange(result.profile.size)
    ax_profile.plot(rows, result.profile, lw=1)
    ax_profile.set_xlabel("bird's-eye row in the crop (px, far to near)")
    ax_profile.set_ylabel('hole fraction')
    ax_spec.stem(freq[1:], amp[1:], basefmt=' ')
    if result.ok:
        f0 = 1.0 / result.period_px
        ax_spec.axvline(f0, color='C3', lw=1, ls='--',
                        label=f'1/T, T = {result.period_px:.2f} px = '
                              f'{result.period_m * 1000:.2f} mm')
        ax_spec.legend(loc='upper right')
    ax_spec.set_xlim(0, min(0.1, freq[-1]))
    ax_spec.set_xlabel('frequency (cycles/px)')
    ax_spec.set_ylabel('|P1(f)|')
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
