"""Paired comparison of two models (or settings) run on the same seeds.

Two models driven by the same irregularity seed see the same excitation, so their
difference seed by seed is free of the seed-to-seed scatter that an unpaired comparison
("within the combined seed spread") lumps in with it.  The paired t interval is the
textbook one (Student's t on the differences, ``scipy.stats.t``), with the sign count
(how many pairs go each way) beside it, which assumes nothing about their distribution.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy import stats as _stats

__all__ = ["paired_difference"]


def paired_difference(a: Any, b: Any, confidence: float = 0.95) -> dict[str, Any]:
    """``b - a`` pair by pair: its mean, ``confidence`` interval and sign count.

    ``a``, ``b``: the values of the two models, one per seed, in the same seed order
    (pairs with a NaN in either are left out).  Returns ``n`` (pairs used),
    ``mean_diff``, ``sd_diff`` (ddof = 1), ``ci_low`` / ``ci_high`` (the two-sided
    Student-t interval of the mean difference, NaN for fewer than 2 pairs),
    ``rel_mean_diff`` (mean of ``(b - a) / a``), ``n_pos`` / ``n_neg`` / ``n_zero``
    (pairs with ``b > a``, ``b < a``, equal), ``p_sign`` (two-sided exact sign test,
    ``scipy.stats.binomtest``, ties left out) and ``verdict``: ``"larger"`` /
    ``"smaller"`` when the interval excludes 0, else ``"not resolved"``.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"a, b: need two 1-D arrays of one length (one value per seed), "
                         f"got shapes {a.shape} and {b.shape}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence: must be in (0, 1), got {confidence!r}")
    keep = np.isfinite(a) & np.isfinite(b)
    a, b = a[keep], b[keep]
    d = b - a
    n = int(d.size)
    out: dict[str, Any] = {"n": n, "confidence": confidence, "mean_diff": math.nan,
                           "sd_diff": math.nan, "ci_low": math.nan, "ci_high": math.nan,
                           "rel_mean_diff": math.nan, "n_pos": int(np.sum(d > 0)),
                           "n_neg": int(np.sum(d < 0)), "n_zero": int(np.sum(d == 0)),
                           "p_sign": math.nan, "verdict": "not resolved"}
    if n == 0:
        return out
    out["mean_diff"] = float(d.mean())
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = d / a
    out["rel_mean_diff"] = float(np.mean(rel)) if np.all(np.isfinite(rel)) else math.nan
    if out["n_pos"] + out["n_neg"] > 0:
        out["p_sign"] = float(_stats.binomtest(out["n_pos"], out["n_pos"] + out["n_neg"],
                                               0.5).pvalue)
    if n >= 2:
        sd = float(d.std(ddof=1))
        out["sd_diff"] = sd
        half = float(_stats.t.ppf(0.5 + confidence / 2.0, n - 1)) * sd / math.sqrt(n)
        out["ci_low"], out["ci_high"] = out["mean_diff"] - half, out["mean_diff"] + half
        if out["ci_low"] > 0:
            out["verdict"] = "larger"
        elif out["ci_high"] < 0:
            out["verdict"] = "smaller"
    return out
