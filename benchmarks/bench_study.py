#!/usr/bin/env python3
"""Benchmark: the four-speed study (examples/four_speeds.toml) end to end.

Prints the study's wall time (running the cases, then evaluation, plots and report) and,
per case, the simulated time, the run's wall time and its real-time factor (simulated
time / wall time, as everywhere in pcsim; > 1 is faster than real time). Nothing here asserts on a timing.

    PYTHONPATH=build/python python benchmarks/bench_study.py [--workers 2] [--seeds 1]
        [--config examples/four_speeds.toml] [--out DIR] [--json bench_study.json]
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"  # one core per case process (inherited by the workers)

import argparse
import json
import platform
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default=str(REPO / "examples" / "four_speeds.toml"))
    ap.add_argument("--workers", type=int, default=None, help="default: study.workers")
    ap.add_argument("--seeds", type=int, default=None,
                    help="use only the first N seeds (default: all)")
    ap.add_argument("--out", default=None, help="default: a temporary directory")
    ap.add_argument("--json", default=None, help="also write the figures as JSON")
    args = ap.parse_args()

    from pcsim.io import read_results
    from pcsim.study import load_study, run_study

    study = load_study(args.config)
    seeds = study.params["seeds"][: args.seeds] if args.seeds else None
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or tmp
        t0 = time.perf_counter()
        res = run_study(study, out, seeds=seeds, workers=args.workers)
        total = time.perf_counter() - t0
        rows = []
        for r in res["cases"]:
            if r["status"] == "missing":
                continue
            t, _, _ = read_results(os.path.join(out, r["results_file"]))
            sim = float(t[-1] - t[0])
            rows.append({"id": r["id"], "status": r["status"], "simulated_s": sim,
                         "wall_s": r["wall_time_s"], "rtf": sim / r["wall_time_s"],
                         "steps": r["steps"]})
    workers = args.workers or study.params["workers"]
    print(f"pcsim study benchmark: {args.config}")
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; "
          f"workers {workers}")
    print(f"{'case':>26} {'status':>7} {'sim s':>7} {'wall s':>7} {'RTF':>6} {'steps':>7}")
    for r in rows:
        print(f"{r['id']:>26} {r['status']:>7} {r['simulated_s']:7.2f} {r['wall_s']:7.2f} "
              f"{r['rtf']:6.3f} {int(r['steps']):7d}")
    sim_sum = sum(r["simulated_s"] for r in rows)
    wall_sum = sum(r["wall_s"] for r in rows)
    print(f"\n{len(rows)} cases: {sim_sum:.1f} s simulated, {wall_sum:.1f} s of run wall time "
          f"(real-time factor {sim_sum / wall_sum:.3g})")
    print(f"study wall time: {total:.1f} s (running {res['wall_s']:.1f} s, evaluation, "
          f"plots and report {total - res['wall_s']:.1f} s); parallel speed-up "
          f"{wall_sum / res['wall_s']:.2f} on {workers} worker(s)")
    if args.json:
        Path(args.json).write_text(json.dumps({"cases": rows, "study_wall_s": total,
                                               "run_wall_s": res["wall_s"],
                                               "workers": workers}, indent=2))
    return 0 if not res["failed"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
