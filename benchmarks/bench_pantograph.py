#!/usr/bin/env python3
"""Benchmark: the multibody pantograph (rigid-flexible and rigid) and, for comparison, the
two-mass oscillator on 1 km of busbar at 80 km/h (issue 3).

Prints figures; it is a benchmark, not a test (nothing here asserts on a timing).

The busbar is that of examples/oscillator_multispan.toml (0.25 m Hermite elements, elastic
supports every 10 m, pinned ends) lengthened to --length m (default 1000); the three loads
start at x0 = 0.5 m and run at 80 km/h: load.kind = 'pantograph' with pantograph.model =
'rigid-flexible' and 'rigid' (schema defaults otherwise, spring preload calibrated), and the
file's own oscillator. A full 1 km crossing is 45 s of simulated time; by default each case
runs --t-end (5 s) of it, and the output says SHORTENED and gives the full crossing's wall
time extrapolated from the run (fixed cost + time-proportional cost x crossing / t_end).
--t-end 0 runs the full crossing.

For each case: simulated time, wall time (of simulate(): model set-up, preload calibration
for the pantograph, static equilibrium, integration, output), real-time factor (simulated s
/ wall s; > 1 is faster than real time), unknowns, Jacobian nonzeros, IDA steps, residual
and Jacobian evaluations, and the cost split from result.stats: wall_residual,
wall_jacobian, wall_linear_setup (KLU factorization), wall_linear_solve, the rest of the
core's wall_total, the static solve and the Python side (calibration, build, output).

Every simulation runs in a child process with a wall-clock timeout and an address-space
cap, on one core (OMP_NUM_THREADS = OPENBLAS_NUM_THREADS = 1 before numpy is imported).

    PYTHONPATH=build/python python benchmarks/bench_pantograph.py
    PYTHONPATH=build/python python benchmarks/bench_pantograph.py --t-end 2 --json bench.json
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"  # one core, set before numpy is imported (also inherited by children)

import argparse
import json
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
CONFIG = REPO / "examples" / "oscillator_multispan.toml"
# "car+rigid-flexible": the whole coupled model of the study (issue 4's benchmark): the car
# of examples/chongqing_line3.toml (Table 2 irregularity, seed 1) carrying the rigid-flexible
# pantograph on the same busbar
CASES = ("rigid-flexible", "rigid", "oscillator", "car+rigid-flexible")
SPLIT = ("wall_residual", "wall_jacobian", "wall_linear_setup", "wall_linear_solve")


def make_config(case: str, length: float, t_end: float):
    from pcsim.config import load_config

    base = load_config(str(CONFIG))
    span = base["busbar.span_length"]
    n_spans = int(round(length / span))
    if abs(n_spans * span - length) > 1e-9 * length:
        raise SystemExit(f"length {length} m is not a whole number of {span} m spans")
    over = {"busbar.n_spans": n_spans, "busbar.probes": [], "simulation.t_end": float(t_end),
            "load.speed_kmh": 80.0}
    if case == "car+rigid-flexible":
        over.update({"load.kind": "vehicle", "pantograph.model": "rigid-flexible",
                     "track.seed": 1})
    elif case != "oscillator":
        over.update({"load.kind": "pantograph", "pantograph.model": case})
    return base.with_overrides(over)


def crossing_time(cfg) -> float:
    return (cfg.busbar_length - cfg["load.x0"]) / cfg["load.speed"]


def run_one(case: str, length: float, t_end: float) -> dict:
    """One run in this process (called in the child)."""
    import numpy as np

    from pcsim.model import simulate

    cfg = make_config(case, length, t_end)
    res = simulate(cfg)
    st = {k: (float(v) if isinstance(v, (int, float)) else v) for k, v in res.stats.items()}
    f = res.signals.get("contact_force", np.zeros(0))
    m = res.time >= 0.5
    force = ({"mean": float(f[m].mean()), "std": float(f[m].std()), "max": float(f[m].max()),
              "min": float(f[m].min())} if m.any() else None)
    return {"case": case, "length": length, "status": res.status, "message": res.message,
            "t_end": float(res.time[-1]) if res.time.size else 0.0,
            "crossing": crossing_time(cfg), "wall": res.wall_time, "stats": st, "force": force}


def _worker(spec: dict) -> None:
    for k in range(4):  # wait for a rebuild in progress (a half-written module)
        try:
            import pcsim._core  # noqa: F401
            break
        except ImportError:
            if k == 3:
                raise
            time.sleep(30)
    Path(spec["out"]).write_text(json.dumps(run_one(spec["case"], spec["length"], spec["t_end"])))


def run_case(args, case: str) -> dict:
    with tempfile.TemporaryDirectory() as d:
        spec = {"case": case, "length": args.length, "t_end": args.t_end,
                "out": str(Path(d) / "out.json")}
        cap = int(args.mem_limit_gb * 2**30)

        def limit():  # runs in the child only
            resource.setrlimit(resource.RLIMIT_AS, (cap, cap))

        t0 = time.perf_counter()
        try:
            p = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--_worker",
                                json.dumps(spec)], preexec_fn=limit, capture_output=True,
                               text=True, timeout=args.case_timeout)
            if p.returncode == 0 and Path(spec["out"]).exists():
                return json.loads(Path(spec["out"]).read_text())
            err = p.stderr.strip().splitlines()
            why = f"child exited with code {p.returncode}" + (f": {err[-1]}" if err else "")
        except subprocess.TimeoutExpired:
            why = f"timed out after {args.case_timeout:.0f} s (killed)"
        return {"case": case, "length": args.length, "status": "died", "message": why,
                "wall": time.perf_counter() - t0}


def report(r: dict) -> None:
    print(f"\n{r['case']}, {r['length']:g} m at 80 km/h:")
    if r["status"] != "ok":
        print(f"  status {r['status']}: {r['message']}")
        if r["status"] == "died":
            return
    st, T, wall = r["stats"], r["t_end"], r["wall"]
    short = T < r["crossing"] - 1e-6
    print(f"  simulated {T:.4g} s" + (f" (SHORTENED: {T:.4g} s of the {r['crossing']:.4g} s "
                                      f"crossing)" if short else " (full crossing)")
          + f", wall {wall:.3g} s, real-time factor {T / wall:.3g} (simulated / wall)")
    print(f"  unknowns {int(st['n_unknowns'])}, Jacobian nonzeros {int(st['jacobian_nnz'])}, "
          f"IDA steps {int(st['steps'])}, residual evaluations {int(st['residual_evals'])}, "
          f"Jacobian evaluations {int(st['jacobian_evals'])}, KLU factorizations "
          f"{int(st['klu_numeric'])}, Newton failures {int(st['nonlinear_failures'])}, "
          f"error-test failures {int(st['error_test_failures'])}")
    core = st["wall_total"]
    parts = [(k.replace("wall_", ""), st[k]) for k in SPLIT]
    rest = core - sum(v for _, v in parts)
    print("  core wall_total {:.3g} s = ".format(core)
          + ", ".join(f"{n} {v:.3g} s ({100 * v / core:.0f} %)" for n, v in parts)
          + f", other (IDA, outputs) {rest:.3g} s ({100 * rest / core:.0f} %)")
    outside = wall - core
    extra = (f"; preload calibration {int(st['calibration_solves'])} static solves"
             if "calibration_solves" in st else "")
    print(f"  static equilibrium {st.get('wall_static', 0.0):.3g} s (inside wall_total); outside "
          f"the core (build, calibration, output) {outside:.3g} s{extra}")
    if r.get("force"):
        f = r["force"]
        print(f"  contact force (t >= 0.5 s): mean {f['mean']:.3f} N, std {f['std']:.3f} N, "
              f"max {f['max']:.3f} N, min {f['min']:.3f} N")
    if short and r["status"] == "ok":
        fixed = outside + st.get("wall_static", 0.0)
        rate = (wall - fixed) / T
        print(f"  EXTRAPOLATION: full crossing about {fixed + rate * r['crossing']:.3g} s wall "
              f"(fixed {fixed:.3g} s + {rate:.3g} s per simulated s x {r['crossing']:.4g} s)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--length", type=float, default=1000.0, help="busbar length, m")
    ap.add_argument("--t-end", type=float, default=5.0,
                    help="simulated time per case, s (0 = the full crossing)")
    ap.add_argument("--cases", default=",".join(CASES), help=f"subset of {','.join(CASES)}")
    ap.add_argument("--case-timeout", type=float, default=900.0)
    ap.add_argument("--mem-limit-gb", type=float, default=4.0)
    ap.add_argument("--json", default=None)
    ap.add_argument("--_worker", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args._worker:
        _worker(json.loads(args._worker))
        return 0
    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    for c in cases:
        if c not in CASES:
            raise SystemExit(f"--cases: unknown case {c!r}; choose from {CASES}")
    print(f"pcsim pantograph benchmark: {args.length:g} m busbar ({CONFIG.name}), 80 km/h, "
          f"t_end {args.t_end:g} s" + (" (full crossing)" if args.t_end == 0 else ""))
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, one "
          f"used per case; Python {platform.python_version()}")
    out = []
    for c in cases:
        r = run_case(args, c)
        report(r)
        out.append(r)
    ok = {r["case"]: r for r in out if r["status"] == "ok"}
    if "oscillator" in ok:
        base = ok["oscillator"]
        print("\nwall time per simulated second, relative to the oscillator:")
        for c, r in ok.items():
            rate = r["wall"] / r["t_end"]
            print(f"  {c:>15}: {rate:.3g} s/s ({rate / (base['wall'] / base['t_end']):.2f}x)")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
