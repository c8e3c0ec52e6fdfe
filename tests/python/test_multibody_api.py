"""The public multibody API (pcsim.multibody) and the one source of solver defaults.

* Regression: the monorail pantograph and car, now built through pcsim.multibody, give the
  results of pcsim 975e923 (before the API; answer files written by
  multibody_regression_cases.py there).
* The API runs with the solver options of ``pcsim run`` (pcsim.solver), not the bare
  ``_core.SolverOptions()`` (BDF order 5, IDA's Jacobian reuse).
* A flexible pendulum built by name matches the elastica reference like the one built on
  ``_core`` (test_geometric_stiffening.py).
* Bad input: named errors when the model is built, before any run.
"""

import os

import numpy as np
import pytest

import multibody_regression_cases as cases
from pcsim import _core, flexible, solver
from pcsim import model as M
from pcsim import multibody as mb
from pcsim.config import load_config_dict

DATA = os.path.join(os.path.dirname(__file__), "data")


@pytest.mark.parametrize("case", sorted(cases.CASES))
@pytest.mark.self_check
def test_pantograph_and_car_on_the_api_reproduce_the_earlier_results(case):
    """Same bodies, joints and forces in the same order: the API rebuild agreed with the
    earlier models to round-off (7e-15 N in the contact force); the answer files are now those
    of the canonical modal bases (multibody_regression_cases.py). Asserted at 1e-5 of each
    signal's range: another BLAS's round-off moves IDA's step decisions (measured with
    OpenBLAS's Prescott and Sandybridge kernels against the file's: 2.8e-8 in the contact
    force, 2.1e-7 in the lower frame's modal coordinate; with the basis that cut a bending
    pair, 1.47 in that coordinate and 2.6e-4 in the force on another machine), far below
    any change of the model."""
    ref = np.loadtxt(os.path.join(DATA, f"regression_multibody_{case}.csv"), delimiter=",")
    t, y = cases.run(case)
    assert np.allclose(t, ref[:, 0], rtol=0, atol=1e-15)  # the file's 16 digits
    for k, name in enumerate(cases.SIGNALS[case]):
        scale = max(np.ptp(ref[:, k + 1]), np.abs(ref[:, k + 1]).max(), 1e-300)
        assert np.abs(y[:, k] - ref[:, k + 1]).max() <= 1e-5 * scale, name


def test_one_source_of_solver_defaults():
    cfg = load_config_dict(cases.CASES["pantograph"])
    o = M.solver_options(cfg)
    a = solver.options(None, multibody=True, t_end=o.t_end, output_interval=o.output_interval)
    for k in ("rtol", "atol", "atol_multiplier", "max_order", "initial_step", "max_step",
              "max_steps", "error_norm", "delta_cj_setup", "jacobian_reuse_steps",
              "atol_rotation", "step_hold_min", "lever_tolerances", "atol_rate",
              "atol_rate_modal"):
        assert getattr(o, k) == getattr(a, k), k
    assert a.max_order == 2 and _core.SolverOptions().max_order == 5  # what the API avoids
    with pytest.raises(ValueError, match="solver: unknown option"):
        solver.options({"rtl": 1e-6}, multibody=True, t_end=1.0, output_interval=0.1)


@pytest.mark.independent
def test_flexible_pendulum_by_name_against_elastica():
    """The pendulum of test_geometric_stiffening.py (EI = 3e3 N m^2, 8 modes) through the API
    with pcsim run's defaults (rtol 1e-6, BDF order <= 2): deflection within 1 % of its
    largest value (measured 0.57 %: BDF2 at rtol 1e-6; the _core run at order 5 gives 0.17 %),
    chord angle 5e-5 (measured 1.2e-6)."""
    ex = _example("flexible_pendulum")
    t, angle, defl, _ = ex.simulate(EI=3000.0)
    ref = np.loadtxt(os.path.join(DATA, "elastica_pendulum_EI3000.csv"), delimiter=",")
    assert np.allclose(t, ref[:, 0])
    assert np.abs(angle - ref[:, 1]).max() / np.abs(ref[:, 1]).max() < 5e-5
    assert np.abs(defl - ref[:, 2]).max() / np.abs(ref[:, 2]).max() < 1e-2


def _two_links():
    s = mb.System(gravity=(0, 0, -9.81))
    s.rigid_body("a", 1.0, np.diag([0.01, 0.1, 0.1]), position=(0.5, 0, 0))
    s.rigid_body("b", 1.0, np.diag([0.01, 0.1, 0.1]), position=(1.5, 0, 0))
    return s


