"""Plots over a sweep: a metric against a swept parameter, the seed spread as a band."""

from __future__ import annotations

import csv
import json
import math
import os
from collections import defaultdict
from typing import Any

from pcsim.study.report import strip_unit

__all__ = ["plot_sweep", "read_catalog"]


def _num(text: str) -> Any:
    if text == "":
        return math.nan
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def read_catalog(out: str) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Rows of ``out/catalog.csv`` (numbers parsed; empty cells NaN) and ``out/sweep.json``."""
    with open(os.path.join(out, "catalog.csv"), newline="", encoding="utf-8") as fh:
        # headers carry units ("std [N]"): the columns are named without them
        rows = [{strip_unit(k): (v if strip_unit(k) in ("id", "status", "message",
                                                       "results_file") else _num(v))
                 for k, v in r.items()} for r in csv.DictReader(fh)]
    info: dict[str, Any] = {}
    path = os.path.join(out, "sweep.json")
    if os.path.exists(path):
        with open(path, encoding="utf-8") as fh:
            info = json.load(fh)
    return rows, info


def _label(v: Any) -> str:
    return format(v, "g") if isinstance(v, float) else str(v)


def plot_sweep(out: str, x: str, y: str, *, where: dict[str, Any] | None = None,
               path: str | None = None, band: str = "sd") -> dict[str, Any]:
    """Plot metric ``y`` against swept parameter ``x`` from the catalog in ``out``.

    One line per combination of the other swept parameters (after the ``where`` filter,
    ``{key: value}``): the mean over the seeds, with a band of ± one SD over the seeds
    (``band="sd"``) or their min to max (``band="range"``), and each seed's value as a
    dot.  Cases not ``ok`` are left out.  Writes ``path`` (default
    ``out/plots/<y>_vs_<x>.png``; ``.svg`` works too) with matplotlib (Agg) and returns
    ``{"path", "lines": {label: {"x": [...], "mean": [...], "low": [...], "high": [...],
    "n": [...]}}}``.  Raises ValueError naming an unknown column or an empty selection.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    rows, info = read_catalog(out)
    if not rows:
        raise ValueError(f"{out}: the catalog has no cases")
    columns = list(rows[0])
    seed_key = info.get("seed_key") or ""
    keys = [k for k in info.get("keys", []) if k != seed_key]
    metrics = info.get("metrics") or []
    for what, name, allowed in (("--x", x, keys), ("--y", y, metrics + ["wall_time_s", "steps"])):
        if name not in columns:
            raise ValueError(f"{what} {name}: not a catalog column (swept: "
                             f"{', '.join(keys)}; metrics: {', '.join(metrics)})")
    if band not in ("sd", "range"):
        raise ValueError(f"band: 'sd' or 'range', got {band!r}")
    for k, v in (where or {}).items():
        if k not in columns:
            raise ValueError(f"--where {k}: not a catalog column")
        rows = [r for r in rows if r[k] == v or _label(r[k]) == _label(v)]
    rows = [r for r in rows if r["status"] == "ok" and isinstance(r[y], (int, float))
            and math.isfinite(r[y])]
    if not rows:
        raise ValueError(f"no finished case to plot (status ok, {y} set)"
                         + (" after --where" if where else ""))
    others = [k for k in keys if k != x and k not in (where or {})
              and len({_label(r[k]) for r in rows}) > 1]
    groups: dict[tuple, dict[Any, list[float]]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        groups[tuple(r[k] for k in others)][r[x]].append(float(r[y]))

    fig, ax = plt.subplots(figsize=(7, 4.5))
    lines = {}
    for gkey in sorted(groups, key=lambda g: tuple(map(_label, g))):
        data = groups[gkey]
        xs = sorted(data)
        mean = np.array([np.mean(data[v]) for v in xs])
        if band == "sd":
            sd = np.array([np.std(data[v], ddof=1) if len(data[v]) > 1 else 0.0 for v in xs])
            low, high = mean - sd, mean + sd
        else:
            low = np.array([min(data[v]) for v in xs])
            high = np.array([max(data[v]) for v in xs])
        label = ", ".join(f"{k} = {_label(v)}" for k, v in zip(others, gkey)) or y
        (line,) = ax.plot(xs, mean, marker="o", ms=3, label=label)
        if any(len(data[v]) > 1 for v in xs):
            ax.fill_between(xs, low, high, color=line.get_color(), alpha=0.2, lw=0)
        for v in xs:
            ax.plot([v] * len(data[v]), data[v], ".", color=line.get_color(), ms=2, alpha=0.5)
        lines[label] = {"x": list(xs), "mean": mean.tolist(), "low": low.tolist(),
                        "high": high.tolist(), "n": [len(data[v]) for v in xs]}
    n_seeds = max(n for ln in lines.values() for n in ln["n"])
    spread = {"sd": "± 1 SD", "range": "min to max"}[band]
    from pcsim.study.report import column_unit

    xu, yu = column_unit(x, ""), column_unit(y, "unit of evaluation.spectrum_signal")
    ax.set_xlabel(x + (f", {xu}" if xu and xu not in ("-", "1") else ""))
    ax.set_ylabel(y + (f", {yu}" if yu and yu not in ("-", "1") else ""))
    ax.set_title(f"{y} against {x}" + (f" (mean over {n_seeds} seeds, band {spread})"
                                       if n_seeds > 1 else ""), fontsize=10)
    ax.grid(True, alpha=0.3)
    if len(lines) > 1:
        ax.legend(fontsize=7)
    fig.tight_layout()
    if path is None:
        path = os.path.join(out, "plots", f"{y}_vs_{x}.png")
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    from pcsim.io._atomic import atomic_path

    ext = os.path.splitext(path)[1].lstrip(".") or "png"
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=ext, dpi=120)
    plt.close(fig)
    return {"path": path, "lines": lines}
