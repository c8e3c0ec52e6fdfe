#!/usr/bin/env python3
"""Benchmark: the multibody models' solver settings (issue 14, targets 2 and 4) measured side by
side against a converged reference, at the study's own evaluation.

Prints figures and errors; it is a benchmark, not a test (nothing here asserts).

Cases: the car of examples/chongqing_line3.toml (Table 2 irregularity, seed 1) on 6 spans
(60 m) of busbar, the rigid and the rigid-flexible pantograph, at 20 and 80 km/h, full
crossings. Statistics: the study's evaluation ([evaluation]: by position over the section
without the first and last span, 20 Hz low-pass), mean, SD, max and min of the contact force,
and the mid-band peak of the head-acceleration spectrum.

Settings compared (each one run of simulate(), the core's own wall time and statistics):
  fresh      the defaults with a fresh Jacobian at every linear setup (pcsim before the
             Jacobian reuse)
  default    pcsim's defaults (solver.options: atol 1e-9, partials kept for up to 1 000 steps)
  reuse-50, reuse-200, reuse-10000   partials kept for up to 50 (the default before
             2026-12-24), 200 or 10 000 steps (or until Newton slows down)
  atol-3e-9  the defaults with atol 3e-9 (measured, not taken: a flexible pendulum's
             deflection is then 1.7 % off the elastica instead of 0.57 %)
  atol-1e-8  the defaults with atol 1e-8
  order-3, order-5   the defaults with BDF orders up to 3 or 5 (the multibody default is 2)
  rotation-deflection, rotation-unit   the FE busbar's rotations held to the deflection
             error they make (solver.busbar_rotation_tolerance = 'deflection': atol /
             (4/27 l); the default since 2026-12-25) or to atol in rad (the rule before)
  rate-300, rate-1000   velocity-level unknowns held to atol x 2 pi f with f = 300 or 1000 Hz
             (solver.velocity_tolerance_hz; -all: the flexible links' modal rates too,
             solver.modal_velocity_tolerance_hz; the defaults are 100 Hz)
  modal-100  the busbar's modal form (busbar.modal_cutoff_hz = 100), modes below 100 Hz plus
             the static correction; -o5 with BDF orders up to 5
against a reference at BDF order 5, rtol 1e-8, atol 1e-10, Jacobian reuse off, kept in
benchmarks/data/car_solver_reference.json with the commit and wall time that made it
(--make-reference; --check-reference re-runs one 10x tighter and prints the distance).

    PYTHONPATH=build/python python benchmarks/bench_car_solver.py
    PYTHONPATH=build/python python benchmarks/bench_car_solver.py --cases rigid-20 --settings default
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"  # one core, set before numpy is imported

import argparse
import json
import platform
import subprocess
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
CONFIG = REPO / "examples" / "chongqing_line3.toml"
REFERENCE_FILE = HERE / "data" / "car_solver_reference.json"
STATS = ("mean", "std", "max", "min")
CASES = {f"{m}-{v}": (m, v) for m in ("rigid", "rigid-flexible") for v in (20, 80)}
REFERENCE = {"max_order": 5, "rtol": 1e-8, "atol": 1e-10, "jacobian_reuse_steps": 0}
TIGHTER = {"max_order": 5, "rtol": 1e-9, "atol": 1e-11, "jacobian_reuse_steps": 0}
SETTINGS = {
    "fresh": {"jacobian_reuse_steps": 0},
    "default": {},
    "reuse-50": {"jacobian_reuse_steps": 50},
    "reuse-200": {"jacobian_reuse_steps": 200},
    "reuse-10000": {"jacobian_reuse_steps": 10000},
    "atol-3e-9": {"atol": 3e-9},
    "atol-1e-8": {"atol": 1e-8},
    "order-3": {"max_order": 3},
    "order-5": {"max_order": 5},
    "order-3-atol-3e-9": {"max_order": 3, "atol": 3e-9},
    "order-3-atol-1e-8": {"max_order": 3, "atol": 1e-8},
    "rotation-deflection": {"lever_tolerances": True},
    "rotation-unit": {"lever_tolerances": False},
    "rate-300": {"solver.velocity_tolerance_hz": 300.0},
    "rate-1000": {"solver.velocity_tolerance_hz": 1000.0},
    "rate-1000-all": {"solver.velocity_tolerance_hz": 1000.0,
                      "solver.modal_velocity_tolerance_hz": 1000.0},
    "modal-100": {"busbar.modal_cutoff_hz": 100.0},
    "modal-100-o5": {"busbar.modal_cutoff_hz": 100.0, "max_order": 5},
}


def run(case: str, options: dict) -> dict:
    from pcsim.config import load_config
    from pcsim.metrics.evaluation import evaluate_run
    from pcsim.model import simulate, solver_options

    kind, speed = CASES[case]
    model_keys = {k: v for k, v in options.items() if "." in k}  # dotted: config keys
    cfg = load_config(str(CONFIG), overrides={"pantograph.model": kind, "load.speed_kmh": speed,
                                              "busbar.n_spans": 6, **model_keys})
    o = solver_options(cfg)
    for k, v in options.items():
        if k not in model_keys:
            setattr(o, k, v)
    t0 = time.perf_counter()
    r = simulate(cfg, options=o)
    wall = time.perf_counter() - t0
    if not r.ok:
        return {"status": r.status, "message": r.message}
    q = evaluate_run(r.time, r.signals, cfg)
    s = r.stats
    return {"status": "ok", "simulated_s": float(r.time[-1]), "wall_s": wall,
            "core_s": s["wall_total"], "jacobian_s": s["wall_jacobian"], "steps": s["steps"],
            "jacobian_evals": s["jacobian_evals"], "jacobian_fresh": s["jacobian_fresh"],
            "newton_per_step": s["nonlinear_iterations"] / s["steps"],
            "atol": o.atol, "reuse": o.jacobian_reuse_steps,
            "stats": {k: q[k] for k in STATS}, "mid_peak_hz": q["mid_peak_hz"]}


def commit() -> str:
    try:
        return subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def load_refs() -> dict:
    return json.loads(REFERENCE_FILE.read_text()) if REFERENCE_FILE.exists() else {}


def errors(r: dict, ref: dict) -> dict:
    return {k: r["stats"][k] / ref["stats"][k] - 1 for k in STATS}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", nargs="*", default=list(CASES), choices=list(CASES))
    ap.add_argument("--settings", nargs="*", default=list(SETTINGS), choices=list(SETTINGS))
    ap.add_argument("--make-reference", action="store_true")
    ap.add_argument("--check-reference", action="store_true")
    a = ap.parse_args()
    refs = load_refs()
    print(f"# {time.strftime('%Y-%m-%d %H:%M')} commit {commit()} on {platform.node()}, "
          f"load average {os.getloadavg()[0]:.1f}")
    if a.make_reference or a.check_reference:
        for case in a.cases:
            if a.make_reference:
                refs[case] = {**run(case, REFERENCE), "settings": REFERENCE, "commit": commit()}
                print(case, "reference:", json.dumps(refs[case]))
            if a.check_reference:
                t = run(case, TIGHTER)
                e = errors(refs[case], t)
                refs[case]["own_error"] = max(abs(v) for v in e.values())
                print(case, "reference vs 10x tighter:", {k: f"{v:+.2e}" for k, v in e.items()})
        REFERENCE_FILE.parent.mkdir(exist_ok=True)
        REFERENCE_FILE.write_text(json.dumps(refs, indent=1) + "\n")
        return
    print("| case | settings | atol | reuse | steps | Jacobians (fresh) | Newton/step | core s | "
          "x real time | worst error | mean | SD | max | min | mid peak Hz |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for case in a.cases:
        ref = refs.get(case)
        base = None
        for name in a.settings:
            r = run(case, SETTINGS[name])
            if r["status"] != "ok":
                print(f"| {case} | {name} | failed: {r['message']} |")
                continue
            base = base or r
            e = errors(r, ref) if ref else None
            worst = f"{100 * max(abs(v) for v in e.values()):.3f} %" if e else "no reference"
            cells = [f"{100 * e[k]:+.3f} %" for k in STATS] if e else ["-"] * 4
            print(f"| {case} | {name} | {r['atol']:.0e} | {r['reuse']} | {r['steps']} | "
                  f"{r['jacobian_evals']} ({r['jacobian_fresh']}) | {r['newton_per_step']:.3f} | "
                  f"{r['core_s']:.2f} ({r['core_s'] / base['core_s']:.2f}x) | "
                  f"{r['simulated_s'] / r['core_s']:.2f} | {worst} | " + " | ".join(cells) +
                  f" | {r['mid_peak_hz']:.3f} |", flush=True)


if __name__ == "__main__":
    main()
