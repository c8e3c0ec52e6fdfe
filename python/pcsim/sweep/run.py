"""Running a sweep: local processes or a Dask distributed scheduler; catalog; resume."""

from __future__ import annotations

import concurrent.futures as cf
import math
import multiprocessing as mp
import os
import time
from collections.abc import Callable, Iterator
from typing import Any

from pcsim.io import write_summary
from pcsim.study.evaluate import PEAK_KEYS, STAT_KEYS
from pcsim.study.report import write_csv

from .paired import write_paired
from .spec import Sweep, SweepCase, load_sweep
from .worker import RESULTS, SUMMARY, case_done, run_case

__all__ = ["run_sweep", "catalog_columns", "METRICS", "CATALOG"]

CATALOG = "catalog.csv"
METRICS = list(STAT_KEYS + PEAK_KEYS)
_CATALOG_INTERVAL = 0.2  # s: the catalog is rewritten at most this often (and at the end)
_POOL_RESTARTS = 2       # local: a pool broken by a dead worker is restarted this often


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
    metrics = (summary.get("sweep") or {}).get("metrics") or {}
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
    return {"id": case.id, "index": case.index, "values": case.config.to_dict(),
            "source": case.config.source, "out_dir": os.path.join(out, "cases", case.id),
            "config_path": os.path.abspath(sweep.source.removesuffix(" with overrides")),
            "overrides": case.overrides, "params": sweep.eval_params}


# -- backends: each yields (spec, summary | None, infrastructure error) as cases finish ----

def _terminate(pool: cf.ProcessPoolExecutor) -> None:
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:  # running cases: killed; their directories are simply not done
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(timeout=5)


def _local(specs: list[dict], workers: int) -> Iterator[tuple[dict, dict | None, str]]:
    """``concurrent.futures.ProcessPoolExecutor`` (spawn) with ``workers`` processes."""
    ctx = mp.get_context("spawn")
    todo, restarts = list(specs), 0
    while todo:
        pool = cf.ProcessPoolExecutor(max_workers=max(1, min(workers, len(todo))),
                                      mp_context=ctx)
        broken: list[dict] = []
        try:
            futures = {pool.submit(run_case, s): s for s in todo}
            pending = set(futures)
            while pending:
                done, pending = cf.wait(pending, timeout=0.5,
                                        return_when=cf.FIRST_COMPLETED)
                for fut in done:
                    s = futures[fut]
                    try:
                        yield s, fut.result(), ""
                    except cf.process.BrokenProcessPool:
                        broken.append(s)
                    except Exception as exc:
                        yield s, None, f"{type(exc).__name__}: {exc}"
        finally:
            _terminate(pool)
        todo = []
        if broken:
            restarts += 1
            if restarts > _POOL_RESTARTS:
                for s in broken:
                    yield s, None, ("a worker process died (the pool broke "
                                    f"{restarts} times); re-run the sweep to retry")
            else:
                todo = broken


def _dask(specs: list[dict], address: str) -> Iterator[tuple[dict, dict | None, str]]:
    """One task per case on a running Dask distributed scheduler at ``address``."""
    from distributed import Client, as_completed

    client = Client(address, timeout="30s")
    futures: dict = {}
    try:
        for s in specs:
            futures[client.submit(run_case, s, pure=False, key=f"pcsim-case-{s['id']}-"
                                  f"{os.urandom(4).hex()}")] = s
        for fut in as_completed(list(futures)):
            s = futures.pop(fut)
            try:
                yield s, fut.result(), ""
            except Exception as exc:  # e.g. KilledWorker, CancelledError
                yield s, None, f"{type(exc).__name__}: {exc}"
    finally:
        if futures:  # interrupted: pending cases are cancelled, running ones finish
            client.cancel(list(futures))
        client.close()


# -- the sweep ---------------------------------------------------------------------------

