"""The case engine: many cases, each run into its own directory, on local processes or on a
Dask distributed scheduler.  ``pcsim study`` and ``pcsim sweep`` are front ends that build
the case list and write their tables; this module runs it.

* A case is a plain dict (:func:`case_spec`), so a spawned process or a Dask worker can take
  it.  :func:`run_case` runs it with :func:`pcsim.run.run_to_directory` (``summary.json``
  says ``running`` until the case is finished), evaluates it with the front end's
  ``evaluate(case_dir, values)`` (``values``: the case config as a dict, whose
  [evaluation] section says how) and writes the final ``summary.json`` with a ``case``
  record (id, overrides, resolved configuration, the front end's ``params``, metrics,
  ``complete = true``).
* Resume: a case is done when that record matches its configuration (which includes its
  [evaluation]) and ``params`` (:func:`case_done`); done cases are never run again.
* A case is never run twice at once: the worker holds an exclusive ``flock`` on
  ``<case_dir>/.lock`` while it runs (released by the kernel when the process dies); a case
  whose lock is held elsewhere is reported ``busy`` and left alone.
* Local workers die with their client (``PR_SET_PDEATHSIG`` plus a parent watch), ignore
  Ctrl-C between cases, and one Ctrl-C of the client stops the queue: pending cases are
  cancelled, running ones are interrupted (they keep their samples so far, status
  ``interrupted``) and the workers are gone within a few seconds.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import json
import multiprocessing as mp
import os
import queue as _queue
import re
import signal
import socket
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

__all__ = ["CaseResult", "Dask", "Local", "case_done", "case_spec", "run_case", "run_cases",
           "SUMMARY", "RESULTS", "DONE_STATUSES", "check_scheduler_address"]

SUMMARY, RESULTS, LOCK = "summary.json", "results.nc", ".lock"
DONE_STATUSES = ("ok", "failed")
_POOL_RESTARTS = 2        # local: a pool broken by a dead worker is restarted this often
_STOP_GRACE_S = 2.0       # interrupted: running cases get this long to write their files
_PROGRESS_INTERVAL = 0.5  # s between progress messages of one case


def case_spec(case_id: str, cfg: Any, out_dir: str, *, config_path: str, overrides: dict,
              params: dict, index: int = 0) -> dict[str, Any]:
    """The plain-dict description of one case (``cfg``: a validated Config)."""
    return {"id": case_id, "index": index, "values": cfg.to_dict(), "source": cfg.source,
            "out_dir": os.path.abspath(out_dir), "config_path": config_path,
            "overrides": dict(overrides), "params": json.loads(json.dumps(params)),
            "simulated_s": float(cfg.end_time)}


@dataclass
class CaseResult:
    spec: dict[str, Any]
    summary: dict[str, Any] | None  # the case's final summary; None if it has none
    ran: bool                       # run by this call (False: done before, or busy)
    note: str = ""                  # why there is no final summary (busy, died, ...)
    metrics: dict[str, Any] | None = None  # the evaluate hook's, when it ran now


# -- one case (runs in a worker) ---------------------------------------------------------

_progress_queue: Any = None   # set in local workers by _init_worker
_local_worker = False
# a Ctrl-C reached this (local) worker: it runs no further case (the pool may have handed it
# one ahead, and a library import the Ctrl-C cut short cannot be imported again here)
_worker_interrupted = False


def _forward_progress(case_id: str) -> Callable[[float, float], None]:
    last = [0.0]

    def update(t: float, fraction: float) -> None:
        now = time.monotonic()
        if _progress_queue is not None and (now - last[0] >= _PROGRESS_INTERVAL or fraction >= 1):
            last[0] = now
            with contextlib.suppress(Exception):  # progress is never worth failing a run
                _progress_queue.put_nowait((case_id, float(fraction)))

    return update


@contextlib.contextmanager
def _interruptible() -> Iterator[None]:
    """In a local worker: Ctrl-C interrupts the case being run (once), not the idle worker."""
    if not _local_worker or threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        global _worker_interrupted
        _worker_interrupted = True
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C: let the files be written
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def _lock_holder(path: str) -> str:
    with contextlib.suppress(OSError, ValueError):
        with open(path, encoding="utf-8") as fh:
            return fh.read().strip()
    return "another process"


def run_case(spec: dict[str, Any],
             evaluate: Callable[[str, dict], tuple[dict, str]] | None = None) -> dict[str, Any]:
    """Run one case (see :func:`case_spec`) into ``spec["out_dir"]``.

    Returns ``{"summary": final summary or None, "ran": bool, "note": str}``.  ``evaluate``
    (case_dir, values) -> (metrics, why-not), ``values`` the case config as a dict, is called
    on an ok run; a non-empty why-not makes the case failed.
    """
    import fcntl

    from pcsim.config import load_config_dict
    from pcsim.io import read_summary, write_summary
    from pcsim.run import run_to_directory

    out = spec["out_dir"]
    if _worker_interrupted:
        return {"summary": None, "ran": False, "note": "interrupted"}
    started = time.perf_counter()
    record = {"id": spec["id"], "index": spec["index"], "overrides": spec["overrides"],
              "config": spec["values"], "params": spec["params"], "metrics": {},
              "complete": False}
    os.makedirs(out, exist_ok=True)
    fd = os.open(os.path.join(out, LOCK), os.O_RDWR | os.O_CREAT, 0o666)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return {"summary": None, "ran": False,
                    "note": f"busy: being run by {_lock_holder(os.path.join(out, LOCK))}; "
                            "run the command again once it has finished"}
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()} on {socket.gethostname()}\n".encode())
        done = case_done(out, spec["values"], spec["params"])
        if done is not None:  # finished by another process since the client looked
            return {"summary": done, "ran": False, "note": ""}
        path = os.path.join(out, SUMMARY)
        try:
            cfg = load_config_dict(spec["values"], source=spec["source"])
            with _interruptible():
                rec = run_to_directory(cfg, out, config_path=spec["config_path"],
                                       overrides=spec["overrides"],
                                       progress=_forward_progress(spec["id"]),
                                       extra={"case": record})
            summary = rec.summary
            if rec.status != "interrupted" and rec.status != "ok" and _worker_interrupted:
                # the Ctrl-C surfaced as another error (e.g. inside a library's import):
                # the case was interrupted, not failed, and a resumed study runs it again
                summary.update(status="interrupted",
                               message=f"interrupted ({summary.get('message', '')})")
                write_summary(path, summary)
                return {"summary": None, "ran": True, "note": "interrupted"}
            if rec.status == "interrupted":
                return {"summary": None, "ran": True, "note": "interrupted"}
            if summary.get("status") == "ok" and evaluate is not None:
                try:
                    record["metrics"], why = evaluate(out, spec["values"])
                except Exception as exc:  # an evaluation bug fails this case, not the rest
                    why = f"evaluation raised {type(exc).__name__}: {exc}"
                if why:
                    summary.update(status="failed", message=why)
        except KeyboardInterrupt:  # outside the run (loading, evaluating): say so on disk
            return _interrupted_here(out)
        except Exception as exc:  # recorded: the other cases go on
            if _worker_interrupted:  # the Ctrl-C surfaced as another error: see above
                return _interrupted_here(out)
            summary = {"status": "failed", "message": f"{type(exc).__name__}: {exc}",
                       "wall_time_s": time.perf_counter() - started, "solver_stats": {}}
        record["case_wall_s"] = time.perf_counter() - started
        record["complete"] = True
        summary["case"] = record
        write_summary(path, summary)
        # the summary as read back later; the metrics as evaluated (no JSON round trip: NaN)
        return {"summary": read_summary(path), "ran": True, "note": "",
                "metrics": record["metrics"]}
    finally:
        os.close(fd)  # releases the lock


def _interrupted_here(case_dir: str) -> dict[str, Any]:
    _mark_interrupted(case_dir, {os.getpid()}, "it came outside the solve", mine=True)
    return {"summary": None, "ran": True, "note": "interrupted"}


def case_done(case_dir: str, values: Any, params: dict) -> dict[str, Any] | None:
    """The final summary of a case finished with configuration ``values`` (a Config or its
    dict) and evaluation keys ``params``, else None (not run, running, killed, interrupted,
    or run or evaluated otherwise)."""
    from pcsim.config import Config, ConfigError, load_config_dict
    from pcsim.io import read_summary

    path = os.path.join(case_dir, SUMMARY)
    if not os.path.exists(path):
        return None
    try:
        summary = read_summary(path)
        rec = summary["case"]
        if summary.get("status") not in DONE_STATUSES or rec.get("complete") is not True:
            return None
        want = values if isinstance(values, Config) else load_config_dict(values)
        if load_config_dict(rec["config"]) != want:
            return None
        if json.loads(json.dumps(params)) != rec["params"]:
            return None
    except (OSError, ValueError, KeyError, TypeError, AttributeError, ConfigError):
        return None
    if summary["status"] == "ok" and not os.path.exists(os.path.join(case_dir, RESULTS)):
        return None
    return summary


# -- backends ----------------------------------------------------------------------------

@dataclass(frozen=True)
class Local:
    """Local processes (spawned), ``workers`` at a time."""
    workers: int = 2


@dataclass(frozen=True)
class Dask:
    """One task per case on a running Dask distributed scheduler (shared file system)."""
    address: str
    timeout_s: float = 30.0


_ADDRESS = re.compile(r"(?:(tcp|tls|ucx|ws|wss|inproc)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+)"
                      r"(?::(\d{1,5}))?/?")


def check_scheduler_address(address: str) -> str | None:
    """Why ``address`` is not a Dask scheduler address (``tcp://host:port``), or None."""
    m = _ADDRESS.fullmatch(address.strip()) if isinstance(address, str) else None
    if not m:
        return (f"{address!r} is not a scheduler address; expected e.g. tcp://10.0.0.5:8786 "
                "(protocol tcp, tls, ucx, ws, wss or inproc; host; port)")
    if m.group(3) is not None and not 0 < int(m.group(3)) < 65536:
        return f"port {m.group(3)} of {address!r}: must be 1 to 65535"
    if m.group(1) != "inproc" and m.group(3) is None:
        return f"{address!r} has no port; expected e.g. tcp://10.0.0.5:8786"
    return None


def _init_worker(progress_queue: Any, parent: int) -> None:
    """Local worker set-up: die with the client, Ctrl-C only inside a case."""
    global _progress_queue, _local_worker
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})  # blocked by the client
    _progress_queue, _local_worker = progress_queue, True
    with contextlib.suppress(Exception):  # Linux: the kernel kills us when the client dies
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    if os.getppid() != parent:  # the client died before prctl
        os._exit(1)

    def watch() -> None:  # elsewhere (and as a fallback): poll the parent
        while True:
            time.sleep(1.0)
            if os.getppid() != parent:
                os.kill(os.getpid(), signal.SIGKILL)

    threading.Thread(target=watch, daemon=True, name="pcsim-parent-watch").start()


