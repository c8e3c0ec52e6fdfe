"""Running an identification: parameter sets as batches of study cases on the case engine
(:func:`pcsim.cases.run_cases`), the search of :mod:`.search`, and the outputs."""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from pcsim.cases import Dask, Local, case_spec, run_cases
from pcsim.io import to_json_compatible, write_summary
from pcsim.io.outdir import claim_output
from pcsim.study.run import evaluate_case_dir

from .search import Box, Search, identifiability
from .spec import Identification, load_identification

__all__ = ["run_identification", "fingerprint", "point_id"]


def point_id(values: dict[str, float]) -> str:
    """Stable name of a parameter set: 12 hex digits of the hash of its values (12
    significant digits, so a resumed search finds its runs)."""
    text = json.dumps({k: float(f"{v:.12g}") for k, v in sorted(values.items())},
                      sort_keys=True)
    return "p" + hashlib.sha256(text.encode("utf-8")).hexdigest()[:12]


def fingerprint(ident: Identification) -> str:
    """What makes two identifications the same: the base cases, the free parameters, the
    targets and the search settings (not the worker count or texts)."""
    keep = {k: v for k, v in ident.params.items() if k not in ("workers", "description", "discussion")}
    payload = {"params": keep,
               "cases": [[c.id, c.config.to_dict()] for c in ident.study.cases],
               "parameters": [p.__dict__ for p in ident.parameters],
               "targets": [[t.model, t.speed_kmh, t.metric, t.value, t.sigma]
                           for t in ident.targets]}
    text = json.dumps(to_json_compatible(payload), sort_keys=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


class Evaluator:
    """Full runs of parameter sets: every case each needs, one batch on the case engine."""

    def __init__(self, ident: Identification, out: str, backend: Any,
                 progress: Callable[[float, str], None] | None = None,
                 log: Callable[[str], None] = lambda text: None):
        self.ident, self.out, self.backend = ident, out, backend
        self.progress, self.log = progress, log
        self.cases_run = 0
        self.failures: list[str] = []

    def _failed(self, sid: str, why: str) -> None:
        self.failures.append(f"{sid}: {why}")
        self.log(f"case {sid} failed: {why}")

    def noise(self, x: np.ndarray) -> tuple[np.ndarray, int]:
        """Seed variance per target at ``x`` over the fit seeds and identify.noise_seeds."""
        seeds = self.ident.seeds + list(self.ident.params["noise_seeds"])
        (_, var), = self([x], np.ones(len(self.ident.targets), bool), seeds=seeds)
        return var, len(seeds)

    def __call__(self, xs: list[np.ndarray], mask: np.ndarray, seeds: list[int] | None = None
                 ) -> list[tuple[np.ndarray, np.ndarray]]:
        ident = self.ident
        seeds = list(seeds or ident.seeds)
        names = [p.key for p in ident.parameters]
        groups = [g for g in ident.groups
                  if any(m and t.group == g for m, t in zip(mask, ident.targets))]
        config_path = os.path.abspath(ident.study.source.removesuffix(" with overrides"))
        specs, where = [], {}
        for i, x in enumerate(xs):
            values = dict(zip(names, map(float, x)))
            pid = point_id(values)
            for cid, speed, model, seed, cfg, over in ident.case_configs(values, groups, seeds):
                sid = f"{pid}_{cid}"
                specs.append(case_spec(sid, cfg, os.path.join(self.out, "cases", pid, cid),
                                       config_path=config_path, overrides=over, params={},
                                       index=len(specs)))
                where[sid] = (i, speed, model, seed)
        metrics: dict[tuple, dict] = {}
        seen: set[str] = set()
        results = run_cases(specs, self.backend, evaluate=evaluate_case_dir,
                            progress=self.progress)
        try:
            for r in results:
                sid = r.spec["id"]
                seen.add(sid)
                s = r.summary
                if s is not None and s.get("status") == "ok":
                    metrics[where[sid]] = (s.get("case") or {}).get("metrics") or {}
                    self.cases_run += r.ran
                else:
                    self._failed(sid, (s or {}).get("message") or r.note or "no summary")
        finally:
            results.close()
        for sid in where:
            if sid not in seen:
                self._failed(sid, "not run")
        out = []
        for i in range(len(xs)):
            mean = np.full(len(ident.targets), math.nan)
            var = np.full(len(ident.targets), math.nan)
            for k, t in enumerate(ident.targets):
                if not mask[k]:
                    continue
                vals = [metrics.get((i, t.speed_kmh, t.model, s), {}).get(t.metric) for s in seeds]
                vals = [float(v) for v in vals if v is not None]
                if len(vals) == len(seeds) and all(math.isfinite(v) for v in vals):
                    mean[k] = float(np.mean(vals))
                    var[k] = float(np.var(vals, ddof=1)) if len(vals) > 1 else 0.0
            out.append((mean, var))
        return out



def run_identification(ident: Identification | str, out: str, *, workers: int | None = None,
                       scheduler: str | None = None, overwrite: bool = False,
                       plots: bool = True, preset: str | None = None,
                       progress: Callable[[float, str], None] | None = None,
                       log: Callable[[str], None] = lambda text: None) -> dict[str, Any]:
    """Run an identification into ``out`` (resuming what it holds of the same one) and
    write its tables, plots, preset (``out/identified.toml``, and also ``preset`` if given,
    its paths relative to where it is written) and report.  Returns the result dict (also in
    ``out/identify.json``).  KeyboardInterrupt: finished cases are kept, the same command
    resumes."""
    from .report import write_outputs

    if not isinstance(ident, Identification):
        ident = load_identification(ident)
    started = time.perf_counter()
    out = os.path.abspath(out)
    fp = fingerprint(ident)
    claim_output(out, "identify", fp, overwrite)
    os.makedirs(os.path.join(out, "cases"), exist_ok=True)
    info = {"identify_config": os.path.abspath(ident.source), "fingerprint": fp,
            "state": "running"}
    write_summary(os.path.join(out, "identify.json"), info)
    backend = Dask(scheduler) if scheduler else Local(workers or ident.params["workers"])
    lines: list[str] = []

    def say(text: str) -> None:
        lines.append(text)
        log(text)

    ev = Evaluator(ident, out, backend, progress, say)
    P = ident.parameters
    box = Box(np.array([p.lower for p in P]), np.array([p.upper for p in P]),
              np.array([p.scale == "log" for p in P]))
    T = ident.targets
    s = Search(box, np.array([t.value for t in T]), np.array([t.sigma for t in T]), ev,
               n_seeds=len(ident.seeds), target_runs=ident.params["target_runs"],
               initial_points=ident.params["initial_points"],
               iterations=ident.params["iterations"], tolerance=ident.params["tolerance"],
               fd_step=ident.params["fd_step"], seed=ident.params["optimizer_seed"],
               groups=[f"{t.speed_kmh:g} km/h" for t in T], log=say,
               noise=ev.noise if ident.params["noise_seeds"] else None)
    try:
        s.design()
        say(f"design: {len(s.runs)} parameter sets, best objective {s.best().objective:.4g}")
        best = s.search()
        J, _ = s.sensitivities(best)
        folds = s.cross_validate() if ident.params["cross_validate"] else []
    except KeyboardInterrupt:
        write_summary(os.path.join(out, "identify.json"), {**info, "state": "interrupted",
                                                           "runs": len(s.runs)})
        raise
    except RuntimeError as exc:
        write_summary(os.path.join(out, "identify.json"), {**info, "state": "failed",
                                                           "message": str(exc),
                                                           "failures": ev.failures[:50]})
        raise
    J_z = J / s.scale[:, None]
    ok_rows = np.all(np.isfinite(J_z), axis=1)
    ida = identifiability(J_z[ok_rows], box, best.u, [p.key for p in P], dof=s.noise_dof)
    result = {"ident": ident, "search": s, "best": best, "J": J, "J_z": J_z,
              "identifiability": ida, "folds": folds, "evaluator": ev, "log": lines,
              "wall_s": time.perf_counter() - started}
    summary = write_outputs(out, result, plots=plots, preset=preset)
    write_summary(os.path.join(out, "identify.json"), {
        **info, "state": "finished", "cases_run": ev.cases_run, "runs": len(s.runs),
        "wall_s": time.perf_counter() - started, "failures": ev.failures[:50], **summary})
    result["summary"] = summary
    return result
