"""One sweep case, run where it is sent: a local process or a Dask worker.

:func:`run_case` is the task: a plain function of a plain dict, importable by a spawned
process or a Dask worker (which must have pcsim installed and see ``out_dir`` on a shared
file system).  It writes the case directory itself, every file atomically: ``results.nc``
and ``summary.json`` as ``pcsim run`` does, then ``summary.json`` again with a ``sweep``
record (the case id, its overrides, the resolved configuration and the metrics).  Only
that last file marks the case done, so a case killed at any point is simply not done.
"""

from __future__ import annotations

import json
import math
import os
import time
from typing import Any

__all__ = ["run_case", "case_done", "SUMMARY", "RESULTS"]

SUMMARY, RESULTS = "summary.json", "results.nc"
DONE_STATUSES = ("ok", "failed")


def _metrics(case_dir: str, values: dict) -> tuple[dict, str]:
    """Metrics of a finished run (the evaluation of its config's [evaluation]), or
    ({}, why not)."""
    from pcsim.study.evaluate import case_metrics, read_case

    try:
        t, signals, _ = read_case(os.path.join(case_dir, RESULTS))
        m = case_metrics(t, signals, values)
    except (OSError, ValueError, KeyError) as exc:
        return {}, f"evaluation failed: {exc}"
    m.pop("spectrum", None)
    return m, ""


def run_case(spec: dict[str, Any]) -> dict[str, Any]:
    """Run one case into ``spec["out_dir"]``; returns its final summary (as written).

    ``spec``: ``id``, ``index``, ``values`` (the resolved case config as a dict), ``source``,
    ``out_dir``, ``config_path``, ``overrides`` and ``params`` (the evaluation keys).
    A case that fails (the core refuses it, the solver fails, its evaluation fails) is
    a summary with ``status = "failed"`` and the reason; an interrupted one (Ctrl-C) is
    returned with ``status = "interrupted"`` and not marked done.
    """
    started = time.perf_counter()
    out = spec["out_dir"]
    record = {"id": spec["id"], "index": spec["index"], "overrides": spec["overrides"],
              "config": spec["values"], "params": spec["params"], "metrics": {}, "host": os.uname().nodename,
              "pid": os.getpid()}
    from pcsim.io import read_summary, write_summary

    path = os.path.join(out, SUMMARY)
    try:
        from pcsim.cli import EXIT_INTERRUPTED, run_to_directory
        from pcsim.config import load_config_dict

        os.makedirs(out, exist_ok=True)
        if os.path.exists(path):  # an older, stale run: never mistaken for this one
            os.remove(path)
        cfg = load_config_dict(spec["values"], source=spec["source"])
        code = run_to_directory(cfg, out, config_path=spec["config_path"],
                                overrides=spec["overrides"], quiet=True)
        summary = read_summary(path)
        if code == EXIT_INTERRUPTED or summary.get("status") == "interrupted":
            summary["status"] = "interrupted"
            return {**summary, "sweep": record}
        if summary.get("status") == "ok":
            record["metrics"], why = _metrics(out, spec["values"])
            if why:
                summary.update(status="failed", message=why)
    except KeyboardInterrupt:
        return {"status": "interrupted", "message": "interrupted", "sweep": record,
                "wall_time_s": time.perf_counter() - started}
    except Exception as exc:  # recorded: the other cases go on
        summary = {"status": "failed", "message": f"{type(exc).__name__}: {exc}",
                   "wall_time_s": time.perf_counter() - started, "solver_stats": {}}
    record["case_wall_s"] = time.perf_counter() - started
    summary["sweep"] = record
    write_summary(path, summary)
    return read_summary(path)  # exactly what a later run reads back


def case_done(case_dir: str, config, params: dict) -> dict[str, Any] | None:
    """The summary of a finished case run with ``config`` (a Config) and evaluated with
    ``params``, else None (not run, half-run, interrupted, or run or evaluated otherwise)."""
    from pcsim.config import ConfigError, load_config_dict
    from pcsim.io import read_summary

    path = os.path.join(case_dir, SUMMARY)
    if not os.path.exists(path):
        return None
    try:
        summary = read_summary(path)
        rec = summary["sweep"]
        if summary.get("status") not in DONE_STATUSES:
            return None
        if load_config_dict(rec["config"]) != config:
            return None
        if json.loads(json.dumps(params)) != rec["params"]:
            return None
    except (OSError, ValueError, KeyError, TypeError, ConfigError):
        return None
    if summary["status"] == "ok" and not os.path.exists(os.path.join(case_dir, RESULTS)):
        return None
    return summary


def metric_value(summary: dict, key: str) -> float:
    v = (summary.get("sweep") or {}).get("metrics", {}).get(key)
    return math.nan if v is None else v
