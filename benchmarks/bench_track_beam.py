#!/usr/bin/env python3
"""Benchmark: the study case (examples/chongqing_line3.toml, rigid pantograph, free busbar
ends) on the rigid track beam against flexible girders (track_beam.model), one after the
other in one process on one core: unknowns, KLU's L + U, steps, wall time and their ratios,
and the contact-force SD of both (the flexible one's own figure, not an error). Nothing here
asserts on a timing.

    PYTHONPATH=build/python python benchmarks/bench_track_beam.py [--speed 80] [--t-end 3]
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--speed", type=float, default=80.0, help="km/h")
    ap.add_argument("--t-end", type=float, default=3.0, help="simulated s")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()

    from pcsim import model as M
    from pcsim.config import load_config

    base = load_config(REPO / "examples" / "chongqing_line3.toml").with_overrides({
        "load.speed_kmh": args.speed, "simulation.t_end": args.t_end, "track.seed": args.seed,
        "pantograph.model": "rigid", "busbar.left_end": "free", "busbar.right_end": "free"})
    rows = {}
    for beam in ("rigid", "flexible"):
        cfg = base.with_overrides({"track_beam.model": beam})
        t0 = time.perf_counter()
        res = M.simulate(cfg)
        wall = time.perf_counter() - t0
        if not res.ok:
            print(f"{beam}: {res.status}: {res.message}")
            return 1
        f = res.signals["contact_force"]
        rows[beam] = dict(unknowns=res.stats["n_unknowns"], lu_nnz=res.stats.get("lu_nnz", 0),
                          steps=res.stats["steps"], wall=wall, rtf=args.t_end / wall,
                          sd=float(np.std(f[res.time > 1.0])))
    print(f"study case, {args.speed:g} km/h, {args.t_end:g} s simulated, seed {args.seed}, one core")
    print(f"{'beam':>9} {'unknowns':>9} {'L+U nnz':>9} {'steps':>7} {'wall s':>8} {'sim/wall':>9}"
          f" {'SD N (t > 1 s)':>15}")
    for beam, r in rows.items():
        print(f"{beam:>9} {r['unknowns']:9d} {r['lu_nnz']:9d} {r['steps']:7d} {r['wall']:8.2f} "
              f"{r['rtf']:9.3f} {r['sd']:15.3f}")
    a, b = rows["rigid"], rows["flexible"]
    print(f"flexible / rigid: unknowns {b['unknowns'] / a['unknowns']:.2f}, L+U "
          f"{b['lu_nnz'] / max(a['lu_nnz'], 1):.2f}, steps {b['steps'] / a['steps']:.2f}, wall "
          f"{b['wall'] / a['wall']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
