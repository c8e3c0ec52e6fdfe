#!/usr/bin/env python3
"""Benchmark: is the contact-force accuracy at the default solver settings independent of the
busbar's length? (issue 14, target 1)

Prints figures and errors; it is a benchmark, not a test (nothing here asserts).

Cases: the two-mass oscillator of examples/oscillator_multispan.toml (0.25 m elements,
supports every 10 m, pinned ends, 80 km/h from x0 = 0.5 m) on busbars of 100 m, 1 km and
10 km; the car of examples/chongqing_line3.toml's model (load.kind = 'vehicle', rigid-flexible
pantograph, Table 2 irregularity, seed 1) on the same busbar, 100 m, 1 km and 10 km (the
10 km one compared with the 1 km reference, see STAND_IN). Every case of
one model simulates the same motion over the same time (the oscillator 3 s, the car 1.5 s:
the first 67 m / 33 m of the line), so the lengths differ only in how many busbar unknowns
lie ahead of the contact, nearly all of them at rest: exactly what an RMS error norm divides
by. Statistics: the contact force's mean, SD, max and min over t >= 0.5 s on the 1 ms output
grid.

For each case it runs the defaults (solver.error_norm = 'block'), the same with
error_norm = 'rms' (IDA's own norm, pcsim's earlier default), and compares each with a
converged reference (rtol 1e-8, atol 1e-11), printing the signed relative error of each
statistic, the wall time, the real-time factor, the IDA steps and Newton iterations.

References are costly (the 10 km one ~20 min), so they are computed once and kept in
benchmarks/data/accuracy_reference.json with the settings, commit and wall time that made
them:

    PYTHONPATH=build/python python benchmarks/bench_accuracy.py                 # compare
    PYTHONPATH=build/python python benchmarks/bench_accuracy.py --cases oscillator-100
    PYTHONPATH=build/python python benchmarks/bench_accuracy.py --make-reference oscillator-100
    PYTHONPATH=build/python python benchmarks/bench_accuracy.py --check-reference oscillator-100

--check-reference re-runs a case 10x tighter (rtol 1e-9, atol 1e-12) and stores and prints
its distance from the reference: the reference's own error bound.

Every simulation runs in its own child process on one core with a wall-clock timeout.
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"  # one core, set before numpy is imported (also inherited by children)

import argparse
import json
import platform
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
CONFIG = REPO / "examples" / "oscillator_multispan.toml"
REFERENCE_FILE = HERE / "data" / "accuracy_reference.json"

T_SKIP = 0.5        # s, statistics over t >= T_SKIP
TARGET = 5e-3       # issue 14: each statistic within 0.5 % of the converged reference
STATS = ("mean", "std", "max", "min")
CASES = {
    "oscillator-100": ("oscillator", 100.0, 3.0),
    "oscillator-1000": ("oscillator", 1000.0, 3.0),
    "oscillator-10000": ("oscillator", 10000.0, 3.0),
    "car-100": ("car", 100.0, 1.5),
    "car-1000": ("car", 1000.0, 1.5),
    "car-10000": ("car", 10000.0, 1.5),
    # full crossings in the 14-span busbar window (busbar.window_spans; its cost per simulated
    # second does not depend on the length): issue 14's wall time per km from 1 to 10 km
    "window-1000": ("oscillator", 1000.0, 0.0, 14),
    "window-10000": ("oscillator", 10000.0, 0.0, 14),
    # the car's full 1 km crossing in the verified 60-span window (CAR_WINDOW; layers of
    # 10 spans at 25 1/s): issue 14's target 2 for the full model
    "car-window-1000": ("car", 1000.0, 0.0, 60),
}
# The 10 km car's reference run would take hours; its motion is the 1 km car's, and within
# the 1.5 s the busbar beyond 1 km does not act on the contact to the references' accuracy:
# the oscillator's own 1 km and 10 km references (same motion over 3 s) are printed beside
# it as the measure of that (they agree within 2e-8).
STAND_IN = {"car-10000": ("car-1000", ("oscillator-1000", "oscillator-10000"))}
REFERENCE = {"rtol": 1e-8, "atol": 1e-11}
TIGHTER = {"rtol": 1e-9, "atol": 1e-12}
VARIANTS = {"default": {}, "rms": {"error_norm": "rms"},
            # KLU on the whole first-order system (the default eliminates the kinematic rows
            # where that makes the solve cheaper: solver.kinematic_elimination)
            "whole-klu": {"kinematic_elimination": "off"},
            # the bodies' orientations weighed component by component (the earlier rule,
            # solver.rotation_tolerance)
            "component-rotations": {"rotation_tolerance": "component"},
            # the multibody settings before solver.rotation_tolerance, solver.step_hold and
            # atol_multiplier 1e-3: orientations component by component, IDA's own step hold
            # orientations against the quaternion's norm, IDA's own step hold
            "norm-no-hold": {"step_hold": 1.0},
            # the multibody models' earlier Newton tolerance of the reactions
            "multiplier-1e-4": {"atol_multiplier": 1e-4},
            "previous-multibody": {"rotation_tolerance": "component", "step_hold": 1.0,
                                   "atol_multiplier": 1e-4},
            # the FE busbar's rotations held to the deflection error they make, or to atol in
            # rad (solver.busbar_rotation_tolerance; the first is the default since
            # 2026-12-25, the second the rule before)
            "rotation-deflection": {"busbar_rotation_tolerance": "deflection"},
            "rotation-unit": {"busbar_rotation_tolerance": "unit"},
            # velocity-level unknowns held to atol x 2 pi f (solver.velocity_tolerance_hz;
            # the default is 100 Hz)
            "rate-1000": {"velocity_tolerance_hz": 1000.0},
            "modal-50-rate-1000": {"busbar.modal_cutoff_hz": 50.0, "velocity_tolerance_hz": 1000.0},
            "rate-1000-all": {"velocity_tolerance_hz": 1000.0, "modal_velocity_tolerance_hz": 1000.0},
            "modal-50-rate-1000-all": {"busbar.modal_cutoff_hz": 50.0, "velocity_tolerance_hz": 1000.0,
                                       "modal_velocity_tolerance_hz": 1000.0},
            # the busbar's modal form (busbar.modal_cutoff_hz) with the static correction
            "modal-100": {"busbar.modal_cutoff_hz": 100.0},
            "modal-200": {"busbar.modal_cutoff_hz": 200.0},
            "modal-200-o5": {"busbar.modal_cutoff_hz": 200.0, "max_order": 5},
            "modal-50": {"busbar.modal_cutoff_hz": 50.0},
            "modal-30": {"busbar.modal_cutoff_hz": 30.0},
            # the car cases at the oscillator file's atol, as they ran until 2026-12-25 (the
            # multibody default is 1e-9)
            "atol-1e-8": {"atol": 1e-8},
            "modal-50-atol-1e-8": {"busbar.modal_cutoff_hz": 50.0, "atol": 1e-8},
            "modal-50-atol-3e-8": {"busbar.modal_cutoff_hz": 50.0, "atol": 3e-8},
            "modal-50-atol-1e-7": {"busbar.modal_cutoff_hz": 50.0, "atol": 1e-7},
            "modal-30-atol-1e-7": {"busbar.modal_cutoff_hz": 30.0, "atol": 1e-7},
            # every dense coupling between modes in Newton's matrix (busbar.modal_jacobian)
            "modal-50-full": {"busbar.modal_cutoff_hz": 50.0, "busbar.modal_jacobian": "full"},
            # the whole-line cases in the 14-span window (an unbounded line, whose error
            # against the whole finite line's reference is then part of the error printed),
            # FE or modal (modes below 100 Hz)
            "window-14": {"busbar.window_spans": 14},
            "window-14-modal-100": {"busbar.window_spans": 14, "busbar.modal_cutoff_hz": 100.0},
            "window-30-modal-100": {"busbar.window_spans": 30, "busbar.modal_cutoff_hz": 100.0},
            "window-30-modal-50": {"busbar.window_spans": 30, "busbar.modal_cutoff_hz": 50.0},
            "window-30": {"busbar.window_spans": 30},
            "window-20-modal-100": {"busbar.window_spans": 20, "busbar.modal_cutoff_hz": 100.0},
            "window-24-modal-100": {"busbar.window_spans": 24, "busbar.modal_cutoff_hz": 100.0}}


def make_config(case: str, solver: dict):
    from pcsim.config import load_config

    model, length, t_end, window = (CASES[case] + (0,))[:4]
    base = load_config(str(CONFIG))
    over = {"busbar.n_spans": int(round(length / base["busbar.span_length"])),
            "busbar.probes": [], "simulation.t_end": t_end, "load.speed_kmh": 80.0,
            "busbar.window_spans": window}
    if model == "car":
        # solver.atol back to automatic (the multibody rule, 1e-9): the oscillator's file sets
        # 1e-8, which the car cases ran at until 2026-12-25 (README, Performance)
        over.update({"load.kind": "vehicle", "pantograph.model": "rigid-flexible",
                     "track.seed": 1, "solver.atol": 0.0})
        if window:  # the verified car window (README, Performance: the window under the car)
            over.update({"busbar.window_lag_spans": 24, "busbar.window_sponge_spans": 10,
                         "busbar.window_sponge_damping": 25.0})
    # a variant's keys: solver options, or dotted config keys (the busbar's modal form)
    over.update({(k if "." in k else f"solver.{k}"): v for k, v in solver.items()})
    return base.with_overrides(over)


def run_child(case: str, solver: dict) -> dict:
    """One simulation in this process (the child)."""
    import scipy.linalg  # noqa: F401  (imported before the timer, as bench_newmark's child
    import scipy.sparse.linalg  # noqa: F401  does: the modal form uses them)
    from pcsim.model import simulate

    cfg = make_config(case, solver)
    t0 = time.perf_counter()
    res = simulate(cfg)
    wall = time.perf_counter() - t0
    out = {"case": case, "solver": solver, "status": res.status, "message": res.message,
           "wall": wall, "stats": {k: v for k, v in res.stats.items()
                                   if isinstance(v, (int, float))},
           "t_end": float(res.time[-1]) if res.time.size else 0.0,
           "error_norm": cfg["solver.error_norm"], "rtol": cfg["solver.rtol"]}
    if "step_groups" in res.stats:  # --step-report
        out["step_groups"] = dict(res.stats["step_groups"])
        out["order_steps"] = list(res.stats["order_steps"])
    if res.ok:
        f = res.signals["contact_force"][res.time >= T_SKIP - 1e-12]
        out["force"] = {"mean": float(f.mean()), "std": float(f.std()),
                        "max": float(f.max()), "min": float(f.min()), "samples": int(f.size)}
    return out


def run(case: str, solver: dict, timeout: float) -> dict:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child",
           json.dumps({"case": case, "solver": solver})]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"case": case, "solver": solver, "status": "died",
                "message": f"timeout after {timeout:g} s"}
    if p.returncode != 0:
        return {"case": case, "solver": solver, "status": "died",
                "message": (p.stderr or p.stdout).strip().splitlines()[-1:]}
    return json.loads(p.stdout.strip().splitlines()[-1])


def errors(r: dict, ref: dict) -> dict:
    return {k: r["force"][k] / ref["force"][k] - 1.0 for k in STATS}


def git_commit() -> str:
    try:
        return subprocess.run(["git", "-C", str(REPO), "describe", "--always", "--dirty"],
                              capture_output=True, text=True).stdout.strip()
    except OSError:
        return "?"


def load_refs() -> dict:
    return json.loads(REFERENCE_FILE.read_text()) if REFERENCE_FILE.exists() else {}


def save_refs(refs: dict) -> None:
    REFERENCE_FILE.parent.mkdir(exist_ok=True)
    REFERENCE_FILE.write_text(json.dumps(refs, indent=1, sort_keys=True) + "\n")


def fmt_err(e: dict) -> str:
    return "  ".join(f"{k} {100 * e[k]:+.3f}%" for k in STATS)


def line(name: str, r: dict, ref: dict | None) -> str:
    if r.get("status") != "ok":
        return f"  {name:8s} {r.get('status')}: {r.get('message')}"
    st = r["stats"]
    sim = r["t_end"]
    s = (f"  {name:8s} wall {r['wall']:7.1f} s (core {st['wall_total']:6.1f} s, "
         f"{1e3 * st['wall_total'] / sim:.3g} ms per simulated s, "
         f"{sim / st['wall_total']:6.3g}x real time)  steps {st['steps']:6.0f}  "
         f"Newton/step {st['nonlinear_iterations'] / max(st['steps'], 1):.2f}  "
         f"err.test fails {st['error_test_failures']:.0f}")
    if "step_groups" in r:
        n = max(st["steps"], 1)
        top = list(r["step_groups"].items())[:3]
        s += ("\n           what sets the step: " +
              ", ".join(f"{g} {100 * c / n:.0f} %" for g, c in top) +
              "; steps at orders 1-5: " + " ".join(str(c) for c in r["order_steps"][1:]))
    if ref:
        e = errors(r, ref)
        worst = max(abs(v) for v in e.values())
        s += f"\n           error vs reference: {fmt_err(e)}   worst {100 * worst:.3f} % " \
             f"({'within' if worst <= TARGET else 'OUTSIDE'} the 0.5 % target)"
    return s


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--cases", default=",".join(CASES),
                    help="comma-separated subset of " + ", ".join(CASES))
    ap.add_argument("--make-reference", metavar="CASES",
                    help="compute and store the references of these cases (comma-separated)")
    ap.add_argument("--check-reference", metavar="CASES",
                    help="run these cases 10x tighter than the reference and store the gap")
    ap.add_argument("--variants", default=",".join(VARIANTS),
                    help="comma-separated subset of " + ", ".join(VARIANTS))
    ap.add_argument("--step-report", action="store_true",
                    help="run the variants with solver.step_report and print what sets the "
                         "step (the groups of unknowns with the largest local error "
                         "estimates, and the steps at each BDF order); costs about 1-2 %% "
                         "of the core time")
    ap.add_argument("--timeout", type=float, default=3600.0, help="per run, s")
    ap.add_argument("--json", help="write every figure to this file")
    a = ap.parse_args()
    if a.child:
        spec = json.loads(a.child)
        print(json.dumps(run_child(spec["case"], spec["solver"])))
        return 0

    def names(s: str) -> list[str]:
        out = [c for c in s.split(",") if c]
        bad = [c for c in out if c not in CASES]
        if bad:
            raise SystemExit(f"unknown case(s) {bad}; known: {', '.join(CASES)}")
        return out

    refs = load_refs()
    print(f"# bench_accuracy  {platform.node()}  {platform.processor() or platform.machine()}"
          f"  commit {git_commit()}  {time.strftime('%Y-%m-%d %H:%M:%S %Z')}")
    if a.make_reference or a.check_reference:
        for case in names(a.make_reference or ""):
            commit = git_commit()  # of the code the run starts with
            r = run(case, REFERENCE, a.timeout)
            print(line(case + " ref", r, None))
            if r.get("status") == "ok":
                r["commit"] = commit
                refs = load_refs()  # as stored now: another run may have added to it
                refs[case] = r  # a new reference: an older one's `tighter` check is stale
                save_refs(refs)
        for case in names(a.check_reference or ""):
            if case not in refs:
                raise SystemExit(f"{case}: no reference yet (--make-reference {case})")
            commit = git_commit()
            r = run(case, TIGHTER, a.timeout)
            print(line(case + " tight", r, refs[case]))
            if r.get("status") == "ok":
                refs = load_refs()
                refs[case] = {**refs[case], "tighter": {
                    "solver": TIGHTER, "force": r["force"], "wall": r["wall"], "commit": commit}}
                save_refs(refs)
        return 0

    results = []
    for case in names(a.cases):
        model, length, t_end = CASES[case][:3]
        ref = refs.get(case)
        stand_in = None
        if ref is None and case in STAND_IN and STAND_IN[case][0] in refs:
            stand_in, (short, long_) = STAND_IN[case]
            ref = refs[stand_in]
        span = f"{t_end:g} s simulated" if t_end > 0 else "full crossing"
        win = f" ({CASES[case][3]}-span window)" if len(CASES[case]) > 3 else ""
        print(f"\n{case}: {model} on {length:g} m of busbar{win}, {span}")
        if stand_in:
            lr = [refs.get(c) for c in (short, long_)]
            d = (max(abs(lr[1]["force"][k] / lr[0]["force"][k] - 1) for k in STATS)
                 if all(lr) else float("nan"))
            print(f"  reference: {stand_in}'s (same motion, the busbar beyond its length at "
                  f"rest; {short} and {long_}'s references differ by {d:.1e} at most)")
        if ref:
            gap = ref.get("tighter")
            print(f"  reference rtol {ref['solver']['rtol']:g} atol {ref['solver']['atol']:g} "
                  f"(norm '{ref['error_norm']}', commit {ref.get('commit', '?')}, "
                  f"{ref['wall']:.0f} s): " +
                  "  ".join(f"{k} {ref['force'][k]:.4f} N" for k in STATS))
            if gap:
                print("  its own error bound (vs rtol 1e-9, atol 1e-12): " +
                      fmt_err({k: ref['force'][k] / gap['force'][k] - 1 for k in STATS}))
        else:
            print(f"  no reference stored (--make-reference {case})")
        for v in a.variants.split(","):
            r = run(case, {**VARIANTS[v], **({"step_report": True} if a.step_report else {})},
                    a.timeout)
            r["variant"] = v
            results.append(r)
            print(line(v, r, ref), flush=True)
    if a.json:
        Path(a.json).write_text(json.dumps({"results": results, "references": refs}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
