"""One case into one directory: the engine under ``pcsim run`` and every study or sweep case.

:func:`run_to_directory` writes ``summary.json`` with ``status = "running"`` first, then
runs the configuration and replaces it, by atomic renames, with ``results.nc`` and the
final ``summary.json``.  A run killed at any point (even SIGKILL) therefore leaves a
directory that says ``running``, never an empty one or an older run's ``ok`` files.  It
returns a :class:`RunRecord`; only the CLI turns that into exit codes and messages.
"""

from __future__ import annotations

import os
import socket
import time
import traceback
from dataclasses import dataclass, field
from typing import Any, Callable

from pcsim.config import Config, ConfigError
from pcsim.config.advice import config_warnings
from pcsim.errors import config_error_from_core
from pcsim.io import STATUSES, write_results, write_summary
from pcsim.resources import check_resources, estimate_memory

__all__ = ["RESULTS_NAME", "SUMMARY_NAME", "RUNNING", "RunRecord", "run_to_directory"]

RESULTS_NAME = "results.nc"
SUMMARY_NAME = "summary.json"
RUNNING = "running"  # summary status while a run is under way (or was killed)


@dataclass
class RunRecord:
    """What a run did.  ``status``: ``ok``, ``failed``, ``interrupted`` or ``invalid`` (the
    configuration was refused: by the memory limit or by the core)."""

    status: str
    message: str
    summary: dict[str, Any]
    summary_path: str
    results_path: str | None = None
    config_error: ConfigError | None = None   # set when status == "invalid"
    traceback: str = ""                       # an unexpected exception in the core
    warnings: list[dict[str, str]] = field(default_factory=list)


def _version() -> str:
    try:
        from pcsim import __version__
    except ImportError:
        return "unknown"
    return str(__version__)


def _text(path: str) -> str:
    """A path as UTF-8-safe text (undecodable bytes escaped), for the result files."""
    return os.fsdecode(path).encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")


def _contact_statistics(t: Any, signals: dict, cfg: Config) -> tuple[dict | None, str | None]:
    """The run's evaluation ([evaluation]: the busbar section, 20 Hz low-pass, indices,
    acceptance, spectral peaks) for the summary, or (None, reason); as study and sweep."""
    from pcsim.metrics.evaluation import summary_evaluation

    return summary_evaluation(t, signals, cfg)


def run_to_directory(cfg: Config, out: str, *, config_path: str, overrides: Any = (),
                     progress: Callable[[float, float], None] | None = None,
                     extra: dict[str, Any] | None = None) -> RunRecord:
    """Run ``cfg`` into directory ``out`` (created if missing): ``summary.json`` (status
    ``running`` first, then the final one) and ``results.nc``.

    ``progress(t, fraction)`` as for :func:`pcsim.model.simulate`; ``overrides`` (key, value
    pairs) and ``extra`` (more summary fields) are recorded in the summary.  A configuration
    over ``limits.max_memory_gb`` is refused before anything runs (status ``invalid``, the
    summary says why).  Never raises for a failing run; KeyboardInterrupt during the solve
    stops it with the samples so far (status ``interrupted``).
    """
    os.makedirs(out, exist_ok=True)
    summary_path = os.path.join(out, SUMMARY_NAME)
    results_path = os.path.join(out, RESULTS_NAME)
    warnings = [{"key": k, "message": m} for k, m in config_warnings(cfg)]
    summary: dict[str, Any] = {
        "status": RUNNING,
        "message": "started; a run that stays 'running' was killed before it finished",
        "pcsim_version": _version(),
        "config_path": _text(os.path.abspath(config_path)),
        "overrides": dict(overrides),
        "host": socket.gethostname(),
        "pid": os.getpid(),
        "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "wall_time_s": None,
        "results_file": None,
        "contact_force": None,
        "solver_stats": {},
        "warnings": warnings,
        **(extra or {}),
    }

    def finish(status: str, message: str, **more: Any) -> RunRecord:
        record_status = status
        if status == "invalid":  # recorded as a failed case: it is done, and says why
            status = "failed"
        summary.update(status=status, message=message, **more)
        write_summary(summary_path, summary)
        return RunRecord(record_status, message, summary, summary_path,
                         results_path if summary.get("results_file") else None,
                         warnings=warnings)

    try:  # the same refusal as `pcsim run` before it writes anything
        check_resources(cfg)
    except ConfigError as exc:
        rec = finish("invalid", f"refused before the run: {exc}")
        rec.config_error = exc
        return rec

    try:  # from the first 'running' summary on, a Ctrl-C always leaves 'interrupted'
        # A stale results file of an earlier run must never sit next to this run's summary.
        write_summary(summary_path, summary)
        if os.path.lexists(results_path):
            os.remove(results_path)
        return _run(cfg, summary, results_path, progress, finish)
    except KeyboardInterrupt:  # outside the solve (set-up, writing): no results kept
        return finish("interrupted", "interrupted before the run could write its results")


