"""Small builders of FE models straight on the C++ core, shared by the verification tests."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from pcsim import _core


def beam_params(nodes, EI, m, left="pinned", right="pinned", supports=(), probes=(),
                alpha=0.0, beta=0.0):
    p = _core.BusbarParams()
    p.node_x = list(map(float, nodes))
    p.EI, p.mass_per_length = EI, m
    p.rayleigh_alpha, p.rayleigh_beta = alpha, beta
    p.left_end = getattr(_core.BeamEnd, left)
    p.right_end = getattr(_core.BeamEnd, right)
    sl = []
    for s in supports:
        q = _core.BusbarSupport()
        for k, v in s.items():
            setattr(q, k, v)
        sl.append(q)
    p.supports = sl
    p.probes = list(map(float, probes))
    return p


def stiffness_mass(model, beam):
    """(K, M) of the beam's free dofs from the model's constant matrices."""
    (d0, i0, p0), (d1, i1, p1) = model.linear_matrices()
    n = model.size
    A0 = sp.csc_matrix((d0, i0, p0), shape=(n, n))
    A1 = sp.csc_matrix((d1, i1, p1), shape=(n, n))
    o, nf = beam.offset, beam.n_free
    K = A0[o + nf:o + 2 * nf, o:o + nf]
    M = A1[o + nf:o + 2 * nf, o + nf:o + 2 * nf]
    return K.tocsc(), M.tocsc()


def options(t_end, dt, rtol=1e-8, atol=1e-12, **kw):
    o = _core.SolverOptions()
    o.t_end, o.output_interval, o.rtol, o.atol = t_end, dt, rtol, atol
    for k, v in kw.items():
        setattr(o, k, v)
    return o


def run(model, opts):
    model.finalize()
    r = _core.Integrator(model, opts).run()
    assert r.status == "ok", r.message
    names = r.output_names
    return r, {n: r.outputs[:, i] for i, n in enumerate(names)}


def oscillator_params(masses, stiffness, damping, static_force, speed, x0=0.0):
    p = _core.OscillatorParams()
    p.masses, p.stiffness, p.damping = list(masses), list(stiffness), list(damping)
    p.static_force, p.speed, p.x0 = list(static_force), speed, x0
    return p


def contact_params(k, c=0.0, gap0=0.0):
    c_ = _core.ContactParams()
    c_.stiffness, c_.damping, c_.gap0 = k, c, gap0
    return c_


def uniform_nodes(length, n_el):
    return np.linspace(0.0, length, n_el + 1)


def assert_jacobian_matches_central_differences(model, t, y, yp, cj, tol=1e-5):
    """The model's iteration matrix dF/dy + cj dF/dy' at (t, y, yp) against central
    differences of its residual, every entry of the dense matrix, relative to each row's
    largest (at least 1). Returns the assembled matrix in CSC form."""
    n = model.size
    data, indices, indptr = model.jacobian(t, y, yp, cj)
    Jc = sp.csc_matrix((data, indices, indptr), shape=(n, n))
    J = Jc.toarray()
    fd = np.zeros((n, n))
    for j in range(n):
        h = 1e-6 * max(1.0, abs(y[j]))
        e = np.zeros(n)
        e[j] = h
        fd[:, j] = (np.asarray(model.residual(t, y + e, yp + cj * e))
                    - np.asarray(model.residual(t, y - e, yp - cj * e))) / (2 * h)
    assert np.all(np.isfinite(J))
    scale = np.maximum(np.abs(fd).max(axis=1, keepdims=True), 1.0)
    err = np.abs(J - fd) / scale
    assert err.max() < tol, np.unravel_index(np.argmax(err), err.shape)
    return Jc