def run_sweep(sweep: Sweep | str, out: str, *, workers: int | None = None,
              scheduler: str | None = None,
              progress: Callable[[float, str], None] | None = None) -> dict[str, Any]:
    """Run the cases of ``sweep`` that ``out`` does not hold yet; write the catalog.

    Local processes (``workers``, default ``sweep.workers``), or with ``scheduler`` (an
    address such as ``tcp://10.0.0.5:8786``) one task per case on that Dask scheduler.
    A case is done when ``out/cases/<id>/summary.json`` records its configuration and
    evaluation keys; done cases are never run again (others are run, over older files).  ``out/catalog.csv`` (every case: parameters, status,
    metrics) is rewritten atomically as cases finish.  ``progress(fraction, text)``.
    Returns ``{"rows", "n_run", "n_done_before", "wall_s", "failed", "missing",
    "invalid"}``.  KeyboardInterrupt: pending cases are cancelled, finished ones kept,
    the catalog written, and the interrupt re-raised.
    """
    if not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep)
    started = time.perf_counter()
    out = os.path.abspath(out)
    os.makedirs(os.path.join(out, "cases"), exist_ok=True)
    columns = catalog_columns(sweep)
    summaries: dict[str, dict | None] = {}
    notes: dict[str, str] = {}
    for c in sweep.cases:
        if c.config is not None:
            summaries[c.id] = case_done(os.path.join(out, "cases", c.id), c.config,
                                       sweep.eval_params)
    todo = [c for c in sweep.cases if c.config is not None and summaries[c.id] is None]
    n_before = sum(s is not None for s in summaries.values())
    by_id = {c.id: c for c in sweep.cases}
    backend = f"dask {scheduler}" if scheduler else f"local, {workers or sweep.params['workers']} processes"
    info = {"sweep_config": os.path.abspath(sweep.source.removesuffix(" with overrides")),
            "description": sweep.params["description"], "mode": sweep.params["mode"],
            "keys": sweep.keys, "seed_key": sweep.params["seed_key"], "metrics": METRICS,
            "n_cases": len(sweep.cases), "n_done_before": n_before, "n_to_run": len(todo),
            "backend": backend, "sweep_text": sweep.text}
    write_summary(os.path.join(out, "sweep.json"), {**info, "state": "running"})

    def write_catalog() -> list[dict]:
        rows = [_row(sweep, c, summaries.get(c.id), notes.get(c.id, "")) for c in sweep.cases]
        write_csv(os.path.join(out, CATALOG), rows, columns)
        return rows

    total = len(sweep.cases)
    n_final = lambda: sum(s is not None for s in summaries.values()) + sum(  # noqa: E731
        c.config is None for c in sweep.cases)
    n_failed = lambda: sum(1 for s in summaries.values()  # noqa: E731
                           if s is not None and s.get("status") != "ok")

    def report() -> None:
        if progress:
            progress(n_final() / max(1, total),
                     f"{n_final()}/{total} cases ({n_failed()} failed)")

    write_catalog()
    report()
    n_run, last, state = 0, time.monotonic(), "finished"
    specs = [_spec(sweep, c, out) for c in todo]
    results = _dask(specs, scheduler) if scheduler else _local(
        specs, workers or sweep.params["workers"])
    try:
        for spec, summary, error in results:
            cid = spec["id"]
            if summary is not None and summary.get("status") in ("ok", "failed"):
                summaries[cid] = summary
                n_run += 1
            else:
                notes[cid] = error or (summary or {}).get("message") or "interrupted"
            if time.monotonic() - last >= _CATALOG_INTERVAL:
                write_catalog()
                last = time.monotonic()
            report()
    except KeyboardInterrupt:
        state = "interrupted"
        raise
    finally:
        results.close()
        rows = write_catalog()
        seed_key = sweep.params["seed_key"]
        write_paired(out, rows, [k for k in sweep.keys if k != seed_key], seed_key)
        info.update(state=state, n_run=n_run, wall_s=time.perf_counter() - started)
        write_summary(os.path.join(out, "sweep.json"), info)
    return {"rows": rows, "n_run": n_run, "n_done_before": n_before,
            "wall_s": time.perf_counter() - started,
            "failed": [r["id"] for r in rows if r["status"] == "failed"],
            "missing": [r["id"] for r in rows if r["status"] == "missing"],
            "invalid": [r["id"] for r in rows if r["status"] == "invalid"],
            "by_id": by_id}