def _run(cfg: Config, summary: dict, results_path: str, progress: Any,
         finish: Callable[..., RunRecord]) -> RunRecord:
    try:
        # Lazy: the compiled core is only needed (and only loaded) to run.
        from pcsim.model import simulate
    except ImportError as exc:
        return finish("failed", f"simulation core not available: {exc}")

    started = time.perf_counter()
    try:
        res = simulate(cfg, progress=progress or (lambda t, f: None))
    except KeyboardInterrupt:
        return finish("interrupted", "interrupted before the core returned any results",
                      wall_time_s=time.perf_counter() - started)
    except ConfigError as exc:
        rec = finish("invalid", f"invalid configuration: {exc}",
                     wall_time_s=time.perf_counter() - started)
        rec.config_error = exc
        return rec
    except ValueError as exc:  # the core refused the configuration (std::invalid_argument)
        err = config_error_from_core(exc, cfg.source)
        rec = finish("invalid", f"invalid configuration: {err}",
                     wall_time_s=time.perf_counter() - started)
        rec.config_error = err
        return rec
    except MemoryError:
        return finish("failed", (f"out of memory (estimated need {estimate_memory(cfg).describe()}); "
                                 "use a smaller model or fewer output samples, or a lower "
                                 "limits.max_memory_gb to refuse such runs up front"),
                      wall_time_s=time.perf_counter() - started)
    except Exception as exc:  # a bug or unexpected failure in the core
        rec = finish("failed", f"simulate() raised {type(exc).__name__}: {exc}",
                     wall_time_s=time.perf_counter() - started)
        rec.traceback = traceback.format_exc()
        return rec

    status, message = res.status, str(res.message)
    if status not in STATUSES:
        status, message = "failed", f"core returned unknown status {status!r}: {message}"
    summary.update(wall_time_s=res.wall_time, solver_stats=dict(res.stats),
                   n_output_samples=len(res.time))
    events = getattr(res, "events", None)
    if events:
        summary["events"] = [list(e) for e in events]
    stats, reason = _contact_statistics(res.time, res.signals, cfg)
    summary["contact_force"] = stats
    if reason:
        summary["contact_force_error"] = reason

    signals, units = dict(res.signals), dict(res.units)
    long_names = dict(getattr(res, "descriptions", None) or {})
    states = getattr(res, "states", None)
    if states is not None:  # present when output.state = true
        signals["state"], units["state"] = states, "SI (per state component)"
        long_names["state"] = "full state vector"
    try:
        write_results(results_path, res.time, signals, units, long_names=long_names,
                      solver_stats=dict(res.stats), attrs={
            "status": status,
            "message": message,
            "config": cfg.to_toml(),
            "config_path": summary["config_path"],
            "pcsim_version": summary["pcsim_version"],
            "wall_time_s": float(res.wall_time),
        })
        summary["results_file"] = RESULTS_NAME
    except (ValueError, OSError) as exc:
        # The results are lost, so the run is not ok whatever the solver said.
        summary["results_error"] = f"could not write {_text(results_path)}: {exc}"
        if status == "ok":
            status, message = "failed", summary["results_error"]
    return finish(status, message)
