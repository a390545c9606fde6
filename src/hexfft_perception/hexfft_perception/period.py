"""Period of a repeating pattern along one image axis, by FFT (paper section 3.1) and better.

The image is reduced to a 1-D profile along ``axis`` (the mean over the other axis). Then:

1. FFT of the mean-free profile; the DC bin is skipped.
2. Harmonic guard: the largest bin can be a 2nd or 3rd harmonic when the fundamental falls
   between two bins (its peak then drops to 2/pi of its height, while a narrow-pulse harmonic
   keeps its full height). For a candidate fundamental at 1/2 or 1/3 of the peak's frequency
   with real spectral energy, the profile's autocorrelation decides: a true period repeats at
   one lag, a harmonic only at a multiple of it.
3. Sub-bin interpolation with Candan's estimator on the complex bins of the rectangular-window
   DFT (``delta = tan(pi/N)/(pi/N) * Re[(X[k-1] - X[k+1]) / (2 X[k] - X[k-1] - X[k+1])]``).
4. Refinement by non-linear least squares: the profile is fitted with a Fourier series of
   fundamental period T (DC plus H harmonics, linear in the coefficients) and T minimises the
   residual (the maximum-likelihood period of a periodic signal in white noise). It copes with a
   non-integer number of periods, which biases every bin-based estimate when few periods fit.

``method='argmax'`` is the paper's estimator (the largest non-DC bin, T = N / k), kept as the
baseline: on the Eq. 4 image it gives 63 px where the truth is 62.83 px. ``method='interp'``
stops after step 3 (for comparisons); ``method='fft'`` (default) runs all four steps.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.optimize import minimize_scalar

__all__ = [
    'METHODS',
    'NoPeriodError',
    'PeriodEstimate',
    'amplitude_spectrum',
    'estimate_period',
    'eq4_test_image',
    'periodic_r2',
    'profile_along',
]

METHODS = ('fft', 'interp', 'argmax')
"""Supported estimators, from the most to the least accurate."""


class NoPeriodError(ValueError):
    """The input has no variation along the axis, or too few samples for a period."""


@dataclasses.dataclass(frozen=True)
class PeriodEstimate:
    """Result of :func:`estimate_period`.

    Attributes
    ----------
    period_px : float
        Period along the axis (pixels).
    phase_px : float
        Position in ``[0, period_px)`` (pixels, pixel centres at integers, from index 0) where
        the fundamental peaks: the centre of the first bright pulse of a pulse train.
    confidence : float
        0..1: the fraction of the profile's variance explained by a periodic model of this
        period (R^2), reduced to 0 as fewer than two periods fit in the profile.
    method : str
        Estimator used (one of :data:`METHODS`).
    frequency : float
        ``1 / period_px`` (cycles per pixel).
    n_samples : int
        Profile length N (pixels).
    n_cycles : float
        Periods that fit in the profile, ``N / period_px``.
    peak_bin : int
        DFT bin of the fundamental chosen by the coarse search (after the harmonic guard).
    harmonic_corrected : bool
        Whether the guard replaced the largest bin by a subharmonic.
    harmonics : int
        Harmonics of the periodic model used for refinement and confidence.
    """

    period_px: float
    phase_px: float
    confidence: float
    method: str
    frequency: float
    n_samples: int
    n_cycles: float
    peak_bin: int
    harmonic_corrected: bool
    harmonics: int


def profile_along(image, axis=0):
    """Mean of an image over every axis but ``axis``, as float64.

    Parameters
    ----------
    image : array_like, shape (N,) or (N0, N1) or (N0, N1, C)
        Real values (bool, integer or float); NaN and inf are rejected.
    axis : int
        Axis along which the period is measured (0 = rows, i.e. down the image).

    Returns
    -------
    numpy.ndarray, shape (image.shape[axis],)

    Raises
    ------
    ValueError
        For an empty, complex or non-finite input, or an invalid axis.
    """
    arr = np.asarray(image)
    if arr.dtype.kind not in 'biuf':
        raise ValueError(f'image must be real numbers or bool, got dtype {arr.dtype}')
    if arr.ndim == 0 or arr.size == 0:
        raise ValueError(f'image must be non-empty with at least one axis, got {arr.shape}')
    if isinstance(axis, bool) or int(axis) != axis or not -arr.ndim <= axis < arr.ndim:
        raise ValueError(f'axis {axis!r} is out of range for an image of shape {arr.shape}')
    axis = int(axis) % arr.ndim
    others = tuple(i for i in range(arr.ndim) if i != axis)
    profile = arr.astype(np.float64, copy=False)
    if others:
        profile = profile.mean(axis=others)
    if not np.all(np.isfinite(profile)):
        raise ValueError('image contains NaN or infinite values')
    return profile


def amplitude_spectrum(profile):
    """Single-sided amplitude spectrum of a profile (the paper's Fig. 4).

    Parameters
    ----------
    profile : array_like, shape (N,)

    Returns
    -------
    frequency : numpy.ndarray, shape (N // 2 + 1,)
        Cycles per pixel, from 0 to 0.5.
    amplitude : numpy.ndarray, shape (N // 2 + 1,)
        ``|X[k]| / N`` for DC and Nyquist, ``2 |X[k]| / N`` in between, so a sinusoid of
        amplitude A shows a peak of height A.
    """
    x = np.asarray(profile, dtype=np.float64)
    if x.ndim != 1 or x.size < 2 or not np.all(np.isfinite(x)):
        raise ValueError(f'profile must be a finite 1-D array of >= 2 samples, got {x.shape}')
    n = x.size
    amplitude = np.abs(np.fft.rfft(x)) / n
    amplitude[1:(n + 1) // 2] *= 2
    return np.fft.rfftfreq(n), amplitude


def eq4_test_image():
    """The paper's Eq. 4 test image, thresholded as in its Fig. 3.

    Every column is ``x = 0, 0.1, ..., 31.4`` (315 samples, 0 to 10 pi) and a pixel is 1 (black,
    a hole) where ``(sin x + 1) / 2 > 0.5``. The true period is ``2 pi / 0.1 = 62.83`` px along
    axis 0.

    Returns
    -------
    numpy.ndarray, shape (315, 315), float64 of 0 and 1
    """
    x = np.arange(0.0, 10 * np.pi, 0.1)
    column = ((np.sin(x) + 1) / 2 > 0.5).astype(np.float64)
    return np.repeat(column[:, None], x.size, axis=1)


def _autocorrelation(x, lag):
    """Normalised autocorrelation of a mean-free profile at a fractional lag (0 if too long)."""
    n = x.size
    if lag >= n - 2:
        return 0.0
    idx = np.arange(n - math.ceil(lag))
    shifted = np.interp(idx + lag, np.arange(n), x)
    a = x[idx]
    denom = math.sqrt(float(a @ a) * float(shifted @ shifted))
    return float(a @ shifted) / denom if denom > 0 else 0.0


def _candan(spectrum, k):
    """Candan's fractional-bin offset of the peak at bin k of an N-point rectangular DFT."""
    n_bins = spectrum.size
    if k < 1 or k + 1 >= n_bins:
        return 0.0
    a, b, c = spectrum[k - 1], spectrum[k], spectrum[k + 1]
    denom = 2 * b - a - c
    if denom == 0:
        return 0.0
    return float(np.real((a - c) / denom))


def _harmonic_design(n, period, harmonics):
    """Columns [1, cos(h w n), sin(h w n)] for h = 1..harmonics, shape (n, 2 H + 1)."""
    z = np.exp(2j * np.pi * np.arange(n) / period)
    powers = np.cumprod(np.repeat(z[:, None], harmonics, axis=1), axis=1)
    design = np.empty((n, 2 * harmonics + 1))
    design[:, 0] = 1.0
    design[:, 1::2] = powers.real
    design[:, 2::2] = powers.imag
    return design


def _periodic_fit(x, period, harmonics):
    """Least-squares Fourier-series fit: (residual sum of squares, coefficients)."""
    design = _harmonic_design(x.size, period, harmonics)
    # Normal equations: the columns are close to orthogonal once a period fits in the profile,
    # and solving (2H+1)^2 is far cheaper than an SVD of the N x (2H+1) design.
    gram = design.T @ design
    rhs = design.T @ x
    try:
        coeffs = np.linalg.solve(gram, rhs)
    except np.linalg.LinAlgError:
        coeffs, *_ = np.linalg.lstsq(design, x, rcond=None)
    residual = x - design @ coeffs
    return float(residual @ residual), coeffs


def _refine(x, n, bin_estimate, harmonics):
    """Least-squares period near ``n / bin_estimate``, searched within +-0.3 bin, then +-0.75."""
    for half_width in (0.3, 0.75):
        lo_f = max(bin_estimate - half_width, 0.5 * bin_estimate)
        hi_f = bin_estimate + half_width
        lo_p, hi_p = n / hi_f, n / lo_f
        result = minimize_scalar(lambda p: _periodic_fit(x, p, harmonics)[0],
                                 bounds=(lo_p, hi_p), method='bounded',
                                 options={'xatol': 1e-3})
        period = float(result.x)
        # A minimum on the bracket's edge means the interpolated bin was off: widen once.
        if lo_p + 0.01 < period < hi_p - 0.01:
            break
    return period


def _harmonics_for(period, n, max_harmonics):
    # Harmonics up to ~0.4 cycles/px (well below Nyquist), and few enough columns for N samples.
    return int(max(1, min(max_harmonics, math.floor(period / 2.5), (n - 1) // 4)))


def periodic_r2(profile, period_px, max_harmonics=12):
    """Fraction of a profile's variance explained by a periodic model of a given period.

    Parameters
    ----------
    profile : array_like, shape (N,)
    period_px : float
        Period (samples).
    max_harmonics : int
        Most harmonics of the Fourier-series model.

    Returns
    -------
    float
        R^2 in 0..1 (0 for a constant profile).
    """
    x = np.asarray(profile, dtype=np.float64)
    if x.ndim != 1 or x.size < 8 or not np.all(np.isfinite(x)):
        raise ValueError(f'profile must be a finite 1-D array of >= 8 samples, got {x.shape}')
    if not math.isfinite(period_px) or period_px <= 2:
        raise ValueError(f'period_px must be finite and > 2, got {period_px!r}')
    x = x - x.mean()
    energy = float(x @ x)
    if energy <= 0:
        return 0.0
    rss, _ = _periodic_fit(x, period_px, _harmonics_for(period_px, x.size, max_harmonics))
    return max(0.0, 1.0 - rss / energy)


def estimate_period(image, axis=0, method='fft', min_period_px=4.0, max_period_px=None,
                    max_harmonics=12, guard_ratio=0.25, guard_margin=0.2):
    """Estimate the period of a repeating pattern along one axis.

    Parameters
    ----------
    image : array_like, shape (N,) or (N0, N1) or (N0, N1, C)
        A profile or an image (for example a hole mask, 1 = hole).
    axis : int
        Axis along which to measure (0: along the rows, down the image).
    method : {'fft', 'interp', 'argmax'}
        ``'fft'``: guard, Candan interpolation and least-squares refinement (default);
        ``'interp'``: guard and Candan interpolation only; ``'argmax'``: the paper's largest
        non-DC bin.
    min_period_px, max_period_px : float
        Range of periods searched (pixels); ``max_period_px`` defaults to the profile length.
    max_harmonics : int
        Most harmonics in the periodic model (refinement and confidence).
    guard_ratio : float
        A subharmonic is considered when its bin holds at least this fraction of the peak's
        amplitude.
    guard_margin : float
        ... and chosen when its autocorrelation beats the peak period's by this much.

    Returns
    -------
    PeriodEstimate

    Raises
    ------
    ValueError
        For an invalid image, axis, method or parameter.
    NoPeriodError
        When the profile is constant or shorter than 8 samples, or the period range is empty.
    """
    if method not in METHODS:
        raise ValueError(f'method must be one of {METHODS}, got {method!r}')
    for name, value in (('min_period_px', min_period_px), ('guard_ratio', guard_ratio),
                        ('guard_margin', guard_margin)):
        if not math.isfinite(value) or value <= 0:
            raise ValueError(f'{name} must be a finite positive number, got {value!r}')
    if int(max_harmonics) != max_harmonics or max_harmonics < 1:
        raise ValueError(f'max_harmonics must be a positive integer, got {max_harmonics!r}')
    profile = profile_along(image, axis)
    n = profile.size
    if n < 8:
        raise NoPeriodError(f'profile of {n} samples is too short for a period (need >= 8)')
    x = profile - profile.mean()
    energy = float(x @ x)
    if energy <= 1e-12 * max(1.0, float(profile @ profile)):
        raise NoPeriodError('profile is constant: no repeating pattern along the axis')
    max_period = float(n) if max_period_px is None else float(max_period_px)
    if not math.isfinite(max_period) or max_period <= min_period_px:
        raise ValueError(f'max_period_px {max_period_px!r} must exceed min_period_px '
                         f'{min_period_px}')
    spectrum = np.fft.rfft(x if method != 'argmax' else profile)
    magnitude = np.abs(spectrum)
    k_lo = max(1, math.ceil(n / max_period - 1e-9))
    k_hi = min(magnitude.size - 1, math.floor(n / min_period_px + 1e-9))
    if k_lo > k_hi:
        raise NoPeriodError(f'no DFT bin between periods {min_period_px} and {max_period} px '
                            f'for a profile of {n} samples')
    k_peak = k_lo + int(np.argmax(magnitude[k_lo:k_hi + 1]))

    corrected = False
    if method == 'argmax':
        k = k_peak
        period = n / k
        phase = (-np.angle(spectrum[k]) / (2 * np.pi) * period) % period
    else:
        k = k_peak
        best_corr = _autocorrelation(x, n / k_peak)
        for divisor in (2, 3):
            target = k_peak / divisor
            if target < k_lo:
                break
            lo, hi = max(k_lo, math.floor(target)), min(k_hi, math.ceil(target))
            local = lo + int(np.argmax(magnitude[lo:hi + 1]))
            if magnitude[local] < guard_ratio * magnitude[k_peak]:
                continue
            corr = _autocorrelation(x, divisor * n / k_peak)
            if corr > best_corr + guard_margin:
                best_corr, k, corrected = corr, local, True
        # The true peak may sit in the neighbour bin of the rounded subharmonic.
        if corrected:
            lo, hi = max(k_lo, k - 1), min(k_hi, k + 1)
            k = lo + int(np.argmax(magnitude[lo:hi + 1]))
        delta = _candan(spectrum, k) * (math.tan(math.pi / n) / (math.pi / n))
        delta = float(np.clip(delta, -0.5, 0.5))
        period = n / (k + delta)
        phase = None
    harmonics = _harmonics_for(period, n, max_harmonics)
    if method == 'fft':
        period = _refine(x, n, k + delta, harmonics)
        harmonics = _harmonics_for(period, n, max_harmonics)
    rss, coeffs = _periodic_fit(x, period, harmonics)
    if phase is None:
        phase = (math.atan2(coeffs[2], coeffs[1]) / (2 * np.pi) * period) % period
    r2 = max(0.0, 1.0 - rss / energy)
    n_cycles = n / period
    confidence = r2 * float(np.clip(n_cycles - 1.0, 0.0, 1.0))
    return PeriodEstimate(
        period_px=float(period), phase_px=float(phase), confidence=float(confidence),
        method=method, frequency=1.0 / float(period), n_samples=n, n_cycles=float(n_cycles),
        peak_bin=int(k), harmonic_corrected=corrected, harmonics=harmonics)
