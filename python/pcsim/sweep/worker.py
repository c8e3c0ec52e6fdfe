"""The evaluation of one finished case, run where the case ran (a local process or a Dask
worker): the hook that studies and sweeps hand to the case engine (:mod:`pcsim.cases`)."""

from __future__ import annotations

import os

__all__ = ["evaluate_case_dir"]


def evaluate_case_dir(case_dir: str, params: dict) -> tuple[dict, str]:
    """Metrics of a finished run (the study's evaluation, keys ``params``), or ({}, why not)."""
    from pcsim.study.evaluate import case_metrics, read_case

    try:
        t, signals, _ = read_case(os.path.join(case_dir, "results.nc"))
        m = case_metrics(t, signals, params, "sweep")
    except (OSError, ValueError, KeyError) as exc:
        return {}, f"evaluation failed: {exc}"
    m.pop("spectrum", None)
    return m, ""
