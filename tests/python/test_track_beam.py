"""The busbar hung on the track beam (track_beam.busbar_mounting = 'beam').

Independent answers: rigid-body motions of a beam (a busbar whose brackets all move by a
rigid motion moves with them and does not bend), the natural cubic spline (a beam pinned at
its supports to given heights takes the spline through them: Hermite elements hold cubics
exactly, and pinned ends carry no moment), translation invariance of the coupled model, and
the pre-change model's results for the busbar fixed in space.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from fe_cases import assert_jacobian_matches_central_differences
from pcsim import _core
from pcsim import model as M
from pcsim.config import load_config

HERE = os.path.dirname(__file__)
CQ3 = os.path.join(HERE, "..", "..", "examples", "chongqing_line3.toml")


def _busbar(x_supports, line_x, line_y, *, rigid=False, k=2e6, k_rot=0.0, ends="pinned",
            elements_per_span=4):
    p = _core.BusbarParams()
    nodes = [x_supports[0]]
    for a, b in zip(x_supports[:-1], x_supports[1:]):
        nodes += list(np.linspace(a, b, elements_per_span + 1)[1:])
    p.node_x = nodes
    p.EI, p.mass_per_length = 1.2e5, 7.2
    p.left_end = p.right_end = getattr(_core.BeamEnd, ends)
    sups = []
    for x in x_supports:
        s = _core.BusbarSupport()
        s.x, s.stiffness, s.rotational_stiffness, s.rigid = x, k, k_rot, rigid
        sups.append(s)
    p.supports = sups
    line = _core.BracketLine()
    line.x0, line.dx, line.y = float(line_x[0]), float(line_x[1] - line_x[0]), list(line_y)
    p.brackets = line
    m = _core.Model()
    beam = m.add_busbar("busbar", p)
    m.finalize()
    opts = _core.SolverOptions()
    opts.t_end = 1.0
    y, _ = _core.Integrator(m, opts).solve_static(m, 0.0, m.initial_guess())
    return np.array(nodes), np.array(y), beam


def _nodal_v(beam, y, nodes):
    """Lateral deflection at the nodes (fixed dofs at their bracket)."""
    out = []
    for i, x in enumerate(nodes):
        k = beam.y_index(2 * i)
        out.append(y[k] if k >= 0 else beam.fixed_value(2 * i))
    return np.array(out)


@pytest.mark.parametrize("ends", ["pinned", "free", "clamped"])
@pytest.mark.independent
def test_busbar_follows_a_rigid_motion_of_its_brackets(ends):
    """Brackets on a straight line y = a + b x (a shift and a rotation of the beam): the
    busbar, springs, rotational springs and pinned/clamped ends together, follows it exactly,
    undeflected (beam stiffness annihilates rigid motions). A wrong sign of the bracket load,
    a missing rotational-spring term or a fixed end left at 0 bends it."""
    xs = np.arange(0.0, 40.1, 10.0)
    lx = np.linspace(-5.0, 45.0, 501)
    a, b = 0.004, -3e-4
    nodes, y, beam = _busbar(xs, lx, a + b * lx, k_rot=5e4, ends=ends)
    v = _nodal_v(beam, y, nodes)
    assert np.max(np.abs(v - (a + b * nodes))) < 1e-11
    # slopes: every free theta equals b
    th = [y[beam.y_index(2 * i + 1)] for i in range(len(nodes)) if beam.y_index(2 * i + 1) >= 0]
    assert np.max(np.abs(np.array(th) - b)) < 1e-11


@pytest.mark.independent
def test_busbar_pinned_to_its_brackets_takes_the_natural_spline():
    """Rigid supports (pinned to their brackets) at random bracket heights and pinned ends:
    the beam's static line is the natural cubic spline through the bracket points
    (scipy.interpolate.CubicSpline, bc 'natural'), node by node."""
    rng = np.random.default_rng(7)
    xs = np.arange(0.0, 50.1, 10.0)
    heights = rng.normal(0.0, 2e-3, xs.size)
    lx = np.linspace(0.0, 50.0, 5001)  # linear between samples: exact at the supports
    ly = np.interp(lx, xs, heights)
    nodes, y, beam = _busbar(xs, lx, ly, rigid=True, elements_per_span=5)
    v = _nodal_v(beam, y, nodes)
    spline = CubicSpline(xs, heights, bc_type="natural")
    assert np.max(np.abs(v - spline(nodes))) < 1e-9 * np.max(np.abs(heights))


@pytest.mark.independent
def test_bracket_line_is_the_rigid_section_at_the_busbar_height():
    """bracket_line: the faces' common part (left + right) / 2 of the guiding and
    stabilizing surfaces, linear in height between their levels; the width term (left minus
    right) does not enter. Checked on profiles made by hand."""
    from pcsim.irregularity import SampledProfile

    x0, dx, n = -10.0, 0.05, 801
    x = x0 + dx * np.arange(n)
    ag, ag_w = 1e-3 * np.sin(x / 3.0), 4e-4 * np.cos(x)
    as_, as_w = -2e-3 * np.cos(x / 5.0), 3e-4 * np.sin(2 * x)
    prof = {("guiding", "left"): SampledProfile(x0, dx, ag + ag_w / 2),
            ("guiding", "right"): SampledProfile(x0, dx, ag - ag_w / 2),
            ("stabilizing", "left"): SampledProfile(x0, dx, as_ + as_w / 2),
            ("stabilizing", "right"): SampledProfile(x0, dx, as_ - as_w / 2),
            ("running", "left"): SampledProfile(x0, dx, 0 * x)}
    v = load_config(CQ3).to_dict()
    veh = v["vehicle"]
    x_line, dx_line, y = M.bracket_line(v, prof)
    assert (x_line, dx_line) == (x0, dx)
    w = (veh["pantograph_z"] - veh["stabilizing_z"]) / (veh["guide_z"] - veh["stabilizing_z"])
    np.testing.assert_allclose(y, as_ + w * (ag - as_), rtol=0, atol=1e-15)
    v["track_beam"]["busbar_mounting"] = "fixed"
    assert M.bracket_line(v, prof) is None


def _run_shifted(monkeypatch, overrides, shift):
    orig = M.track_profiles

    def shifted(v, x_car0, travel):
        prof = orig(v, x_car0, travel)
        return {key: (p if key[0] == "running" else p + shift(p.x)) for key, p in prof.items()}

    monkeypatch.setattr(M, "track_profiles", shifted)
    cfg = load_config(CQ3).with_overrides(overrides)
    res = M.simulate(cfg)
    monkeypatch.undo()
    assert res.ok, res.message
    return res.signals["contact_force"]


def test_rigid_motion_of_beam_busbar_and_car_leaves_the_contact_force(monkeypatch):
    """A uniform 10 mm lateral offset of the beam (every guiding and stabilizing face and so
    the brackets) moves car, pantograph and busbar together: the contact force does not
    change, up to the solver's tolerance (rtol 1e-8: measured 6e-6 of the mean; bound 3x).
    A 500 m alignment wave (starting at its crest, so the car's start at rest on it is
    consistent) leaves it within the lateral inertia of the collector (measured 9e-5; bound
    2.5x). With the busbar fixed in space the same offset is pressed into the pantograph's
    stroke: the preload calibration takes out its static part, the rest changes the force by
    up to 0.83 % of the mean (bound: half of it; with the busbar's pinned ends left fixed in
    space, a bug met on the way, it was 10 %)."""
    ov = {"load.speed_kmh": 60.0, "simulation.t_end": 0.5, "solver.rtol": 1e-8,
          "solver.atol": 1e-11}
    ref = _run_shifted(monkeypatch, ov, lambda x: 0.0)
    uniform = _run_shifted(monkeypatch, ov, lambda x: 0.01)
    wave = _run_shifted(monkeypatch, ov, lambda x: 0.01 * np.cos(2 * np.pi * (x - 5.0) / 500.0))
    scale = ref.mean()
    assert np.max(np.abs(uniform - ref)) / scale < 2e-5
    assert np.max(np.abs(wave - ref)) / scale < 2.5e-4
    fixed = {**ov, "track_beam.busbar_mounting": "fixed"}
    ref_f = _run_shifted(monkeypatch, fixed, lambda x: 0.0)
    uni_f = _run_shifted(monkeypatch, fixed, lambda x: 0.01)
    assert np.max(np.abs(uni_f - ref_f)) / scale > 4e-3


@pytest.mark.self_check
def test_busbar_fixed_in_space_reproduces_the_earlier_model():
    """track_beam.busbar_mounting = 'fixed' is the model before the busbar hung on the beam:
    its contact force equals the stored one of that version (tests/python/data) far inside
    either's accuracy. The calibration now places the car on the run's own track at every
    position and the profiles start 1 m further back, so the preload differs at the
    calibration's tolerance and the steps differ (run with that version's solver settings,
    the RMS error norm and IDA's Jacobian reuse): measured max 0.005 N sample by sample,
    where the run's own error against a converged one (rtol 1e-8, atol 1e-11) is 0.06 N;
    mean 4e-8 and SD 1e-5 relative. The stored run's SD is itself 1.1e-4 below the
    converged one's (measured 2026-12-24); with the kinematic rows eliminated before KLU
    (round-off only) this run's SD came within 2e-6 of the converged one and 1.15e-4 of the
    stored one, max 0.009 N. Bounds: 0.02 N, 1e-6 and 2.5e-4 (about twice the stored run's
    own SD error)."""
    ref = np.loadtxt(os.path.join(HERE, "data", "regression_fixed_busbar.csv"), delimiter=",")
    cfg = load_config(CQ3).with_overrides({
        "load.speed_kmh": 60.0, "simulation.t_end": 2.0, "track.spectrum": "none",
        "track.span_lateral": 0.002, "track.span_sag": 0.002, "track.joint_step": 0.001,
        "track_beam.busbar_mounting": "fixed"})
    # that version's solver: IDA's RMS norm, its Jacobian reuse, the busbar's rotations at
    # atol in rad
    opts = M.solver_options(cfg)
    opts.error_norm, opts.delta_cj_setup, opts.lever_tolerances = "rms", 0.25, False
    res = M.simulate(cfg, options=opts)
    assert res.ok, res.message
    f = res.signals["contact_force"][::5]
    assert f.size == ref.shape[0]
    np.testing.assert_allclose(res.time[::5], ref[:, 0], atol=1e-9)
    assert np.max(np.abs(f - ref[:, 1])) < 0.02
    assert abs(f.mean() / ref[:, 1].mean() - 1) < 1e-6
    assert abs(f.std() / ref[:, 1].std() - 1) < 2.5e-4


def test_last_sample_at_the_busbar_end_is_in_contact():
    """At 60 km/h over 120 m from x0 = 0.5 m the end time (L - x0) / v puts the last point at
    x0 + v t_end = 120.00000000000001 m, past the last node by round-off: it is on the busbar
    (no false contact loss at the end)."""
    cfg = load_config(os.path.join(HERE, "..", "..", "examples", "oscillator_multispan.toml"))
    cfg = cfg.with_overrides({"busbar.n_spans": 12, "busbar.elements_per_span": 10,
                              "load.speed_kmh": 60.0, "load.x0": 0.5, "busbar.probes": []})
    v = cfg.to_dict()
    speed = v["load"]["speed"]
    assert v["load"]["x0"] + speed * ((120.0 - 0.5) / speed) > 120.0  # the case is the one
    res = M.simulate(cfg)
    assert res.ok, res.message
    f = res.signals["contact_force"]
    assert f[-1] > 0.5 * np.median(f)


@pytest.mark.parametrize("overrides", [
    {"track.scale": 0.1},
    {"busbar.n_spans": 48, "busbar.span_length": 2.5, "busbar.elements_per_span": 5},
    {"track.seed": 4, "track.scale": 0.3},
], ids=["scale0.1", "48x2.5m", "seed4-scale0.3"])
def test_static_equilibrium_of_legitimate_cases(overrides):
    """Cases whose static equilibrium failed before (the preload calibration placed the car
    on a track generated for another start, its rearmost tire on the profile's flat
    continuation): every calibration converges, to the target force."""
    cfg = load_config(CQ3).with_overrides({**overrides, "load.speed_kmh": 80.0})
    cal = M.calibrate_preload(cfg)
    assert abs(cal["contact_force"] - cfg.to_dict()["pantograph"]["static_contact_force"]) < 1e-3


# ---------------------------------------------------------------- flexible girders

def _girder_config(**overrides):
    return load_config(CQ3).with_overrides({
        "track_beam.model": "flexible", "busbar.left_end": "free", "busbar.right_end": "free",
        **overrides})


def _spring_supported_modes(kappa, n, lam_max=15.0):
    """The first n modes of a uniform beam on translational springs k at both ends (moments
    zero), kappa = k L^3 / EI: roots lambda = beta L of the determinant of w''(0),
    EI w'''(0) + k w(0), w''(L), EI w'''(L) - k w(L) for w = (cos, sin, cosh, sinh)(beta x),
    and each mode's share of strain energy in the springs, kappa (w(0)^2 + w(L)^2) /
    (integral of w''^2 + that), x in units of L. Its limits: kappa -> infinity the simply
    supported n pi; kappa -> 0 the rigid bounce lambda^4 = 2 kappa (checked)."""
    from scipy.integrate import trapezoid
    from scipy.optimize import brentq

    def rows(lam):
        def d(k, xi):
            c, s, ch, sh = np.cos(lam * xi), np.sin(lam * xi), np.cosh(lam * xi), np.sinh(lam * xi)
            return np.array([(c, s, ch, sh), (-s, c, sh, ch), (-c, -s, ch, sh),
                             (s, -c, sh, ch)][k]) * lam**k
        return np.array([d(2, 0), d(3, 0) + kappa * d(0, 0), d(2, 1), d(3, 1) - kappa * d(0, 1)]), d

    def det(lam):
        return np.linalg.det(rows(lam)[0])

    grid = np.linspace(1e-3, lam_max, 20000)
    vals = np.array([det(g) for g in grid])
    lams = [brentq(det, a, b, xtol=1e-14) for a, b, fa, fb in
            zip(grid[:-1], grid[1:], vals[:-1], vals[1:]) if np.sign(fa) != np.sign(fb)][:n]
    xi = np.linspace(0.0, 1.0, 4001)
    share = []
    for lam in lams:
        A, d = rows(lam)
        c = np.linalg.svd(A)[2][-1]                      # the mode's coefficients
        w = lambda x: d(0, x) @ c
        curv = np.array([d(2, x) @ c for x in xi])
        u_spring = kappa * (w(0.0) ** 2 + w(1.0) ** 2)
        share.append(u_spring / (trapezoid(curv**2, xi) + u_spring))
    return np.array(lams), np.array(share)


@pytest.mark.parametrize("plane", ["z", "y"])
@pytest.mark.independent
def test_girder_bending_frequencies(plane):
    """One girder as the config builds it (22 elements). On rigid bearings (1e14 N/m) its
    first three bending frequencies are the simply supported span's, f_n = (n pi / L)^2
    sqrt(EI/m) / 2 pi, within 1e-4 (the accuracy track_beam.elements_per_girder states). On
    the default bearing springs they are the roots of the spring-supported beam's frequency
    equation (0.3 % below the simply supported ones in z; the bearings at half stiffness
    move them by another 0.3 %). Measured within 2.3e-5 on either; tolerance 1e-4.

    Damping: track_beam.damping_ratio sets the Rayleigh coefficients through the simply
    supported modes 1 and 3 (zeta(w) = alpha / 2w + beta w / 2 = zeta there, checked). The
    girder's complex modes (pcsim.analysis.linearized_modes, bearings at their defaults) then
    have, to first order in the damping, zeta_n = alpha / 2 w_n + (beta w_n / 2)(1 - s_n),
    s_n the mode's strain-energy share in the undamped bearing springs (Rayleigh acts on the
    beam's own matrices): mode 3 has 0.93 % (z) and 0.88 % (y), not 1 %. Tolerance 2e-6 on
    zeta, ten times the measured 2.2e-7 (the first-order formula against the complex modes)."""
    import scipy.linalg
    from fe_cases import stiffness_mass

    from pcsim.analysis import linearized_modes

    assert _spring_supported_modes(1e-4, 1)[0][0] == pytest.approx((2e-4) ** 0.25, rel=1e-6)
    for bearings in (1e14, None):
        over = {} if bearings is None else {"track_beam.bearing_stiffness_vertical": bearings,
                                            "track_beam.bearing_stiffness_lateral": bearings}
        v = _girder_config(**over).to_dict()
        p = M.girder_params(v, 0, plane)
        p.rayleigh_alpha = p.rayleigh_beta = 0.0
        model = _core.Model()
        beam = model.add_busbar("g", p)
        model.finalize()
        K, Mm = stiffness_mass(model, beam)
        w2 = scipy.linalg.eigh(K.toarray(), Mm.toarray(), eigvals_only=True,
                               subset_by_index=[0, 2])
        f = np.sqrt(w2) / (2 * np.pi)
        pr = M.girder_properties(v)[plane]
        L = v["track"]["beam_span"]
        kb = v["track_beam"]["bearing_stiffness_vertical" if plane == "z" else
                             "bearing_stiffness_lateral"]
        lam, share = _spring_supported_modes(kb * L**3 / pr["EI"], 3)
        exact = (lam / L) ** 2 * np.sqrt(pr["EI"] / pr["mass_per_length"]) / (2 * np.pi)
        print(f"{plane}, bearings {kb:.0e} N/m: FE {f} Hz, exact {exact} Hz, "
              f"max rel. error {np.max(np.abs(f / exact - 1)):.1e}")
        np.testing.assert_allclose(f, exact, rtol=1e-4)
    # damped, at the default bearings, as the run builds the girder
    model = _core.Model()
    model.add_busbar("g", M.girder_params(v, 0, plane))
    model.finalize()
    m = linearized_modes(model, np.zeros(model.size), f_max=1.5 * exact[2])
    z_asked = v["track_beam"]["damping_ratio"]
    w_ss = 2 * np.pi * np.array([1.0, 9.0]) * (np.pi / L) ** 2 * np.sqrt(
        pr["EI"] / pr["mass_per_length"]) / (2 * np.pi)
    np.testing.assert_allclose(pr["rayleigh_alpha"] / (2 * w_ss) + pr["rayleigh_beta"] * w_ss / 2,
                               z_asked, rtol=1e-12)
    w_n = 2 * np.pi * exact
    expected = pr["rayleigh_alpha"] / (2 * w_n) + pr["rayleigh_beta"] * w_n / 2 * (1 - share)
    print(f"{plane}: damping ratios {m['damping_ratio'][:3]}, first-order prediction "
          f"{expected} (bearing energy shares {share})")
    np.testing.assert_allclose(m["frequency"][:3], exact, rtol=1e-4)
    np.testing.assert_allclose(m["damping_ratio"][:3], expected, rtol=0, atol=2e-6)


@pytest.mark.independent
def test_girder_under_a_moving_force_against_fryba():
    """A 100 kN force crossing one girder at 80 km/h (the config's girder, stiff bearings,
    its Rayleigh damping): midspan deflection against Fryba's modal closed form with the
    same modal damping ratios, during the passage and 0.5 s after: measured 6.3e-6 of its
    peak (2.9 mm); bound 1e-4."""
    from reference import fryba

    v = _girder_config(**{"track_beam.bearing_stiffness_vertical": 1e14}).to_dict()
    p = M.girder_params(v, 0, "z")
    pr = M.girder_properties(v)["z"]
    L = v["track"]["beam_span"]
    c, F = 80 / 3.6, 1e5
    model = _core.Model()
    beam = model.add_busbar("girder", p)
    model.add_moving_force("load", beam, 0.0, c, F)
    model.finalize()
    opts = _core.SolverOptions()
    opts.rtol, opts.atol, opts.t_end, opts.output_interval = 1e-8, 1e-12, L / c + 0.5, 1e-3
    opts.static_equilibrium = True
    res = _core.Integrator(model, opts).run()
    assert res.status == "ok", res.message
    t = np.array(res.t)
    w = np.array(res.outputs)[:, list(res.output_names).index("girder_deflection_0")]
    n_modes = 30
    om = fryba.modal_frequencies(L, pr["EI"], pr["mass_per_length"], n_modes)
    zeta = pr["rayleigh_alpha"] / (2 * om) + pr["rayleigh_beta"] * om / 2
    ref = fryba.midspan_deflection(t, L, pr["EI"], pr["mass_per_length"], F, c, n_modes=n_modes,
                                   zeta=zeta)
    peak = np.max(np.abs(ref))
    assert peak > 0.5 * fryba.static_midspan_deflection(L, pr["EI"], F)
    assert np.max(np.abs(w - ref)) < 1e-4 * peak


@pytest.mark.parametrize("overrides, key", [
    ({"busbar.left_end": "pinned"}, "busbar.left_end"),
    ({"busbar.right_end": "clamped"}, "busbar.right_end"),
    ({"busbar.rigid_supports": True}, "busbar.rigid_supports"),
    ({"busbar.window_spans": 6}, "busbar.window_spans"),
    ({"track_beam.bearing_stiffness_vertical": 0.0}, "track_beam.bearing_stiffness_vertical"),
    ({"track_beam.damping_ratio": -0.1}, "track_beam.damping_ratio"),
    ({"track_beam.elements_per_girder": 1}, "track_beam.elements_per_girder"),
])
def test_flexible_girders_refuse_bad_input_naming_the_key(overrides, key):
    from pcsim.config import ConfigError

    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        _girder_config(**overrides)


def _reference_car(cfg, res):
    """The independent vertical-plane model (reference/car_on_girders.py) with the config's
    parameters: masses, suspension, tire laws, girders; the collector's bodies lumped on the
    front bogie from the pcsim model's own body data (masses and positions only)."""
    import pcsim.tire as T
    from reference.car_on_girders import CarOnGirders

    v = cfg.to_dict()
    veh = v["vehicle"]
    g = 9.81
    m_b = veh["bogie_mass"]
    m_c = veh["car_mass"] + veh["payload"] - 2 * m_b
    run, gui, stb = (T.params(k) for k in ("running", "guide", "stabilizing"))
    d_run = (m_c + 2 * m_b) * g / 8 / run["K_z"]
    V = v["load"]["speed"]
    model = M.build_model(cfg, preload=res.stats["pantograph_spring_preload"])
    model.finalize()
    mbs = model.multibody_systems()[0]
    y0 = np.array(model.initial_guess())
    _, x_car0 = M._vehicle_start(v)
    xb, zb = x_car0 + veh["bogie_distance"] / 2, veh["bogie_com_height"] - d_run
    extra = []
    for b in range(3, mbs.n_bodies):  # the collector's bodies (after car body and bogies)
        Mb = mbs.mass_matrix(b, y0)
        q = y0[mbs.q_index(b):mbs.q_index(b) + 7]
        e0, e1, e2, e3 = q[3:7]
        A = np.array([[1 - 2 * (e2 * e2 + e3 * e3), 2 * (e1 * e2 - e0 * e3), 2 * (e1 * e3 + e0 * e2)],
                      [2 * (e1 * e2 + e0 * e3), 1 - 2 * (e1 * e1 + e3 * e3), 2 * (e2 * e3 - e0 * e1)],
                      [2 * (e1 * e3 - e0 * e2), 2 * (e2 * e3 + e0 * e1), 1 - 2 * (e1 * e1 + e2 * e2)]])
        extra.append((Mb[0, 0], q[0] - xb, q[2] - zb, (A @ Mb[3:6, 3:6] @ A.T)[1, 1]))
    m_p = sum(e[0] for e in extra)
    loads = tuple((m_c * g / 2 + m_b * g + (m_p * g if front else 0.0)) / 4 for front in (1, 0))
    rolling = tuple(((4 * run["rolling_resistance"] * W, 0.0),
                     (4 * gui["rolling_resistance"] * veh["guide_preload"], veh["guide_z"]),
                     (2 * stb["rolling_resistance"] * veh["stabilizing_preload"],
                      veh["stabilizing_z"])) for W in loads)
    gp = M.girder_properties(v)["z"]
    return CarOnGirders(
        speed=V, x_car0=x_car0, m_car=m_c,
        I_car=m_c * (veh["car_length"] ** 2 + veh["car_height"] ** 2) / 12,
        z_car=veh["car_com_height"], m_bogie=m_b, I_bogie=veh["bogie_inertia"][1], z_bogie=zb,
        bogie_distance=veh["bogie_distance"], axle_distance=veh["running_axle_distance"],
        guide_distance=veh["guide_axle_distance"], wheel_z=run["radius"] - d_run, K_z=run["K_z"],
        C_z=run["C_z"], c_guide=gui["K_alpha"] / V, c_stab=stb["K_alpha"] / V,
        k_air_v=2 * veh["air_spring_k_vertical"], c_air_v=2 * veh["air_spring_c_vertical"],
        k_air_h=2 * veh["air_spring_k_horizontal"], c_air_h=2 * veh["air_spring_c_horizontal"],
        z_air=veh["air_spring_z"], k_trac=veh["traction_stiffness"],
        c_trac=veh["traction_damping"], z_trac=veh["traction_z"], L=v["track"]["beam_span"],
        girders=M.girder_range(v), EI=gp["EI"], m_girder=gp["mass_per_length"],
        alpha=gp["rayleigh_alpha"], beta=gp["rayleigh_beta"], n_modes=8, extra=tuple(extra),
        rolling=rolling, tire_load=loads)


