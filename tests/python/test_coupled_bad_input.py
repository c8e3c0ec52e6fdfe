"""Bad input to the coupled models gets a clear answer naming the field: a failed run with the
reason (no static equilibrium: a linkage at a dead point, an impossible contact force), or a
configuration error naming the key; never a crash or an exception from deep inside."""

import json

import pytest

from pcsim import simulate
from pcsim.config import ConfigError, load_config_dict

BASE = {"load": {"kind": "vehicle", "speed_kmh": 40, "x0": 5.0}, "busbar": {"n_spans": 3},
        "simulation": {"t_end": 0.2}}


def cfg(**sections):
    d = json.loads(json.dumps(BASE))
    for k, v in sections.items():
        d.setdefault(k, {}).update(v)
    return d


@pytest.mark.parametrize("sections, words", [
    ({"pantograph": {"knee": [0.0, 0.5]}}, "pantograph.knee"),
    ({"pantograph": {"static_contact_force": 1e6}}, "pantograph.static_contact_force"),
    ({"vehicle": {"air_spring_k_vertical": 0.0}}, "singular"),
])
def test_no_static_equilibrium_is_a_failed_run_with_the_reason(sections, words):
    r = simulate(cfg(**sections))
    assert r.status == "failed" and "at t = 0 s" in r.message and words in r.message, r.message


@pytest.mark.parametrize("sections, key", [
    ({"track": {"n_min": 5.0, "n_max": 4.0}}, "track.n_min"),
    ({"track": {"dx": 1.0}}, "track.dx"),
    ({"vehicle": {"car_mass": 5000.0, "payload": 0.0}}, "vehicle.car_mass"),
    ({"simulation": {"t_end": 10.0}}, "simulation.t_end"),
    ({"pantograph": {"model": "flexible"}}, "pantograph.model"),
    ({"pantograph": {"n_modes": 7}}, "pantograph.n_modes"),
    ({"load": {"speed_kmh": 0.0}}, "load.speed_kmh"),
])
def test_config_errors_name_the_key(sections, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        load_config_dict(cfg(**sections))


def test_a_busbar_window_under_the_car_needs_the_verified_settings():
    """Under the car the window is accepted only from the verified settings up (README,
    Performance): the oscillator's defaults are refused naming each key short of them; the
    verified settings, the whole busbar (window_spans = 0, or the window as long as the
    busbar) and the window under the oscillator stay allowed."""
    with pytest.raises(ConfigError) as e:
        load_config_dict(cfg(busbar={"n_spans": 100, "window_spans": 14}))
    for key in ("busbar.window_lag_spans", "busbar.window_spans", "busbar.window_sponge_spans",
                "busbar.window_sponge_damping"):
        assert key + ": under the car" in str(e.value), key
    verified = {"n_spans": 100, "window_spans": 60, "window_lag_spans": 24,
                "window_sponge_spans": 10, "window_sponge_damping": 25.0}
    load_config_dict(cfg(busbar=verified))
    with pytest.raises(ConfigError, match=r"busbar\.window_static_end_spans: under the car"):
        load_config_dict(cfg(busbar={**verified, "window_static_end_spans": 0}))
    load_config_dict(cfg(busbar={"n_spans": 20, "window_spans": 0}))
    load_config_dict(cfg(busbar={"n_spans": 14, "window_spans": 14}))
    from pathlib import Path

    from pcsim.config import load_config
    osc = load_config(Path(__file__).parents[2] / "examples" / "oscillator_10km_window.toml")
    assert 0 < osc["busbar.window_spans"] < osc["busbar.n_spans"]


def test_coarse_flexible_mesh_still_runs():
    """One element per link: every node is a joint (Craig-Bampton boundary), the basis is the
    constraint modes alone."""
    r = simulate(cfg(pantograph={"model": "rigid-flexible", "n_elements": 1}))
    assert r.ok, r.message


@pytest.mark.parametrize("sections, key", [
    # found by fuzzing: a section that overflows or vanishes, a car whose static sag is not
    # representable where the pantograph is welded to the bogie
    ({"pantograph": {"lower_frame_diameter": 1e300}}, "pantograph.lower_frame_diameter"),
    ({"pantograph": {"steady_rod_wall": 1e-170}}, "pantograph.steady_rod_diameter"),
    ({"vehicle": {"car_mass": 1e20}, "busbar": {"n_spans": 1, "elements_per_span": 1}}, "vehicle"),
])
def test_extreme_sizes_are_errors_naming_a_field(sections, key):
    with pytest.raises(ConfigError) as info:
        simulate(cfg(**sections))
    assert info.value.errors[0][0] == key, info.value.errors