def test_bad_input_named_errors_before_the_run():
    s = _two_links()
    with pytest.raises(ValueError, match=r"unknown body 'c' \(bodies: 'a', 'b'"):
        s.marker("c")
    with pytest.raises(ValueError, match="body 'a': a body of that name exists already"):
        s.rigid_body("a", 1.0, np.eye(3), position=(0, 0, 0))
    with pytest.raises(ValueError, match="negative inertia"):
        s.rigid_body("neg", 1.0, np.diag([1.0, 1.0, -0.5]), position=(0, 0, 0))
    with pytest.raises(ValueError, match="triangle inequality"):
        s.rigid_body("thin", 1.0, np.diag([1.0, 1.0, 3.0]), position=(0, 0, 0))
    with pytest.raises(ValueError, match="mass must be"):
        s.rigid_body("light", -1.0, np.eye(3), position=(0, 0, 0))
    with pytest.raises(ValueError, match="unknown kind 'hinge'"):
        s.joint("j", "hinge", s.marker("a"), s.marker("b"))
    with pytest.raises(ValueError, match="revolute takes no \\['speed'\\]"):
        s.joint("j", "revolute", s.marker("a"), s.marker("b"), speed=1.0)
    # a loop that cannot close: a's end at x = 1 and b's start at x = 1 meet, but a second
    # pin of b at the ground's x = 2.5 is 0.5 m from b's end at x = 2
    s.joint("pin_a", "revolute", s.marker("a", (-0.5, 0, 0)), s.marker(mb.GROUND, (0, 0, 0)),
            axis=(0, 1, 0))
    s.joint("knee", "revolute", s.marker("b", (-0.5, 0, 0)), s.marker("a", (0.5, 0, 0)),
            axis=(0, 1, 0))
    with pytest.raises(ValueError, match=r"joint 'pin_b': its two points are 0.5 m apart"):
        s.joint("pin_b", "spherical", s.marker("b", (0.5, 0, 0)), s.marker(mb.GROUND, (2.5, 0, 0)))
    link = flexible.beam_link(1.0, flexible.BeamSection.tube(0.03, 0.002), n_elements=4, n_modes=3)
    s.flexible_body("f", link, position=(0, 2, 0))
    with pytest.raises(ValueError, match="marker on body 'f': node 9 does not exist \\(5 nodes\\)"):
        s.marker("f", node=9)
    with pytest.raises(ValueError, match="stiffening_anchor must be a node index"):
        s.flexible_body("g", link, position=(0, 3, 0), stiffening_anchor=5)


def test_mode_table_shapes_named():
    link = flexible.beam_link(1.0, flexible.BeamSection.tube(0.03, 0.002), n_elements=4, n_modes=3)
    nf, nn = link.modes.shape[1], link.n_nodes
    assert nf == 4  # three asked for: the second bending pair is not cut
    Phi = link.modes.reshape(nn, 6, nf)
    good = dict(point_mass=link.point_mass, point_x=link.point_x,
                point_phi=np.einsum("pik,kj->pij", link.point_N, link.modes),
                node_x=link.node_x, node_phi=Phi[:, :3], node_psi=Phi[:, 3:],
                node_inertia=link.node_inertia, stiffness=np.diag((2 * np.pi * link.frequencies)**2),
                damping=np.zeros((nf, nf)))
    s = mb.System()
    s.flexible_body("own", mb.ModeTable(**good), position=(0, 0, 0))
    # the same body from its table and from the link: the same mass matrix
    s.flexible_body("link", link, position=(0, 1, 0))
    s.model.finalize()
    y = np.asarray(s.model.initial_guess())
    assert np.allclose(s.core.mass_matrix(0, y), s.core.mass_matrix(1, y), rtol=1e-12, atol=1e-14)
    for key, bad in (("point_phi", good["point_phi"][:, :, :2]), ("node_psi", good["node_psi"][:-1]),
                     ("stiffness", np.eye(nf + 1)[:nf])):
        with pytest.raises(ValueError, match=f"body 'bad': mode table {key}: expected shape"):
            s.flexible_body("bad", mb.ModeTable(**{**good, key: bad}), position=(0, 0, 0))
    with pytest.raises(ValueError, match="mode table geometric: expected shape \\(12, 4, 4\\)"):
        s.flexible_body("bad", mb.ModeTable(**good, geometric=np.zeros((12, 2, 2))), position=(0, 0, 0))
    neg = good["node_inertia"].copy()
    neg[1, 0, 0] = -1.0
    with pytest.raises(ValueError, match=r"node_inertia\[1\].*negative inertia"):
        s.flexible_body("bad", mb.ModeTable(**{**good, "node_inertia": neg}), position=(0, 0, 0))
    with pytest.raises(ValueError, match="data must be a pcsim.flexible.FlexibleLink or a"):
        s.flexible_body("bad", {"modes": 1}, position=(0, 0, 0))


