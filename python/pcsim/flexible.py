"""Flexible links for the floating-frame-of-reference multibody engine.

A straight link is meshed with 3-D Euler-Bernoulli frame elements (axial, torsion, bending
in two planes; 6 dof per node) along the body-frame x axis, centred on its mid-point (the
frame origin is the undeformed centre of mass of a uniform link). Its modes come from
``scipy.linalg.eigh``:

* ``"free"``: free-free modes, the six rigid-body modes dropped;
* ``"craig-bampton"``: Craig-Bampton reduction with all six dof of the boundary (joint) nodes
  kept as constraint modes plus fixed-interface modes, then orthonormalised (eigenproblem of
  the reduced matrices) and the six rigid-body modes dropped -- the usual way a CB basis
  enters a floating-frame code (e.g. MSC ADAMS/Flex), since the frame already carries the
  rigid motion.

Both truncations (the fixed-interface modes, and the orthonormalised modes kept) end on a
whole cluster of equal frequencies (``_cluster_end``): a tube's two bending planes share each
frequency, and within such a pair the eigensolver's vectors are arbitrary (they differ between
LAPACK builds), so a basis that kept one of the two would bend in an arbitrary plane. So a
link may carry one mode more than asked for. Within a cluster the vectors are then turned to
a canonical choice (``_canonical_modes``: in-plane (body x-y) bending first), and every
mode's sign fixed, so that the modal coordinates a run writes are the same on every machine.

The translational inertia is represented by mass points at four Gauss points per element
with the element's interpolation (linear axial, cubic Hermite bending): sums over them are
exactly the consistent-mass integrals, so the engine's inertia shape integrals
(Shabana, *Dynamics of Multibody Systems*, 3rd ed., ch. 5) equal those of the FE model the
modes were computed with. The cross sections' rotary inertia (torsion and, optionally,
bending rotary inertia) is lumped at the nodes. Modes are mass-normalised, so the modal mass
is the identity and the modal stiffness is diag(omega^2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import linalg

__all__ = ["BeamSection", "FlexibleLink", "LOAD_CASES", "beam_link", "cantilever_frequencies"]

# The inertia-load coefficients of the engine's geometric stiffening, in its order
# (cpp/include/pcsim/multibody/system.hpp): the frame origin's acceleration less gravity, the
# angular acceleration and the six products of the angular velocity, all in body axes.
LOAD_CASES = ("abar_x", "abar_y", "abar_z", "alpha_x", "alpha_y", "alpha_z",
              "w_x^2", "w_y^2", "w_z^2", "w_x w_y", "w_y w_z", "w_z w_x")


def _unit_field(k, x):
    """Acceleration (per unit load coefficient k) of the body-frame points x (n, 3): the
    inertia load on a unit mass there is minus this."""
    x = np.asarray(x, dtype=float)
    e = np.eye(3)
    if k < 3:
        return np.broadcast_to(e[k], x.shape).copy()
    if k < 6:
        return np.cross(e[k - 3], x)
    if k < 9:  # w_a^2: w (w . x) - |w|^2 x with w = e_a
        a = k - 6
        return x[:, [a]] * e[a] - x
    a, b = {9: (0, 1), 10: (1, 2), 11: (2, 0)}[k]  # w_a w_b: x_b e_a + x_a e_b
    return x[:, [b]] * e[a] + x[:, [a]] * e[b]


def _hermite_slope(xi, l):
    """d/dx of the cubic Hermite shape functions (element length l) at xi in [0, 1]."""
    return np.array([(-6 * xi + 6 * xi**2) / l, 1 - 4 * xi + 3 * xi**2, (6 * xi - 6 * xi**2) / l,
                     -2 * xi + 3 * xi**2])

_GAUSS = np.polynomial.legendre.leggauss(4)
MAX_MODES = 12  # modal coordinates per body in the engine (kMaxModes, checked by add_body)


@dataclass(frozen=True)
class BeamSection:
    """Uniform section: E (Pa), G (Pa), rho (kg/m^3), A (m^2), Iy, Iz (m^4, bending about
    the section's y and z axes), J (m^4, torsion constant); rotary inertia of the bending
    kind is included when ``bending_rotary_inertia`` is set (Rayleigh beam mass)."""

    E: float
    G: float
    rho: float
    A: float
    Iy: float
    Iz: float
    J: float
    bending_rotary_inertia: bool = False

    def __post_init__(self):
        for name in ("E", "G", "rho", "A", "Iy", "Iz", "J"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"BeamSection.{name}: must be a finite number > 0, got {v!r}")

    @classmethod
    def tube(cls, outer_diameter, wall, E=210e9, G=81e9, rho=7850.0):
        """Circular tube (m); steel defaults (EN 1993-1-1 3.2.6: E = 210 GPa, G = 81 GPa)."""
        if not (outer_diameter > 0 and 0 < wall <= outer_diameter / 2):
            raise ValueError("BeamSection.tube: need outer_diameter > 0 and 0 < wall <= diameter/2")
        ro, ri = outer_diameter / 2, outer_diameter / 2 - wall
        A = math.pi * (ro**2 - ri**2)
        I = math.pi / 4 * (ro**4 - ri**4)
        return cls(E=E, G=G, rho=rho, A=A, Iy=I, Iz=I, J=2 * I)


def _hermite(xi, l):
    """Cubic Hermite shape functions and their 2nd derivatives on [0, 1] (element length l)."""
    N = np.array([1 - 3 * xi**2 + 2 * xi**3, l * (xi - 2 * xi**2 + xi**3), 3 * xi**2 - 2 * xi**3,
                  l * (-(xi**2) + xi**3)])
    return N


def _element_interpolation(xi, l):
    """3 x 12 matrix: displacement (u, v, w) of the centroid line at xi from the element dofs
    [u, v, w, rx, ry, rz] of both nodes (v uses rz = dv/dx, w uses ry = -dw/dx)."""
    H = _hermite(xi, l)
    Nm = np.zeros((3, 12))
    Nm[0, 0], Nm[0, 6] = 1 - xi, xi
    Nm[1, 1], Nm[1, 5], Nm[1, 7], Nm[1, 11] = H[0], H[1], H[2], H[3]
    Nm[2, 2], Nm[2, 4], Nm[2, 8], Nm[2, 10] = H[0], -H[1], H[2], -H[3]
    return Nm


def _element_stiffness(sec: BeamSection, l: float) -> np.ndarray:
    K = np.zeros((12, 12))
    ea, gj = sec.E * sec.A / l, sec.G * sec.J / l
    for (a, b), k in (((0, 6), ea), ((3, 9), gj)):
        K[np.ix_([a, b], [a, b])] += k * np.array([[1, -1], [-1, 1]])
    def bend(EI, idx, sgn):
        c = EI / l**3
        kb = c * np.array([[12, 6 * l, -12, 6 * l], [6 * l, 4 * l * l, -6 * l, 2 * l * l],
                           [-12, -6 * l, 12, -6 * l], [6 * l, 2 * l * l, -6 * l, 4 * l * l]])
        S = np.diag([1, sgn, 1, sgn])
        K[np.ix_(idx, idx)] += S @ kb @ S
    bend(sec.E * sec.Iz, [1, 5, 7, 11], 1.0)     # x-y plane: v, rz
    bend(sec.E * sec.Iy, [2, 4, 8, 10], -1.0)    # x-z plane: w, ry = -w'
    return K


@dataclass
class FlexibleLink:
    """A meshed link and its modal basis, ready for ``pcsim._core.FlexibleData``."""

    length: float
    section: BeamSection
    node_x: np.ndarray            # (nn, 3) body frame
    K: np.ndarray                 # full FE stiffness (6 nn square)
    M: np.ndarray                 # full FE mass
    point_mass: np.ndarray        # (np,)
    point_x: np.ndarray           # (np, 3)
    point_N: np.ndarray           # (np, 3, 6 nn): displacement of each mass point from the dofs
    node_inertia: np.ndarray      # (nn, 3, 3)
    kind: str = ""
    boundary_nodes: tuple = ()
    modes: np.ndarray = field(default=None)   # (6 nn, nf) mass-normalised
    frequencies: np.ndarray = field(default=None)  # Hz
    damping_ratio: float = 0.0

    @property
    def n_nodes(self):
        return self.node_x.shape[0]

    @property
    def mass(self):
        return float(self.point_mass.sum())

    def node_at(self, distance: float) -> int:
        """Index of the node nearest to `distance` from the link's start."""
        return int(np.argmin(np.abs(self.node_x[:, 0] + self.length / 2 - distance)))

    def mode_table(self) -> str:
        """Printable table: mode, kind, frequency, boundary set."""
        rows = [f"{'mode':>4}  {'kind':<14} {'f (Hz)':>10}  boundary nodes"]
        for k, f in enumerate(self.frequencies):
            rows.append(f"{k + 1:>4}  {self.kind:<14} {f:>10.3f}  {list(self.boundary_nodes)}")
        return "\n".join(rows)

    def axial_force(self, anchor: int, k: int, x):
        """Axial force (N, tension > 0) at body-frame abscissae x of the link held at node
        `anchor` under the inertia load of unit coefficient k (LOAD_CASES): the statics of the
        straight beam, the distributed load rho A (-a_x) carried to the anchor from both free
        ends. Exact for the uniform link (a_x is linear along the axis)."""
        mu = self.section.rho * self.section.A
        xa = self.node_x[anchor % self.n_nodes, 0]
        lo, hi = self.node_x[0, 0], self.node_x[-1, 0]
        # a_x(s) = c0 + c1 s along the axis
        c0 = _unit_field(k, np.zeros((1, 3)))[0, 0]
        c1 = _unit_field(k, np.array([[1.0, 0, 0]]))[0, 0] - c0
        x = np.asarray(x, dtype=float)
        prim = lambda s: -mu * (c0 * s + 0.5 * c1 * s * s)  # integral of the load density
        beyond = prim(hi) - prim(x)        # load on (x, hi]: pulls the part x.. away if > 0
        before = prim(x) - prim(lo)        # load on [lo, x)
        return np.where(x >= xa, beyond, -before)

    def geometric_stiffness(self, anchor: int = 0) -> np.ndarray:
        """Modal geometric stiffness of the twelve unit inertia-load cases (LOAD_CASES), an
        array (12, n_modes, n_modes): Phi^T K_G(N_k) Phi with K_G(N) = int N (v'^T v' +
        w'^T w') dx the geometric stiffness of the axial force N_k of the link held at node
        `anchor` (Wallrapp's standard input data; the anchor is the joint the link's load
        leaves by, e.g. the pin of a pendulum or the hub of a rotor blade). The bending
        slopes are integrated by 4-point Gauss quadrature on each element (exact: N is at
        most quadratic, the slopes quadratic)."""
        if self.modes is None:
            raise ValueError("geometric_stiffness: the link has no modes")
        if not (isinstance(anchor, (int, np.integer)) and -self.n_nodes <= anchor < self.n_nodes):
            raise ValueError(f"anchor: must be a node index of the link (0..{self.n_nodes - 1}), "
                             f"got {anchor!r}")
        nn, ndof = self.n_nodes, 6 * self.n_nodes
        xs = self.node_x[:, 0]
        gp, gw = _GAUSS
        out = np.zeros((len(LOAD_CASES), self.modes.shape[1], self.modes.shape[1]))
        for k in range(len(LOAD_CASES)):
            KG = np.zeros((ndof, ndof))
            for e in range(nn - 1):
                l = xs[e + 1] - xs[e]
                dofs = np.arange(6 * e, 6 * e + 12)
                for xg, wg in zip(gp, gw):
                    xi = 0.5 * (xg + 1)
                    N = self.axial_force(anchor, k, xs[e] + xi * l)
                    if N == 0.0:
                        continue
                    d = _hermite_slope(xi, l)
                    bv, bw = np.zeros(12), np.zeros(12)
                    bv[[1, 5, 7, 11]] = d                      # v' from v, rz
                    bw[[2, 4, 8, 10]] = d * np.array([1, -1, 1, -1])  # w' from w, ry = -w'
                    KG[np.ix_(dofs, dofs)] += 0.5 * wg * l * N * (np.outer(bv, bv) + np.outer(bw, bw))
            out[k] = self.modes.T @ KG @ self.modes
        return out

    def flexible_data(self, core=None, anchor: int | None = None):
        """Build the C++ FlexibleData (modal damping ratio applied to every mode); with an
        `anchor` node, the geometric stiffening of the link held there (geometric_stiffness)."""
        if core is None:
            from . import _core as core
        nf = self.modes.shape[1]
        nn = self.n_nodes
        Phi = self.modes.reshape(nn, 6, nf)
        node_phi = np.ascontiguousarray(Phi[:, 0:3, :])
        node_psi = np.ascontiguousarray(Phi[:, 3:6, :])
        point_phi = np.einsum("pik,kj->pij", self.point_N, self.modes)
        w = 2 * np.pi * self.frequencies
        Kf = np.diag(w**2)
        Df = np.diag(2 * self.damping_ratio * w)
        fd = core.FlexibleData(nf, self.point_mass, self.point_x, np.ascontiguousarray(point_phi),
                               self.node_x, node_phi, node_psi, self.node_inertia, Kf, Df)
        if anchor is not None:
            fd.geometric = np.ascontiguousarray(self.geometric_stiffness(anchor))
        return fd


# Relative gap between two eigenvalues below which they are one cluster: the FE matrices of a
# tube give the two planes' equal frequencies to about 1e-13 (round-off); distinct modes of
# the links are at least 1e-3 apart.
_CLUSTER_RTOL = 1e-8


def _cluster_end(lam: np.ndarray, n: int) -> int:
    """The smallest count >= n that does not split a cluster of equal eigenvalues of the
    ascending `lam` (n itself if lam[n - 1] and lam[n] differ)."""
    while 0 < n < len(lam) and abs(lam[n] - lam[n - 1]) <= _CLUSTER_RTOL * abs(lam[n]):
        n += 1
    return n


def _canonical_modes(modes: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """The mass-normalised `modes` (columns, eigenvalues `lam`) with each cluster of equal
    eigenvalues turned by the orthogonal matrix that orders it by body-y translation content
    (in-plane bending first; a small fixed, generic weight on every dof separates other ties),
    and each sign chosen so that the mode's dot product with a fixed generic vector is
    positive: a choice that does not depend on the eigensolver, unlike its own."""
    ndof = modes.shape[0]
    rng = np.random.default_rng(20261221)  # fixed: the same weights everywhere
    g = 1e-3 * rng.uniform(0.5, 1.0, ndof)
    g[1::6] += 1.0
    w = rng.standard_normal(ndof)
    out = modes.copy()
    i = 0
    while i < len(lam):
        j = _cluster_end(lam, i + 1)
        if j - i > 1:
            V = out[:, i:j]
            _, Q = linalg.eigh(V.T @ (g[:, None] * V))
            out[:, i:j] = V @ Q[:, ::-1]
        i = j
    return out * np.where(w @ out < 0, -1.0, 1.0)


def beam_link(length, section: BeamSection, n_elements=10, n_modes=4, kind="craig-bampton",
              boundary_nodes=(0, -1), n_fixed_interface=None, damping_ratio=0.0,
              stations=()) -> FlexibleLink:
    """Mesh a straight link along body x in [-L/2, L/2] and compute its modal basis.

    ``stations`` are distances from the link's start (in (0, L)) that must be nodes (joints
    between the ends, added to the Craig-Bampton boundary); the elements are spread over the
    segments in proportion to length.

    ``boundary_nodes`` (node indices, negative from the end) are the Craig-Bampton boundary
    (the joint nodes); ``n_fixed_interface`` fixed-interface modes (default ``n_modes``) are
    added to the constraint modes before orthonormalisation. ``n_modes`` <= MAX_MODES (12,
    the engine's limit) lowest non-rigid modes are kept; each count is raised to the end of
    a cluster of equal frequencies (module docstring), within MAX_MODES.
    """
    if not (isinstance(length, (int, float)) and math.isfinite(length) and length > 0):
        raise ValueError(f"length: must be > 0, got {length!r}")
    if not (isinstance(n_elements, int) and n_elements >= 1):
        raise ValueError(f"n_elements: must be an integer >= 1, got {n_elements!r}")
    if not (isinstance(n_modes, int) and 0 <= n_modes <= MAX_MODES):
        raise ValueError(f"n_modes: must be an integer in [0, {MAX_MODES}], got {n_modes!r}")
    if kind not in ("free", "craig-bampton"):
        raise ValueError(f"kind: must be 'free' or 'craig-bampton', got {kind!r}")
    if not (0 <= damping_ratio < 1):
        raise ValueError(f"damping_ratio: must be in [0, 1), got {damping_ratio!r}")
    cuts = sorted(float(c) for c in stations)
    if any(not (0 < c < length) for c in cuts):
        raise ValueError(f"stations: must lie strictly inside (0, {length}), got {cuts}")
    bounds = [0.0, *cuts, float(length)]
    xs = [0.0]
    for a, b in zip(bounds[:-1], bounds[1:]):
        k = max(1, round(n_elements * (b - a) / length))
        xs.extend(np.linspace(a, b, k + 1)[1:])
    xs = np.array(xs) - length / 2
    n_elements = len(xs) - 1
    nn = n_elements + 1
    ndof = 6 * nn
    node_x = np.column_stack([xs, np.zeros(nn), np.zeros(nn)])
    K = np.zeros((ndof, ndof))
    Mt = np.zeros((ndof, ndof))
    pm, px, pN = [], [], []
    gp, gw = _GAUSS
    mu = section.rho * section.A
    lengths = np.diff(xs)
    for e in range(n_elements):
        l = lengths[e]
        ke = _element_stiffness(section, l)
        dofs = np.arange(6 * e, 6 * e + 12)
        K[np.ix_(dofs, dofs)] += ke
        for xg, wg in zip(gp, gw):
            xi = 0.5 * (xg + 1)
            m = mu * l * 0.5 * wg
            Ne = _element_interpolation(xi, l)
            N = np.zeros((3, ndof))
            N[:, dofs] = Ne
            Mt += m * N.T @ N
            pm.append(m)
            px.append([xs[e] + xi * l, 0.0, 0.0])
            pN.append(N)
    # rotary inertia of the cross sections, lumped at the nodes (tributary length)
    trib = np.zeros(nn)
    trib[:-1] += lengths / 2
    trib[1:] += lengths / 2
    node_inertia = np.zeros((nn, 3, 3))
    Mr = np.zeros((ndof, ndof))
    for n in range(nn):
        Ixx = section.rho * (section.Iy + section.Iz) * trib[n]
        Iyy = section.rho * section.Iy * trib[n] if section.bending_rotary_inertia else 0.0
        Izz = section.rho * section.Iz * trib[n] if section.bending_rotary_inertia else 0.0
        node_inertia[n] = np.diag([Ixx, Iyy, Izz])
        Mr[6 * n + 3: 6 * n + 6, 6 * n + 3: 6 * n + 6] = node_inertia[n]
    M = Mt + Mr
    link = FlexibleLink(length=float(length), section=section, node_x=node_x, K=K, M=M,
                        point_mass=np.array(pm), point_x=np.array(px), point_N=np.array(pN),
                        node_inertia=node_inertia, kind=kind, damping_ratio=float(damping_ratio))
    # joints between the ends (stations) are part of the Craig-Bampton boundary too
    station_nodes = {int(np.argmin(np.abs(xs + length / 2 - c))) for c in cuts}
    bnodes = tuple(sorted({b % nn for b in boundary_nodes} | station_nodes))
    link.boundary_nodes = bnodes if kind == "craig-bampton" else ()
    if kind == "free":
        basis = np.eye(ndof)
    else:
        bd = np.array([6 * b + k for b in bnodes for k in range(6)])
        idof = np.setdiff1d(np.arange(ndof), bd)
        nfi = n_modes if n_fixed_interface is None else int(n_fixed_interface)
        nfi = min(nfi, len(idof))  # a link meshed with boundary nodes only has none
        Kii, Kib = K[np.ix_(idof, idof)], K[np.ix_(idof, bd)]
        Mii = M[np.ix_(idof, idof)]
        psi = -linalg.solve(Kii, Kib, assume_a="sym") if len(idof) else np.zeros((0, len(bd)))
        basis = np.zeros((ndof, len(bd) + nfi))
        basis[bd, np.arange(len(bd))] = 1.0
        basis[np.ix_(idof, np.arange(len(bd)))] = psi
        if nfi:
            lam_i, phi_i = linalg.eigh(Kii, Mii, subset_by_index=[0, min(nfi + 2, len(idof)) - 1])
            nfi = _cluster_end(lam_i, nfi)
            if nfi > len(lam_i):  # a cluster of more than three: take the whole spectrum
                lam_i, phi_i = linalg.eigh(Kii, Mii)
                nfi = _cluster_end(lam_i, nfi)
            basis = np.zeros((ndof, len(bd) + nfi))
            basis[bd, np.arange(len(bd))] = 1.0
            basis[np.ix_(idof, np.arange(len(bd)))] = psi
            basis[np.ix_(idof, len(bd) + np.arange(nfi))] = phi_i[:, :nfi]
    Kr, Mr_ = basis.T @ K @ basis, basis.T @ M @ basis
    lam, vec = linalg.eigh(Kr, Mr_)
    # the six smallest eigenvalues are the rigid-body modes (zero up to round-off)
    # (their round-off is ~eps * the largest eigenvalue; demand a clear gap to the 7th)
    if len(lam) < 7 or np.any(np.abs(lam[:6]) > 1e-6 * lam[6]) or lam[6] <= 0:
        raise ValueError("beam_link: could not separate the six rigid-body modes")
    if vec.shape[1] < 6 + n_modes:
        raise ValueError(f"n_modes: the basis has only {vec.shape[1] - 6} flexible modes")
    n_keep = _cluster_end(lam[6:], n_modes)
    if n_keep > MAX_MODES:
        raise ValueError(f"n_modes: {n_modes} modes end inside a cluster of equal frequencies "
                         f"that would take the link to {n_keep} modes, over the engine's "
                         f"{MAX_MODES}; ask for fewer")
    keep = slice(6, 6 + n_keep)
    link.modes = _canonical_modes(basis @ vec[:, keep], lam[keep])
    link.frequencies = np.sqrt(np.maximum(lam[keep], 0.0)) / (2 * np.pi)
    return link


def cantilever_frequencies(length, section: BeamSection, n=4, plane="xy"):
    """Euler-Bernoulli clamped-free bending frequencies (Hz): beta_k L from cos cosh = -1."""
    from scipy.optimize import brentq

    EI = section.E * (section.Iz if plane == "xy" else section.Iy)
    roots = []
    for k in range(n):
        a, b = (k + 0.5) * np.pi - 0.6, (k + 0.5) * np.pi + 0.6
        roots.append(brentq(lambda x: np.cos(x) * np.cosh(x) + 1, max(a, 0.5), b))
    bl = np.array(roots)
    return bl**2 / (2 * np.pi * length**2) * math.sqrt(EI / (section.rho * section.A))
