"""The solver's step report (solver.step_report): after every step, the unknown with the largest
weighted local error estimate is counted against its group, and the step against its order.
Checked here, through the config: the report leaves the run unchanged bit for bit; every step
is counted exactly once, also across the busbar window's restarts; only unknowns in IDA's error
test are counted (the multibody's constraint rows and the contact force are algebraic and out
of it); a bad value names the key. tests/cpp/test_integrator.cpp checks that it names the
faster of two oscillators, whichever it is."""

import os

import numpy as np
import pytest

from pcsim.config import ConfigError, load_config, load_config_dict
from pcsim.model import simulate

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
OSCILLATOR = load_config(os.path.join(ROOT, "examples", "oscillator_multispan.toml")).to_dict()


def _run(base, **solver):
    d = {k: dict(v) for k, v in base.items()}
    d["solver"] = {**d.get("solver", {}), **solver}
    r = simulate(load_config_dict(d))
    assert r.ok, r.message
    return r


def _window():
    d = {k: dict(v) for k, v in OSCILLATOR.items()}
    d["busbar"].update(n_spans=30, window_spans=14, probes=[15.0])
    d["simulation"]["t_end"] = 6.0  # past the window's first shifts
    return d


def test_the_report_counts_every_step_once_and_changes_nothing():
    base = _window()
    plain, reported = _run(base), _run(base, step_report=True)
    assert "step_groups" not in plain.stats and "order_steps" not in plain.stats
    s = reported.stats
    assert s["scheduled_events"] >= 2  # restarts: IDA's step count starts again at each
    assert s["steps"] == plain.stats["steps"]
    for k in plain.signals:
        assert np.array_equal(plain.signals[k], reported.signals[k], equal_nan=True), k  # NaN: probe off the window
    assert sum(s["step_groups"].values()) == s["steps"]
    assert sum(s["order_steps"]) == s["steps"] and s["order_steps"][0] == 0
    counts = list(s["step_groups"].values())
    assert counts == sorted(counts, reverse=True)  # most first
    # groups are kinds of unknowns, not single nodes
    assert set(s["step_groups"]) <= {"busbar deflections", "busbar rotations",
                                     "busbar deflection rates", "busbar rotation rates",
                                     "pantograph mass 1 displacement",
                                     "pantograph mass 2 displacement",
                                     "pantograph mass 1 velocity", "pantograph mass 2 velocity"}


def test_only_unknowns_in_the_error_test_are_counted():
    car = {"load": {"kind": "vehicle", "speed_kmh": 80, "x0": 5.0}, "busbar": {"n_spans": 4},
           "simulation": {"t_end": 0.3}, "pantograph": {"model": "rigid"}}
    s = _run(car, step_report=True).stats
    assert sum(s["step_groups"].values()) == s["steps"]
    assert s["step_groups"]
    for name in s["step_groups"]:
        assert "constraint" not in name and "normalisation" not in name, name
        assert not name.startswith("contact"), name  # the strip's contact force: algebraic
    assert len(s["order_steps"]) <= 3  # the multibody models' BDF order is at most 2


def test_a_bad_value_names_the_key():
    d = {k: dict(v) for k, v in OSCILLATOR.items()}
    d["solver"] = {**d["solver"], "step_report": "yes"}
    with pytest.raises(ConfigError, match="solver.step_report"):
        load_config_dict(d)


def test_describe_unknown_names_each_unknown_in_its_component_s_words():
    """Model.describe_unknown(i): the step report's names, unknown by unknown (used to label
    linearised modes); an index outside the model is an IndexError naming the range."""

    from pcsim import multibody as mb

    sy = mb.System(gravity=(0.0, -9.81, 0.0))
    sy.rigid_body("bob", 1.0, [0.01, 0, 0, 0, 0.01, 0, 0, 0, 0.01], position=(0.0, -0.5, 0.0))
    sy.joint("hinge", "revolute", sy.marker("bob", (0.0, 0.5, 0.0)),
             sy.marker(mb.GROUND, (0.0, 0.0, 0.0)), axis=(0, 0, 1))
    sy.model.finalize()
    names = [sy.model.describe_unknown(i) for i in range(sy.model.size)]
    # a rigid body's block: x, y, z, e0..e3 (kinematic rows), then v, w (momentum rows)
    assert names[0] == "mb body 'bob' x (kinematic row)"
    assert names[4] == "mb body 'bob' e1 (kinematic row)"
    assert names[7 + 5] == "mb body 'bob' w_z (momentum row)"
    assert any("constraint row" in n for n in names)
    assert len(set(names[:13])) == 13
    with pytest.raises(IndexError, match="outside 0.."):
        sy.model.describe_unknown(sy.model.size)