@pytest.mark.independent
def test_car_crossing_flexible_girders_against_an_independent_model():
    """The car at 80 km/h on a smooth track over flexible girders (stiff bearings: simply
    supported), both bogies crossing the joint at 22 m, against the independent vertical
    model of reference/car_on_girders.py (girders by modal superposition, linear tires and
    suspension, trapezoidal rule). Girder midspan deflections (peaks 8.8 and 7.5 mm): measured
    within 2.9e-4 of their peak (bound 1e-3). Bogie vertical accelerations (pcsim's by central
    differences of the 1 kHz bogie heights; peaks 0.85 and 0.50 m/s^2): RMS error measured
    0.38 % (front) and 0.64 % (rear) of the peak, bound 2 %; largest error after the first
    0.1 s 1.1 % and 1.8 %, bound 3 %. In the first 10 ms pcsim's bogies start with a
    0.02 m/s^2 larger acceleration than the reference's (2.3 and 3.7 % of the peak, decaying
    in 0.05 s): a start-up detail the plane model leaves out, not found. Before the guide
    tires' pitch slip entered the reference, the errors were 5 and 9 %: the check sees it."""
    ov = {"load.speed_kmh": 80.0, "simulation.t_end": 1.3, "track.spectrum": "none",
          "track_beam.bearing_stiffness_vertical": 1e13,
          "track_beam.bearing_stiffness_lateral": 1e13, "solver.rtol": 1e-7,
          "solver.atol": 1e-10}
    cfg = _girder_config(**ov)
    res = M.simulate(cfg)
    assert res.ok, res.message
    ref = _reference_car(cfg, res)
    t = res.time
    Q, A = ref.run(t)
    for k in (0, 1):
        w, wr = res.signals[f"girder_z_{k}_deflection_0"], ref.midspan(Q, k)
        assert np.abs(wr).max() > 5e-3  # the car's weight on it: mm, not a no-load case
        assert np.max(np.abs(w - wr)) < 1e-3 * np.abs(wr).max()
    h = t[1] - t[0]
    for sig, i in (("car_front_bogie_z", 2), ("car_rear_bogie_z", 4)):
        z = res.signals[sig]
        acc, ar = (z[2:] - 2 * z[1:-1] + z[:-2]) / h ** 2, A[1:-1, i]
        peak = np.abs(ar).max()
        assert np.sqrt(np.mean((acc - ar) ** 2)) < 0.02 * peak
        late = t[1:-1] > 0.1
        assert np.max(np.abs(acc - ar)[late]) < 0.03 * peak


