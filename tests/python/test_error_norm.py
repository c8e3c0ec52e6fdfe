"""solver.error_norm (issue 14): the key reaches IDA, bad values are errors naming the key,
and the default block norm keeps the oscillator's contact-force error on a long busbar at its
short-busbar level, where IDA's RMS norm lets it grow (a self-convergence check: pcsim
against pcsim at tight tolerances)."""

import numpy as np
import pytest

from pcsim import _core
from pcsim.config import ConfigError, load_config, load_config_dict
from pcsim.model import simulate, solver_options


def test_default_and_choices_reach_the_solver_options():
    cfg = load_config_dict({"simulation": {"t_end": 0.1}, "load": {"speed_kmh": 80.0}})
    assert solver_options(cfg).error_norm == "block"
    for norm in ("block", "max", "rms"):
        cfg = load_config_dict({"simulation": {"t_end": 0.1}, "load": {"speed_kmh": 80.0},
                                "solver": {"error_norm": norm}})
        assert solver_options(cfg).error_norm == norm


def test_bad_norm_in_the_config_names_the_key():
    with pytest.raises(ConfigError) as info:
        load_config_dict({"solver": {"error_norm": "l2"}})
    assert "solver.error_norm" in str(info.value)


def test_bad_norm_in_the_options_names_the_option():
    o = _core.SolverOptions()
    o.error_norm = "L2"
    m = _core.Model()
    with pytest.raises(ValueError, match="solver.error_norm"):
        _core.Integrator(m, o)


def _force_stats(r):
    f = r.signals["contact_force"][r.time >= 0.5]
    return np.array([f.mean(), f.std(), f.max(), f.min()])


@pytest.fixture(scope="module")
def oscillator_runs(request):
    """The oscillator over the first 1.5 s of a 100 m and a 600 m busbar: the same motion,
    only the count of busbar unknowns at rest ahead of it differs (6x). The two norms are
    compared with the busbar's rotations at atol in rad (busbar_rotation_tolerance = 'unit',
    the rule when the norms were measured): under the default 'deflection' rule the RMS
    norm's error grows only 1.11x here (5.9e-4 -> 6.5e-4, measured 2026-12-25), too little
    for the control below to tell the norms apart. The defaults ('block', 'deflection') are
    run as well and held to the same bound."""
    base = load_config(request.config.rootpath / "examples" / "oscillator_multispan.toml")
    out = {}
    for n_spans in (10, 60):
        cfg = base.with_overrides({"busbar.n_spans": n_spans, "busbar.probes": [],
                                   "simulation.t_end": 1.5})
        ref = simulate(cfg.with_overrides({"solver.rtol": 1e-8, "solver.atol": 1e-11}))
        assert ref.ok, ref.message
        unit = {"solver.busbar_rotation_tolerance": "unit"}
        for name, over in (("block", {**unit, "solver.error_norm": "block"}),
                           ("rms", {**unit, "solver.error_norm": "rms"}), ("default", {})):
            r = simulate(cfg.with_overrides(over))
            assert r.ok, r.message
            out[name, n_spans] = np.abs(_force_stats(r) / _force_stats(ref) - 1)
    return out


@pytest.mark.self_check
def test_block_norm_error_does_not_grow_with_the_busbar_length(oscillator_runs):
    e = oscillator_runs
    # measured 2026-12-25 (the worst of mean, SD, max, min), rotations at atol in rad:
    # block 100 m 6.4e-4, 600 m 3.9e-4; rms 100 m 5.7e-4, 600 m 1.23e-3; the defaults
    # (block, deflection) 100 m 1.8e-4, 600 m 1.5e-4
    assert e["block", 60].max() < 1.5 * e["block", 10].max()
    assert e["block", 60].max() < 2e-3
    assert e["default", 60].max() < 1.5 * e["default", 10].max()
    assert e["default", 60].max() < 2e-3
    # the RMS norm's error does grow: the test would notice the block norm being lost
    assert e["rms", 60].max() > 1.5 * e["rms", 10].max()
