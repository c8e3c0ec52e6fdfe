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


def test_busbar_fixed_in_space_reproduces_the_earlier_model():
    """track_beam.busbar_mounting = 'fixed' is the model before the busbar hung on the beam:
    its contact force equals the stored one of that version (tests/python/data) far inside
    either's accuracy. The calibration now places the car on the run's own track at every
    position and the profiles start 1 m further back, so the preload differs at the
    calibration's tolerance and the steps differ: measured max 0.005 N sample by sample,
    where the run's own error against a converged one (rtol 1e-8, atol 1e-11) is 0.06 N;
    mean 4e-8 and SD 1e-5 relative. Bounds: 0.02 N, 1e-6 and 1e-4."""
    ref = np.loadtxt(os.path.join(HERE, "data", "regression_fixed_busbar.csv"), delimiter=",")
    cfg = load_config(CQ3).with_overrides({
        "load.speed_kmh": 60.0, "simulation.t_end": 2.0, "track.spectrum": "none",
        "track.span_lateral": 0.002, "track.span_sag": 0.002, "track.joint_step": 0.001,
        "track_beam.busbar_mounting": "fixed"})
    res = M.simulate(cfg)
    assert res.ok, res.message
    f = res.signals["contact_force"][::5]
    assert f.size == ref.shape[0]
    np.testing.assert_allclose(res.time[::5], ref[:, 0], atol=1e-9)
    assert np.max(np.abs(f - ref[:, 1])) < 0.02
    assert abs(f.mean() / ref[:, 1].mean() - 1) < 1e-6
    assert abs(f.std() / ref[:, 1].std() - 1) < 1e-4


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
