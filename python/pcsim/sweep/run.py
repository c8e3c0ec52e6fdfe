"""Running a sweep: local processes or a Dask distributed scheduler; catalog; resume."""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from collections.abc import Callable
from typing import Any

from pcsim.cases import RESULTS, Dask, Local, case_spec, run_cases
from pcsim.io import to_json_compatible, write_summary
from pcsim.io.outdir import claim_output
from pcsim.study.evaluate import PEAK_KEYS, STAT_KEYS
from pcsim.study.report import write_csv
from pcsim.study.run import evaluate_case_dir

from .paired import write_paired
from .spec import Sweep, SweepCase, load_sweep

# The case evaluation (by each case config's [evaluation]), run where each case runs.
_evaluate = evaluate_case_dir

__all__ = ["run_sweep", "catalog_columns", "METRICS", "CATALOG"]

CATALOG = "catalog.csv"
METRICS = list(STAT_KEYS + PEAK_KEYS)
_CATALOG_INTERVAL = 0.2  # s: the catalog is rewritten at most this often (and at the end)


def catalog_columns(sweep: Sweep) -> list[str]:
    seed_col = [sweep.params["seed_key"]] if sweep.params["seed_key"] else []
    keys = [k for k in sweep.keys if k not in seed_col]
    return (["index", "id", "status", "message"] + keys + seed_col + METRICS
            + ["wall_time_s", "steps", "results_file"])


def _row(sweep: Sweep, case: SweepCase, summary: dict | None, note: str = "") -> dict:
    """One catalog row, from a case's summary (the source of truth)."""
    row: dict[str, Any] = {"index": case.index, "id": case.id}
    seed_key = sweep.params["seed_key"]
    for k in sweep.keys + ([seed_key] if seed_key else []):
        if k in case.overrides:
            v = case.overrides[k]
        elif case.config is not None and k in case.config:
            v = case.config[k]
        else:
            v = None
        row[k] = " ".join(map(repr, v)) if isinstance(v, list) else v
    if case.config is None:
        row.update(status="invalid", message=case.error)
        return row
    if summary is None:
        row.update(status="missing", message=note or "not run yet")
        return row
    metrics = (summary.get("case") or {}).get("metrics") or {}
    row.update(status=summary.get("status", "failed"), message=summary.get("message") or "",
               wall_time_s=summary.get("wall_time_s"),
               steps=(summary.get("solver_stats") or {}).get("steps"))
    for k in METRICS:
        v = metrics.get(k)
        row[k] = math.nan if v is None else v
    if row["status"] == "ok":
        row["results_file"] = os.path.join("cases", case.id, RESULTS)
    return row


def _spec(sweep: Sweep, case: SweepCase, out: str) -> dict[str, Any]:
    return case_spec(case.id, case.config, os.path.join(out, "cases", case.id),
                     config_path=os.path.abspath(sweep.source.removesuffix(" with overrides")),
                     overrides=case.overrides, params=sweep.eval_params, index=case.index)


def fingerprint(sweep: Sweep) -> str:
    """What makes two sweeps the same: their cases, each with its whole config (so also its
    [evaluation] section; ``sweep.eval_params`` is empty), not the worker count or the
    description."""
    params = sweep.eval_params
    cases = [[c.id, c.config.to_dict() if c.config is not None else c.error]
             for c in sweep.cases]
    text = json.dumps(to_json_compatible({"sweep": params, "cases": cases}), sort_keys=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


# -- the sweep ---------------------------------------------------------------------------

def run_sweep(sweep: Sweep | str, out: str, *, workers: int | None = None,
              scheduler: str | None = None, overwrite: bool = False,
              progress: Callable[[float, str], None] | None = None) -> dict[str, Any]:
    """Run the cases of ``sweep`` that ``out`` does not hold yet; write the catalog.

    Local processes (``workers``, default ``sweep.workers``), or with ``scheduler`` (an
    address such as ``tcp://10.0.0.5:8786``) one task per case on that Dask scheduler, both
    through the case engine :func:`pcsim.cases.run_cases` (resume, per-case memory check,
    one case never run twice at once).  ``out`` holding anything but this same sweep is
    refused (:class:`~pcsim.io.outdir.OutputDirError`) unless ``overwrite``; cases whose
    configuration is unchanged are kept even then.  ``out/catalog.csv`` (every case:
    parameters, status, metrics) is rewritten atomically as cases finish.
    ``progress(fraction, text)``.  Returns ``{"rows", "n_run", "n_done_before", "wall_s",
    "failed", "missing", "invalid", "busy"}``.  KeyboardInterrupt: pending cases are
    cancelled, running ones interrupted, finished ones kept, the catalog written, and the
    interrupt re-raised.
    """
    if not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep)
    started = time.perf_counter()
    out = os.path.abspath(out)
    fp = fingerprint(sweep)
    claim_output(out, "sweep", fp, overwrite)
    os.makedirs(os.path.join(out, "cases"), exist_ok=True)
    columns = catalog_columns(sweep)
    summaries: dict[str, dict | None] = {}
    notes: dict[str, str] = {}
    by_id = {c.id: c for c in sweep.cases}
    specs = [_spec(sweep, c, out) for c in sweep.cases if c.config is not None]
    backend = Dask(scheduler) if scheduler else Local(workers or sweep.params["workers"])
    info = {"sweep_config": os.path.abspath(sweep.source.removesuffix(" with overrides")),
            "description": sweep.params["description"], "mode": sweep.params["mode"],
            "keys": sweep.keys, "seed_key": sweep.params["seed_key"], "metrics": METRICS,
            "n_cases": len(sweep.cases), "fingerprint": fp,
            "backend": (f"dask {scheduler}" if scheduler else
                        f"local, {backend.workers} processes"),
            "sweep_text": sweep.text}
    write_summary(os.path.join(out, "sweep.json"), {**info, "state": "running"})

    def write_catalog() -> list[dict]:
        rows = [_row(sweep, c, summaries.get(c.id), notes.get(c.id, "")) for c in sweep.cases]
        write_csv(os.path.join(out, CATALOG), rows, columns)
        return rows

    n_run, n_before, last, state = 0, 0, time.monotonic(), "finished"
    results = run_cases(specs, backend, evaluate=_evaluate, progress=progress)
    write_catalog()
    try:
        for r in results:
            cid = r.spec["id"]
            if r.summary is not None:
                summaries[cid] = r.summary
                n_run += r.ran
                n_before += not r.ran
            else:
                notes[cid] = r.note or "interrupted"
            if time.monotonic() - last >= _CATALOG_INTERVAL:
                write_catalog()
                last = time.monotonic()
    except KeyboardInterrupt:
        state = "interrupted"
        raise
    finally:
        results.close()
        rows = write_catalog()
        seed_key = sweep.params["seed_key"]
        write_paired(out, rows, [k for k in sweep.keys if k != seed_key], seed_key)
        info.update(state=state, n_done_before=n_before, n_run=n_run,
                    wall_s=time.perf_counter() - started)
        write_summary(os.path.join(out, "sweep.json"), info)
    busy = [cid for cid, n in notes.items() if n.startswith("busy")]
    return {"rows": rows, "n_run": n_run, "n_done_before": n_before,
            "wall_s": time.perf_counter() - started,
            "failed": [r["id"] for r in rows if r["status"] == "failed"],
            "missing": [r["id"] for r in rows if r["status"] == "missing"],
            "invalid": [r["id"] for r in rows if r["status"] == "invalid"],
            "busy": busy, "by_id": by_id}
