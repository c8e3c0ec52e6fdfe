"""Current-collection quality over a section of the line, as the field evaluates it.

EN 50317 (measurement) and EN 50318 (simulation) take the contact-force statistics over
a *section of the line*, located by position, not over a time window: whole spans, the
spans next to the ends of the modelled line left out (entry transient, end reflections).
This module does that on plain arrays: the sample times ``t``, the contact force ``f``
and the contact position ``x`` (the moving contact point, m along the busbar), with the
support positions of the busbar.

* :func:`evaluation_section`: the whole spans evaluated, from the supports and the
  spans to leave out at each end, cut to the spans the record covers;
* :func:`collection_quality`: Fm, sigma, sigma/Fm, Fmax, Fmin, Fm +- 3 sigma, contact
  loss (share of time and of distance, count, longest), statistics per span and a
  histogram, over that section;
* :func:`acceptance`: those indices against limits (EN 50367 style), each with its
  source.

The 0-20 Hz low-pass (EN 50317 / EN 50367 practice) is applied to the part of the
record where the contact point is on the busbar, before the section is cut: past the
busbar's end there is no contact force to filter, and filtering the zeros there would
smear the exit into the last evaluated span.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .contact import _as_1d, _check_series, _lowpass, _sample_weights

__all__ = ["Section", "evaluation_section", "collection_quality", "acceptance",
           "loss_intervals", "LIMIT_KEYS"]


@dataclass(frozen=True)
class Section:
    """Whole spans ``first_span`` .. ``last_span`` (0-based, inclusive) of the busbar,
    from ``x_start`` to ``x_end`` in m; ``wanted`` = the spans asked for (before cutting
    to the record), ``complete`` whether the record covers all of them."""

    first_span: int
    last_span: int
    x_start: float
    x_end: float
    wanted: tuple[int, int]
    complete: bool

    @property
    def n_spans(self) -> int:
        return self.last_span - self.first_span + 1

    def describe(self) -> str:
        which = (f"span {self.first_span + 1}" if self.n_spans == 1 else
                 f"spans {self.first_span + 1}-{self.last_span + 1}")
        text = f"{which} (x = {self.x_start:g} to {self.x_end:g} m, {self.n_spans} whole span(s))"
        if not self.complete:
            text += (f"; spans {self.wanted[0] + 1}-{self.wanted[1] + 1} were asked for, "
                     "the run covers only these")
        return text


def evaluation_section(supports: Any, exclude_start: int, exclude_end: int,
                       covered: tuple[float, float] | None = None,
                       step: float = 0.0) -> Section:
    """The whole spans evaluated.

    ``supports``: support positions in m, increasing (span i lies between supports i and
    i + 1).  ``exclude_start`` / ``exclude_end``: spans left out at the start / end of
    the busbar.  ``covered``: ``(x_first, x_last)`` reached by the contact point in the
    record; the section is cut to the whole spans inside it, a span counting as whole
    when the record reaches within ``step`` (the sample spacing in m) of its supports:
    the exact exit time is not on the output grid.  Raises ValueError naming
    ``evaluation.exclude_*_spans`` when no whole span is left.
    """
    s = _as_1d("supports", supports)
    if s.size < 2 or np.any(np.diff(s) <= 0):
        raise ValueError("supports: need at least 2 increasing support positions")
    n = s.size - 1
    for name, k in (("exclude_start_spans", exclude_start), ("exclude_end_spans", exclude_end)):
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 0:
            raise ValueError(f"evaluation.{name}: must be an integer >= 0, got {k!r}")
    a, b = int(exclude_start), n - 1 - int(exclude_end)
    if a > b:
        raise ValueError(f"evaluation.exclude_start_spans + exclude_end_spans = "
                         f"{exclude_start + exclude_end}: leaves no span of the {n} of the "
                         "busbar to evaluate")
    wanted = (a, b)
    if covered is not None:
        x0, x1 = (float(v) for v in covered)
        # rounding of the position signal (x0 + v t on the output grid) must not lose a span
        tol = max(1e-9 * max(1.0, abs(s[-1])), float(step))
        while a <= b and s[a] < x0 - tol:
            a += 1
        while b >= a and s[b + 1] > x1 + tol:
            b -= 1
        if a > b:
            raise ValueError(
                f"evaluation: the contact point covers x = {x0:g} to {x1:g} m, which holds no "
                f"whole span of spans {wanted[0] + 1}-{wanted[1] + 1} (x = {s[wanted[0]]:g} to "
                f"{s[wanted[1] + 1]:g} m; evaluation.exclude_start_spans / "
                "exclude_end_spans, or a longer run)")
    return Section(a, b, float(s[a]), float(s[b + 1]), wanted, (a, b) == wanted)


def _crossing(t0: float, t1: float, f0: float, f1: float, level: float) -> float:
    """Time where the straight line between two samples crosses ``level``."""
    if f1 == f0:
        return t0
    return t0 + (level - f0) * (t1 - t0) / (f1 - f0)


def loss_intervals(t: np.ndarray, f: np.ndarray, threshold: float,
                   t_start: float, t_end: float) -> list[tuple[float, float]]:
    """Intervals ``(t_a, t_b)`` with ``f <= threshold`` inside ``[t_start, t_end]``.

    Between samples the force is taken as linear, so each loss starts and ends where
    that line crosses the threshold (exact for a piecewise-linear force; the error of a
    smooth one falls with the square of the sample spacing).  A loss open at a section
    end is cut there.
    """
    lost = f <= threshold
    out = []
    i, n = 0, f.size
    while i < n:
        if not lost[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and lost[j + 1]:
            j += 1
        ta = t_start if i == 0 else _crossing(t[i - 1], t[i], f[i - 1], f[i], threshold)
        tb = t_end if j == n - 1 else _crossing(t[j], t[j + 1], f[j], f[j + 1], threshold)
        out.append((max(ta, t_start), min(tb, t_end)))
        i = j + 1
    return out


def _weighted(fw: np.ndarray, w: np.ndarray) -> tuple[float, float]:
    mean = float(np.average(fw, weights=w))
    return mean, float(np.sqrt(np.average((fw - mean) ** 2, weights=w)))


def collection_quality(t: Any, f: Any, x: Any, supports: Any, *, exclude_start: int = 0,
                       exclude_end: int = 0, lowpass_hz: float | None = None,
                       threshold: float = 0.0, histogram_bin: float = 1.0) -> dict[str, Any]:
    """Contact-force indices over the whole spans of a busbar section.

    Parameters
    ----------
    t : sample times in s, strictly increasing (uniform if ``lowpass_hz``).
    f : contact force in N.
    x : contact-point position in m at each sample, increasing (the moving contact).
    supports : support positions in m, increasing.
    exclude_start, exclude_end : spans left out next to the busbar's two ends.
    lowpass_hz : cut-off of the zero-phase 4th-order Butterworth low-pass applied (to
        the samples with the contact point on the busbar) before the section is cut;
        None = unfiltered.
    threshold : force in N at or below which contact counts as lost.
    histogram_bin : bin width of the force histogram in N.

    Returns a dict: ``mean`` (Fm), ``std`` (sigma, population, ddof = 0),
    ``std_over_mean``, ``max``, ``min``, ``stat_max`` / ``stat_min`` (Fm +- 3 sigma), in N;
    ``loss_percent`` (of the section's time) and ``loss_percent_distance`` (of its
    length), ``loss_events``, ``loss_longest_s``, ``loss_longest_m``; ``per_span``: a
    list of ``{span, x_start, x_end, mean, std, max, min, loss_percent}``;
    ``histogram``: ``{edges_N, counts, share}`` (share of the section's samples);
    ``section`` (the :class:`Section` as a dict), ``window`` (the section's time span),
    ``n_samples``, ``lowpass_hz``, ``threshold``.  Samples are weighted by the time
    they stand for, so uniform sampling gives the plain sample statistics.
    """
    t, f = _check_series(t, f)
    x = _as_1d("x", x)
    if x.size != t.size:
        raise ValueError(f"x: expected {t.size} samples like t, got {x.size}")
    if np.any(np.diff(x) < 0):
        raise ValueError("x: the contact position must not decrease (a moving contact)")
    for name, v in (("threshold", threshold), ("histogram_bin", histogram_bin)):
        if isinstance(v, bool) or not isinstance(v, (int, float, np.number)) \
                or not math.isfinite(v):
            raise ValueError(f"{name}: must be a finite number, got {v!r}")
    if histogram_bin <= 0:
        raise ValueError(f"histogram_bin: must be > 0, got {histogram_bin!r}")
    s = _as_1d("supports", supports)
    on = (x >= s[0]) & (x <= s[-1])
    if np.count_nonzero(on) < 2:
        raise ValueError(f"x: the contact point is on the busbar ({s[0]:g} to {s[-1]:g} m) "
                         f"at {np.count_nonzero(on)} sample(s)")
    t_on, f_on, x_on = t[on], f[on], x[on]
    sec = evaluation_section(s, exclude_start, exclude_end, (x_on[0], x_on[-1]),
                             step=float(np.max(np.diff(x_on))))
    if lowpass_hz is not None:
        f_on = _lowpass(t_on, f_on, lowpass_hz)
    inside = (x_on >= sec.x_start) & (x_on <= sec.x_end)
    tw, fw, xw = t_on[inside], f_on[inside], x_on[inside]
    if tw.size < 2:
        raise ValueError(f"evaluation: the section {sec.describe()} holds {tw.size} "
                         "sample(s), need 2")
    w = _sample_weights(tw)
    mean, std = _weighted(fw, w)
    t0, t1 = float(tw[0]), float(tw[-1])
    losses = loss_intervals(tw, fw, float(threshold), t0, t1)
    # distance of each loss: the contact position at its ends (x is linear in t
    # between samples, as the force is taken to be)
    xl = [(float(np.interp(a, tw, xw)), float(np.interp(b, tw, xw))) for a, b in losses]
    dur = [b - a for a, b in losses]
    dist = [b - a for a, b in xl]
    per_span = []
    for k in range(sec.first_span, sec.last_span + 1):
        m = (xw >= s[k]) & (xw <= s[k + 1])
        if np.count_nonzero(m) < 2:
            continue
        ts, fs = tw[m], fw[m]
        ws = _sample_weights(ts)
        ms, ss = _weighted(fs, ws)
        lk = loss_intervals(ts, fs, float(threshold), float(ts[0]), float(ts[-1]))
        per_span.append({"span": k + 1, "x_start": float(s[k]), "x_end": float(s[k + 1]),
                         "mean": ms, "std": ss, "max": float(fs.max()), "min": float(fs.min()),
                         "loss_percent": 100.0 * sum(b - a for a, b in lk) / (ts[-1] - ts[0])})
    lo = math.floor(float(fw.min()) / histogram_bin) * histogram_bin
    hi = math.ceil(float(fw.max()) / histogram_bin) * histogram_bin
    if hi <= lo:
        hi = lo + histogram_bin
    nbins = int(round((hi - lo) / histogram_bin))
    if nbins > 100000:
        raise ValueError(f"evaluation.histogram_bin_N: {histogram_bin:g} N gives {nbins} bins "
                         f"over {lo:g} .. {hi:g} N; choose a wider bin")
    counts, edges = np.histogram(fw, bins=nbins, range=(lo, hi), weights=w)
    return {
        "mean": mean, "std": std,
        "std_over_mean": std / mean if mean != 0 else math.nan,
        "max": float(fw.max()), "min": float(fw.min()),
        "stat_max": mean + 3.0 * std, "stat_min": mean - 3.0 * std,
        "loss_percent": 100.0 * sum(dur) / (t1 - t0),
        "loss_percent_distance": 100.0 * sum(dist) / (float(xw[-1]) - float(xw[0])),
        "loss_events": len(losses),
        "loss_longest_s": max(dur, default=0.0),
        "loss_longest_m": max(dist, default=0.0),
        "per_span": per_span,
        "histogram": {"edges_N": edges.tolist(),
                      "counts": [int(c) for c in np.histogram(fw, bins=edges)[0]],
                      "share": (counts / w.sum()).tolist()},
        "section": {"first_span": sec.first_span + 1, "last_span": sec.last_span + 1,
                    "x_start_m": sec.x_start, "x_end_m": sec.x_end, "complete": sec.complete,
                    "text": sec.describe()},
        "window": [t0, t1],
        "n_samples": int(tw.size),
        "lowpass_hz": None if lowpass_hz is None else float(lowpass_hz),
        "threshold": float(threshold),
    }


# The acceptance limits (EN 50367 style): index -> (label, comparison).
LIMIT_KEYS = ("fm_min_N", "fm_max_N", "std_over_mean_max", "stat_min_min_N", "fmax_max_N",
              "loss_percent_max")


def acceptance(q: dict[str, Any], limits: dict[str, Any],
               sources: dict[str, str]) -> list[dict[str, Any]]:
    """The indices of :func:`collection_quality` against ``limits``.

    ``limits``: the ``evaluation.*`` limit keys (:data:`LIMIT_KEYS`); a limit that is
    NaN / None is not set and its row says so.  ``sources``: key -> where the limit
    comes from.  Returns rows ``{criterion, value, limit, unit, ok, source}``, ``ok``
    None where no limit is set.
    """
    rows = []

    def row(key: str, criterion: str, value: float, unit: str, passes) -> None:
        lim = limits.get(key)
        set_ = lim is not None and not (isinstance(lim, float) and math.isnan(lim))
        rows.append({"key": key, "criterion": criterion, "value": value,
                     "limit": lim if set_ else None, "unit": unit,
                     "ok": bool(passes(value, lim)) if set_ else None,
                     "source": sources.get(key, "")})

    row("fm_min_N", "Fm >= limit", q["mean"], "N", lambda v, l: v >= l)
    row("fm_max_N", "Fm <= limit", q["mean"], "N", lambda v, l: v <= l)
    row("std_over_mean_max", "sigma / Fm <= limit", q["std_over_mean"], "-",
        lambda v, l: v <= l)
    row("stat_min_min_N", "Fm - 3 sigma > limit", q["stat_min"], "N", lambda v, l: v > l)
    row("fmax_max_N", "Fmax <= limit", q["max"], "N", lambda v, l: v <= l)
    row("loss_percent_max", "contact loss (% of time) <= limit", q["loss_percent"], "%",
        lambda v, l: v <= l)
    return rows
