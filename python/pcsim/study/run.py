"""Running a study: a sweep over speed x model x seed on the case engine, plus its report."""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import time
from typing import Any, Callable

from pcsim.cases import Dask, Local, case_spec, run_cases
from pcsim.io import to_json_compatible, write_summary
from pcsim.io.outdir import claim_output

from .spec import Study, load_study

__all__ = ["evaluate_case_dir", "fingerprint", "run_study"]


def evaluate_case_dir(case_dir: str, values: dict) -> tuple[dict, str]:
    """Metrics of a finished case, evaluated as its config ``values`` (the case config as a
    dict) says in its [evaluation] section, or ({}, why not): the evaluation hook studies
    and sweeps hand to the case engine, run where the case ran (a local process or a Dask
    worker)."""
    from pcsim.io import read_results
    from pcsim.metrics.evaluation import uniform_grid

    from .evaluate import case_metrics

    try:
        t, signals, _, units = read_results(os.path.join(case_dir, "results.nc"),
                                            return_units=True)
        t, signals = uniform_grid(t, signals)
        m = case_metrics(t, signals, values, units)
    except (OSError, ValueError, KeyError) as exc:
        return {}, f"evaluation failed: {exc}"
    return m, ""


def _version() -> str:
    from pcsim import __version__

    return str(__version__)


