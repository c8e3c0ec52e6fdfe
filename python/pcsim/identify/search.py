"""The identification's numerics, apart from pcsim's runs: the parameter box, the design,
the surrogate search, the sensitivities and the identifiability analysis.

Everything works in unit coordinates u in [0, 1]^d (linear or logarithmic in each
parameter), on standardised residuals z_i = (prediction_i - target_i) / s_i, where s_i
combines the target's own uncertainty with the seed noise of its prediction, so that the
objective sum z_i^2 is a chi-square and its Hessian gives the parameters' covariance.

``evaluate(points, mask)`` is the caller's: full runs at the parameter sets ``points``
(physical values, one array each) of the targets selected by the boolean ``mask``,
returning per point ``(mean, var)`` arrays over all targets (seed mean and seed variance;
NaN where not run or failed).  The search never needs to know that these are simulations.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Box", "Run", "Search", "identifiability"]


@dataclass(frozen=True)
class Box:
    lower: np.ndarray
    upper: np.ndarray
    log: np.ndarray   # bool per parameter

    @property
    def d(self) -> int:
        return len(self.lower)

    def _ln(self) -> tuple[np.ndarray, np.ndarray]:
        """ln(lower) and ln(upper / lower) of the log-scaled parameters (0 elsewhere)."""
        lo = np.where(self.log, self.lower, 1.0)
        up = np.where(self.log, self.upper, 1.0)
        return np.log(lo), np.log(up / lo)

    def to_phys(self, u: np.ndarray) -> np.ndarray:
        u = np.asarray(u, dtype=float)
        ln_lo, ln_r = self._ln()
        return np.where(self.log, np.exp(ln_lo + u * ln_r),
                        self.lower + u * (self.upper - self.lower))

    def to_unit(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        ln_lo, ln_r = self._ln()
        lg = (np.log(np.where(self.log, x, 1.0)) - ln_lo) / np.where(self.log, ln_r, 1.0)
        return np.where(self.log, lg, (x - self.lower) / (self.upper - self.lower))

    def dphys_du(self, u: np.ndarray) -> np.ndarray:
        """d x / d u at ``u``: the chain rule from unit to physical coordinates."""
        _, ln_r = self._ln()
        return np.where(self.log, self.to_phys(u) * ln_r, self.upper - self.lower)


@dataclass
class Run:
    """One parameter set run in full."""
    index: int
    stage: str                 # 'design', 'search', 'explore', 'sensitivity', 'cv:<group>'
    u: np.ndarray
    x: np.ndarray
    mean: np.ndarray           # per target (NaN: not run / failed)
    var: np.ndarray            # seed variance per target
    objective: float = math.nan
    predicted: float = math.nan  # the surrogate's objective there, before the run


@dataclass
class Search:
    box: Box
    values: np.ndarray         # target values
    sigma: np.ndarray          # the targets' own uncertainty
    evaluate: Callable[[list[np.ndarray], np.ndarray], list[tuple[np.ndarray, np.ndarray]]]
    n_seeds: int
    target_runs: int = 1
    initial_points: int = 0
    iterations: int = 8
    tolerance: float = 0.01
    fd_step: float = 0.05
    seed: int = 1
    groups: Sequence[str] = ()          # per target: its group (cross-validation folds)
    log: Callable[[str], None] = lambda text: None
    runs: list[Run] = field(default_factory=list)
    scale: np.ndarray | None = None     # s_i, fixed after the design
    # (seed variance per target, seeds it is over) at a parameter set, on more seeds than
    # the fit's; None: the fit seeds' variance at the box centre
    noise: Callable[[np.ndarray], tuple[np.ndarray, int]] | None = None
    noise_dof: int = 0

    # -- runs ------------------------------------------------------------------------
    def _run(self, us: list[np.ndarray], stage: str | list[str],
             mask: np.ndarray | None = None, predicted: list[float] | None = None) -> list[Run]:
        mask = np.ones(len(self.values), bool) if mask is None else mask
        xs = [self.box.to_phys(u) for u in us]
        res = self.evaluate(xs, mask) if xs else []
        out = []
        for i, (u, x, (mean, var)) in enumerate(zip(us, xs, res)):
            r = Run(len(self.runs), stage if isinstance(stage, str) else stage[i], u, x,
                    np.asarray(mean, float), np.asarray(var, float),
                    predicted=(predicted[i] if predicted else math.nan))
            self.runs.append(r)
            out.append(r)
        if self.scale is not None:
            for r in out:
                r.objective = self.objective(r.mean, mask)
        return out

    def z(self, mean: np.ndarray) -> np.ndarray:
        return (mean - self.values) / self.scale

    def objective(self, mean: np.ndarray, mask: np.ndarray | None = None) -> float:
        z = self.z(mean)
        if mask is not None:
            z = z[mask]
        return float(np.sum(z ** 2)) if np.all(np.isfinite(z)) else math.nan

    def _set_scale(self, centre: Run) -> None:
        """s_i^2 = sigma_i^2 + v_i (1/n + 1/target_runs), v_i the seed variance of the
        metric at the box centre: over the fit seeds and the extra noise seeds if the
        caller gives ``noise`` (the prediction is a mean of n seeds; a target of one run
        scatters with the seed spread itself).  With common random numbers every parameter
        set shares the seeds, so pooling the design's variances would add no degrees of
        freedom: only more seeds do."""
        if self.noise is not None:
            var, n_noise = self.noise(centre.x)
        else:
            var, n_noise = centre.var, self.n_seeds
        self.seed_var = np.nan_to_num(np.asarray(var, float)) if n_noise > 1 else \
            np.zeros(len(self.values))
        self.noise_dof = max(0, n_noise - 1)
        k = 1.0 / self.n_seeds + (1.0 / self.target_runs if self.target_runs else 0.0)
        self.scale = np.sqrt(self.sigma ** 2 + self.seed_var * k)
        for r in self.runs:
            r.objective = self.objective(r.mean)

    # -- surrogate -------------------------------------------------------------------
    def _fit(self, mask: np.ndarray):
        """A thin-plate-spline radial basis surrogate of z over u (SciPy), per target."""
        from scipy.interpolate import RBFInterpolator

        ok = [r for r in self.runs if np.all(np.isfinite(r.mean[mask]))]
        if len(ok) < self.box.d + 2:
            return None
        U = np.array([r.u for r in ok])
        Z = np.array([self.z(r.mean)[mask] for r in ok])
        # keep distinct points only (a repeated parameter set would make the system singular)
        _, keep = np.unique(np.round(U, 12), axis=0, return_index=True)
        keep = np.sort(keep)
        rbf = RBFInterpolator(U[keep], Z[keep], kernel="thin_plate_spline", degree=1,
                              smoothing=1e-9)
        return rbf

    def _minimise(self, rbf, seed: int) -> tuple[np.ndarray, float]:
        from scipy.optimize import differential_evolution

        res = differential_evolution(lambda u: float(np.sum(rbf(u[None])[0] ** 2)),
                                     [(0.0, 1.0)] * self.box.d,
                                     seed=seed, tol=1e-8, maxiter=300, polish=True,
                                     init="sobol")
        return np.clip(res.x, 0.0, 1.0), float(res.fun)

    def _explore(self, rbf, seed: int) -> np.ndarray:
        """The best surrogate point among space-filling candidates away from every run."""
        from scipy.stats import qmc

        cand = qmc.Sobol(self.box.d, seed=seed).random(256)
        U = np.array([r.u for r in self.runs])
        dist = np.min(np.linalg.norm(cand[:, None, :] - U[None], axis=2), axis=1)
        far = cand[dist > 0.1 * math.sqrt(self.box.d)] if np.any(dist > 0.1 * math.sqrt(self.box.d)) \
            else cand[np.argsort(dist)[-8:]]
        return far[int(np.argmin(np.sum(rbf(far) ** 2, axis=1)))]

    # -- the stages ------------------------------------------------------------------
    def design(self) -> list[Run]:
        from scipy.stats import qmc

        d = self.box.d
        n = self.initial_points or 4 * d + 1
        pts = [np.full(d, 0.5)]
        if n > 1:
            pts += list(qmc.LatinHypercube(d, seed=self.seed).random(n - 1))
        runs = self._run(pts, "design")
        self._set_scale(runs[0])
        return runs

    def best(self, mask: np.ndarray | None = None) -> Run:
        cand = [r for r in self.runs if r.stage in ("design", "search", "explore")
                and math.isfinite(self.objective(r.mean, mask))]
        if not cand:
            raise RuntimeError("no parameter set ran successfully at every target")
        return min(cand, key=lambda r: self.objective(r.mean, mask))

    def search(self) -> Run:
        mask = np.ones(len(self.values), bool)
        history = [self.best().objective]
        for k in range(self.iterations):
            rbf = self._fit(mask)
            if rbf is None:
                self.log("too few successful runs for the surrogate; stopping the search")
                break
            u, pred = self._minimise(rbf, self.seed + 1 + k)
            U = np.array([r.u for r in self.runs])
            stage = "search"
            if np.min(np.linalg.norm(U - u, axis=1)) < 0.01:  # already run: look elsewhere
                u, stage = self._explore(rbf, self.seed + 101 + k), "explore"
                pred = float(np.sum(rbf(u[None])[0] ** 2))
            run = self._run([u], stage, predicted=[pred])[0]
            history.append(self.best().objective)
            self.log(f"round {k + 1}: {stage} run {run.index}, objective {run.objective:.4g} "
                     f"(surrogate {pred:.4g}); best {history[-1]:.4g}")
            if k >= 2 and len(history) >= 3:
                gain = (history[-3] - history[-1]) / max(history[-3], 1e-300)
                close = abs(run.objective - pred) <= max(0.1 * run.objective, 1.0)
                if gain < self.tolerance and close:
                    self.log(f"converged: best objective improved {gain:.2%} in two rounds")
                    break
        return self.best()

    def sensitivities(self, best: Run) -> tuple[np.ndarray, list[Run]]:
        """Forward (backward at the upper bound) differences of the seed means at ``best``:
        d mean_i / d u_j, one run per parameter."""
        h = self.fd_step
        us, signs = [], []
        for j in range(self.box.d):
            u = best.u.copy()
            sgn = 1.0 if u[j] + h <= 1.0 else -1.0
            u[j] += sgn * h
            us.append(u)
            signs.append(sgn)
        runs = self._run(us, "sensitivity")
        J = np.column_stack([(r.mean - best.mean) / (s * h) for r, s in zip(runs, signs)])
        return J, runs

    def cross_validate(self) -> list[dict]:
        """Leave one group out: the surrogate fitted on the rest, its optimum run for the
        held-out group only."""
        folds = []
        names = list(dict.fromkeys(self.groups))
        if len(names) < 2:
            return folds
        for g in names:
            held = np.array([x == g for x in self.groups])
            rbf = self._fit(~held)
            if rbf is None:
                continue
            u, pred = self._minimise(rbf, self.seed + 1000)
            run = self._run([u], f"cv:{g}", mask=held)[0]
            run.objective = self.objective(run.mean, held)
            folds.append({"group": g, "u": u, "x": run.x, "fit_objective": pred,
                          "run": run, "mask": held})
        return folds


def identifiability(J_z: np.ndarray, box: Box, u: np.ndarray, names: Sequence[str],
                    corr_limit: float = 0.9, dof: int = 0) -> dict:
    """The Gauss-Newton picture at the best run: ``J_z`` = d z / d u (standardised residuals
    per unit coordinate).  Covariance of u = (J^T J)^+; a parameter is *fixed by the data*
    when its 95 % interval covers less than half its bound interval (+-t SE, t Student's
    quantile for ``dof`` degrees of freedom of the seed-noise estimate, 1.96 if 0 = known); pairs
    with |correlation| > ``corr_limit`` trade off; singular directions whose value is below
    1 (moving along them across the whole box changes the chi-square by less than one) are
    not resolved."""
    d = J_z.shape[1]
    F = J_z.T @ J_z
    # A vanishing prior (sd 10^4 box widths) keeps the inverse defined along directions the
    # targets do not see, so that they show as an unbounded error and as the correlation
    # of the parameters moving together along them (a pseudo-inverse would drop them).
    C = np.linalg.inv(F + 1e-8 * np.eye(d))
    se_u = np.sqrt(np.clip(np.diag(C), 0.0, None))
    corr = C / np.outer(se_u, se_u)
    se_u = np.where(se_u > 100.0, np.inf, se_u)   # not bounded by the data at all
    se_x = se_u * box.dphys_du(u)
    _, s, Vt = np.linalg.svd(np.vstack([J_z, np.zeros((max(0, d - J_z.shape[0]), d))]),
                             full_matrices=False)
    from scipy.stats import t as student

    t95 = float(student.ppf(0.975, dof)) if dof > 0 else 1.96
    fixed = [bool(t95 * se_u[j] < 0.25) for j in range(d)]
    pairs = [(names[a], names[b], float(corr[a, b])) for a in range(d) for b in range(a + 1, d)
             if np.isfinite(corr[a, b]) and abs(corr[a, b]) > corr_limit]
    unresolved = [{"singular_value": float(s[k]),
                   "direction": {names[j]: float(Vt[k, j]) for j in range(d)
                                 if abs(Vt[k, j]) > 0.2}}
                  for k in range(len(s)) if s[k] < 1.0]
    at_bound = [names[j] for j in range(d) if u[j] < 0.01 or u[j] > 0.99]
    return {"t95": t95, "se_u": se_u, "se": se_x, "corr": corr, "fixed": fixed, "pairs": pairs,
            "singular_values": s, "unresolved": unresolved, "at_bound": at_bound}
