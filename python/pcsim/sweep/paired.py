"""Paired comparison of a sweep's parameter combinations, seed by seed: ``DIR/paired.csv``.

Cases that differ only in their swept parameters but share a seed see the same random
input, so each combination is compared with the first one of the catalog (the
reference) pair by pair over the seeds both have finished: mean difference, its 95 %
Student-t interval and the sign count (:func:`pcsim.metrics.paired_difference`).  This
replaces judging a difference against the seed band of ``pcsim sweep-plot``.
"""

from __future__ import annotations

import math
import os
from typing import Any

from pcsim.metrics.paired import paired_difference
from pcsim.study.report import write_csv

__all__ = ["PAIRED", "PAIRED_METRICS", "paired_rows", "write_paired"]

PAIRED = "paired.csv"
PAIRED_METRICS = ("mean", "std", "max", "min", "stat_min", "loss_percent", "low_peak_hz",
                  "mid_peak_hz")
_FIELDS = (("n", "n"), ("mean_diff", "diff"), ("ci_low", "ci95_low"),
           ("ci_high", "ci95_high"), ("n_pos", "n_larger"), ("n_neg", "n_smaller"))


def paired_rows(rows: list[dict[str, Any]], keys: list[str], seed_key: str
                ) -> list[dict[str, Any]]:
    """One row per parameter combination other than the reference (the first in the
    catalog): its values of ``keys``, the reference's, and per metric the paired columns
    ``<metric>_paired_<diff|ci95_low|ci95_high|n|n_larger|n_smaller>``.  Empty without a
    seed key (nothing to pair by)."""
    if not seed_key:
        return []
    combos: dict[tuple, dict[Any, dict]] = {}
    for r in rows:
        if r.get("status") != "ok":
            continue
        combos.setdefault(tuple(r.get(k) for k in keys), {})[r.get(seed_key)] = r
    if len(combos) < 2:
        return []
    order = list(combos)
    ref = order[0]
    out = []
    for combo in order[1:]:
        seeds = [s for s in combos[ref] if s in combos[combo]]
        row: dict[str, Any] = {k: v for k, v in zip(keys, combo)}
        row.update({f"ref {k}": v for k, v in zip(keys, ref)})
        row["seeds"] = " ".join(str(s) for s in seeds)
        for m in PAIRED_METRICS:
            a = [_num(combos[ref][s].get(m)) for s in seeds]
            b = [_num(combos[combo][s].get(m)) for s in seeds]
            d = paired_difference(a, b)
            for name, col in _FIELDS:
                row[f"{m}_paired_{col}"] = d[name]
        out.append(row)
    return out


def _num(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def write_paired(out: str, rows: list[dict[str, Any]], keys: list[str], seed_key: str) -> str:
    """Write ``out/paired.csv`` (see :func:`paired_rows`); returns its path."""
    prs = paired_rows(rows, keys, seed_key)
    columns = list(keys) + [f"ref {k}" for k in keys] + ["seeds"] + [
        f"{m}_paired_{col}" for m in PAIRED_METRICS for _, col in _FIELDS]
    path = os.path.join(out, PAIRED)
    write_csv(path, prs, columns)
    return path
