#!/usr/bin/env python3
"""Benchmark: pcsim against the honest competitor, a plain NumPy/SciPy Newmark (issue 14,
target 3), side by side in one run, both against bench_accuracy.py's converged references.

Prints figures and ratios; it is a benchmark, not a test (nothing here asserts).

The competitor is what a careful user would write for the busbar + two-mass oscillator of
examples/oscillator_multispan.toml: the same consistent-mass Hermite FE matrices
(bench_busbar.ScipyBusbarModel, checked there against pcsim's own), Newmark's average
acceleration rule (beta 1/4, gamma 1/2: unconditionally stable, second order, no numerical
damping) with a fixed step h, the effective matrix K + M / (beta h^2) + gamma C / (beta h)
of the busbar and the oscillator factorized once (banded Cholesky, LAPACK through scipy),
and the moving penalty
contact k_c b b^T (b: the Hermite shape vector under x_c(t) and the strip mass) applied as a
rank-one Sherman-Morrison update: two triangular solves per step. The contact state is
predicted from the previous step and corrected in the same step if the gap changed sign.
It starts from the same static equilibrium, samples the contact force every 1 ms, and its
h ladder (1, 0.5, 0.25, 0.125 ms) shows its convergence; its accuracy is measured against the
same references as pcsim's.

    PYTHONPATH=build/python python benchmarks/bench_newmark.py                  # 100 m, 1 km
    PYTHONPATH=build/python python benchmarks/bench_newmark.py --cases oscillator-100
    PYTHONPATH=build/python python benchmarks/bench_newmark.py --cases oscillator-100 --variant modal-100
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"  # one core, set before numpy is imported

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import bench_accuracy as acc  # noqa: E402  (cases, references, the pcsim runs)

STEPS_MS = (1.0, 0.5, 0.25, 0.125)  # Newmark steps tried, ms


def newmark(case: str, h: float) -> dict:
    """One Newmark run of an oscillator case with step h (s); in this process."""
    import scipy.sparse as sp
    from scipy.linalg import cholesky_banded
    from scipy.linalg.lapack import dpbtrs

    from bench_busbar import ScipyBusbarModel

    t_wall = time.perf_counter()
    cfg = acc.make_config(case, {})
    bm = ScipyBusbarModel(cfg.to_dict())
    T = acc.CASES[case][2]
    dt_out = cfg["simulation.output_interval"]
    every = int(round(dt_out / h))
    if abs(every * h - dt_out) > 1e-12:
        raise SystemExit(f"h = {h} s does not divide the output interval {dt_out} s")
    nf = bm.nf
    n = nf + 2  # q = [Y, y0, y1]
    iy0, iy1 = nf, nf + 1
    Mo = sp.csc_matrix(np.diag([bm.m0, bm.m1]))
    Ko = sp.csc_matrix(np.array([[bm.k0 + bm.k1, -bm.k1], [-bm.k1, bm.k1]]))
    Co = sp.csc_matrix(np.array([[bm.c0 + bm.c1, -bm.c1], [-bm.c1, bm.c1]]))
    M = sp.block_diag([bm.M, Mo], format="csr")
    K = sp.block_diag([bm.K, Ko], format="csr")
    C = sp.block_diag([bm.C, Co], format="csr")
    f = np.zeros(n)
    f[iy0], f[iy1] = bm.fs0, bm.fs1
    beta, gamma = 0.25, 0.5
    a0, a1 = 1 / (beta * h * h), gamma / (beta * h)
    a2, a3 = 1 / (beta * h), 1 / (2 * beta) - 1
    a4, a5 = gamma / beta - 1, h * (gamma / (2 * beta) - 1)
    # the one factorization: K0 is symmetric positive definite and banded (Hermite elements
    # couple neighbouring nodes; the oscillator's 2 x 2 block is uncoupled until the contact),
    # so LAPACK's banded Cholesky; its solve (dpbtrs) measured 6x faster than SuperLU's here
    K0 = (K + a0 * M + a1 * C).tocsc()
    coo = K0.tocoo()
    bw = int(np.max(np.abs(coo.col - coo.row)))
    ab = np.zeros((bw + 1, n))
    for d in range(bw + 1):
        ab[bw - d, d:] = K0.diagonal(d)
    cb = cholesky_banded(ab)

    def solve(rhs):
        x, info = dpbtrs(cb, rhs)
        if info != 0:
            raise RuntimeError(f"dpbtrs failed: info {info}")
        return x

    kc, gap0 = bm.kc, bm.gap0

    z0 = bm.static_state()
    q = np.concatenate([z0[:nf], [z0[bm.iy0], z0[bm.iy1]]])
    v = np.zeros(n)
    acc_ = np.zeros(n)  # static equilibrium: at rest
    nsteps = int(round(T / h))
    out_t, out_f = [0.0], [bm.contact_force(0.0, z0)]
    closed = out_f[0] > 0
    t_loop = time.perf_counter()
    for k in range(1, nsteps + 1):
        t = k * h
        r = f + M @ (a0 * q + a2 * v + a3 * acc_) + C @ (a1 * q + a4 * v + a5 * acc_)
        x0 = solve(r)
        el = bm.element(t)
        if el is not None:
            idx, N = el
            b = np.zeros(n)
            b[idx] = -N
            b[iy1] = 1.0
            z = solve(b)
            bx, bz = b @ x0, b @ z
            for _ in range(2):  # predicted contact state, then the corrected one
                qn = x0 + z * (kc * (gap0 - bx) / (1 + kc * bz)) if closed else x0
                d = b @ qn - gap0
                if (d > 0) == closed:
                    break
                closed = not closed
            F = kc * d if d > 0 else 0.0
        else:
            qn, F, closed = x0, 0.0, False
        an = a0 * (qn - q) - a2 * v - a3 * acc_
        v = v + h * ((1 - gamma) * acc_ + gamma * an)
        q, acc_ = qn, an
        if k % every == 0:
            out_t.append(t)
            out_f.append(F)
    wall = time.perf_counter() - t_wall
    tt, ff = np.array(out_t), np.array(out_f)
    g = ff[tt >= acc.T_SKIP - 1e-12]
    return {"case": case, "h": h, "wall": wall, "wall_loop": time.perf_counter() - t_loop,
            "steps": nsteps, "t_end": T, "status": "ok",
            "force": {"mean": float(g.mean()), "std": float(g.std()), "max": float(g.max()),
                      "min": float(g.min()), "samples": int(g.size)}}


def child(spec: dict) -> dict:
    return newmark(spec["case"], spec["h"])


def run_newmark(case: str, h: float, timeout: float) -> dict:
    import subprocess

    cmd = [sys.executable, str(Path(__file__).resolve()), "--child",
           json.dumps({"case": case, "h": h})]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"status": "died", "message": f"timeout after {timeout:g} s"}
    if p.returncode != 0:
        return {"status": "died", "message": (p.stderr or p.stdout).strip().splitlines()[-1:]}
    return json.loads(p.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--cases", default="oscillator-100,oscillator-1000")
    ap.add_argument("--timeout", type=float, default=900.0)
    ap.add_argument("--variant", default="default", choices=list(acc.VARIANTS),
                    help="pcsim's settings: a bench_accuracy.py variant (modal-100: the "
                         "busbar's modal form)")
    ap.add_argument("--json", help="write every figure to this file")
    a = ap.parse_args()
    if a.child:
        print(json.dumps(child(json.loads(a.child))))
        return 0
    refs = acc.load_refs()
    results = []
    print(f"# bench_newmark  commit {acc.git_commit()}  {time.strftime('%Y-%m-%d %H:%M:%S %Z')}")
    for case in a.cases.split(","):
        if acc.CASES[case][0] != "oscillator" or len(acc.CASES[case]) > 3:
            raise SystemExit(f"{case}: the Newmark competitor models the oscillator on the "
                             "whole busbar only")
        ref = refs.get(case)
        if not ref:
            raise SystemExit(f"{case}: no reference (bench_accuracy.py --make-reference {case})")
        print(f"\n{case}: {acc.CASES[case][1]:g} m of busbar, {acc.CASES[case][2]:g} s simulated")
        p = acc.run(case, acc.VARIANTS[a.variant], a.timeout)
        p["code"] = "pcsim"
        results.append(p)
        print(acc.line(f"pcsim ({a.variant})", p, ref))
        p_worst = max(abs(e) for e in acc.errors(p, ref).values()) if p.get("force") else None
        matched = nearest = None
        for h_ms in STEPS_MS:
            r = run_newmark(case, h_ms * 1e-3, a.timeout)
            r["code"] = "newmark"
            results.append(r)
            if r.get("status") != "ok":
                print(f"  newmark h {h_ms:g} ms: {r.get('status')}: {r.get('message')}")
                continue
            e = acc.errors(r, ref)
            worst = max(abs(x) for x in e.values())
            print(f"  newmark h {h_ms:5.3f} ms  wall {r['wall']:7.1f} s  ({r['t_end'] / r['wall']:.3g}x "
                  f"real time, {r['steps']} steps)\n           error vs reference: "
                  f"{acc.fmt_err(e)}   worst {100 * worst:.3f} %")
            if matched is None and p_worst is not None and worst <= p_worst:
                matched = r
            if p_worst and worst > 0:
                gap = abs(math.log(worst / p_worst))
                if nearest is None or gap < nearest[0]:
                    nearest = (gap, r, worst)
        if p.get("status") == "ok":
            if matched:
                print(f"  at matched accuracy (Newmark's largest h as accurate as pcsim's "
                      f"run, h {matched['h'] * 1e3:g} ms): pcsim is "
                      f"{matched['wall'] / p['wall']:.2f}x faster (wall of the whole run each)")
            else:
                print("  no Newmark step tried was as accurate as pcsim's run")
            if nearest:  # the rule above jumps where pcsim's error crosses one of Newmark's
                _, r, worst = nearest
                print(f"  nearest in accuracy (h {r['h'] * 1e3:g} ms, worst {100 * worst:.3f} % "
                      f"against pcsim's {100 * p_worst:.3f} %): pcsim is "
                      f"{r['wall'] / p['wall']:.2f}x faster")
    if a.json:
        Path(a.json).write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
