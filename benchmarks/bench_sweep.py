#!/usr/bin/env python3
"""Benchmark: `pcsim sweep` throughput and per-case overhead.

A sweep of the coupled Chongqing line 3 model (examples/chongqing_line3.toml, shortened to
--spans spans and --t-end seconds) over speeds x seeds, run three ways into fresh
directories: local processes with 1 and with 2 workers, and a Dask distributed LocalCluster
(2 worker processes, 1 thread each, loopback; its start-up is timed apart). Prints the
throughput in cases per minute and the overhead per case: the sweep's wall time per case
(times the number of workers) minus the case's own simulation time (the core's wall time,
from its summary.json), and a single `pcsim run` of one case for comparison. Nothing here
asserts on a timing.

    PYTHONPATH=build/python python benchmarks/bench_sweep.py [--speeds 40 60 80] [--seeds 2]
        [--spans 3] [--t-end 1.0] [--json bench_sweep.json]
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"  # one core per case process (inherited by the workers)

import argparse
import json
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def sweep_text(speeds, seeds, spans, t_end) -> str:
    return f"""
[sweep]
base = {json.dumps(str(REPO / "examples" / "chongqing_line3.toml"))}
seeds = {{start = 1, stop = {seeds}}}

[sweep.axes]
"load.speed_kmh" = {json.dumps([float(s) for s in speeds])}

[simulation]
t_end = {t_end}

[busbar]
n_spans = {spans}

[load]
x0 = 0.0        # from the first support: a --t-end 1 s run then holds a whole 10 m span

[evaluation]    # (evaluated by whole spans: none left out of the short busbar)
exclude_start_spans = 0
exclude_end_spans = 0
spectrum_signal = "car_head_ay"
"""


def timed_sweep(path, out, **kw) -> dict:
    from pcsim.sweep import load_sweep, run_sweep

    sweep = load_sweep(path)
    t0 = time.perf_counter()
    res = run_sweep(sweep, out, **kw)
    wall = time.perf_counter() - t0
    core = [float(r["wall_time_s"]) for r in res["rows"] if r["status"] == "ok"]
    return {"n": len(res["rows"]), "n_ok": len(core), "wall_s": wall,
            "cases_per_min": 60.0 * len(res["rows"]) / wall, "core_mean_s": statistics.mean(core) if core else float("nan")}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--speeds", type=float, nargs="+", default=[40.0, 60.0, 80.0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--spans", type=int, default=3)
    ap.add_argument("--t-end", type=float, default=1.0)
    ap.add_argument("--no-dask", action="store_true")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        path = tmp / "sweep.toml"
        path.write_text(sweep_text(args.speeds, args.seeds, args.spans, args.t_end))
        n = len(args.speeds) * args.seeds

        # One case alone, as a user would run it: `pcsim run` (process start, import, run, write).
        from pcsim.sweep import load_sweep

        case = load_sweep(path).cases[0]
        (tmp / "one.toml").write_text(case.config.to_toml())
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, "-m", "pcsim", "run", str(tmp / "one.toml"),
                            "--out", str(tmp / "one"), "--quiet"], capture_output=True, text=True)
        alone_wall = time.perf_counter() - t0
        if p.returncode != 0:
            print(p.stderr, file=sys.stderr)
            return 1
        alone_core = json.loads((tmp / "one" / "summary.json").read_text())["wall_time_s"]

        runs = {}
        runs["local, 1 worker"] = (1, timed_sweep(path, tmp / "l1", workers=1))
        runs["local, 2 workers"] = (2, timed_sweep(path, tmp / "l2", workers=2))
        cluster_start = None
        if not args.no_dask:
            from distributed import LocalCluster

            t0 = time.perf_counter()
            with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                              dashboard_address=None, host="127.0.0.1") as cluster:
                cluster_start = time.perf_counter() - t0
                runs["Dask LocalCluster, 2 workers"] = (2, timed_sweep(
                    path, tmp / "dask", scheduler=cluster.scheduler_address))

    print(f"pcsim sweep benchmark: chongqing_line3, {args.spans} spans, t_end {args.t_end} s, "
          f"{n} cases ({len(args.speeds)} speeds x {args.seeds} seeds)")
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}; the machine is shared, figures vary between runs")
    print(f"one case alone: `pcsim run` {alone_wall:.2f} s wall (simulation {alone_core:.2f} s)")
    if cluster_start is not None:
        print(f"Dask LocalCluster start-up (not in the figures below): {cluster_start:.2f} s")
    print(f"{'backend':32s} {'wall s':>8s} {'cases/min':>10s} {'sim/case s':>11s} "
          f"{'overhead/case s':>16s}")
    figures = {"alone_wall_s": alone_wall, "alone_core_s": alone_core,
               "cluster_start_s": cluster_start, "n_cases": n, "runs": {}}
    for name, (w, r) in runs.items():
        overhead = r["wall_s"] * w / r["n"] - r["core_mean_s"]
        print(f"{name:32s} {r['wall_s']:8.2f} {r['cases_per_min']:10.1f} "
              f"{r['core_mean_s']:11.2f} {overhead:16.2f}"
              + ("" if r["n_ok"] == r["n"] else f"  ({r['n'] - r['n_ok']} not ok)"))
        figures["runs"][name] = {**r, "workers": w, "overhead_per_case_s": overhead}
    print("overhead/case = wall x workers / cases - simulation time of a case "
          "(process start-up, import, results and summary writing, evaluation, scheduling)")
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
