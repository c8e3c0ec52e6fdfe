#!/usr/bin/env python3
"""Benchmark: the moving two-mass oscillator at 80 km/h over long busbars (issue 2).

Prints figures and ratios; it is a benchmark, not a test (nothing here asserts on a timing).

For each busbar length (default 100, 1000, 10000 m; 0.25 m elements, supports every 10 m)
it runs pcsim on examples/oscillator_multispan.toml and prints simulated time, wall time,
real-time factor, unknowns, IDA steps, the cost split from result.stats and the
contact-force statistics after the first 0.5 s; then wall time per metre across lengths.
A length whose full crossing would take more than --full-limit seconds is run over a
shorter simulated time and extrapolated (said so in the output, with the measured figures).

It also runs a SciPy baseline of the same model -- what a user would otherwise write:
NumPy/SciPy assembly of M, K, C and the contact force, scipy's BDF (the integrator behind
solve_ivp(method='BDF')) with a sparse Jacobian -- at 100 m and 1000 m, with its tolerances
chosen so that its contact-force statistics match pcsim's within 0.1 %, and prints the
speed ratio. See benchmarks/README.md for the baseline's design choices.

Every simulation runs in a child process with a wall-clock timeout and an address-space
cap, on one core (OMP_NUM_THREADS = OPENBLAS_NUM_THREADS = 1 before numpy is imported).

    PYTHONPATH=build/python python benchmarks/bench_busbar.py --quick
    PYTHONPATH=build/python python benchmarks/bench_busbar.py --json bench.json
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"  # one core, set before numpy is imported (also inherited by children)

import argparse
import json
import math
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
CONFIG = REPO / "examples" / "oscillator_multispan.toml"

T_SKIP = 0.5                 # s, contact-force statistics over t >= T_SKIP
MATCH = 1e-3                 # relative agreement wanted for the contact-force statistics
PCSIM_RTOL, PCSIM_ATOL = 1e-6, 1e-8  # the config's tolerances (checked at run time)
# SciPy tolerance ladder, loosest first: (rtol, atol) = s * (1e-6, 1e-8).
TOL_SCALES = (1000.0, 300.0, 100.0, 30.0, 10.0, 3.0, 1.0)
STATS_KEYS = ("mean", "std", "max", "min")
TARGET_RTF_1KM = 5.0
TARGET_SPEEDUP = 30.0
WINDOW_SPANS = 14            # busbar window of the windowed runs (lag, layers: the defaults)


# =============================================================================================
# configuration

def make_config(length: float, t_end: float = 0.0, window: int = 0):
    """The benchmark case: examples/oscillator_multispan.toml over `length` m of busbar;
    window > 0: only a `window`-span busbar window with its absorbing layers (defaults)."""
    from pcsim.config import load_config

    base = load_config(str(CONFIG))
    span = base["busbar.span_length"]
    n_spans = int(round(length / span))
    if abs(n_spans * span - length) > 1e-9 * length:
        raise SystemExit(f"length {length} m is not a whole number of {span} m spans")
    return base.with_overrides({"busbar.n_spans": n_spans, "busbar.probes": [],
                                "simulation.t_end": float(t_end),
                                "busbar.window_spans": int(window)})


def crossing_time(cfg) -> float:
    """Simulated time of a full crossing (t_end = 0 in the config means exactly this)."""
    return (cfg.busbar_length - cfg["load.x0"]) / cfg["load.speed"]


def force_stats(t: np.ndarray, f: np.ndarray, t_skip: float = T_SKIP) -> dict:
    m = t >= t_skip - 1e-12
    g = f[m]
    return {"mean": float(g.mean()), "std": float(g.std()), "max": float(g.max()),
            "min": float(g.min()), "samples": int(g.size)}


def rel_dev(a: dict, b: dict) -> dict:
    """|a - b| / |b| for each contact-force statistic."""
    return {k: abs(a[k] - b[k]) / abs(b[k]) for k in STATS_KEYS}


# =============================================================================================
# pcsim

def run_pcsim(length: float, t_end: float, wall_budget: float | None = None,
              diag: bool = False, window: int = 0) -> dict:
    """One pcsim run (in this process); t_end = 0: the full crossing. With a wall budget the
    run is stopped (status 'interrupted', figures up to there) once it is spent."""
    from pcsim.model import simulate

    cfg = make_config(length, t_end, window)
    assert cfg["solver.rtol"] == PCSIM_RTOL and cfg["solver.atol"] == PCSIM_ATOL
    t0 = time.perf_counter()
    stop = None
    if wall_budget:
        stop = lambda t, frac: time.perf_counter() - t0 < wall_budget
    res = simulate(cfg, progress=stop)
    st = {k: (float(v) if isinstance(v, (int, float)) else v) for k, v in res.stats.items()}
    out = {"code": "pcsim", "length": length, "status": res.status, "message": res.message,
           "t_end": float(res.time[-1]) if res.time.size else 0.0,
           "t_requested": t_end if t_end > 0 else crossing_time(cfg),
           "wall": res.wall_time, "stats": st, "events": len(res.events)}
    if res.time.size and res.time[-1] > T_SKIP:
        out["force"] = force_stats(res.time, res.signals["contact_force"])
    if diag:
        out["subnormal"] = static_state_subnormals(cfg)
    return out


def static_state_subnormals(cfg) -> dict:
    """How many unknowns of pcsim's initial (static) state are subnormal floats: the static
    deflection decays exponentially along the busbar away from the pantograph, and arithmetic
    on subnormals is many times slower on x86 unless flush-to-zero is set."""
    from pcsim import _core
    from pcsim.model import build_model, solver_options

    m = build_model(cfg)
    m.finalize()
    o = solver_options(cfg)
    o.t_end = o.output_interval  # the static solve and one output step
    y0 = np.abs(np.asarray(_core.Integrator(m, o).run(None).y0))
    tiny = np.finfo(float).tiny
    return {"n": int(y0.size), "subnormal": int(((y0 > 0) & (y0 < tiny)).sum()),
            "zero": int((y0 == 0).sum())}


# =============================================================================================
# SciPy baseline: the same model written directly in NumPy/SciPy

class ScipyBusbarModel:
    """Busbar + 2-mass oscillator + penalty contact as an explicit first-order ODE z' = g(t, z).

    State z = [Y (n_free beam dofs v, theta), V (their velocities), y0, y1, u0, u1], the same
    ordering as pcsim. Beam: Y' = V, V' = M^-1 (f_c - C V - K Y) with the consistent Hermite
    mass M factorized once (splu); oscillator: y' = u, m u' = springs, dampers, static forces
    and -F on the strip mass; contact F = k_c d for d = y1 - w(x_c) > 0, else 0.
    """

    def __init__(self, v: dict):
        import scipy.sparse as sp
        from scipy.sparse.linalg import splu

        b, load, osc, con = v["busbar"], v["load"], v["oscillator"], v["contact"]
        if len(osc["masses"]) != 2:
            raise NotImplementedError("baseline: two-mass oscillator only")
        if con["damping"] != 0.0:
            raise NotImplementedError("baseline: contact damping 0 only")
        if b["support_rotational_stiffness"] != 0.0 or b["support_mass"] != 0.0:
            raise NotImplementedError("baseline: no support mass / rotational stiffness")
        ne = b["n_spans"] * b["elements_per_span"]
        self.x = np.linspace(0.0, b["n_spans"] * b["span_length"], ne + 1)
        self.le = self.x[1] - self.x[0]
        nn = ne + 1
        fixed = np.zeros(2 * nn, bool)
        for end, node in ((b["left_end"], 0), (b["right_end"], nn - 1)):
            if end in ("pinned", "clamped"):
                fixed[2 * node] = True
            if end == "clamped":
                fixed[2 * node + 1] = True
        sup_nodes = np.arange(b["n_spans"] + 1) * b["elements_per_span"]
        if b["rigid_supports"]:
            fixed[2 * sup_nodes] = True
        self.free = np.full(2 * nn, -1)
        self.free[~fixed] = np.arange(int((~fixed).sum()))
        nf = self.nf = int((~fixed).sum())

        # element matrices (uniform mesh: one element matrix for all)
        l, EI, mu = self.le, b["EI"], b["mass_per_length"]
        Ke = EI / l**3 * np.array([[12, 6 * l, -12, 6 * l], [6 * l, 4 * l * l, -6 * l, 2 * l * l],
                                   [-12, -6 * l, 12, -6 * l], [6 * l, 2 * l * l, -6 * l, 4 * l * l]])
        Me = mu * l / 420 * np.array([[156, 22 * l, 54, -13 * l], [22 * l, 4 * l * l, 13 * l, -3 * l * l],
                                      [54, 13 * l, 156, -22 * l], [-13 * l, -3 * l * l, -22 * l, 4 * l * l]])
        dofs = 2 * np.arange(ne)[:, None] + np.arange(4)[None, :]       # ne x 4 global dofs
        fd = self.free[dofs]
        R = np.repeat(fd, 4, axis=1).ravel()
        Cc = np.tile(fd, (1, 4)).ravel()
        keep = (R >= 0) & (Cc >= 0)
        tile = lambda A: np.tile(A.ravel(), ne)[keep]
        Kb = sp.coo_matrix((tile(Ke), (R[keep], Cc[keep])), shape=(nf, nf)).tocsc()
        M = sp.coo_matrix((tile(Me), (R[keep], Cc[keep])), shape=(nf, nf)).tocsc()
        # supports: transverse springs and dampers at their nodes
        sv = self.free[2 * sup_nodes] if not b["rigid_supports"] else np.array([], int)
        sv = sv[sv >= 0]
        ks = sp.coo_matrix((np.full(sv.size, b["support_stiffness"]), (sv, sv)), shape=(nf, nf))
        cs = sp.coo_matrix((np.full(sv.size, b["support_damping"]), (sv, sv)), shape=(nf, nf))
        self.M = M
        self.K = (Kb + ks).tocsc()
        self.C = (b["rayleigh_alpha"] * M + b["rayleigh_beta"] * Kb + cs).tocsc()
        self.Mlu = splu(M.tocsc())

        self.m0, self.m1 = osc["masses"]
        self.k0, self.k1 = osc["stiffness"]
        self.c0, self.c1 = osc["damping"]
        self.fs0, self.fs1 = osc["static_force"]
        self.kc, self.gap0 = con["stiffness"], con["gap0"]
        self.x0, self.speed = load["x0"], load["speed"]
        self.n = 2 * nf + 4
        self.iy0, self.iy1, self.iu0, self.iu1 = 2 * nf, 2 * nf + 1, 2 * nf + 2, 2 * nf + 3
        self._J0 = None

    # -- contact kinematics ----------------------------------------------------------------
    def element(self, t: float):
        """(element dofs' free indices, Hermite N at x_c) or None when x_c is off the busbar."""
        xc = self.x0 + self.speed * t
        if not (self.x[0] <= xc <= self.x[-1]):
            return None
        e = min(int(np.searchsorted(self.x, xc, side="right")) - 1, self.x.size - 2)
        xi = (xc - self.x[e]) / self.le
        l, x2 = self.le, xi * xi
        N = np.array([1 - 3 * x2 + 2 * x2 * xi, l * (xi - 2 * x2 + x2 * xi),
                      3 * x2 - 2 * x2 * xi, l * (x2 * xi - x2)])
        idx = self.free[2 * e + np.arange(4)]
        ok = idx >= 0
        return idx[ok], N[ok]

    def contact_force(self, t: float, z: np.ndarray) -> float:
        el = self.element(t)
        if el is None:
            return 0.0
        idx, N = el
        d = z[self.iy1] - N @ z[idx] - self.gap0
        return self.kc * d if d > 0 else 0.0

    # -- ODE ---------------------------------------------------------------------------------
    def rhs(self, t: float, z: np.ndarray) -> np.ndarray:
        nf = self.nf
        Y, V = z[:nf], z[nf:2 * nf]
        y0, y1, u0, u1 = z[2 * nf:]
        fb = -(self.K @ Y) - (self.C @ V)
        F = 0.0
        el = self.element(t)
        if el is not None:
            idx, N = el
            d = y1 - N @ Y[idx] - self.gap0
            if d > 0:
                F = self.kc * d
                fb[idx] += F * N
        out = np.empty_like(z)
        out[:nf] = V
        out[nf:2 * nf] = self.Mlu.solve(fb)
        s1 = self.k1 * (y1 - y0) + self.c1 * (u1 - u0)       # force of spring/damper 1 on mass 0
        out[self.iy0], out[self.iy1] = u0, u1
        out[self.iu0] = (self.fs0 - self.k0 * y0 - self.c0 * u0 + s1) / self.m0
        out[self.iu1] = (self.fs1 - F - s1) / self.m1
        return out

    # -- Jacobian ------------------------------------------------------------------------------
    def _minv_times(self, A, drop: float):
        """M^-1 A for a banded A, keeping the entries above drop * max|entry|.

        M^-1 decays exponentially away from the diagonal, so column j of M^-1 A is negligible
        outside j +- h. Columns 2h + 3 apart are then summed into one right-hand side and
        separated again after the solve (the usual column colouring): 2h + 3 solves with the
        factorized M instead of n.
        """
        import scipy.sparse as sp

        A = A.tocsc()
        n = A.shape[1]
        e = np.zeros(n)
        e[n // 2] = 1.0
        g = np.abs(self.Mlu.solve(e))
        far = np.nonzero(g > 1e-3 * drop * g.max())[0]
        coo = A.tocoo()
        h = int(max(abs(far - n // 2).max(), 1) + np.abs(coo.row - coo.col).max())
        P = 2 * h + 3
        offs = np.arange(-h, h + 1)
        rows, cols, vals = [], [], []
        for c in range(min(P, n)):
            js = np.arange(c, n, P)
            X = self.Mlu.solve(np.asarray(A[:, js].sum(axis=1)).ravel())
            R = js[:, None] + offs[None, :]
            ok = (R >= 0) & (R < n)
            rows.append(R[ok]), cols.append(np.broadcast_to(js[:, None], R.shape)[ok])
            vals.append(X[R[ok]])
        r, c, v = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
        keep = np.abs(v) > drop * np.abs(v).max()
        return sp.csc_matrix((v[keep], (r[keep], c[keep])), shape=(self.nf, n))

    def constant_jacobian(self, drop: float = 1e-8):
        """Jacobian of the linear part, with M^-1 K and M^-1 C truncated to their band.

        M^-1 is dense, but its entries (and those of M^-1 K, M^-1 C) decay exponentially away
        from the diagonal; entries below `drop` times the largest are dropped. BDF uses the
        Jacobian only in its Newton matrix, so this is a near-exact (not exact) Jacobian.
        """
        import scipy.sparse as sp

        nf = self.nf
        AK = -self._minv_times(self.K, drop)
        AC = -self._minv_times(self.C, drop)
        osc = np.zeros((4, 4))
        m0, m1, k0, k1, c0, c1 = self.m0, self.m1, self.k0, self.k1, self.c0, self.c1
        osc[0, 2] = osc[1, 3] = 1.0
        osc[2] = [-(k0 + k1) / m0, k1 / m0, -(c0 + c1) / m0, c1 / m0]
        osc[3] = [k1 / m1, -k1 / m1, c1 / m1, -c1 / m1]
        Z = None
        J = sp.bmat([[Z, sp.identity(nf), Z], [AK, AC, Z], [Z, Z, sp.csc_matrix(osc)]],
                    format="csc")
        self._J0 = J
        return J

    def jac(self, t: float, z: np.ndarray):
        """Near-exact sparse Jacobian: the constant part plus the active contact's terms."""
        import scipy.sparse as sp

        if self._J0 is None:
            self.constant_jacobian()
        el = self.element(t)
        if el is None:
            return self._J0
        idx, N = el
        nf = self.nf
        d = z[self.iy1] - N @ z[idx] - self.gap0
        if d <= 0:
            return self._J0
        kc = self.kc
        rhs = np.zeros(nf)
        rhs[idx] = N
        g = self.Mlu.solve(rhs)                     # M^-1 N, decays away from the contact
        keep = np.nonzero(np.abs(g) > 1e-12 * np.abs(g).max())[0]
        gk = g[keep]
        # dV'/dY_e = -kc (M^-1 N) N^T, dV'/dy1 = kc M^-1 N; du1'/dY_e = kc N / m1,
        # du1'/dy1 = -kc / m1
        r = [np.repeat(nf + keep, idx.size), nf + keep, np.full(idx.size, self.iu1), [self.iu1]]
        c = [np.tile(idx, keep.size), np.full(keep.size, self.iy1), idx, [self.iy1]]
        val = [-kc * np.outer(gk, N).ravel(), kc * gk, kc * N / self.m1, [-kc / self.m1]]
        Jc = sp.csc_matrix((np.concatenate(val), (np.concatenate(r), np.concatenate(c))),
                           shape=(self.n, self.n))
        return self._J0 + Jc

    # -- static equilibrium --------------------------------------------------------------------
    def static_state(self) -> np.ndarray:
        """K Y = F N, oscillator springs vs static forces, F = kc d (contact assumed closed,
        then checked; reopened if the strip hangs below the busbar)."""
        import scipy.sparse as sp
        from scipy.sparse.linalg import spsolve

        nf, kc = self.nf, self.kc
        el = self.element(0.0)
        for closed in (True, False):
            kk = kc if (closed and el is not None) else 0.0
            Kc = self.K.tolil()
            col = np.zeros(nf)
            if el is not None:
                idx, N = el
                Kc[np.ix_(idx, idx)] = Kc[np.ix_(idx, idx)].toarray() + kk * np.outer(N, N)
                col[idx] = -kk * N
            A = sp.bmat([[Kc.tocsc(), None, sp.csc_matrix(col[:, None])],
                         [None, sp.csc_matrix([[self.k0 + self.k1]]), sp.csc_matrix([[-self.k1]])],
                         [sp.csc_matrix(col[None, :]), sp.csc_matrix([[-self.k1]]),
                          sp.csc_matrix([[self.k1 + kk]])]], format="csc")
            rhs = np.zeros(nf + 2)
            rhs[nf], rhs[nf + 1] = self.fs0, self.fs1 + kk * self.gap0
            s = spsolve(A, rhs)
            z = np.zeros(self.n)
            z[:nf], z[self.iy0], z[self.iy1] = s[:nf], s[nf], s[nf + 1]
            d = z[self.iy1] - (el[1] @ z[el[0]] if el is not None else 0.0) - self.gap0
            if (d > 0) == closed:
                return z
        raise RuntimeError("baseline static equilibrium: no consistent contact state")


def crosscheck_baseline(cfg, bm: ScipyBusbarModel, seed: int = 1) -> dict:
    """Compare the baseline's matrices with pcsim's, and its ODE with pcsim's residual:
    F(t, z, g(t, z)) = 0 must hold for pcsim's residual F and the baseline's g."""
    import scipy.sparse as sp
    from pcsim.model import build_model

    m = build_model(cfg)
    m.finalize()
    (d0, i0, p0), (d1, i1, p1) = m.linear_matrices()
    n = m.size
    A0 = sp.csc_matrix((np.asarray(d0), np.asarray(i0), np.asarray(p0)), shape=(n, n))
    A1 = sp.csc_matrix((np.asarray(d1), np.asarray(i1), np.asarray(p1)), shape=(n, n))
    out = {"n_core": n, "n_baseline": bm.n}
    if n != bm.n:
        out["note"] = "different unknown counts: matrices not compared"
        return out
    nf = bm.nf
    V, Y = slice(nf, 2 * nf), slice(0, nf)
    rel = lambda a, b: float(abs(a - b).max() / max(abs(b).max(), 1e-300))
    out["M"] = rel(bm.M, A1[V, V])
    out["K"] = rel(bm.K, A0[V, Y])
    out["C"] = rel(bm.C, A0[V, V])
    rng = np.random.default_rng(seed)
    z_s = bm.static_state()
    worst = 0.0
    t_end = crossing_time(cfg)
    for k in range(6):
        t = float(rng.uniform(0, t_end))
        z = z_s * (1 + 0.3 * rng.standard_normal(bm.n))
        z[nf:2 * nf] = 1e-3 * rng.standard_normal(nf)
        z[bm.iu0:] = 1e-2 * rng.standard_normal(2)
        el = bm.element(t)
        w = el[1] @ z[el[0]] if el is not None else 0.0
        # half the states with the contact closed, half open
        z[bm.iy1] = w + (1e-4 if k % 2 == 0 else -1e-4)
        zp = bm.rhs(t, z)
        r = np.asarray(m.residual(t, z, zp))
        scale = np.abs(A0 @ z).max() + np.abs(A1 @ zp).max()
        worst = max(worst, float(np.abs(r).max() / scale))
    out["residual"] = worst
    # static state: pcsim's static residual F(0, z, 0) at the baseline's equilibrium
    r0 = np.asarray(m.residual(0.0, z_s, np.zeros(bm.n)))
    out["static_residual"] = float(np.abs(r0).max() / (np.abs(A0 @ z_s).max()))
    return out


def run_scipy(length: float, t_end: float, tol_scale: float, check: bool = False,
              wall_budget: float | None = None) -> dict:
    """One baseline run (in this process): scipy's BDF, stepped to t_end, contact force
    evaluated on pcsim's output grid from each step's dense output. With a wall budget the
    run stops (status 'interrupted', figures up to the last output time) once it is spent."""
    from scipy.integrate import BDF

    tw = time.perf_counter()
    cfg = make_config(length, t_end)
    v = cfg.to_dict()
    T = t_end if t_end > 0 else crossing_time(cfg)
    dt = v["simulation"]["output_interval"]
    kmax = int(math.floor(T / dt + 1e-9))
    grid = np.arange(kmax + 1) * dt
    if grid[-1] < T - 1e-12 * max(1.0, T):
        grid = np.append(grid, T)
    bm = ScipyBusbarModel(v)
    rtol, atol0 = PCSIM_RTOL * tol_scale, PCSIM_ATOL * tol_scale
    atol = np.full(bm.n, atol0)
    atol[bm.nf:2 * bm.nf] *= 2 * math.pi * 100       # velocity unknowns, as pcsim does
    atol[bm.iu0:] *= 2 * math.pi * 100
    z0 = bm.static_state()
    t_jac = time.perf_counter()
    bm.constant_jacobian()
    t_jac = time.perf_counter() - t_jac
    solver = BDF(bm.rhs, 0.0, z0, T, rtol=rtol, atol=atol, jac=bm.jac)
    force = np.empty(grid.size)
    force[0] = bm.contact_force(0.0, z0)
    k = 1
    steps, status, msg = 0, "ok", ""
    while solver.status == "running":
        m = solver.step()
        if solver.status == "failed":
            status, msg = "failed", f"BDF failed at t = {solver.t}: {m}"
            break
        steps += 1
        j = int(np.searchsorted(grid, solver.t, side="right"))
        if j > k:
            sol = solver.dense_output()
            for i in range(k, j):
                force[i] = bm.contact_force(grid[i], sol(grid[i]))
            k = j
        if wall_budget and time.perf_counter() - tw > wall_budget and solver.status == "running":
            status, msg = "interrupted", f"wall budget {wall_budget:.0f} s spent at t = {grid[k - 1]:.4g} s"
            break
    wall = time.perf_counter() - tw
    out = {"code": "scipy", "length": length, "status": status, "message": msg,
           "t_end": float(grid[k - 1]), "t_requested": T, "wall": wall, "tol_scale": tol_scale,
           "rtol": rtol, "atol": atol0, "steps": steps, "nfev": solver.nfev,
           "njev": solver.njev, "nlu": solver.nlu, "n": bm.n, "wall_setup_jac": t_jac,
           "jac_nnz": int(bm._J0.nnz)}
    if grid[k - 1] > T_SKIP:
        out["force"] = force_stats(grid[:k], force[:k])
    if check:
        out["crosscheck"] = crosscheck_baseline(cfg, bm)
    return out


# =============================================================================================
# child processes: every simulation runs in one, with a timeout and a memory cap

def _import_core(tries: int = 4, wait: float = 30.0) -> None:
    """Import pcsim._core, waiting for a rebuild in progress (a half-written module)."""
    for k in range(tries):
        try:
            import pcsim._core  # noqa: F401
            return
        except ImportError:
            if k == tries - 1:
                raise
            time.sleep(wait)


def _worker(spec: dict) -> None:
    _import_core()
    if spec["code"] == "pcsim":
        out = run_pcsim(spec["length"], spec["t_end"], spec.get("wall_budget"),
                        spec.get("diag", False), spec.get("window", 0))
    else:
        out = run_scipy(spec["length"], spec["t_end"], spec["tol_scale"], spec.get("check", False),
                        spec.get("wall_budget"))
    Path(spec["out"]).write_text(json.dumps(out))


def run_case(args, code: str, length: float, t_end: float = 0.0, **kw) -> dict:
    """Run one case in a child process; a child that dies or times out gives status 'died'."""
    with tempfile.TemporaryDirectory() as d:
        spec = dict(code=code, length=length, t_end=t_end, out=str(Path(d) / "out.json"), **kw)
        cap = int(args.mem_limit_gb * 2**30)

        def limit():  # runs in the child only
            resource.setrlimit(resource.RLIMIT_AS, (cap, cap))

        t0 = time.perf_counter()
        try:
            p = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--_worker",
                                json.dumps(spec)], preexec_fn=limit, capture_output=True,
                               text=True, timeout=args.case_timeout)
            err = p.stderr.strip().splitlines()
            if p.returncode == 0 and Path(spec["out"]).exists():
                return json.loads(Path(spec["out"]).read_text())
            why = (f"child exited with code {p.returncode}"
                   + (f" (signal {-p.returncode})" if p.returncode < 0 else "")
                   + (f": {err[-1]}" if err else ""))
        except subprocess.TimeoutExpired:
            why = f"timed out after {args.case_timeout:.0f} s (killed)"
        return {"code": code, "length": length, "t_requested": t_end, "status": "died",
                "message": why + f" [memory cap {args.mem_limit_gb:g} GB]",
                "wall": time.perf_counter() - t0}


# =============================================================================================
# printing

def fmt_s(x: float) -> str:
    return f"{x:.3g} s" if x < 100 else f"{x:.0f} s"


def print_force(f: dict, indent: str = "    ") -> None:
    print(f"{indent}contact force (t >= {T_SKIP} s, {f['samples']} samples): mean {f['mean']:.4f} N,"
          f" std {f['std']:.4f} N, max {f['max']:.4f} N, min {f['min']:.4f} N")


def dyn_split(r: dict) -> tuple[float, float]:
    """(fixed cost, time-proportional cost) of a pcsim run: fixed = model build and output
    conversion outside the core + the static equilibrium; the rest grows with simulated time."""
    st = r["stats"]
    fixed = (r["wall"] - st["wall_total"]) + st.get("wall_static", 0.0)
    return fixed, r["wall"] - fixed


def print_pcsim(r: dict, label: str = "") -> None:
    L = r["length"]
    print(f"  pcsim, {L:g} m{label}:")
    if r["status"] == "interrupted":
        print(f"    stopped at its wall budget: {r['message']}")
    elif r["status"] != "ok":
        print(f"    status {r['status']}: {r['message']}")
        if r["status"] == "died":
            return
    st = r["stats"]
    T = r["t_end"]
    print(f"    simulated time {T:.4g} s (of {r['t_requested']:.4g} s requested), wall {fmt_s(r['wall'])}"
          f" (core {fmt_s(st['wall_total'])}), real-time factor {T / r['wall']:.3g}")
    print(f"    unknowns {int(st['n_unknowns'])}, Jacobian nnz {int(st['jacobian_nnz'])}, IDA steps "
          f"{int(st['steps'])}, residuals {int(st['residual_evals'])}, Jacobians "
          f"{int(st['jacobian_evals'])}, KLU numeric {int(st['klu_numeric'])}"
          + (f" (new pivots {int(st['klu_pivoting'])})" if "klu_pivoting" in st else "")
          + f", contact events {r['events']}")
    parts = [("residual", st["wall_residual"]), ("jacobian", st["wall_jacobian"]),
             ("linear setup", st["wall_linear_setup"]), ("linear solve", st["wall_linear_solve"])]
    rest = st["wall_total"] - sum(v for _, v in parts)
    parts.append(("rest (IDA internals, outputs)", rest))
    tot = st["wall_total"]
    print("    cost split of the core's wall time: " + ", ".join(
        f"{k} {v:.3g} s ({100 * v / tot:.0f} %)" for k, v in parts))
    print(f"    (static equilibrium {st.get('wall_static', 0.0):.3g} s, its KLU work included above;"
          f" outside the core: {r['wall'] - tot:.3g} s)")
    n, steps = st["n_unknowns"], max(st["steps"], 1)
    print(f"    per IDA step: {1e3 * tot / steps:.3g} ms wall = {1e9 * tot / steps / n:.3g} ns per unknown;"
          f" per residual {1e6 * st['wall_residual'] / max(st['residual_evals'], 1):.3g} us, per "
          f"linear solve {1e6 * st['wall_linear_solve'] / max(st['linear_solves'], 1):.3g} us")
    if "subnormal" in r:
        sn = r["subnormal"]
        print(f"    static state: {sn['subnormal']} of {sn['n']} unknowns are subnormal floats "
              f"(< {np.finfo(float).tiny:.3g}), {sn['zero']} exactly zero")
    if "force" in r:
        print_force(r["force"])


def print_scipy(r: dict, label: str = "") -> None:
    print(f"  SciPy BDF, {r['length']:g} m{label}:")
    if r["status"] != "ok":
        print(f"    status {r['status']}: {r['message']}")
        if r["status"] == "died":
            return
    print(f"    rtol {r['rtol']:.3g}, atol {r['atol']:.3g} (x {2 * math.pi * 100:.0f} on velocities);"
          f" simulated time {r['t_end']:.4g} s, wall {fmt_s(r['wall'])}, real-time factor "
          f"{r['t_end'] / r['wall']:.3g}")
    print(f"    unknowns {r['n']}, steps {r['steps']}, RHS evaluations {r['nfev']}, Jacobians "
          f"{r['njev']}, LU factorizations {r['nlu']}, constant-Jacobian set-up "
          f"{r['wall_setup_jac']:.3g} s (nnz {r['jac_nnz']})")
    if "force" in r:
        print_force(r["force"])


def print_dev(dev: dict, indent: str = "    ") -> None:
    print(indent + "deviation from pcsim: " + ", ".join(f"{k} {100 * dev[k]:.4f} %" for k in STATS_KEYS)
          + f"  (worst {100 * max(dev.values()):.4f} %, wanted <= {100 * MATCH:g} %)")


# =============================================================================================
# driver

def pcsim_rate(r: dict) -> float:
    """Wall seconds per simulated second per unknown of the time-proportional part."""
    _, dyn = dyn_split(r)
    return dyn / r["t_end"] / r["stats"]["n_unknowns"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--lengths", default="100,1000,10000", help="busbar lengths in m (comma-separated)")
    ap.add_argument("--no-scipy", action="store_true", help="skip the SciPy baseline")
    ap.add_argument("--quick", action="store_true", help="100 m only (smoke run)")
    ap.add_argument("--json", metavar="PATH", help="write the figures to PATH")
    ap.add_argument("--full-limit", type=float, default=600.0,
                    help="longest predicted full-crossing wall time (s) that is run as such; "
                         "longer ones are extrapolated from a partial run (default 600)")
    ap.add_argument("--partial-t-end", type=float, default=20.0,
                    help="simulated time requested of a partial run (s, default 20)")
    ap.add_argument("--partial-budget", type=float, default=200.0,
                    help="wall time after which a partial run stops and reports what it "
                         "reached (s, default 200)")
    ap.add_argument("--scipy-limit", type=float, default=240.0,
                    help="wall time after which a 1000 m baseline run stops; both codes are "
                         "then compared over the simulated time it reached (s, default 240)")
    ap.add_argument("--scipy-tol-scale", type=float, default=None,
                    help="use (rtol, atol) = s * (1e-6, 1e-8) for the baseline at 100 m instead "
                         "of calibrating it")
    ap.add_argument("--scipy-tries", type=int, default=2,
                    help="tolerances tried for the baseline at 1000 m (default 2)")
    ap.add_argument("--case-timeout", type=float, default=330.0,
                    help="hard wall-clock limit of one simulation (s, default 330)")
    ap.add_argument("--mem-limit-gb", type=float, default=4.0,
                    help="address-space cap of one simulation (GB, default 4)")
    ap.add_argument("--window-spans", type=int, default=WINDOW_SPANS,
                    help="also run the lengths above this many spans in a busbar window of "
                         "this many spans with its absorbing layers (0: do not)")
    ap.add_argument("--_worker", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args._worker:
        _worker(json.loads(args._worker))
        return 0

    lengths = [100.0] if args.quick else sorted(float(x) for x in args.lengths.split(","))
    import scipy

    _import_core()  # fail early if the module is not importable
    t_start = time.perf_counter()
    soft = 0.9 * args.case_timeout  # wall budget of a run meant to complete
    print("pcsim busbar benchmark: two-mass oscillator at 80 km/h, 0.25 m elements, supports "
          "every 10 m")
    print(f"config {CONFIG.relative_to(REPO)}; pcsim rtol {PCSIM_RTOL:g}, atol {PCSIM_ATOL:g}; "
          f"python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__};"
          f" one core (OMP/OPENBLAS_NUM_THREADS=1), {platform.machine()}, "
          f"load average {os.getloadavg()[0]:.2f} at start")
    print(f"each simulation in a child process (hard timeout {args.case_timeout:.0f} s, memory cap "
          f"{args.mem_limit_gb:g} GB); wall times include model set-up and output")
    report = {"lengths": lengths, "args": {k: v for k, v in vars(args).items() if k != "_worker"},
              "pcsim": {}, "scipy": {}, "compare": {}, "summary": {}}

    # ---------------------------------------------------------------- pcsim
    print("\n== pcsim ==")
    full = {}  # length -> figures of the full crossing (measured or extrapolated)
    ref_run = None  # largest completed full crossing, for predictions
    for L in lengths:
        T_full = crossing_time(make_config(L))
        pred = pcsim_rate(ref_run) * (16 * L) * T_full if ref_run else None  # ~16 unknowns/m
        if pred is None or pred <= args.full_limit:
            r = run_case(args, "pcsim", L, 0.0, wall_budget=soft, diag=True)
            label = " (full crossing)"
        else:
            print(f"  {L:g} m: a full crossing ({T_full:.4g} s simulated) is predicted at ~{pred:.0f} s"
                  f" wall (> {args.full_limit:.0f} s), scaled from the {ref_run['length']:g} m run's "
                  f"cost per step and unknown: PARTIAL run instead, {args.partial_t_end:g} s of "
                  f"simulated time requested, stopped after {args.partial_budget:.0f} s wall")
            Tp = min(args.partial_t_end, T_full)
            r = run_case(args, "pcsim", L, Tp, wall_budget=args.partial_budget, diag=True)
            label = f" (PARTIAL run, {Tp:g} s requested)"
        print_pcsim(r, label)
        entry = {"run": r, "predicted_full_wall": pred}
        report["pcsim"][str(L)] = entry
        if r["status"] == "ok" and r["t_end"] >= T_full - 1e-9:
            full[L] = {"wall": r["wall"], "t": r["t_end"], "extrapolated": False,
                       "dyn_per_s": dyn_split(r)[1] / r["t_end"], "n": r["stats"]["n_unknowns"]}
            ref_run = r
        elif r["status"] in ("ok", "interrupted") and r["t_end"] >= 0.2:
            fixed, dyn = dyn_split(r)
            est = fixed + dyn * T_full / r["t_end"]
            print(f"    EXTRAPOLATION from this partial run ({r['t_end']:.4g} s of {T_full:.4g} s "
                  f"simulated; not measured): full crossing wall ~{est:.0f} s = fixed {fixed:.3g} s "
                  f"(set-up, static equilibrium) + {dyn / r['t_end']:.3g} s wall per simulated s x "
                  f"{T_full:.4g} s; real-time factor ~{T_full / est:.3g}")
            if r["t_end"] < 2.0:
                h_ref = (1e3 * ref_run["t_end"] / ref_run["stats"]["steps"]) if ref_run else float("nan")
                print(f"    (rough: under 2 s simulated, the start of the run weighs in; mean IDA "
                      f"step {1e3 * r['t_end'] / max(r['stats']['steps'], 1):.3g} ms here, "
                      f"{h_ref:.3g} ms over the largest full crossing)")
            full[L] = {"wall": est, "t": T_full, "extrapolated": True, "partial_t": r["t_end"],
                       "dyn_per_s": dyn / r["t_end"], "n": r["stats"]["n_unknowns"]}
            entry["extrapolated_full_wall"] = est
        else:
            print("    no figures for this length: the run did not get far enough")

    # ---------------------------------------------------------------- SciPy baseline
    if not args.no_scipy:
        print("\n== SciPy baseline (scipy.integrate BDF, sparse near-exact Jacobian) ==")
        run_baseline(args, lengths, report, soft)

    # ---------------------------------------------------------------- summary
    print("\n== scaling with length (pcsim) ==")
    if full:
        L0 = min(full)
        f0 = full[L0]
        print(f"  {'length':>8} {'unknowns':>9} {'sim. time':>10} {'wall':>10} {'wall/m':>10} "
              f"{'ratio':>7}   {'wall per sim. s':>15} {'per m':>10} {'ratio':>7}")
        for L, f in sorted(full.items()):
            per_m = f["wall"] / L
            per_sm = f["dyn_per_s"] / L
            tag = (f"  (EXTRAPOLATED from {f['partial_t']:.3g} s simulated)"
                   if f["extrapolated"] else "")
            print(f"  {L:>7g}m {int(f['n']):>9} {f['t']:>9.4g}s {f['wall']:>9.4g}s {per_m:>9.3g}s "
                  f"{per_m / (f0['wall'] / L0):>7.3g}   {f['dyn_per_s']:>14.4g}s {per_sm:>9.3g}s "
                  f"{per_sm / (f0['dyn_per_s'] / L0):>7.3g}{tag}")
        print("  wall/m: full-crossing wall time per metre of busbar. A crossing also lasts longer "
              "in proportion to the length, so even at a constant cost per step and unknown this "
              "ratio grows like the length.")
        print("  per m of 'wall per sim. s': time-proportional wall time per simulated second per "
              "metre; a ratio <= 1 means the cost of a step grows at most linearly with length.")
        report["summary"]["full"] = {str(k): v for k, v in full.items()}

    print("\n== targets (measured vs wanted; reported, not enforced) ==")
    if 1000.0 in full:
        f = full[1000.0]
        rtf = f["t"] / f["wall"]
        print(f"  real-time factor at 1 km: {rtf:.3g}{' (extrapolated)' if f['extrapolated'] else ''}"
              f"   target >= {TARGET_RTF_1KM:g}: {'met' if rtf >= TARGET_RTF_1KM else 'NOT met'}")
        report["summary"]["rtf_1km"] = rtf
    else:
        print("  real-time factor at 1 km: not measured")
    ls = sorted(full)
    for a, b in zip(ls, ls[1:]):
        g_full = (full[b]["wall"] / full[a]["wall"]) / (b / a)
        g_step = (full[b]["dyn_per_s"] / full[a]["dyn_per_s"]) / (b / a)
        ex = " (extrapolated)" if full[a]["extrapolated"] or full[b]["extrapolated"] else ""
        print(f"  wall-time growth {a:g} m -> {b:g} m relative to linear (1 = linear){ex}: full "
              f"crossing {g_full:.3g}, per simulated second {g_step:.3g}   target <= 1: full "
              f"crossing {'met' if g_full <= 1.0 else 'NOT met'}, per simulated second "
              f"{'met' if g_step <= 1.0 else 'NOT met'}")
        report["summary"][f"growth_{a:g}_{b:g}"] = {"full": g_full, "per_sim_s": g_step}
    for L, c in sorted(report["compare"].items(), key=lambda kv: float(kv[0])):
        if "ratio" in c:
            agree = (f", contact-force statistics within {100 * max(c['dev'].values()):.3g} %"
                     if "dev" in c else "")
            print(f"  SciPy/pcsim wall at {float(L):g} m (t_end {c['t_end']:.4g} s{agree}): "
                  f"{c['ratio']:.3g}x   target >= {TARGET_SPEEDUP:g}x: "
                  f"{'met' if c['ratio'] >= TARGET_SPEEDUP else 'NOT met'}")
    run_windowed(args, lengths, report, full)
    print(f"\nbenchmark wall time {time.perf_counter() - t_start:.0f} s; load average "
          f"{os.getloadavg()[0]:.2f} at the end (2 = both cores busy: timings then vary more)")
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=1))
        print(f"figures written to {args.json}")
    return 0


def run_windowed(args, lengths, report, full) -> None:
    """The lengths longer than the window, in the window: full crossings, their cost per
    simulated second against length, and their contact-force statistics against the whole
    busbar's where that crossing was measured."""
    w = args.window_spans
    span = make_config(100.0)["busbar.span_length"]
    longer = [L for L in lengths if L > w * span] if w > 0 else []
    if not longer:
        return
    print(f"\n== pcsim in a {w}-span busbar window (busbar.window_spans = {w}, lag and "
          f"absorbing layers at their defaults) ==")
    print("  the window stands for a busbar without end reflections; against the whole "
          "(finite, lightly damped, reverberant) busbar its statistics differ (below)")
    wins = {}
    for L in longer:
        r = run_case(args, "pcsim", L, 0.0, window=w)
        print_pcsim(r, " (full crossing, windowed)")
        report.setdefault("window", {})[str(L)] = r
        if r["status"] == "ok":
            wins[L] = r
            if L in full and not full[L]["extrapolated"]:
                fr = report["pcsim"][str(L)]["run"]
                if "force" in fr and "force" in r:
                    dev = {k: (r["force"][k] - fr["force"][k]) / abs(fr["force"][k])
                           for k in STATS_KEYS}
                    print("    window vs whole busbar (signed, relative): " + ", ".join(
                        f"{k} {100 * v:+.3g} %" for k, v in dev.items()))
                    report["window"][f"dev_{L:g}"] = dev
    for L, r in sorted(wins.items()):
        rtf = r["t_end"] / r["wall"]
        print(f"  windowed {L:g} m: wall {fmt_s(r['wall'])} for {r['t_end']:.4g} s simulated, "
              f"real-time factor {rtf:.3g}, {r['wall'] / L * 1e3:.3g} ms wall per metre of busbar"
              + (f"   target (1 km) >= {TARGET_RTF_1KM:g}: {'met' if rtf >= TARGET_RTF_1KM else 'NOT met'}"
                 if L == 1000.0 else ""))
    ls = sorted(wins)
    for a, b in zip(ls, ls[1:]):
        g = (wins[b]["wall"] / wins[a]["wall"]) / (b / a)
        print(f"  windowed full-crossing wall-time growth {a:g} m -> {b:g} m relative to linear: "
              f"{g:.3g}   target <= 1: {'met' if g <= 1.0 else 'NOT met'}")
        report["summary"][f"window_growth_{a:g}_{b:g}"] = g


def run_baseline(args, lengths, report, soft) -> None:
    """Tolerance calibration at 100 m, then the comparison at 100 m and 1000 m."""
    base_L = [L for L in lengths if L <= 1000.0]
    p100 = report["pcsim"].get(str(100.0), {}).get("run")
    if 100.0 not in base_L or p100 is None or p100["status"] != "ok" or "force" not in p100:
        print("  needs the 100 m pcsim run for the tolerance calibration: skipped")
        return
    print(f"  tolerance calibration at 100 m (full crossing), loosest first, until the contact-"
          f"force statistics agree with pcsim's within {100 * MATCH:g} %:")
    scales = [args.scipy_tol_scale] if args.scipy_tol_scale else list(TOL_SCALES)
    chosen, ladder = None, []
    for i, s in enumerate(scales):
        r = run_case(args, "scipy", 100.0, 0.0, tol_scale=s, check=(i == 0), wall_budget=soft)
        if i == 0 and "crosscheck" in r:
            c = r["crosscheck"]
            g = lambda k: c.get(k, float("nan"))
            print(f"  cross-check of the baseline against the pcsim core (100 m): max rel. "
                  f"difference M {g('M'):.1e}, K {g('K'):.1e}, C {g('C'):.1e}; pcsim residual of "
                  f"the baseline ODE F(t, z, g(t, z)) at 6 random states {g('residual'):.1e} "
                  f"(relative), at the baseline's static state {g('static_residual'):.1e}")
            report["scipy"]["crosscheck"] = c
        print_scipy(r, " (calibration)")
        step = {"run": r}
        if r["status"] == "ok" and "force" in r:
            step["dev"] = dev = rel_dev(r["force"], p100["force"])
            print_dev(dev)
            if max(dev.values()) <= MATCH:
                chosen = (s, r, dev)
        ladder.append(step)
        if chosen:
            break
    report["scipy"]["calibration"] = ladder
    if chosen is None:
        print("  no tolerance on the ladder matched: baseline comparison skipped")
        return
    s100, r100, dev100 = chosen
    print(f"  chosen at 100 m: rtol {r100['rtol']:.3g}, atol {r100['atol']:.3g} (worst deviation "
          f"{100 * max(dev100.values()):.4f} %)")
    ratio = r100["wall"] / p100["wall"]
    report["compare"]["100.0"] = {"t_end": r100["t_end"], "scipy_wall": r100["wall"],
                                  "pcsim_wall": p100["wall"], "ratio": ratio, "dev": dev100,
                                  "tol_scale": s100}
    report["scipy"]["100.0"] = r100
    print(f"  100 m, full crossing ({r100['t_end']:.4g} s): SciPy wall {fmt_s(r100['wall'])} / "
          f"pcsim wall {fmt_s(p100['wall'])} = {ratio:.3g}x")

    for L in [L for L in base_L if L != 100.0]:
        T_full = crossing_time(make_config(L))
        # Both codes' error norms are RMS over all unknowns: with L/100 times more unknowns
        # (most of them at rest far from the pantograph) the same tolerance is looser near the
        # contact by about sqrt(L/100), so start tighter by that factor.
        want = s100 / math.sqrt(L / 100.0)
        tries = [x for x in TOL_SCALES if x <= want * (1 + 1e-9)][: max(1, args.scipy_tries)]
        if not tries:
            tries = [want]
        print(f"  {L:g} m: tolerance scale {s100:g} / sqrt({L / 100:g}) -> starting at {tries[0]:g} "
              f"(RMS error norm over {L / 100:g}x more unknowns); a run stops after "
              f"{args.scipy_limit:.0f} s wall and both codes are compared over the simulated time "
              f"it reached (full crossing {T_full:.4g} s)")
        pf_full = report["pcsim"].get(str(L), {}).get("run")
        attempts = []
        for s in tries:
            rs = run_case(args, "scipy", L, 0.0, tol_scale=s, wall_budget=args.scipy_limit)
            Ts = rs.get("t_end", 0.0)
            short = rs["status"] == "interrupted"
            print_scipy(rs, f" (SHORTENED: stopped at t = {Ts:.4g} s of {T_full:.4g} s)" if short
                        else " (full crossing)")
            cmp = {"t_end": Ts, "tol_scale": s, "shortened": short}
            if rs["status"] not in ("ok", "interrupted") or Ts <= T_SKIP + 0.5:
                print("    baseline did not get far enough for a comparison")
                attempts.append(cmp)
                break
            if short or pf_full is None or pf_full["status"] != "ok":
                pf = run_case(args, "pcsim", L, Ts, wall_budget=soft)
                print_pcsim(pf, f" (same t_end {Ts:.4g} s as the baseline)")
            else:
                pf = pf_full
            cmp.update(scipy=rs, pcsim=pf)
            if pf["status"] == "ok":
                cmp.update(scipy_wall=rs["wall"], pcsim_wall=pf["wall"], ratio=rs["wall"] / pf["wall"])
                if "force" in rs and "force" in pf:
                    cmp["dev"] = rel_dev(rs["force"], pf["force"])
                    print_dev(cmp["dev"])
                print(f"  {L:g} m, t_end {Ts:.4g} s{' (shortened)' if short else ''}: SciPy wall "
                      f"{fmt_s(rs['wall'])} / pcsim wall {fmt_s(pf['wall'])} = {cmp['ratio']:.3g}x")
            attempts.append(cmp)
            if "dev" in cmp and max(cmp["dev"].values()) <= MATCH:
                break
        good = [a for a in attempts if "dev" in a and max(a["dev"].values()) <= MATCH]
        final = good[0] if good else (attempts[-1] if attempts else {})
        if not good and attempts:
            print(f"  {L:g} m: no tried tolerance matched within {100 * MATCH:g} %; the comparison "
                  f"below uses the tightest one tried")
        report["compare"][str(L)] = {k: v for k, v in final.items() if k not in ("scipy", "pcsim")}
        report["scipy"][str(L)] = attempts


if __name__ == "__main__":
    sys.exit(main())
