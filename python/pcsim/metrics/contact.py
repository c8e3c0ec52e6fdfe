"""Contact-force statistics in the style of EN 50317 / EN 50318.

Plain numpy arrays in, a dict out, so simulated and measured contact forces
go through the same code.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy import signal as _signal

from .series import resolve_series, window_bounds

__all__ = ["contact_force_statistics", "lowpass"]

_LOWPASS_ORDER = 4
# Relative spread of the sampling intervals still treated as uniform
# (simulation output times carry rounding noise).
_UNIFORM_RTOL = 1e-6


def _as_1d(name: str, values: Any) -> np.ndarray:
    try:
        arr = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected an array of numbers") from None
    if arr.ndim != 1:
        raise ValueError(f"{name}: expected a 1-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise ValueError(f"{name}: values must be finite, got {arr[bad]} at index {bad}")
    return arr


def _sample_weights(t: np.ndarray) -> np.ndarray:
    """Time each sample stands for: half the spacing to each neighbour.

    The end samples get one full neighbouring spacing, so that uniform
    sampling gives equal weights, i.e. plain sample statistics.
    """
    if t.size == 1:
        return np.ones(1)
    dt = np.diff(t)
    w = np.empty_like(t)
    w[1:-1] = 0.5 * (dt[:-1] + dt[1:])
    w[0], w[-1] = dt[0], dt[-1]
    return w


def lowpass(t: Any, f: Any, cutoff_hz: float) -> np.ndarray:
    """Zero-phase 4th-order Butterworth low-pass of a uniformly sampled signal.

    Implemented with ``scipy.signal.butter(4, ..., output="sos")`` and
    ``sosfiltfilt`` (forward and backward pass: no phase shift, effective
    order 8, amplitude response squared, so -6 dB at ``cutoff_hz``).
    """
    t, f = _check_series(*resolve_series(t, f))
    return _lowpass(t, f, cutoff_hz)


def _check_series(t: Any, f: Any) -> tuple[np.ndarray, np.ndarray]:
    t, f = _as_1d("t", t), _as_1d("f", f)
    if t.size != f.size:
        raise ValueError(f"f: expected {t.size} samples like t, got {f.size}")
    if t.size < 2:
        raise ValueError(f"t: need at least 2 samples, got {t.size}")
    if np.any(np.diff(t) <= 0):
        bad = int(np.flatnonzero(np.diff(t) <= 0)[0]) + 1
        raise ValueError(f"t: must be strictly increasing (t[{bad}] = {t[bad]!r} "
                         f"after t[{bad - 1}] = {t[bad - 1]!r})")
    return t, f


def _lowpass(t: np.ndarray, f: np.ndarray, cutoff_hz: Any) -> np.ndarray:
    if isinstance(cutoff_hz, bool) or not isinstance(cutoff_hz, (int, float, np.number)) \
            or not math.isfinite(cutoff_hz) or cutoff_hz <= 0:
        raise ValueError(f"lowpass_hz: must be a positive number, got {cutoff_hz!r}")
    dt = np.diff(t)
    if np.ptp(dt) > _UNIFORM_RTOL * np.mean(dt):
        raise ValueError("t: low-pass filtering needs uniformly sampled data")
    fs = 1.0 / np.mean(dt)
    if cutoff_hz >= fs / 2:
        raise ValueError(f"lowpass_hz: must be below the Nyquist frequency {fs / 2:g} Hz, "
                         f"got {cutoff_hz:g}")
    sos = _signal.butter(_LOWPASS_ORDER, cutoff_hz, btype="low", fs=fs, output="sos")
    padlen = 3 * (2 * len(sos) + 1)  # sosfiltfilt's default edge padding
    if f.size <= padlen:
        raise ValueError(f"f: low-pass filtering needs more than {padlen} samples, "
                         f"got {f.size}")
    return _signal.sosfiltfilt(sos, f)


def contact_force_statistics(t: Any, f: Any, window: tuple[float, float] | None = None,
                             lowpass_hz: float | None = None,
                             threshold: float = 0.0) -> dict[str, Any]:
    """Statistics of a contact-force time series.

    Parameters
    ----------
    t : sample times in s, strictly increasing; may be non-uniform.
    f : contact force in N, same length as ``t``.  Alternatively ``t`` is a
        simulation result or results file and ``f`` the name of its signal,
        e.g. ``contact_force_statistics(res, "contact_force")``.
    window : ``(t_start, t_end)`` in s to evaluate, inside the data range;
        ``None`` = all samples.  Samples with ``t_start <= t <= t_end`` count.
    lowpass_hz : if given, ``f`` is first low-pass filtered with a zero-phase
        4th-order Butterworth filter (``sosfiltfilt``, see :func:`lowpass`) at
        this cut-off; EN 50317 practice evaluates the force up to 20 Hz.
        The whole signal is filtered before the window is cut, so the window
        is not affected by the filter's edge transients unless it touches the
        data ends.  Requires uniform sampling.
    threshold : force in N at or below which the contact counts as lost.

    Returns
    -------
    dict with

    * ``mean``, ``std`` (population standard deviation, ddof = 0),
      ``max``, ``min`` in N;
    * ``stat_max`` = mean + 3 std and ``stat_min`` = mean - 3 std in N;
    * ``loss_percent``: share of the window time with ``f <= threshold``, in %;
    * ``loss_events``: number of separate losses (runs of consecutive loss
      samples; a loss already in progress at the window start counts);
    * ``n_samples`` in the window, ``window`` = ``(t_start, t_end)`` used,
      ``lowpass_hz`` and ``threshold`` as given.

    Each sample is weighted by the time it stands for (half the spacing to
    each neighbour), so non-uniform sampling gives time-weighted mean, std
    and loss share; for uniform sampling these are the plain sample values.

    Raises ValueError naming the offending argument for unequal lengths,
    non-finite values, non-increasing time or a window outside the data.
    """
    t, f = _check_series(*resolve_series(t, f))
    if isinstance(threshold, bool) or not isinstance(threshold, (int, float, np.number)) \
            or not math.isfinite(threshold):
        raise ValueError(f"threshold: must be a finite number, got {threshold!r}")

    t0, t1 = window_bounds(t, window)

    if lowpass_hz is not None:
        f = _lowpass(t, f, lowpass_hz)

    inside = (t >= t0) & (t <= t1)
    tw, fw = t[inside], f[inside]
    if tw.size < 2:
        raise ValueError(f"window: ({t0:g}, {t1:g}) s holds {tw.size} sample(s), need 2")

    w = _sample_weights(tw)
    mean = float(np.average(fw, weights=w))
    std = float(np.sqrt(np.average((fw - mean) ** 2, weights=w)))
    lost = fw <= threshold
    # A loss event starts wherever a loss sample follows a contact sample
    # (or opens the window).
    events = int(np.count_nonzero(lost[1:] & ~lost[:-1]) + lost[0])
    return {
        "mean": mean,
        "std": std,
        "max": float(fw.max()),
        "min": float(fw.min()),
        "stat_max": mean + 3.0 * std,
        "stat_min": mean - 3.0 * std,
        "loss_percent": float(100.0 * w[lost].sum() / w.sum()),
        "loss_events": events,
        "n_samples": int(tw.size),
        "window": (t0, t1),
        "lowpass_hz": None if lowpass_hz is None else float(lowpass_hz),
        "threshold": float(threshold),
    }
