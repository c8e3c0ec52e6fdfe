"""The busbar's modal form: its modes below a cut-off plus a static correction at the contact.

The FE busbar (cpp/include/pcsim/busbar/busbar.hpp) carries every nodal dof, and with them
lightly damped modes up to kHz that the integrator must follow although the analysis band
ends at 20 Hz. The modal form keeps the modes below ``busbar.modal_cutoff_hz``,

    w(x, t) = w_s(x) + sum_i phi_i(x) eta_i(t) + R(x) F(t),

with w_s the static deflection on the brackets, phi_i the mass-normalised modes
(K phi = omega^2 M phi of the FE model, the same elements and supports), and R(x) the residual
flexibility N(x)^T (K^-1 - Phi Omega^-2 Phi^T) N(x) at the contact point x: the static
response of every mode left out to the contact's own force (the mode-acceleration method, e.g.
Craig & Kurdila, *Fundamentals of Structural Dynamics*, 2nd ed., §14.3). So the static
deflection under the load is exact at any cut-off, and the modes left out answer the contact
quasi-statically instead of vibrating. The damping is the FE model's in modal coordinates,
Phi^T C Phi, a full matrix: the Rayleigh damping is that of the beam elements, whose
stiffness is not the whole K (the support springs), so it couples the modes.

Everything here is computed from the FE model's own matrices, assembled by the C++ core, so
the two forms share their elements, supports and brackets.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from . import _core

__all__ = ["modal_form", "fe_matrices"]

# Dense eigensolver up to this many free dofs (the study's 120 m busbar has 482), or up to
# _DENSE_MAX where the modes wanted are a large share of them; otherwise shift-invert Lanczos
# (scipy eigsh), its block grown until the cut-off is passed. Measured on a 30-span window
# (2 402 dofs, 180 modes below 100 Hz): dense 1.87 s, eigsh with k = 190 0.21 s.
_LANCZOS_FROM = 800
_DENSE_MAX = 3000


def fe_matrices(params: _core.BusbarParams):
    """(K, M, C, f_s, beam) of the FE busbar `params` on its free dofs, as the C++ core
    assembles them: f_s the constant load of the brackets (M V' + C V + K Y = f_s)."""
    model = _core.Model()
    beam = model.add_busbar("busbar", params)
    model.finalize()
    (d0, i0, p0), (d1, i1, p1) = model.linear_matrices()
    n, nf = model.size, beam.n_free
    A0 = sp.csc_matrix((d0, i0, p0), shape=(n, n))
    A1 = sp.csc_matrix((d1, i1, p1), shape=(n, n))
    zero = np.zeros(n)
    f_s = -np.asarray(model.residual(0.0, zero, zero))[nf:]
    return (A0[nf:, :nf].tocsc(), A1[nf:, nf:].tocsc(), A0[nf:, nf:].tocsc(), f_s, beam)


# The most modes the modal form keeps: its damping is a full matrix and the contact's row a
# dense one, so beyond a few thousand modes the FE form's banded matrices are far cheaper.
MAX_MODES = 4000


def _count_below(K, M, limit: float) -> int:
    """The number of eigenvalues of (K, M) below `limit` by Sylvester's law of inertia: the
    negative pivots of K - limit M, factored in the dofs' own (banded) order with diagonal
    pivots. Only the first block size of the Lanczos search rests on it: the search itself
    still checks that it passed the cut-off."""
    try:
        lu = spla.splu((K - limit * M).tocsc(), permc_spec="NATURAL", diag_pivot_thresh=0.0,
                       options={"SymmetricMode": True})
    except RuntimeError:  # singular: the limit is an eigenvalue
        return 64
    return int(np.count_nonzero(lu.U.diagonal() < 0))


class _BandedCholesky:
    """K = U^T U by LAPACK's banded Cholesky (dpbtrf) in the dofs' own order, in which a
    beam's stiffness is banded (half-bandwidth 3 for Hermite elements). Its solves cost
    O(n b): SuperLU's took 1.2 ms each on a 60-span window's 4 800 dofs (0.2 ms here), and
    the shift-invert Lanczos takes one per Lanczos vector. K not positive definite (a
    busbar free to move as a whole) raises LinAlgError, which _build names."""

    def __init__(self, K):
        C = sp.coo_matrix(K)
        self.n = K.shape[0]
        self.u = int(np.max(np.abs(C.row - C.col))) if C.nnz else 0
        up = C.row <= C.col
        ab = np.zeros((self.u + 1, self.n))
        np.add.at(ab, (self.u + C.row[up] - C.col[up], C.col[up]), C.data[up])
        self.cb = scipy.linalg.cholesky_banded(ab, lower=False)

    def solve(self, b):
        return scipy.linalg.cho_solve_banded((self.cb, False), b)

    def inverse_band(self) -> np.ndarray:
        """Z[d, j] = (K^-1)[j + d, j] for d = 0..u: the band of the inverse, without the rest
        of it, by the Takahashi recurrence. With L = U^T, K^-1 L = L^-T, upper triangular with
        diagonal 1 / L_jj, so for i >= j within the band, column by column from the last:
        Z_ij = (delta_ij / L_jj - sum_{k = j+1}^{j+u} Z_ik L_kj) / L_jj, every Z_ik in it
        already known and within the band (Takahashi, Fagan & Chen 1973; Erisman & Tinney,
        Comm. ACM 18, 1975). O(n u^2) instead of the n solves of the whole inverse."""
        n, u = self.n, self.u
        cb = self.cb.tolist()
        Z = [[0.0] * n for _ in range(u + 1)]
        for j in range(n - 1, -1, -1):
            kmax = min(j + u, n - 1)
            ljj = cb[u][j]
            lk = [cb[u + j - k][k] for k in range(j + 1, kmax + 1)]  # L_kj = U_jk
            for i in range(kmax, j, -1):
                acc = 0.0
                for k in range(j + 1, kmax + 1):
                    acc += (Z[i - k][k] if i >= k else Z[k - i][i]) * lk[k - j - 1]
                Z[i - j][j] = -acc / ljj
            acc = 0.0
            for k in range(j + 1, kmax + 1):
                acc += Z[k - j][j] * lk[k - j - 1]
            Z[0][j] = (1.0 / ljj - acc) / ljj
        return np.array(Z)


def _modes_below(K, M, omega_c: float, chol: _BandedCholesky | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(omega^2, mass-normalised shapes) of (K, M) below omega_c; `chol`: K's factor, if
    already made (the shift-invert Lanczos solves with it)."""
    n = K.shape[0]
    limit = omega_c**2 if omega_c < 1e150 else np.inf  # a cut-off above every mode: all

    def dense():
        if limit == np.inf:
            return scipy.linalg.eigh(K.toarray(), M.toarray())
        return scipy.linalg.eigh(K.toarray(), M.toarray(), subset_by_value=(-np.inf, limit))

    if n <= _LANCZOS_FROM or (limit == np.inf and n <= _DENSE_MAX):
        return dense()
    k = min(max(_count_below(K, M, limit) + 4, 16), n - 2) if limit < np.inf else min(64, n - 2)
    # ARPACK's own starting vector is random: a fixed one makes the modes, and so the runs,
    # the same bit for bit from one run to the next
    v0 = np.random.default_rng(0).standard_normal(n)
    chol = _BandedCholesky(K) if chol is None else chol
    OPinv = spla.LinearOperator(K.shape, matvec=chol.solve, dtype=float)  # K^-1: sigma = 0
    while True:
        w2, V = spla.eigsh(K, k=k, M=M, sigma=0.0, which="LM", v0=v0, OPinv=OPinv)
        order = np.argsort(w2)
        w2, V = w2[order], V[:, order]
        if w2[-1] > limit or k >= n - 2:
            keep = w2 <= limit
            return w2[keep], V[:, keep]
        if k >= MAX_MODES:
            raise ValueError(f"more than {MAX_MODES} modes below the cut-off; the modal form "
                             f"is meant for far fewer than the FE dofs ({n}): lower it, or "
                             f"use the FE form (0)")
        # the count below the cut-off as if omega grew with the mode number (bending's
        # grows faster, so this overshoots), between 2 and 4 times the block
        grow = 1.1 * np.sqrt(limit / max(w2[-1], 1e-300))
        k = int(min(max(2.0, grow), 4.0) * k) + 8
        if 2 * k > n and n <= _DENSE_MAX:
            return dense()  # most of them: cheaper at once
        k = min(k, n - 2)


def _with_end_attachments(K, M, w2, Phi, beam, chol):
    """The modes of a window, plus the static response to a load at each free dof of its two
    end nodes (K^-1 e), made M-orthogonal to the modes, M-orthonormalised and diagonalised by
    a Rayleigh-Ritz step (modal truncation augmentation). Their Rayleigh quotients lie above
    the cut-off (they are M-orthogonal to every mode below it), and the core keeps them
    quasi-static (BusbarModes::quasi_static). Why: where the window reaches one of the line's
    ends its static end is shorter or gone, and the core adds that change as Phi^T dS Phi; the
    change's static response lies in this span and not in the modes' (without it the contact
    force errs by up to 2 N of 50 near the line's start). Returns (omega^2, shapes, count)."""
    dofs = [beam.y_index(2 * node + a) for node in (0, beam.n_nodes - 1) for a in (0, 1)]
    dofs = [d for d in dofs if d >= 0]
    if not dofs or Phi.shape[1] >= K.shape[0]:
        return w2, Phi, 0
    E = np.zeros((K.shape[0], len(dofs)))
    E[dofs, np.arange(len(dofs))] = 1.0
    A = chol.solve(E)
    size = np.sqrt(np.einsum("ij,ij->j", A, M @ A))
    for _ in range(2):  # twice: Gram-Schmidt against the modes in the mass inner product
        A -= Phi @ (Phi.T @ (M @ A))
    s, U = scipy.linalg.eigh(A.T @ (M @ A))
    keep = s > (1e-10 * size.max()) ** 2  # what the modes do not already span
    if not np.any(keep):
        return w2, Phi, 0
    B = A @ (U[:, keep] / np.sqrt(s[keep]))
    Kr = B.T @ (K @ B)
    wr, Q = scipy.linalg.eigh(0.5 * (Kr + Kr.T))
    return np.concatenate([w2, wr]), np.hstack([Phi, B @ Q]), int(keep.sum())


def _build(params: _core.BusbarParams, cutoff_hz: float, correction: bool) -> dict:
    try:
        return _build_unchecked(params, cutoff_hz, correction)
    except Exception as exc:  # LAPACK/ARPACK/SuperLU failures on absurd inputs: name the key
        message = str(exc)
        if message.startswith("busbar.modal_cutoff_hz: "):
            raise ValueError(message) from None
        raise ValueError(f"busbar.modal_cutoff_hz: the modal form of this busbar could not be "
                         f"computed ({type(exc).__name__}: {message}); check its EI, masses "
                         f"and supports, or use the FE form (0)") from None


def _build_unchecked(params: _core.BusbarParams, cutoff_hz: float, correction: bool) -> dict:
    K, M, C, f_s, beam = fe_matrices(params)
    if not (np.all(np.isfinite(K.data)) and np.all(np.isfinite(M.data))
            and np.all(np.isfinite(C.data)) and np.all(np.isfinite(f_s))):
        raise ValueError("busbar.modal_cutoff_hz: the busbar's matrices are not finite")
    nf = K.shape[0]
    windowed = params.window.enabled
    if windowed:  # the modes of the window inside the line: both static ends at full length
        K = K.tolil()
        for front, node in ((False, 0), (True, beam.n_nodes - 1)):
            S = np.asarray(beam.interior_static_end_stiffness(front)).reshape(2, 2)
            for a in range(2):
                for b in range(2):
                    fa, fb = beam.y_index(2 * node + a), beam.y_index(2 * node + b)
                    if fa >= 0 and fb >= 0 and S[a, b] != 0:
                        K[fa, fb] += S[a, b]
        K = K.tocsc()
    omega_c = 2 * np.pi * cutoff_hz
    chol = _BandedCholesky(K)
    w2, Phi = _modes_below(K, M, omega_c, chol)
    if len(w2) == 0:
        lowest = spla.eigsh(K, k=1, M=M, sigma=0.0, which="LM")[0][0] if nf > 2 else \
            scipy.linalg.eigh(K.toarray(), M.toarray(), eigvals_only=True)[0]
        f1 = np.sqrt(max(lowest, 0.0)) / (2 * np.pi)
        raise ValueError(f"busbar.modal_cutoff_hz: no mode of the busbar below {cutoff_hz:g} Hz "
                         f"(its lowest is at {f1:.4g} Hz)")
    if len(w2) > MAX_MODES:
        raise ValueError(f"busbar.modal_cutoff_hz: {len(w2)} modes below {cutoff_hz:g} Hz, "
                         f"over {MAX_MODES}; the modal form is meant for far fewer than the FE "
                         f"dofs ({nf}): lower it, or use the FE form (0)")
    if not (np.all(np.isfinite(w2)) and np.all(w2 > 0) and np.all(np.isfinite(Phi))):
        raise ValueError("busbar.modal_cutoff_hz: the busbar's modes are not finite and "
                         "positive (check its EI, masses and supports)")
    quasi_static = 0
    if windowed:
        w2, Phi, quasi_static = _with_end_attachments(K, M, w2, Phi, beam, chol)
    # the busbar's damping (Rayleigh on the beam elements, support dampers) in modal
    # coordinates: not diagonal, the support springs are in K but not in C
    Cm = Phi.T @ (C @ Phi)
    Cm = 0.5 * (Cm + Cm.T)
    # in a window the core solves w_s itself at every position of the window
    y_s = np.zeros(nf) if windowed else chol.solve(f_s)
    # residual flexibility on each element's 4 nodal dofs (fixed dofs: 0): the element's
    # block of K^-1, which lies within K's band
    nn = beam.n_nodes
    free = np.array([beam.y_index(d) for d in range(2 * nn)])  # offset 0: the free index
    ne = nn - 1
    G = np.zeros((ne, 4, 4))
    if correction:
        Z = chol.inverse_band()
        F = np.stack([free[2 * np.arange(ne) + i] for i in range(4)], axis=1)  # (ne, 4)
        Fi, Fj = F[:, :, None], F[:, None, :]
        ok = (Fi >= 0) & (Fj >= 0)
        d = np.abs(Fi - Fj)
        if np.any(d[ok] > chol.u):
            raise ValueError("busbar.modal_cutoff_hz: an element's dofs lie outside the "
                             "stiffness matrix's band")
        G = np.where(ok, Z[np.minimum(d, chol.u), np.maximum(np.minimum(Fi, Fj), 0)], 0.0)
        for a in range(0, ne, 256):  # (elements, 4, modes) blocks of at most 256 elements
            f = F[a:a + 256]
            P = np.where((f >= 0)[:, :, None], Phi[np.maximum(f, 0)], 0.0)
            G[a:a + 256] -= np.einsum("eik,ejk->eij", P / w2, P)
        G = 0.5 * (G + G.transpose(0, 2, 1))
    if not all(np.all(np.isfinite(a)) for a in (Cm, y_s, G)):
        raise ValueError("busbar.modal_cutoff_hz: the modal form's damping, static deflection "
                         "or residual flexibility is not finite (check the busbar's EI, masses "
                         "and supports)")
    return {"omega": np.sqrt(w2), "damping": Cm, "shapes": Phi, "static_y": y_s,
            "flexibility": G.reshape(ne, 16), "quasi_static": quasi_static}


_CACHE: dict = {}  # modal data by the busbar's parameters, cut-off and correction


def _key(p: _core.BusbarParams) -> tuple:
    s = tuple((q.x, q.stiffness, q.damping, q.mass, q.rotational_stiffness, q.rigid)
              for q in p.supports)
    b, w = p.brackets, p.window
    return (w.enabled, w.static_end_length, tuple(p.node_x), p.EI, p.mass_per_length,
            p.rayleigh_alpha, p.rayleigh_beta, str(p.left_end), str(p.right_end), s,
            (b.x0, b.dx, tuple(b.y)))


def modal_form(params: _core.BusbarParams, cutoff_hz: float,
               static_correction: bool = True) -> _core.BusbarModes:
    """The BusbarModes of the FE busbar `params`: its modes up to `cutoff_hz` and, with
    `static_correction`, the residual flexibility of those left out. In a window
    (`params.window`) the modes are the window's with both static ends at full length, the
    window inside the line; the core keeps w_s and the layers (busbar.hpp, BusbarModes). A
    run builds the same busbar for every static solve of the preload calibration: computed
    once (cached on the busbar's parameters)."""
    key = (_key(params), float(cutoff_hz), bool(static_correction))
    if key not in _CACHE:
        if len(_CACHE) >= 8:
            _CACHE.pop(next(iter(_CACHE)))  # the oldest
        _CACHE[key] = _build(params, cutoff_hz, static_correction)
    d = _CACHE[key]
    m = _core.BusbarModes()
    m.omega = d["omega"].tolist()
    m.damping = d["damping"].ravel().tolist()
    m.shapes = d["shapes"].ravel().tolist()
    m.static_y = d["static_y"].tolist()
    m.flexibility = d["flexibility"].ravel().tolist()
    m.quasi_static = d["quasi_static"]
    return m