def test_flexible_girder_model_jacobian_against_finite_differences():
    """The assembled car-on-girders model's Jacobian (the tires' links, the girder coupling,
    the brackets on the girders) against central differences of its residual, at a moving
    state off equilibrium, column by column. A sign or a missing term in any coupling entry
    fails it."""
    cfg = _girder_config(**{"load.speed_kmh": 60.0, "simulation.t_end": 0.5,
                            "busbar.n_spans": 4})
    cal = M.calibrate_preload(cfg)
    model = M.build_model(cfg, preload=cal["preload"], track=cal["track"])
    y = M.moving_start_state(model, cal["state"], cfg.to_dict()["load"]["speed"])
    rng = np.random.default_rng(3)
    n = model.size
    y = y + 1e-4 * rng.standard_normal(n) * np.maximum(np.abs(y), 1e-3)
    yp = 1e-3 * rng.standard_normal(n)
    assert_jacobian_matches_central_differences(model, 0.37, y, yp, 250.0)


def test_rough_surfaces_run_one_path_on_the_full_run_s_realisation():
    """track.rough_surfaces = ['running']: the running surface's profiles are exactly those of
    the full run (same seed), the guiding and stabilizing faces carry only the deterministic
    bow; bad entries name the key."""
    from pcsim.config import ConfigError

    ov = {"track.span_lateral": 0.001}
    full = M.vehicle_track(load_config(CQ3).with_overrides(ov).to_dict())
    one = M.vehicle_track(load_config(CQ3).with_overrides(
        {**ov, "track.rough_surfaces": ["running"]}).to_dict())
    for key, p in full.items():
        q = one[key]
        if key[0] == "running":
            np.testing.assert_array_equal(q.values, p.values)
        else:
            from pcsim.irregularity import span_deflection
            np.testing.assert_allclose(q.values, span_deflection(q.x, 0.001, spacing=22.0),
                                       rtol=0, atol=1e-15)
            assert np.std(p.values - q.values) > 1e-5  # the full run's face was rough
    for bad in (["roof"], ["running", "running"]):
        with pytest.raises(ConfigError, match=r"track\.rough_surfaces"):
            load_config(CQ3).with_overrides({"track.rough_surfaces": bad})


