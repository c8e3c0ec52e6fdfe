"""The multibody monorail pantograph (pcsim.pantograph, load.kind = 'pantograph').

Independent references, all computed here in NumPy/SciPy from the ``[pantograph]`` values
(not from pcsim's builder):

* statics: the planar linkage A-B-E-D / B-C-G-F solved by circle intersections, the strip's
  y position and the spring length differentiated numerically with respect to the
  lower-frame angle, and the principle of virtual work
  F_contact dy_strip + T_spring dl_spring = 0 (gravity acts along -z, normal to the
  mechanism's plane, and does no in-plane work); the busbar's deflection under the contact
  force from the closed-form continuous-beam formula;
* dynamics: the rigid mechanism as a 2-dof Lagrangian system (lower-frame angle, strip
  slide), its mass matrix from the bodies' kinetic energy and its stiffness matrix from the
  Hessian of the potential (pantograph spring with its geometric stiffness, head spring,
  penalty contact in series with the busbar's static compliance);
* flexible links: free-free Euler-Bernoulli bending frequencies ((beta L)^2 = 4.730^2);
* the rigid-flexible model must tend to the rigid one as its links stiffen
  (``stiffness_scale``).
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
import scipy.linalg
from scipy.linalg import eigh
from scipy.optimize import brentq

from pcsim import _core, flexible
from pcsim import model as M
from pcsim.analysis import linearized_modes
from pcsim.config import load_config_dict
from pcsim.io import read_results
from pcsim.pantograph import LINKS, add_pantograph

MODELS = ("rigid", "rigid-flexible")
X0 = 5.0        # m, the contact point at t = 0: mid-span of the first 10 m span, a mesh node
SPAN = 10.0     # m, schema default span length


def config(model="rigid", busbar=None, pantograph=None, solver=None, t_end=0.2, n_spans=2):
    d = {"load": {"kind": "pantograph", "speed_kmh": 40.0, "x0": X0},
         "busbar": {"n_spans": n_spans, "elements_per_span": 10, **(busbar or {})},
         "simulation": {"t_end": t_end},
         "pantograph": {"model": model, **(pantograph or {})}}
    if solver:
        d["solver"] = solver
    return load_config_dict(d)


# =============================================================================================
# the independent planar model of the rigid linkage

def _rot(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s], [s, c]])


def _angle(v):
    return np.arctan2(v[1], v[0])


def _circles(P1, r1, P2, r2, near):
    """The intersection of two circles nearest to `near` (the assembly branch)."""
    d = np.linalg.norm(P2 - P1)
    a = (r1 * r1 - r2 * r2 + d * d) / (2 * d)
    h = np.sqrt(r1 * r1 - a * a)
    e = (P2 - P1) / d
    n = np.array([-e[1], e[0]])
    c1, c2 = P1 + a * e + h * n, P1 + a * e - h * n
    return c1 if np.linalg.norm(c1 - near) < np.linalg.norm(c2 - near) else c2


def _jac(f, q, h=1e-6):
    """Central-difference Jacobian (columns: d f / d q_i)."""
    q = np.asarray(q, float)
    cols = []
    for i in range(q.size):
        e = np.zeros_like(q)
        e[i] = h
        cols.append((np.atleast_1d(f(q + e)) - np.atleast_1d(f(q - e))) / (2 * h))
    return np.array(cols).T


class PlanarLinkage:
    """The rigid pantograph in the x-y plane with generalized coordinates q = (theta, s):
    theta the lower frame's rotation about A from the working position, s the strip base's
    slide on the head base (along the head base's y). Built from the ``[pantograph]`` values
    as the schema documents them (E = B + upper_extension (B - C)/|B - C|, F/G = B/C - head_drop
    e_y, S = C + strip_height e_y); the four-bar closes at E, the parallelogram at G."""

    def __init__(self, p, contact_stiffness):
        self.p = p
        self.B0, self.C0, self.D = (np.array(p[k], float) for k in ("knee", "head_pivot", "rod_base"))
        u = (self.B0 - self.C0) / np.linalg.norm(self.B0 - self.C0)
        self.E0 = self.B0 + p["upper_extension"] * u
        drop = np.array([0.0, -p["head_drop"]])
        self.F0, self.G0 = self.B0 + drop, self.C0 + drop
        self.S0 = self.C0 + np.array([0.0, p["strip_height"]])
        self.lever0 = np.array(p["spring_lever"], float)
        self.anchor = np.array(p["spring_anchor"], float)
        self.kc = contact_stiffness

    def pos(self, q):
        th, s = q
        B, F = _rot(th) @ self.B0, _rot(th) @ self.F0
        E = _circles(B, np.linalg.norm(self.E0 - self.B0), self.D, np.linalg.norm(self.E0 - self.D),
                     self.E0)
        phi = _angle(E - B) - _angle(self.E0 - self.B0)          # upper frame rotation
        C = B + _rot(phi) @ (self.C0 - self.B0)
        G = _circles(C, np.linalg.norm(self.G0 - self.C0), F, np.linalg.norm(self.G0 - self.F0),
                     self.G0)
        psi = _angle(G - C) - _angle(self.G0 - self.C0)          # head base rotation
        S = C + _rot(psi) @ (self.S0 - self.C0 + np.array([0.0, s]))
        return dict(A=np.zeros(2), B=B, C=C, D=self.D, E=E, F=F, G=G, S=S, theta=th, phi=phi,
                    psi=psi, lever=_rot(th) @ self.lever0)

    def y_strip(self, q):
        return self.pos(q)["S"][1]

    def spring_length(self, q):
        return np.linalg.norm(self.pos(q)["lever"] - self.anchor)

    def statics(self, force, w=0.0, kc=None):
        """Configuration and spring preload (tension at the working position) for a static
        contact force `force` with the busbar surface displaced by `w` (+y) and contact
        stiffness `kc`: the strip sits at S0_y + w + force / kc; the slide balances the
        head spring (compressed by static_contact_force at s = 0, the schema's definition)
        against the contact force's component along the tilted slide; virtual work in theta
        at fixed s gives the spring tension."""
        p, kc = self.p, self.kc if kc is None else kc
        kh, f_head = p["head_spring_stiffness"], p["static_contact_force"]
        s = 0.0
        for _ in range(8):
            th = brentq(lambda t: self.y_strip([t, s]) - self.S0[1] - w - force / kc, -0.1, 0.1,
                        xtol=1e-15)
            s = (f_head - force * np.cos(self.pos([th, s])["psi"])) / kh
        q = np.array([th, s])
        dy = _jac(self.y_strip, q)[0, 0]
        dl = _jac(self.spring_length, q)[0, 0]
        tension = -force * dy / dl
        preload = tension - p["spring_stiffness"] * (self.spring_length(q) - self.spring_length([0, 0]))
        return q, tension, preload

    def bodies(self, q):
        """(mass, polar moment about the centre of mass, centre, angle) of each moving body:
        tubes as slender uniform rods, head and strip bases as boxes of the schema's sizes."""
        p, c = self.p, self.pos(q)
        out = []
        for name, (a, b) in {"lower_frame": ("A", "B"), "upper_frame": ("E", "C"),
                             "support_rod": ("D", "E"), "steady_rod": ("F", "G")}.items():
            d, t = p[f"{name}_diameter"], p[f"{name}_wall"]
            L = np.linalg.norm(c[b] - c[a])
            m = p["density"] * np.pi * ((d / 2) ** 2 - (d / 2 - t) ** 2) * L
            out.append((m, m * L * L / 12, (c[a] + c[b]) / 2, _angle(c[b] - c[a])))
        mh, ms, Ls = p["head_mass"], p["strip_mass"], p["strip_length"]
        out.append((mh, mh * (Ls**2 + 0.08**2) / 12, c["C"], c["psi"]))   # head base 0.4 x 0.08
        out.append((ms, ms * (Ls**2 + 0.04**2) / 12, c["S"], c["psi"]))   # strip base 0.4 x 0.04
        return out

    def mass_matrix(self, q):
        Mq = np.zeros((2, 2))
        for i, (m, I, _, _) in enumerate(self.bodies(q)):
            J = _jac(lambda qq: np.r_[self.bodies(qq)[i][2], self.bodies(qq)[i][3]], q)
            Mq += m * J[:2].T @ J[:2] + I * np.outer(J[2], J[2])
        return Mq

    def frequencies(self, force, w=0.0, kc=None):
        """Undamped natural frequencies (Hz) about the static state: K = Hessian of the
        potential, sum over the springs of k grad(l) grad(l)^T + (tension) Hess(l)."""
        p, kc = self.p, self.kc if kc is None else kc
        q, tension, _ = self.statics(force, w, kc)
        gy = _jac(self.y_strip, q)[0]
        gl = _jac(self.spring_length, q)[0]
        hess = lambda f: _jac(lambda qq: _jac(f, qq, 1e-5)[0], q, 1e-5)
        gh = np.array([0.0, 1.0])   # head spring length 0.09 m + s, along the slide
        K = (p["spring_stiffness"] * np.outer(gl, gl) + tension * hess(self.spring_length)
             + kc * np.outer(gy, gy) + force * hess(self.y_strip)
             + p["head_spring_stiffness"] * np.outer(gh, gh))
        return np.sqrt(eigh(K, self.mass_matrix(q), eigvals_only=True)) / (2 * np.pi)

    def damper_length(self, q):
        return np.linalg.norm(_rot(q[0]) @ np.array(self.p["damper_arm"], float)
                              - np.array(self.p["damper_base"], float))

    def damped_modes(self, force, w, kb, contact_damping=0.0):
        """Frequencies |s| / 2 pi (Hz) and damping ratios -Re s / |s| of the damped linkage on
        a busbar of static stiffness `kb` at the contact (deflected by `w` under `force`). The
        linear dampers act along their own lengths, C = sum c grad(l) grad(l)^T: the damping
        cylinder between damper_arm and damper_base, the head damper along the slide; the
        contact is a spring and damper on the penetration y_strip - w_b, in series with the
        busbar's spring kb on the massless contact point w_b (a descriptor system: one more
        first-order state, or an infinite eigenvalue without contact damping)."""
        p, kc, cc = self.p, self.kc, contact_damping
        q, tension, _ = self.statics(force, w, kc)
        gy, gl = _jac(self.y_strip, q)[0], _jac(self.spring_length, q)[0]
        gd = _jac(self.damper_length, q)[0]
        hess = lambda f: _jac(lambda qq: _jac(f, qq, 1e-5)[0], q, 1e-5)
        gh = np.array([0.0, 1.0])
        K = (p["spring_stiffness"] * np.outer(gl, gl) + tension * hess(self.spring_length)
             + kc * np.outer(gy, gy) + force * hess(self.y_strip)
             + p["head_spring_stiffness"] * np.outer(gh, gh))
        C = (p["damper_damping"] * np.outer(gd, gd) + p["head_spring_damping"] * np.outer(gh, gh)
             + cc * np.outer(gy, gy))
        Mq = self.mass_matrix(q)
        # x = [q (2), w_b, q' (2)]; E x' = A x
        E, A = np.zeros((5, 5)), np.zeros((5, 5))
        E[:2, :2], A[:2, 3:] = np.eye(2), np.eye(2)
        E[2, 2], A[2, :2], A[2, 2], A[2, 3:] = cc, kc * gy, -(kc + kb), cc * gy
        E[3:, 2], E[3:, 3:] = -cc * gy, Mq
        A[3:, :2], A[3:, 2], A[3:, 3:] = -K, kc * gy, -C
        s = scipy.linalg.eigvals(A, E)
        s = s[np.isfinite(s) & (s.imag > 0)]
        s = s[np.argsort(np.abs(s))]
        return np.abs(s) / (2 * np.pi), -s.real / np.abs(s)


def linkage(cfg):
    v = cfg.to_dict()
    return PlanarLinkage(v["pantograph"], v["contact"]["stiffness"])


def two_span_deflection(force, EI, L=SPAN):
    """Deflection under a point load at the middle of one span of a two-span continuous beam
    on rigid pins: simple-span P L^3 / 48 EI less the support moment's 3 P L / 32 share
    (M L^2 / 16 EI) = 23 P L^3 / (1536 EI)."""
    return 23.0 * force * L**3 / (1536.0 * EI)


# =============================================================================================
# 1. calibration and the static start of a run

@pytest.mark.parametrize("car", [False, True], ids=["pantograph", "car"])
def test_calibration_setting_the_spring_preload_in_place_is_building_again(car):
    """The calibration builds each position's model once and sets the lift spring's preload
    in it (MultibodySystem.set_force_preload) for the next preloads: the same preload,
    forces and static state, bit for bit, as building the model for every preload."""
    if car:
        from pcsim.config import load_config
        root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        cfg = load_config(os.path.join(root, "examples", "chongqing_line3.toml"))
    else:
        cfg = config("rigid-flexible")
    a = M.calibrate_preload(cfg)
    b = M.calibrate_preload(cfg, reuse=False)
    assert a["solves"] == b["solves"] == 12  # three preloads at four positions
    for key in ("preload", "contact_force", "contact_force_x0"):
        assert a[key] == b[key], key
    assert np.array_equal(a["state"], b["state"])
    # and it is the preload that the reused model changes: a set preload is its force
    model = M.build_model(cfg, preload=a["preload"], at_rest=True, track=a["track"])
    model.finalize()
    mbs = next(s for s in model.multibody_systems() if s.force_index("pantograph_spring") >= 0)
    k = mbs.force_index("pantograph_spring")
    assert mbs.force_preload(k) == a["preload"]
    f0, y0 = M._static_force(model, cfg, a["preload"], a["state"])
    mbs.set_force_preload(k, a["preload"] + 10.0)
    f1, _ = M._static_force(model, cfg, a["preload"] + 10.0, y0)
    assert 0.5 < f1 - f0 < 2.5  # ~0.14 N per N of preload (the lever ratio)
    with pytest.raises(ValueError, match="unknown force index"):
        mbs.set_force_preload(10**6, 1.0)
    with pytest.raises(ValueError, match="preload must be finite"):
        mbs.set_force_preload(k, float("nan"))


@pytest.mark.parametrize("model", MODELS)
def test_calibrated_static_force_and_static_start(model):
    cfg = config(model, t_end=0.2)
    target = cfg["pantograph.static_contact_force"]
    assert target == 58.68
    calib = M.calibrate_preload(cfg)
    # the target is the mean of the static forces at the calibration positions (one span);
    # calibrate_preload's own tolerance is 1e-4 N: assert the residual it reached
    forces = [M.static_contact_force(cfg, calib["preload"], x0=x)[0] for x in calib["positions"]]
    assert calib["positions"][0] == X0 and len(forces) == 4
    assert abs(np.mean(forces) - target) < 1e-4
    assert abs(calib["contact_force"] - target) < 1e-4
    assert forces[0] == pytest.approx(calib["contact_force_x0"], abs=1e-9)
    r = M.simulate(cfg)
    assert r.ok, r.message
    print(f"{model}: preload {calib['preload']:.6f} N, static force residual "
          f"{calib['contact_force'] - target:.3e} N (span mean), static force at x0 "
          f"{calib['contact_force_x0']:.6f} N, F(t=0) - that {r.signals['contact_force'][0] - calib['contact_force_x0']:.3e} N, "
          f"max constraint violation "
          f"{np.abs(r.signals['panto_constraint_violation']).max():.2e}")
    assert r.stats["pantograph_spring_preload"] == pytest.approx(calib["preload"], rel=1e-12)
    # the run starts from the static state at x0: F(0) is the static force there
    assert abs(r.signals["contact_force"][0] - calib["contact_force_x0"]) < 1e-4
    assert abs(r.stats["static_contact_force"] - target) < 1e-4
    assert np.abs(r.signals["panto_constraint_violation"]).max() < 1e-8


# =============================================================================================
# 2. statics against virtual work

@pytest.mark.independent
def test_linkage_geometry_is_a_parallelogram():
    """The independent kinematics: the steady rod keeps the head base parallel to the lower
    frame (psi = theta) and the strip moves toward the busbar as the frame rises."""
    lk = linkage(config())
    for th in (-0.02, 0.01, 0.03):
        assert lk.pos([th, 0.0])["psi"] == pytest.approx(th, abs=1e-12)
    assert _jac(lk.y_strip, [0.0, 0.0])[0, 0] > 0


@pytest.mark.parametrize("EI", [1.61e9, 1.61e5])
@pytest.mark.independent
def test_preload_against_virtual_work(EI):
    """The rigid model's calibrated spring preload equals the virtual-work tension of the
    planar linkage (busbar on rigid pins, its deflection under the force from the closed-form
    two-span formula: 0.55 um at EI = 1.61e9, 5.5 mm at the schema's 1.61e5 N m^2).

    The comparison is at the static force pcsim reached at x0 with its calibrated preload
    (calibrate_preload targets the mean over one span; the head spring's preload stays the
    target, so the strip slides by (target - F) / k_head). Error budget: central differences (h = 1e-6 rad) ~1e-12 relative; the
    Hermite busbar is nodally exact for a point load at a node. Tolerance 1e-5 N, 100x that
    budget; without the busbar deflection the error would be dT/dw * w = 590 N/m * w
    (3.2e-4 N at EI = 1.61e9, 3.3 N at 1.61e5), without the contact penetration F/k_c
    0.7 N."""
    cfg = config("rigid", busbar={"rigid_supports": True, "EI": EI})
    lk = linkage(cfg)
    calib = M.calibrate_preload(cfg, tol=1e-8)
    F = calib["contact_force_x0"]  # pcsim's static force at x0 for its calibrated preload
    w = two_span_deflection(F, EI)
    _, tension, preload_vw = lk.statics(F, w=w)
    print(f"EI {EI:g}: busbar deflection {w:.3e} m, virtual work {preload_vw:.7f} N, pcsim "
          f"{calib['preload']:.7f} N, difference {calib['preload'] - preload_vw:.2e} N")
    assert abs(calib["preload"] - preload_vw) < 1e-5


def test_rigid_flexible_preload_tends_to_virtual_work():
    """The rigid-flexible model's links yield under the spring and contact loads, which
    changes the preload a little (measured 6e-3 N of 414 N at stiffness_scale 1). Bound at
    scale 1: 0.05 N, the preload sensitivity to the strip position (590 N/m) times an
    estimate of the strip's displacement by the lower frame's bending under the spring
    moment (0.06 m x 414 N = 25 N m, M L^2 / 2 EI = 8e-5 m with EI = 2.6e4 N m^2). Stiffened
    1000x the difference must fall below 1e-3 N (rigid limit)."""
    EI = 1.61e9
    cfg = config("rigid-flexible", busbar={"rigid_supports": True, "EI": EI})
    lk = linkage(cfg)
    d = {}
    for s in (1.0, 1000.0):
        calib = M.calibrate_preload(cfg, tol=1e-8, stiffness_scale=s)
        F = calib["contact_force_x0"]
        d[s] = calib["preload"] - lk.statics(F, w=two_span_deflection(F, EI))[2]
    print(f"rigid-flexible preload - virtual work: {d[1.0]:.3e} N (scale 1), "
          f"{d[1000.0]:.3e} N (scale 1000)")
    assert abs(d[1.0]) < 0.05
    assert abs(d[1000.0]) < 1e-3


# =============================================================================================
# 3. natural frequencies

def _static_modes(cfg, f_max, **kw):
    calib = M.calibrate_preload(cfg, tol=1e-8, **kw)
    model = M.build_model(cfg, preload=calib["preload"], **kw)
    model.finalize()
    y, _ = _core.Integrator(model, M.solver_options(cfg)).solve_static(model, 0.0,
                                                                       model.initial_guess())
    y = np.asarray(y)
    modes = linearized_modes(model, y, f_max=f_max)
    # strip-base motion of each mode (y: in plane, toward the busbar; z: out of plane)
    names = list(model.output_names)
    iy, iz = names.index("panto_strip_base_y"), names.index("panto_strip_base_z")
    zero = np.zeros(model.size)

    def strip(u, h=1e-7):
        o = (np.asarray(model.evaluate_outputs(0.0, y + h * u, zero))
             - np.asarray(model.evaluate_outputs(0.0, y - h * u, zero))) / (2 * h)
        return o[[iy, iz]]

    V = modes["vectors"]
    V = V / np.abs(V).max(axis=0)
    modes["strip_yz"] = np.array([np.abs(strip(V[:, k].real) + 1j * strip(V[:, k].imag))
                                  for k in range(V.shape[1])])
    modes["force_x0"] = calib["contact_force_x0"]
    return modes


def _stiff_support(model, damped=True):
    """One 10 m span on rigid pins, EI 1e4 x the schema's: its first mode is at 235 Hz, far
    above the pantograph's in-plane modes; its static compliance at mid-span, L^3 / 48 EI =
    1.3e-8 m/N, is 6.5e-4 of the contact's 1/k_c and is kept in the hand model."""
    pan = {} if damped else {"damper_damping": 0.0, "head_spring_damping": 0.0,
                             "modal_damping": 0.0}
    return config(model, n_spans=1, busbar={"rigid_supports": True, "EI": 1.61e9,
                                            "rayleigh_beta": 0.0}, pantograph=pan)


@pytest.mark.independent
def test_rigid_frequencies_against_lagrangian_model():
    """Undamped (damper, head damper and busbar damping off) so that |s| / 2 pi are the
    undamped frequencies. The rigid model has two in-plane modes (frame on the contact, strip
    on head spring + contact); everything else below 5 kHz is the busbar's. Hand model:
    the 2-dof Lagrangian model of PlanarLinkage with the contact stiffness in series with the
    busbar's static compliance at mid-span. What it leaves out: the busbar's inertia, which
    changes its dynamic stiffness by (f / 235 Hz)^2 = 1.5 % of a compliance that is 6.5e-4 of
    the contact's -> ~1e-5 relative; tolerance 1e-4."""
    cfg = _stiff_support("rigid", damped=False)
    modes = _static_modes(cfg, f_max=5000.0)
    f = modes["frequency"]
    f_bus = np.pi / (2 * SPAN**2) * np.sqrt(1.61e9 / cfg["busbar.mass_per_length"])
    panto = f[f < 0.5 * f_bus]
    lk = linkage(cfg)
    c_bus = SPAN**3 / (48 * 1.61e9)
    F = modes["force_x0"]
    hand = lk.frequencies(F, w=F * c_bus, kc=1.0 / (1.0 / lk.kc + c_bus))
    print(f"rigid pantograph on a stiff support: pcsim {panto} Hz, hand model {hand} Hz; "
          f"busbar's first mode {f[f > 0.5 * f_bus][0]:.2f} Hz (beam theory {f_bus:.2f})")
    assert len(panto) == 2
    np.testing.assert_allclose(panto, hand, rtol=1e-4)
    assert f[f > 0.5 * f_bus][0] == pytest.approx(f_bus, rel=1e-3)  # 10 Hermite elements


@pytest.mark.parametrize("pan, contact_damping", [({}, 0.0),
                                                   ({"damper_damping": 30.0}, 0.0),
                                                   ({"head_spring_damping": 60.0}, 40.0)])
@pytest.mark.independent
def test_rigid_damping_against_lagrangian_model(pan, contact_damping):
    """The damped modes: the damping cylinder (150 N s/m at the defaults), the head damper and
    the contact damper, each along its own line of action, in the 2-dof hand model (contact in
    series with the busbar's static spring); pcsim's busbar undamped (Rayleigh off) and stiff,
    as above. Measured: frequencies within 4e-6 (relative), damping ratios within 2e-6
    (absolute) of the hand model's, the order of the busbar inertia left out of it; tolerances
    1e-4 and 1e-5. At the defaults zeta = 0.0357 (8.66 Hz mode) and 0.0323 (33.1 Hz); the
    cylinder at 30 N s/m (x 0.2) takes the first to 0.0178, the head and contact dampers
    (60 and 40 N s/m) the second to 0.148: every damper is seen far outside the tolerance."""
    cfg = config("rigid", n_spans=1, busbar={"rigid_supports": True, "EI": 1.61e9,
                                             "rayleigh_beta": 0.0},
                 pantograph=pan)
    if contact_damping:
        d = cfg.to_dict()
        d["contact"]["damping"] = contact_damping
        cfg = load_config_dict({k: v for k, v in d.items() if k in
                                ("load", "busbar", "simulation", "pantograph", "contact")})
    modes = _static_modes(cfg, f_max=5000.0)
    f_bus = np.pi / (2 * SPAN**2) * np.sqrt(1.61e9 / cfg["busbar.mass_per_length"])
    keep = modes["frequency"] < 0.5 * f_bus
    f, zeta = modes["frequency"][keep], modes["damping_ratio"][keep]
    lk = linkage(cfg)
    c_bus = SPAN**3 / (48 * 1.61e9)
    F = modes["force_x0"]
    f_hand, z_hand = lk.damped_modes(F, w=F * c_bus, kb=1.0 / c_bus,
                                     contact_damping=contact_damping)
    print(f"{pan} contact c {contact_damping}: pcsim f {f} Hz zeta {zeta}; hand f {f_hand} "
          f"zeta {z_hand}; max |df/f| {np.max(np.abs(f / f_hand - 1)):.1e}, max |dzeta| "
          f"{np.max(np.abs(zeta - z_hand)):.1e}")
    assert len(f) == 2
    np.testing.assert_allclose(f, f_hand, rtol=1e-4)
    np.testing.assert_allclose(zeta, z_hand, rtol=0, atol=1e-5)


def test_head_mode_on_the_default_busbar_is_the_documented_calibration():
    """pantograph.head_spring_stiffness's documented calibration (docs/config.md): the rigid
    model's head mode on a 2-span default busbar at 9.20 Hz. A calibration, so a pcsim-only
    value (to the documented two decimals); the hand model above is its independent check."""
    m = _static_modes(config("rigid", n_spans=2), f_max=30.0)
    near = m["frequency"][(m["frequency"] > 7.0) & (m["frequency"] < 12.0)]
    print(f"rigid pantograph on the default 2-span busbar: modes {np.round(m['frequency'], 3)} "
          f"Hz, zeta {np.round(m['damping_ratio'], 4)}")
    band = (m["frequency"] > 7.0) & (m["frequency"] < 12.0)
    print("strip y motion in 7-12 Hz:", m["strip_yz"][band, 0])
    head = m["frequency"][band][np.argmax(m["strip_yz"][band, 0])]
    assert head == pytest.approx(9.20, abs=0.005)


def _in_plane(m, n=2):
    """The n lowest modes whose strip-base motion is in plane (|y| > |z|)."""
    yz = m["strip_yz"]
    return m["frequency"][yz[:, 0] > yz[:, 1]][:n]


@pytest.mark.self_check
def test_frequencies_both_models_and_flexible_convergence():
    """Report both models' frequencies (default damping). The rigid-flexible model adds the
    links' modes, out of plane too (the lowest, ~31 Hz, is the linkage swaying out of its
    plane on the links' bending); the in-plane mechanism modes are picked by the strip's
    motion (|y| > |z|). They lie within 1 % of the rigid model's (link compliance in series
    with the head spring and contact: the links are ~1e6 N/m at the strip against 2e4 N/m,
    < 2 % in stiffness, < 1 % in frequency) and, with the links stiffened 100x, 100x closer
    (1e-4: the compliance effect falls like 1/scale)."""
    out = {}
    for model in MODELS:
        m = _static_modes(_stiff_support(model), f_max=2000.0)
        out[model] = m
        print(f"{model}: f = {np.round(m['frequency'], 3)} Hz, zeta = "
              f"{np.round(m['damping_ratio'], 4)}, in plane: {np.round(_in_plane(m, 99), 3)}")
    fr = out["rigid"]["frequency"][:2]
    near = _in_plane(out["rigid-flexible"])
    assert np.all(np.abs(near / fr - 1) < 1e-2), (near, fr)
    near100 = _in_plane(_static_modes(_stiff_support("rigid-flexible"), f_max=2000.0,
                                      stiffness_scale=100.0))
    print(f"in-plane modes: rigid {fr}, rigid-flexible {near} (scale 1), {near100} (scale 100)")
    assert np.all(np.abs(near100 / fr - 1) < 1e-4), (near100, fr)
    assert np.all(np.abs(near100 / fr - 1) < np.abs(near / fr - 1))


@pytest.mark.independent
def test_link_mode_tables_against_beam_theory():
    """The flexible links the builder adds: mass rho A L, first bending pair (in and out of
    plane, the tube is axisymmetric) at the free-free Euler-Bernoulli frequency
    (beta L = 4.730) -- from above, as Rayleigh-Ritz (FE + Craig-Bampton reduction) gives
    upper bounds, and within 0.5 % (8 elements, 4 kept modes: measured 0.08-0.36 %);
    identical to pcsim.flexible.beam_link with the same data; stiffness_scale s multiplies
    every frequency by sqrt(s)."""
    p = config("rigid-flexible").to_dict()["pantograph"]
    mbs = _core.Model().add_multibody("p", [0.0, 0.0, -9.81])
    pan = add_pantograph(_core, mbs, p, origin=[0.0, 0.0, 0.0])
    stiff = add_pantograph(_core, _core.Model().add_multibody("q", [0.0, 0.0, 0.0]), p,
                           origin=[0.0, 0.0, 0.0], stiffness_scale=100.0)
    print(pan.mode_tables())
    for name in LINKS:
        link = pan.links[name]
        P1, P2 = pan.geometry.link_ends(name)
        L = float(np.linalg.norm(P2 - P1))
        d, t = p[f"{name}_diameter"], p[f"{name}_wall"]
        ro, ri = d / 2, d / 2 - t
        A, I = np.pi * (ro**2 - ri**2), np.pi / 4 * (ro**4 - ri**4)
        assert link.length == pytest.approx(L, rel=1e-12)
        assert link.mass == pytest.approx(p["density"] * A * L, rel=1e-12)
        f_ff = 4.730040745**2 / (2 * np.pi * L**2) * np.sqrt(p["E"] * I / (p["density"] * A))
        ratio = link.frequencies[:2] / f_ff
        print(f"{name}: first bending pair / free-free beam theory = {ratio}")
        assert np.all(ratio > 1 - 1e-9) and np.all(ratio < 1.005)
        sec = flexible.BeamSection.tube(d, t, E=p["E"], G=p["G"], rho=p["density"])
        stations = (float(np.linalg.norm(pan.geometry.B - pan.geometry.E)),) \
            if name == "upper_frame" else ()
        ref = flexible.beam_link(L, sec, n_elements=p["n_elements"], n_modes=p["n_modes"],
                                 kind=p["mode_kind"], boundary_nodes=(0, -1), stations=stations)
        np.testing.assert_allclose(link.frequencies, ref.frequencies, rtol=1e-12)
        np.testing.assert_allclose(stiff.links[name].frequencies / link.frequencies, 10.0,
                                   rtol=1e-9)


# =============================================================================================
# 4. stiff -> rigid convergence of the dynamic response

def _contact_force_run(model, rtol, atol, t_end, **kw):
    cfg = config(model, t_end=t_end, solver={"rtol": rtol, "atol": atol})
    calib = M.calibrate_preload(cfg, tol=1e-8, **kw)
    m = M.build_model(cfg, preload=calib["preload"], **kw)
    m.finalize()
    opts = M.solver_options(cfg)
    # With the default atol_multiplier = 1e-6 the stiffened models (scale >= 10) fail at
    # t = 0 (Newton does not converge, see the report); 1e-4 N only loosens how far Newton
    # resolves the constraint reactions, which stay out of the error test.
    opts.atol_multiplier = 1e-4
    res = _core.Integrator(m, opts).run(None)
    assert res.status == "ok", res.message
    F = np.asarray(res.outputs)[:, list(res.output_names).index("contact_force")]
    return np.asarray(res.t), F


def _convergence(scales, rtol, atol, t_end):
    t0, F0 = _contact_force_run("rigid", rtol, atol, t_end)
    diffs = []
    for s in scales:
        t, F = _contact_force_run("rigid-flexible", rtol, atol, t_end, stiffness_scale=s)
        assert np.array_equal(t, t0)
        diffs.append(float(np.abs(F - F0).max()))
    print(f"rtol {rtol:g}, {t_end} s at 40 km/h: contact force std (rigid) {F0.std():.4f} N; "
          + ", ".join(f"scale {s:g}: max|F - F_rigid| = {d:.3e} N" for s, d in zip(scales, diffs)))
    return diffs, float(F0.std())


@pytest.mark.self_check
def test_stiffened_links_tend_to_rigid_model():
    """0.3 s at 40 km/h across the first support, rtol 1e-8 (at the default rtol 1e-6 the
    rigid model's own integration error in the contact force, measured against rtol 1e-10,
    was 0.011 N, of the order of the flexible-rigid difference). Measured max|F - F_rigid|:
    2.6e-2, 2.7e-3, 5.5e-4 N at scales 1, 10, 100 (rtol 1e-9: 4.1e-4 N at 100, so the last
    is near the integration floor). Expected ~1/scale (compliance) down to that floor;
    asserted: monotone, at least 10x from scale 1 to 100 (47x measured), and scale 1 below
    10 % of the contact force's std (link compliance ~2 % of the strip's, see above, on a
    force variation of a few std)."""
    (d1, d10, d100), std = _convergence((1.0, 10.0, 100.0), 1e-8, 1e-10, 0.3)
    assert d1 > d10 > d100
    assert d100 < d1 / 10
    assert d1 < 0.1 * std


# =============================================================================================
# 5. configuration and command line

TOML = """\
[simulation]
t_end = 0.1

[busbar]
n_spans = 2
elements_per_span = 10

[load]
kind = "pantograph"
speed_kmh = 40.0
x0 = 5.0

[pantograph]
model = "{model}"
"""


def _pcsim(*args):
    return subprocess.run([sys.executable, "-m", "pcsim", *args], capture_output=True, text=True,
                          timeout=300, env=dict(os.environ))


@pytest.mark.parametrize("model", MODELS)
def test_cli_run_writes_results(tmp_path, model):
    cfg = tmp_path / "panto.toml"
    cfg.write_text(TOML.format(model=model))
    out = tmp_path / "out"
    p = _pcsim("run", str(cfg), "--out", str(out), "--quiet")
    assert p.returncode == 0, p.stderr
    t, sig, attrs = read_results(out / "results.nc")
    assert attrs["status"] == "ok" and f'model = "{model}"' in attrs["config"]
    assert t[-1] == pytest.approx(0.1, abs=1e-9)
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "ok"
    # the start is the static state at x0, whose force differs from the 58.68 N span mean
    # by the busbar's deflection under the pantograph's stiffness (a few N at most here)
    assert abs(sig["contact_force"][0] - 58.68) < 5.0
    assert "panto_head_ay" in sig


def test_cli_bad_pantograph_model_names_the_key(tmp_path):
    cfg = tmp_path / "panto.toml"
    cfg.write_text(TOML.format(model="flexible"))
    p = _pcsim("run", str(cfg), "--out", str(tmp_path / "out"))
    assert p.returncode == 2
    assert "pantograph.model" in p.stderr and "flexible" in p.stderr
    assert not (tmp_path / "out" / "results.nc").exists()