def _example(name):
    import importlib.util

    path = os.path.join(os.path.dirname(__file__), "..", "..", "examples", f"{name}.py")
    spec = importlib.util.spec_from_file_location(name, path)
    ex = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ex)
    return ex


def test_second_pantograph_design_single_arm():
    """A different collector through the API (examples/single_arm_pantograph.py: vertical
    single arm, two flexible arms with stiffening, a four-bar closed by point-in-plane rows,
    welded head, sliding strip, prescribed wire motion): its lift-spring calibration reaches
    the 70 N static force, it runs from that static state and keeps the strip on the moving
    wire (force 27-122 N over 1 s, measured; here 0.5 s, asserted > 0) with the constraints
    held (drift measured 2.5e-10)."""
    ex = _example("single_arm_pantograph")
    p, f = ex.calibrate()
    assert p > 0 and abs(f - ex.F_STATIC) < 1e-3
    r = ex.build(lift_preload=p).run(t_end=0.5, output_interval=0.005, static_equilibrium=True)
    assert r.ok, r.message
    force = ex.contact_force(r)
    assert abs(force[0] - ex.F_STATIC) < 1e-3
    assert force.min() > 0 and force.max() > 1.2 * ex.F_STATIC  # the wire's motion is felt
    assert np.abs(r.signals["sa_constraint_violation"]).max() < 1e-8


EXAMPLES = os.path.join(os.path.dirname(__file__), "..", "..", "examples")


def test_config_route_user_pantograph_file():
    """pcsim run with pantograph.model = 'file': the swing-arm collector of
    examples/user_pantograph.py, calibrated like the built-in one (static force 58.68 N to
    1e-4 N; the lift spring's preload 197.8 N, about F L_arm / L_lever = 58.68 x 0.5 / 0.15
    = 196 N plus the head spring's share), runs on the busbar; the file's path is relative
    to the config file and survives overrides."""
    import pcsim
    from pcsim.config import load_config

    cfg = load_config(os.path.join(EXAMPLES, "user_pantograph.toml"),
                      {"simulation.t_end": 0.1})
    assert os.path.isabs(cfg["pantograph.model_file"])
    r = pcsim.simulate(cfg)
    assert r.ok, r.message
    assert abs(r.stats["static_contact_force"] - 58.68) < 1e-4
    assert 190.0 < r.stats["pantograph_spring_preload"] < 205.0
    f = r.signals["contact_force"]
    assert abs(f[0] - r.stats["static_contact_force_x0"]) < 1e-4
    assert np.all(np.abs(f - 58.68) < 5.0)


def test_config_route_bad_model_file_named():
    import pcsim
    from pcsim.config import ConfigError, load_config_dict

    base = {"load": {"kind": "pantograph", "speed_kmh": 40.0, "x0": 5.0},
            "busbar": {"n_spans": 2, "elements_per_span": 10}, "simulation": {"t_end": 0.05}}
    with pytest.raises(ConfigError, match="pantograph.model_file: must name a Python file"):
        load_config_dict({**base, "pantograph": {"model": "file"}})
    cfg = load_config_dict({**base, "pantograph": {"model": "file", "model_file": "/nonexistent/x.py"}})
    with pytest.raises(ConfigError, match="pantograph.model_file: no such file"):
        pcsim.simulate(cfg)


def test_study_takes_a_user_model_file_relative_to_its_files(tmp_path):
    """pantograph.model_file in a study: relative to the base case file when it comes from
    there, relative to the study file when the study names it (inline or per model); every
    case config then names an existing file (they are re-loaded elsewhere, by the workers)."""
    import shutil

    from pcsim.study import load_study

    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    base = os.path.join(root, "examples", "user_pantograph.toml")
    shutil.copy(os.path.join(root, "examples", "user_pantograph.py"), tmp_path / "mine.py")
    (tmp_path / "study.toml").write_text(f"""
[study]
description = "a user collector against the built-in one"
base = {base!r}
speeds_kmh = [40.0]
models = ["builtin", "theirs", "mine"]
seeds = [1]

[study.model.builtin]
"pantograph.model" = "rigid"

[study.model.theirs]

[study.model.mine]
"pantograph.model_file" = "mine.py"
""")
    study = load_study(tmp_path / "study.toml")
    files = {c.model: c.config["pantograph.model_file"] for c in study.cases}
    assert files["theirs"] == os.path.join(root, "examples", "user_pantograph.py")
    assert files["mine"] == str(tmp_path / "mine.py")
    assert all(os.path.isfile(f) for m, f in files.items() if m != "builtin")