def fingerprint(study: Study) -> str:
    """What makes two studies the same: their cases (each with its whole config, so also
    its [evaluation] section), not the worker count or the texts of the report, which is
    rewritten from the cases every time."""
    cases = [[c.id, c.config.to_dict()] for c in study.cases]
    text = json.dumps(to_json_compatible({"cases": cases}), sort_keys=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def run_study(study: Study | str, out: str, *, speeds=None, models=None, seeds=None,
              workers: int | None = None, scheduler: str | None = None, run: bool = True,
              plots: bool = True, overwrite: bool = False,
              progress: Callable[[float, str], None] | None = None) -> dict[str, Any]:
    """Run the selected cases of a study that ``out`` does not hold yet (the case engine
    :func:`pcsim.cases.run_cases`: local processes, or ``scheduler`` a Dask address), then
    write its tables, plots and report over every case ``out`` holds.

    ``out`` holding anything but this same study is refused
    (:class:`~pcsim.io.outdir.OutputDirError`) unless ``overwrite`` (cases whose
    configuration is unchanged are kept).  ``run=False`` only re-evaluates what ``out``
    holds.  Returns ``{"summary", "cases", "figures", "n_run", "n_done_before", "wall_s",
    "failed", "busy"}``.  KeyboardInterrupt: the queue is cancelled, finished cases are
    kept (the same command resumes), and the interrupt re-raised.
    """
    from .evaluate import aggregate, evaluate_case
    from .report import CASE_COLUMNS, SUMMARY_COLUMNS, write_csv, write_report

    if not isinstance(study, Study):
        study = load_study(study)
    started = time.perf_counter()
    out = os.path.abspath(out)
    fp = fingerprint(study)
    if run:
        claim_output(out, "study", fp, overwrite)
    else:  # re-evaluating: the directory stays claimed by the study that ran there
        with contextlib.suppress(OSError, ValueError, AttributeError):
            with open(os.path.join(out, "study.json"), encoding="utf-8") as fh:
                fp = json.load(fh).get("fingerprint", fp)
    os.makedirs(out, exist_ok=True)
    selected = study.select(speeds, models, seeds)
    workers = workers or study.params["workers"]
    config_path = os.path.abspath(study.source.removesuffix(" with overrides"))
    info: dict[str, Any] = {"pcsim_version": _version(), "study_config": config_path,
                            "fingerprint": fp, "workers": workers,
                            "backend": f"dask {scheduler}" if scheduler else "local"}
    ran: dict[str, dict] = {}
    fresh: dict[str, dict] = {}  # metrics of the cases run now, as their workers evaluated them
    evaluated: dict[str, dict] = {}  # case id -> its row, once evaluated
    drawn: dict[float, dict] = {}    # speed -> its figures, drawn while the last cases ran
    tried: set[float] = set()
    busy: list[str] = []

    def row(c) -> dict[str, Any]:
        if c.id not in evaluated:
            evaluated[c.id] = evaluate_case(study, c, os.path.join(out, "cases", c.id),
                                            fresh.get(c.id))
        return evaluated[c.id]

    def draw_early(speed: float) -> None:
        """A speed's figures before the run ends, on the core the last cases leave idle
        (drawn while every worker is busy, they would only slow the workers). A failure
        here is left to the drawing after the run (where it is reported), so that it never
        stops cases."""
        from .plots import plot_speed

        tried.add(speed)
        try:
            drawn[speed] = plot_speed(study, out, speed,
                                      [row(c) for c in study.cases if c.speed_kmh == speed])
        except Exception:  # noqa: BLE001 - drawn again, and reported, after the run
            pass

    n_before = 0
    if run and selected:
        write_summary(os.path.join(out, "study.json"), {**info, "state": "running",
                                                         "selected": [c.id for c in selected]})
        specs = [case_spec(c.id, c.config, os.path.join(out, "cases", c.id),
                           config_path=config_path, overrides=c.overrides, params={},
                           index=i) for i, c in enumerate(selected)]
        backend = Dask(scheduler) if scheduler else Local(workers)
        results = run_cases(specs, backend, evaluate=evaluate_case_dir, progress=progress)
        waiting = {}  # speed -> ids of its selected cases not back yet
        for c in selected:
            waiting.setdefault(c.speed_kmh, set()).add(c.id)
        speed_of = {c.id: c.speed_kmh for c in selected}
        left = len(specs)  # cases not back yet
        try:
            for r in results:
                if r.ran and r.summary is not None:
                    ran[r.spec["id"]] = {"status": r.summary.get("status"),
                                         "wall_s": r.summary.get("wall_time_s")}
                    fresh[r.spec["id"]] = r.metrics or {}
                elif r.summary is not None:
                    n_before += 1
                elif r.note.startswith("busy"):
                    busy.append(r.spec["id"])
                left -= 1
                if not busy or busy[-1] != r.spec["id"]:  # a busy case is another run's
                    waiting[speed_of[r.spec["id"]]].discard(r.spec["id"])
                if plots and 0 < left < workers:  # a worker has no case left: a core idles
                    for speed in [sp for sp, ids in waiting.items() if not ids and sp not in tried]:
                        draw_early(speed)
        except KeyboardInterrupt:
            write_summary(os.path.join(out, "study.json"), {
                **info, "state": "interrupted", "selected": [c.id for c in selected],
                "run": ran, "wall_s": time.perf_counter() - started})
            raise
        finally:
            results.close()
    run_wall = time.perf_counter() - started

    rows = [row(c) for c in study.cases]
    summary = aggregate(study, rows)
    write_csv(os.path.join(out, "summary.csv"), summary, SUMMARY_COLUMNS)
    write_csv(os.path.join(out, "cases.csv"), rows, CASE_COLUMNS)
    figures = {}
    if plots:
        from .plots import make_plots

        figures = make_plots(study, out, rows, summary, done=drawn)
    info.update(n_run=len(ran), wall_s=run_wall)
    write_report(os.path.join(out, "report.md"), study, summary, rows, figures, info)
    selected_ids = {c.id for c in selected} if run else set()
    failed = sorted(r["id"] for r in rows if r["status"] == "failed" and r["id"] in selected_ids)
    missing = sorted(r["id"] for r in rows if r["status"] in ("missing", "stale")
                     and r["id"] in selected_ids)
    write_summary(os.path.join(out, "study.json"), {
        **info, "state": "finished", "selected": sorted(selected_ids), "run": ran,
        "n_done_before": n_before, "failed": failed, "missing": missing,
        "busy": busy, "statuses": {r["id"]: r["status"] for r in rows},
        "total_wall_s": time.perf_counter() - started})
    return {"summary": summary, "cases": rows, "figures": figures, "n_run": len(ran),
            "n_done_before": n_before, "wall_s": run_wall, "failed": failed, "missing": missing, "busy": busy}