@pytest.mark.independent
def test_girder_under_a_moving_sprung_mass_against_modal_superposition():
    """A quarter car (11 t on a 1.2 MN/m spring over a 500 kg wheel) crossing the config's
    girder (stiff bearings, its Rayleigh damping) at 80 km/h: midspan deflection and the
    sprung mass's displacement against the modal-superposition solution of
    reference/sprung_mass.py (20 exact modes, the same Rayleigh damping). Measured 1.9e-5 and
    1.1e-5 of their peaks (3.3 and 4.5 mm); bound 1e-3."""
    from fe_cases import contact_params, oscillator_params, options, run
    from reference import sprung_mass

    v = _girder_config(**{"track_beam.bearing_stiffness_vertical": 1e14}).to_dict()
    p = M.girder_params(v, 0, "z")
    pr = M.girder_properties(v)["z"]
    L, c, g = v["track"]["beam_span"], 80 / 3.6, 9.81
    M1, M2, k1, K_C = 11000.0, 500.0, 1.2e6, 1e10
    model = _core.Model()
    beam = model.add_busbar("girder", p)
    osc = model.add_oscillator("car", oscillator_params([M1, M2], [0.0, k1], [0.0, 0.0],
                                                        [M1 * g, M2 * g], c))
    model.add_contact("contact", beam, osc, contact_params(K_C))
    T = L / c
    res, fe = run(model, options(T, T / 2000, rtol=1e-8, atol=1e-11))
    ref = sprung_mass.simulate(res.t, L, pr["EI"], pr["mass_per_length"], M1, M2, k1, 0.0, K_C,
                               0.0, M1 * g, M2 * g, c, n_modes=20,
                               rayleigh=(pr["rayleigh_alpha"], pr["rayleigh_beta"]))
    w, wr = fe["girder_deflection_0"], ref.midspan
    assert np.abs(wr).max() > 1e-3
    assert np.abs(w - wr).max() < 1e-3 * np.abs(wr).max()
    y1, y1r = fe["car_y0"] - fe["car_y0"][0], ref.y1 - ref.y1[0]
    assert np.abs(y1 - y1r).max() < 1e-3 * np.abs(y1r).max()
