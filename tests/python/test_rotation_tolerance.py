"""solver.rotation_tolerance (issue 14): the error test on a body's orientation does not depend on
which body frame describes it.

A compound pendulum swings 0.02 rad about a hinge (axis z) under gravity. It is built in
several body frames, the same physics each time: frame A with the body at its identity
orientation at rest, frame B turned 90 degrees about the hinge axis (the inertia and the
marker given in B's axes). In A the Euler parameter e3 = sin(theta / 2) stays near 0; in B e0
and e3 both stay near 0.71. Component by component (rtol |e_i| + atol, the earlier rule,
rotation_tolerance = 'component') A's e3 is held ~70 times tighter than B's, and A takes
twice B's steps for the same motion; with the tolerance taken against the unit quaternion's
norm (the default) the runs in any body frame make the same steps and the same swing, as
accurate as the component rule's in frame B against a converged run.
"""

import math

import numpy as np
import pytest

from pcsim import _core, solver
from pcsim import multibody as mb
from pcsim.config import ConfigError, load_config_dict

L, M, I_HINGE_AXIS, THETA0 = 0.5, 2.0, 0.03, 0.02
# 3 m from the world origin: the positions' own weights (rtol |r_i| + atol) are then looser
# than the orientation's, which set the step
HINGE = (3.0, 3.0, 0.0)


def _pendulum(frame_turn: float) -> mb.System:
    """The pendulum with its body frame turned `frame_turn` (rad) about the hinge axis z."""
    c, s = math.cos(frame_turn), math.sin(frame_turn)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])  # body axes in the reference body frame
    I_ref = np.diag([0.01, 0.02, I_HINGE_AXIS])
    I_body = R.T @ I_ref @ R
    sy = mb.System(gravity=(0.0, -9.81, 0.0))
    a = THETA0 + frame_turn
    q = (math.cos(a / 2), 0.0, 0.0, math.sin(a / 2))
    sy.rigid_body("bob", M, I_body, position=(HINGE[0] + L * math.sin(THETA0),
                                              HINGE[1] - L * math.cos(THETA0), 0.0), orientation=q)
    hinge_ref = np.array([0.0, L, 0.0])  # the hinge from the centre of mass, reference frame
    sy.joint("hinge", "revolute", sy.marker("bob", (R.T @ hinge_ref).tolist()),
             sy.marker(mb.GROUND, HINGE), axis_i=(0, 0, 1), axis_j=(0, 0, 1))
    sy.sensor("bob", sy.marker("bob"))
    return sy


def _swing(frame_turn, settings=None):
    r = _pendulum(frame_turn).run(1.0, 1e-3, solver_settings=settings)
    assert r.ok, r.message
    return r.signals["mb_bob_x"] - HINGE[0], r.stats["steps"]


def test_the_same_steps_in_any_body_frame_and_the_earlier_rule_fails_it():
    xa, na = _swing(0.0)
    assert np.abs(xa).max() > 9e-3  # the swing, 10 mm at the bob
    for turn in (math.pi / 2, 1.0):  # measured: 141 steps in each frame, x within 1e-15 m
        xb, nb = _swing(turn)
        assert abs(na - nb) <= 0.01 * na, (turn, na, nb)
        assert np.abs(xa - xb).max() < 1e-9
    # the component-wise rule: frame A's e3 near 0 is held far tighter than frame B's
    # (measured 332 against 167 steps)
    _, na_old = _swing(0.0, {"rotation_tolerance": "component"})
    _, nb_old = _swing(math.pi / 2, {"rotation_tolerance": "component"})
    assert na_old > 1.5 * nb_old, (na_old, nb_old)
    # accuracy against a converged run (BDF5, rtol 1e-10): measured 0.16 % of the swing for
    # the norm in every frame, 0.034 % (A) and 0.11 % (B) for the component rule
    ref, _ = _swing(0.0, {"rtol": 1e-10, "atol": 1e-13, "max_order": 5})
    assert np.abs(xa - ref).max() < 5e-3 * np.abs(ref).max()


def test_settings_reach_the_solver_and_bad_input():
    o = solver.options({}, multibody=True, t_end=1.0, output_interval=1e-3)
    assert o.atol_rotation == pytest.approx(o.rtol + o.atol)
    o = solver.options({"rotation_tolerance": "component"}, multibody=True, t_end=1.0,
                       output_interval=1e-3)
    assert o.atol_rotation == 0.0
    with pytest.raises(ConfigError, match="solver.rotation_tolerance"):
        load_config_dict({"solver": {"rotation_tolerance": "vector"}})
    bad = _core.SolverOptions()
    bad.atol_rotation = float("nan")
    with pytest.raises(ValueError, match="solver.atol_rotation"):
        _core.Integrator(_core.Model(), bad)


CAR = {"load": {"kind": "vehicle", "speed_kmh": 80, "x0": 5.0}, "busbar": {"n_spans": 4},
       "simulation": {"t_end": 1.0}, "pantograph": {"model": "rigid"}}


def _car(solver):
    from pcsim import simulate
    r = simulate({**CAR, "solver": solver})
    assert r.ok, r.message
    return r.signals["contact_force"][r.time > 0.3], r.stats


def test_step_hold_reaches_ida_and_keeps_the_force():
    """solver.step_hold (multibody default 0.7): IDA keeps its step while the ratio it would
    choose lies in (0.7, 2). With IDA's own 1 every ratio below 1 shrinks the step, a new cj
    and a linear setup: measured on this car 1.9x the setups (252 against 130). The force
    moves within the solver's accuracy (measured 0.008 N, against an SD of 3.6 N)."""
    assert solver.options({}, multibody=True, t_end=1.0, output_interval=1e-3).step_hold_min == 0.7
    assert solver.options({}, multibody=False, t_end=1.0, output_interval=1e-3).step_hold_min == 1.0
    f_hold, st_hold = _car({})
    f_ida, st_ida = _car({"step_hold": 1.0})
    assert st_ida["linear_setups"] > 1.5 * st_hold["linear_setups"], (st_ida, st_hold)
    assert np.abs(f_hold - f_ida).max() < 0.05  # N, SD about 3 N
    with pytest.raises(ConfigError, match="solver.step_hold"):
        load_config_dict({"solver": {"step_hold": 1.5}})
    bad = _core.SolverOptions()
    bad.step_hold_min = 0.0
    with pytest.raises(ValueError, match="solver.step_hold_min"):
        _core.Integrator(_core.Model(), bad)
