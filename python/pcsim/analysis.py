"""Linear analyses of an assembled model: busbar natural frequencies."""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .busbar_modes import fe_matrices
from .model import _busbar_params, _values

__all__ = ["busbar_matrices", "busbar_frequencies"]


def busbar_matrices(cfg: Any) -> tuple[sp.csc_matrix, sp.csc_matrix, sp.csc_matrix]:
    """(K, M, C) of the busbar's free dofs with its supports, as assembled by the C++ core."""
    K, M, C, _, _ = fe_matrices(_busbar_params(_values(cfg)["busbar"]))
    return K, M, C


def busbar_frequencies(cfg: Any, n_modes: int = 10) -> np.ndarray:
    """Lowest `n_modes` undamped natural frequencies (Hz) of the busbar on its supports."""
    K, M, _ = busbar_matrices(cfg)
    n = K.shape[0]
    if n_modes < 1:
        raise ValueError("n_modes: must be >= 1")
    n_modes = min(n_modes, n)
    if n <= 400 or n_modes >= n - 1:
        w2 = scipy.linalg.eigh(K.toarray(), M.toarray(), eigvals_only=True,
                               subset_by_index=[0, n_modes - 1])
    else:
        # shift-invert just below zero: robust for free-free (singular K) busbars
        w2 = spla.eigsh(K, k=n_modes, M=M, sigma=-1.0, which="LM", return_eigenvectors=False)
        w2 = np.sort(w2)
    return np.sqrt(np.clip(w2, 0.0, None)) / (2 * np.pi)


def linearized_modes(model: Any, y: np.ndarray, t: float = 0.0, f_max: float = np.inf,
                     yp: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Natural frequencies and damping ratios of an assembled model linearised at (t, y, y').

    The residual F(t, y, y') = 0 linearised about an equilibrium gives the pencil
    (dF/dy + s dF/dy') v = 0 (both from the C++ core's exact Jacobian); its finite
    eigenvalues s are the system's, whatever the index of the DAE (the algebraic unknowns and
    constraint multipliers give only infinite eigenvalues). Solved densely with
    ``scipy.linalg.eig``: meant for mechanisms and vehicles (hundreds of unknowns), not for a
    long busbar. Returns the oscillatory modes (Im s > 0) with 0 < f <= f_max, sorted by
    frequency: ``frequency`` (undamped, |s| / 2 pi, Hz), ``damped_frequency`` (Hz),
    ``damping_ratio`` (-Re s / |s|) and ``vectors`` (columns, state space).
    """
    n = model.size
    y = np.asarray(y, dtype=float)
    yp = np.zeros(n) if yp is None else np.asarray(yp, dtype=float)

    def dense(cj):
        d, i, p = model.jacobian(t, y, yp, cj)
        return sp.csc_matrix((d, i, p), shape=(n, n)).toarray()

    A = dense(0.0)
    B = dense(1.0) - A
    s, V = scipy.linalg.eig(A, -B)
    ok = np.isfinite(s) & (np.abs(s) < 1e12)
    s, V = s[ok], V[:, ok]
    osc = (s.imag > 1e-9 * np.maximum(np.abs(s), 1.0))
    s, V = s[osc], V[:, osc]
    f = np.abs(s) / (2 * np.pi)
    keep = (f > 0) & (f <= f_max)
    s, V, f = s[keep], V[:, keep], f[keep]
    order = np.argsort(f)
    s, V, f = s[order], V[:, order], f[order]
    return {"frequency": f, "damped_frequency": s.imag / (2 * np.pi),
            "damping_ratio": -s.real / np.abs(s), "eigenvalues": s, "vectors": V}
