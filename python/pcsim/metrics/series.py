"""Getting a (time, signal) pair out of whatever holds it.

Every metric takes plain numpy arrays ``(t, x)``; :func:`series` also accepts
a :class:`pcsim.model.SimulationResult`, a results file written by
``pcsim run`` (path to ``results.nc``) or a ``(time, signals)`` pair, plus
the name of the signal, so that ``amplitude_spectrum(*series(res, "pantograph_a1"))``
and ``amplitude_spectrum(res, "pantograph_a1")`` are the same.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["series", "resolve_series", "cut_window", "window_bounds"]


def series(source: Any, name: str) -> tuple[np.ndarray, np.ndarray]:
    """``(time, signal)`` of the signal ``name`` held by ``source``.

    ``source`` is a simulation result (anything with ``.time`` and a
    ``.signals`` mapping), a path to a results file, or a ``(time, signals)``
    pair with ``signals`` a mapping.  Raises KeyError naming the signal and the
    available ones when it is missing.
    """
    if isinstance(source, (str, bytes)) or hasattr(source, "__fspath__"):
        from pcsim.io import read_results  # lazy: metrics stay numpy-only otherwise

        t, signals, _ = read_results(os.fsdecode(source))
    elif hasattr(source, "time") and hasattr(source, "signals"):
        t, signals = source.time, source.signals
    elif isinstance(source, tuple) and len(source) == 2 and isinstance(source[1], Mapping):
        t, signals = source
    else:
        raise TypeError(f"cannot take signal {name!r} from a {type(source).__name__}: "
                        "expected a simulation result, a results file path or "
                        "(time, signals)")
    if name not in signals:
        raise KeyError(f"signal {name!r} not in the results (available: "
                       f"{', '.join(sorted(signals))})")
    return np.asarray(t), np.asarray(signals[name])


def resolve_series(t: Any, x: Any) -> tuple[Any, Any]:
    """Arguments ``(t, x)`` of a metric: arrays as they are, or (source, signal name)."""
    if isinstance(x, str):
        return series(t, x)
    return t, x


def window_bounds(t: np.ndarray, window: tuple[float, float] | None) -> tuple[float, float]:
    """``(t_start, t_end)`` of an evaluation window, checked against the data range.

    ``None`` = the whole record.  Raises ValueError unless the window is a finite
    ``t_start < t_end`` inside ``[t[0], t[-1]]`` (rounding of 1e-9 relative is
    tolerated, for windows computed from the data range).
    """
    if window is None:
        return float(t[0]), float(t[-1])
    try:
        t0, t1 = (float(v) for v in window)
    except (TypeError, ValueError):
        raise ValueError(f"window: expected (t_start, t_end), got {window!r}") from None
    tol = 1e-9 * max(1.0, abs(t[0]), abs(t[-1]))
    if not (np.isfinite(t0) and np.isfinite(t1) and t0 < t1):
        raise ValueError(f"window: need finite t_start < t_end, got {window!r}")
    if t0 < t[0] - tol or t1 > t[-1] + tol:
        raise ValueError(f"window: ({t0:g}, {t1:g}) s is not inside the data "
                         f"range [{t[0]:g}, {t[-1]:g}] s")
    return t0, t1


def cut_window(t: np.ndarray, x: np.ndarray, window: tuple[float, float] | None
               ) -> tuple[np.ndarray, np.ndarray]:
    """Samples with ``t_start <= t <= t_end`` (all for ``window = None``).

    The window is checked by :func:`window_bounds`; one holding fewer than
    2 samples is an error too.
    """
    t0, t1 = window_bounds(t, window)
    inside = (t >= t0) & (t <= t1)
    n = int(np.count_nonzero(inside))
    if n < 2:
        raise ValueError(f"window: ({t0:g}, {t1:g}) s holds {n} sample(s), need 2")
    return t[inside], x[inside]
