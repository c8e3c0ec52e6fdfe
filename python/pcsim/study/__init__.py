"""Parameter studies: many cases of one base configuration, evaluated together.

``pcsim study CONFIG --out DIR`` (or :func:`run_study`) expands a study file
(:mod:`pcsim.config.study`) into cases (speed x model x seed), runs them in
parallel processes, each into ``DIR/cases/<id>/`` in the format of ``pcsim run``,
then evaluates every case found in ``DIR`` as ``pcsim run`` does (its config's
``[evaluation]``: the busbar section by position, the field's indices) and writes

* ``DIR/summary.csv``: one row per (speed, model), each metric's mean over the
  seeds and its spread (``<metric>_spread``, SD over the seeds), and each model against
  the first seed by seed (``<metric>_paired_diff`` / ``_ci95_low`` / ``_ci95_high`` /
  ``_n`` / ``_n_larger`` / ``_n_smaller``); every header carries its unit;
* ``DIR/cases.csv``: one row per case, with its status and message;
* ``DIR/plots/*.png|svg`` and ``DIR/report.md``;
* ``DIR/study.json``: what this invocation ran, with timings.

A run for part of the study (``--speed 40 --model rigid``) re-runs those cases only;
the tables cover every case present in ``DIR`` (older ones are checked to have been
run with the same configuration, else they are marked ``stale``).
"""

from __future__ import annotations

import os
import time
from typing import Any, Callable

from .spec import Case, Study, case_id, load_study

__all__ = ["Case", "Study", "case_id", "load_study", "run_study"]


def _version() -> str:
    from pcsim import __version__

    return str(__version__)


def run_study(study: Study | str, out: str, *, speeds=None, models=None, seeds=None,
              workers: int | None = None, run: bool = True, plots: bool = True,
              progress: Callable[[float, str], None] | None = None) -> dict[str, Any]:
    """Run (part of) a study into ``out`` and write its tables, plots and report.

    Returns ``{"summary": [...], "cases": [...], "figures": {...}, "n_run", "wall_s",
    "failed": [ids]}``.  ``run=False`` only re-evaluates what ``out`` holds.
    """
    from pcsim.io import write_summary

    from .evaluate import aggregate, evaluate_case
    from .report import CASE_COLUMNS, SUMMARY_COLUMNS, write_csv, write_report
    from .run import run_cases

    if not isinstance(study, Study):
        study = load_study(study)
    started = time.perf_counter()
    os.makedirs(out, exist_ok=True)
    selected = study.select(speeds, models, seeds)
    workers = workers or study.params["workers"]
    ran: dict[str, dict] = {}
    if run and selected:
        ran = run_cases(selected, out, study.source, workers, progress=progress)
    run_wall = time.perf_counter() - started

    rows = [evaluate_case(study, c, os.path.join(out, "cases", c.id)) for c in study.cases]
    summary = aggregate(study, rows)
    write_csv(os.path.join(out, "summary.csv"), summary, SUMMARY_COLUMNS)
    write_csv(os.path.join(out, "cases.csv"), rows, CASE_COLUMNS)
    figures = {}
    if plots:
        from .plots import make_plots

        figures = make_plots(study, out, rows, summary)
    info = {"pcsim_version": _version(), "n_run": len(ran), "wall_s": run_wall,
            "workers": workers}
    write_report(os.path.join(out, "report.md"), study, summary, rows, figures, info)
    failed = sorted(cid for cid, r in ran.items() if r.get("code"))
    failed += sorted(r["id"] for r in rows if r["status"] == "failed" and r["id"] in ran
                     and r["id"] not in failed)
    write_summary(os.path.join(out, "study.json"), {
        **info, "study_config": os.path.abspath(study.source),
        "selected": [c.id for c in selected] if run else [],
        "run": ran, "failed": failed,
        "statuses": {r["id"]: r["status"] for r in rows},
        "total_wall_s": time.perf_counter() - started})
    return {"summary": summary, "cases": rows, "figures": figures, "n_run": len(ran),
            "wall_s": run_wall, "failed": failed}