@contextlib.contextmanager
def _sigint_blocked() -> Iterator[None]:
    """Block Ctrl-C while worker processes are spawned: they inherit the mask (and unblock
    it with SIGINT ignored), so a Ctrl-C then cannot hit a half-started worker; one sent
    meanwhile is delivered to the client afterwards."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _stop_pool(pool: cf.ProcessPoolExecutor, futures: dict, interrupt: bool) -> None:
    """Cancel what has not started; interrupt (SIGINT), then terminate, the workers."""
    main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None  # no 2nd traceback
    try:
        _stop_workers(pool, futures, interrupt)
    finally:
        if main:
            signal.signal(signal.SIGINT, old)


def _stop_workers(pool: cf.ProcessPoolExecutor, futures: dict, interrupt: bool) -> None:
    procs = [p for p in (getattr(pool, "_processes", None) or {}).values()]
    pool.shutdown(wait=False, cancel_futures=True)
    if interrupt:
        for p in procs:
            if p.is_alive():
                with contextlib.suppress(OSError):
                    os.kill(p.pid, signal.SIGINT)
        running = [f for f in futures if not f.done()]
        if running:
            cf.wait(running, timeout=_STOP_GRACE_S)
    stopped = {p.pid for p in procs if p.is_alive()}
    for p in procs:
        if p.is_alive():
            p.terminate()
    deadline = time.monotonic() + 1.0
    for p in procs:
        p.join(timeout=max(0.0, deadline - time.monotonic()))
        if p.is_alive():
            p.kill()
            p.join(timeout=1.0)
    if interrupt:  # cases whose worker was stopped before they wrote their final summary
        for fut, spec in futures.items():
            if not fut.done() or fut.cancelled():
                _mark_interrupted(spec["out_dir"], stopped)


def _mark_interrupted(case_dir: str, pids: set[int], why: str = "its worker was stopped",
                      mine: bool = False) -> None:
    from pcsim.io import read_summary, write_summary

    path = os.path.join(case_dir, SUMMARY)
    with contextlib.suppress(OSError, ValueError, KeyError):
        summary = read_summary(path)
        unfinished = summary["status"] == "running" or (
            mine and not summary.get("case", {}).get("complete", True))  # ok, not evaluated
        if unfinished and summary.get("pid") in pids:
            summary.update(status="interrupted", message=(
                f"interrupted (Ctrl-C) before the case could write its results: {why}; "
                "the same command runs it again"))
            write_summary(path, summary)


def _local(specs: list[dict], workers: int, evaluate: Any,
           progress: Callable[[str, float], None] | None) -> Iterator[CaseResult]:
    ctx = mp.get_context("spawn")
    q = ctx.Queue() if progress else None
    todo, restarts = list(specs), 0

    def drain() -> None:
        while q is not None:
            try:
                cid, frac = q.get_nowait()
            except (_queue.Empty, OSError, EOFError, ValueError):
                return
            progress(cid, frac)

    try:
        while todo:
            with _sigint_blocked():
                pool = cf.ProcessPoolExecutor(max_workers=max(1, min(workers, len(todo))),
                                              mp_context=ctx, initializer=_init_worker,
                                              initargs=(q, os.getpid()))
                futures = {pool.submit(run_case, s, evaluate): s for s in todo}
            broken: list[dict] = []
            finished = False
            try:
                pending = set(futures)
                while pending:
                    done, pending = cf.wait(pending, timeout=0.25,
                                            return_when=cf.FIRST_COMPLETED)
                    drain()
                    for fut in done:
                        s = futures[fut]
                        try:
                            r = fut.result()
                        except cf.process.BrokenProcessPool:
                            broken.append(s)
                            continue
                        except cf.CancelledError:
                            continue
                        except Exception as exc:
                            yield CaseResult(s, None, False, f"{type(exc).__name__}: {exc}")
                            continue
                        yield CaseResult(s, r["summary"], r["ran"], r["note"], r.get("metrics"))
                finished = True
            finally:
                _stop_pool(pool, futures, interrupt=not finished)
            todo = []
            if broken:
                restarts += 1
                if restarts > _POOL_RESTARTS:
                    for s in broken:
                        yield CaseResult(s, None, False, "a worker process died (the pool broke "
                                         f"{restarts} times); run the command again to retry")
                else:
                    todo = broken
    finally:
        if q is not None:
            q.close()
            q.cancel_join_thread()


def _dask(specs: list[dict], backend: Dask, evaluate: Any) -> Iterator[CaseResult]:
    from distributed import Client, as_completed

    try:
        client = Client(backend.address, timeout=f"{backend.timeout_s}s")
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise OSError(f"--scheduler {backend.address}: cannot connect: "
                      f"{type(exc).__name__}: {exc}") from None
    futures: dict = {}
    try:
        for s in specs:
            futures[client.submit(run_case, s, evaluate, pure=False,
                                  key=f"pcsim-case-{s['id']}-{os.urandom(4).hex()}")] = s
        for fut in as_completed(list(futures)):
            s = futures.pop(fut)
            try:
                r = fut.result()
            except Exception as exc:  # e.g. KilledWorker, CancelledError
                yield CaseResult(s, None, False, f"{type(exc).__name__}: {exc}")
                continue
            yield CaseResult(s, r["summary"], r["ran"], r["note"], r.get("metrics"))
    finally:
        if futures:  # interrupted: pending cases are cancelled; running ones finish there
            with contextlib.suppress(Exception):
                client.cancel(list(futures))
        with contextlib.suppress(Exception):
            client.close(timeout=2)


def run_cases(specs: list[dict], backend: Local | Dask, *,
              evaluate: Callable[[str, dict], tuple[dict, str]] | None = None,
              progress: Callable[[float, str], None] | None = None) -> Iterator[CaseResult]:
    """Run the cases of ``specs`` that are not done yet; yield a :class:`CaseResult` per case
    as it is known (done ones first, with ``ran = False``).

    ``progress(fraction, text)`` in this process (per-case fractions on local processes).
    KeyboardInterrupt (one Ctrl-C): pending cases are cancelled, running local ones
    interrupted and their workers stopped within a few seconds, then it propagates; further
    Ctrl-C meanwhile are ignored.  Closing the iterator early stops the cases the same way.
    """
    total = len(specs)
    fractions: dict[str, float] = {}
    todo, done = [], []
    for s in specs:
        summary = case_done(s["out_dir"], s["values"], s["params"])
        if summary is None:
            todo.append(s)
            fractions[s["id"]] = 0.0
        else:
            done.append(CaseResult(s, summary, False))
            fractions[s["id"]] = 1.0
    n_final = [total - len(todo)]

    def report() -> None:
        if progress:
            frac = sum(fractions.values()) / max(1, total)
            progress(frac, f"{n_final[0]}/{total} cases done")

    def case_progress(cid: str, frac: float) -> None:
        if fractions.get(cid, 1.0) < 1.0:
            fractions[cid] = min(frac, 0.999)
        report()

    yield from done
    report()
    if not todo:
        return
    # longest first: a long case started last would keep one worker busy after the others
    # have finished (a 20 km/h crossing lasts 4x an 80 km/h one); results come as they finish
    todo.sort(key=lambda s: -s["simulated_s"])
    results = (_dask(todo, backend, evaluate) if isinstance(backend, Dask) else
               _local(todo, backend.workers, evaluate, case_progress if progress else None))
    main = threading.current_thread() is threading.main_thread()
    try:
        for r in results:
            fractions[r.spec["id"]] = 1.0
            n_final[0] += 1
            report()
            yield r
    finally:
        old = signal.getsignal(signal.SIGINT) if main else None
        if main:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            results.close()
        finally:
            if main:
                signal.signal(signal.SIGINT, old)

