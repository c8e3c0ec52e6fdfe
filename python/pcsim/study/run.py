"""Running the cases of a study in parallel local processes."""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os
import queue as _queue
import time
from typing import Any, Callable

from pcsim.config import load_config_dict

from .spec import Case

__all__ = ["run_cases"]

_PROGRESS_INTERVAL = 0.5  # s between progress messages of one case


class _QueueBar:
    """The progress callback of one case, forwarded to the parent (throttled)."""

    def __init__(self, q: Any, case_id: str):
        self.q, self.case_id, self.last = q, case_id, 0.0

    def update(self, t: float, fraction: float) -> None:
        now = time.monotonic()
        if self.q is not None and (now - self.last >= _PROGRESS_INTERVAL or fraction >= 1.0):
            self.last = now
            try:
                self.q.put_nowait((self.case_id, float(fraction)))
            except Exception:  # a progress message is never worth failing a run
                pass

    def close(self) -> None:
        pass


def _run_one(case_id: str, values: dict, source: str, out_dir: str, config_path: str,
             overrides: dict, q: Any) -> dict[str, Any]:
    """Child process: one case, like ``pcsim run`` into ``out_dir``."""
    started = time.perf_counter()
    try:
        from pcsim.cli import run_to_directory

        cfg = load_config_dict(values, source=source)
        os.makedirs(out_dir, exist_ok=True)
        code = run_to_directory(cfg, out_dir, config_path=config_path,
                                overrides=overrides, bar=_QueueBar(q, case_id), quiet=True)
        return {"id": case_id, "code": code, "wall_s": time.perf_counter() - started}
    except BaseException as exc:  # recorded; the other cases go on
        return {"id": case_id, "code": 1, "wall_s": time.perf_counter() - started,
                "error": f"{type(exc).__name__}: {exc}"}


def run_cases(cases: list[Case], out: str, config_path: str, workers: int,
              progress: Callable[[float, str], None] | None = None) -> dict[str, dict]:
    """Run ``cases`` into ``out/cases/<id>/`` with ``workers`` processes (spawn).

    Returns case id -> {"code", "wall_s", "error"?}.  A case that raises, or whose
    process dies, is recorded as failed (with a summary.json saying why, if the case
    wrote none) and the others go on.  ``progress(fraction, text)`` is called in this
    process as the cases advance.
    """
    ctx = mp.get_context("spawn")
    results: dict[str, dict] = {}
    fractions = {c.id: 0.0 for c in cases}
    manager = ctx.Manager() if progress else None
    q = manager.Queue() if manager else None
    try:
        with cf.ProcessPoolExecutor(max_workers=max(1, workers), mp_context=ctx) as pool:
            futures = {}
            for c in cases:
                d = os.path.join(out, "cases", c.id)
                for name in ("summary.json", "results.nc"):  # never report an older run
                    if os.path.exists(os.path.join(d, name)):
                        os.remove(os.path.join(d, name))
                futures[pool.submit(_run_one, c.id, c.config.to_dict(), c.config.source, d,
                                    config_path, c.overrides, q)] = c
            pending = set(futures)
            while pending:
                done, pending = cf.wait(pending, timeout=0.25)
                for fut in done:
                    c = futures[fut]
                    try:
                        results[c.id] = fut.result()
                    except BaseException as exc:  # e.g. the process died (BrokenProcessPool)
                        results[c.id] = {"id": c.id, "code": 1, "wall_s": float("nan"),
                                         "error": f"{type(exc).__name__}: {exc}"}
                    fractions[c.id] = 1.0
                if q is not None:
                    while True:
                        try:
                            cid, frac = q.get_nowait()
                        except (_queue.Empty, OSError, EOFError):
                            break
                        if cid in fractions and fractions[cid] < 1.0:
                            fractions[cid] = frac
                if progress:
                    n_done = len(results)
                    frac = sum(fractions.values()) / max(1, len(fractions))
                    progress(frac, f"{n_done}/{len(cases)} cases done")
    finally:
        if manager is not None:
            manager.shutdown()
    for c in cases:  # a case whose process died wrote no summary: say why
        r = results[c.id]
        path = os.path.join(out, "cases", c.id, "summary.json")
        if "error" in r and not os.path.exists(path):
            from pcsim.io import write_summary

            os.makedirs(os.path.dirname(path), exist_ok=True)
            write_summary(path, {"status": "failed", "message": r["error"],
                                 "wall_time_s": r["wall_s"], "solver_stats": {}})
    return results
