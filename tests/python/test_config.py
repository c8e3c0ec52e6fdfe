"""Configuration: declaration-driven validation, defaults, TOML round trip, docs."""

import math
import tomllib
from pathlib import Path

import pytest

from pcsim.config import (
    SCHEMA,
    ConfigError,
    Param,
    config_reference_markdown,
    load_config,
    load_config_dict,
    parse_override,
)
from pcsim.config.toml_writer import dumps

REPO = Path(__file__).resolve().parents[2]

MINIMAL = {"load": {"speed": 20.0}}
OSCILLATOR = {
    "load": {"kind": "oscillator", "speed_kmh": 90.0},
    "oscillator": {"masses": [10.0, 7.0], "stiffness": [80.0, 7000.0],
                   "damping": [70.0, 10.0], "static_force": [120.0, 0.0]},
    "busbar": {"probes": [5.0, 15.0]},
}


def with_(base, **sections):
    """Copy of ``base`` with the given sections' keys updated."""
    data = {s: dict(v) for s, v in base.items()}
    for section, entries in sections.items():
        data.setdefault(section, {}).update(entries)
    return data


def errors_of(data):
    with pytest.raises(ConfigError) as info:
        load_config_dict(data)
    return info.value


# -- defaults and access ------------------------------------------------------

def test_defaults_filled_for_every_declared_key():
    cfg = load_config_dict(MINIMAL)
    d = cfg.to_dict()
    for section in SCHEMA.sections:
        if section.active_when is not None:
            assert section.name not in d  # inactive optional section stays out
            continue
        for p in section.primary_params:
            value = d[section.name][p.name]
            if not p.required:
                expected = list(p.default) if isinstance(p.default, tuple) else p.default
                assert value == expected, f"{section.name}.{p.name}"
    assert d["load"]["speed"] == 20.0
    assert "speed_kmh" not in d["load"]


def test_get_and_derived_values():
    cfg = load_config_dict(with_(MINIMAL, busbar={"n_spans": 4, "span_length": 12.5}))
    assert cfg.get("busbar.EI") == pytest.approx(1.61e5)
    assert cfg["busbar.n_spans"] == 4
    assert cfg.busbar_length == 50.0
    assert cfg.end_time == pytest.approx(50.0 / 20.0)  # t_end = 0: until the load leaves
    assert load_config_dict(with_(MINIMAL, simulation={"t_end": 1.5})).end_time == 1.5
    with pytest.raises(KeyError, match="busbar.nope: unknown key"):
        cfg.get("busbar.nope")
    with pytest.raises(KeyError, match="load.kind"):
        cfg.get("oscillator.masses")  # section absent with a moving force
    assert cfg.get("oscillator.masses", None) is None
    assert "busbar.EI" in cfg and "oscillator.masses" not in cfg


def test_config_is_not_changed_through_returned_lists():
    cfg = load_config_dict(OSCILLATOR)
    cfg.get("oscillator.masses").append(1.0)
    cfg.to_dict()["oscillator"]["masses"].append(1.0)
    assert cfg.get("oscillator.masses") == [10.0, 7.0]


def test_ints_are_accepted_as_floats_and_stored_as_float():
    cfg = load_config_dict({"load": {"speed": 20}, "busbar": {"EI": 200000}})
    assert isinstance(cfg.get("load.speed"), float)
    assert isinstance(cfg.get("busbar.EI"), float)


# -- errors: each kind names the dotted key ----------------------------------

@pytest.mark.parametrize("data, expected", [
    (with_(MINIMAL, busbar={"EI": -1.0}), "busbar.EI: must be > 0 N m^2, got -1.0"),
    (with_(MINIMAL, busbar={"support_damping": -1.0}), "busbar.support_damping: must be >= 0 N s/m"),
    (with_(MINIMAL, solver={"max_order": 6}), "solver.max_order: must be >= 0 and <= 5, got 6"),
    (with_(MINIMAL, busbar={"foo": 1}), "busbar.foo: unknown key (known keys: n_spans,"),
    (with_(MINIMAL, busbar={"ei": 1.0}), "busbar.ei: unknown key (did you mean 'EI'?"),
    (with_(MINIMAL, bogus={"a": 1}), "bogus: unknown section (known sections: simulation,"),
    ({"load": {"speed": 1.0}, "t_end": 1.0}, "t_end: unknown top-level key"),
    (with_(MINIMAL, busbar={"n_spans": 2.5}), "busbar.n_spans: expected an integer, got 2.5"),
    (with_(MINIMAL, busbar={"n_spans": True}), "busbar.n_spans: expected an integer, got true"),
    ({"load": {"speed": "fast"}}, "load.speed: expected a number, got 'fast'"),
    ({"load": {"speed": True}}, "load.speed: expected a number, got true"),
    ({"load": {"speed": math.nan}}, "load.speed: must be finite, got nan"),
    ({"load": {"speed": math.inf}}, "load.speed: must be finite, got inf"),
    (with_(MINIMAL, busbar={"rigid_supports": 1}), "busbar.rigid_supports: expected true or false, got 1"),
    (with_(MINIMAL, busbar={"left_end": "fixed"}),
     "busbar.left_end: must be one of 'free', 'pinned', 'clamped', got 'fixed'"),
    (with_(MINIMAL, busbar={"probes": 3.0}), "busbar.probes: expected a list of numbers, got 3.0"),
    (with_(MINIMAL, busbar={"probes": [1.0, "a"]}), "busbar.probes[1]: expected a number, got 'a'"),
    (with_(MINIMAL, busbar={"probes": [1.0, math.nan]}), "busbar.probes[1]: must be finite"),
    (with_(OSCILLATOR, oscillator={"masses": [1.0, 2.0, 3.0]}),
     "oscillator.masses: expected 1 to 2 values, got 3"),
    (with_(OSCILLATOR, oscillator={"masses": [1.0, -2.0]}), "oscillator.masses[1]: must be > 0 kg"),
    ({"load": {"kind": "oscillator", "speed": 1.0}}, "oscillator.masses: required"),
    ({"load": {"kind": "moving_force"}}, "load.speed: required (give one of load.speed [m/s], "
                                         "load.speed_kmh [km/h])"),
    ({"load": {"speed": 1.0, "speed_kmh": 3.6}}, "load.speed: give only one of load.speed, load.speed_kmh"),
    ({"load": {"speed": 0.0}},
     "load.speed: must be > 0 m/s (a speed of zero never crosses the busbar)"),
    ({"load": {"speed_kmh": -5.0}}, "load.speed_kmh: must be > 0 km/h"),
    ({"load": {"speed": 1.0}, "busbar": 3.0}, "busbar: expected a table, got 3.0"),
    (with_(MINIMAL, simulation={"t_end": -1.0}), "simulation.t_end: must be >= 0 s, got -1.0"),
])
def test_error_names_the_key(data, expected):
    assert expected in str(errors_of(data))


@pytest.mark.parametrize("data, expected", [
    (with_(OSCILLATOR, oscillator={"stiffness": [1.0]}),
     "oscillator.stiffness: expected 2 values (one per mass, as oscillator.masses), got 1"),
    (with_(OSCILLATOR, oscillator={"static_force": [1.0, 2.0, 3.0]}),
     "oscillator.static_force: expected 2 values"),
    (with_(MINIMAL, busbar={"probes": [10.0, 100.5]}),
     "busbar.probes[1]: must be within the busbar [0, 100] m, got 100.5"),
    (with_(MINIMAL, busbar={"probes": [-0.1]}), "busbar.probes[0]: must be within the busbar"),
    (with_(MINIMAL, simulation={"t_end": 1.0, "output_interval": 2.0}),
     "simulation.output_interval: must be <= simulation.t_end (1 s), got 2.0"),
    ({"load": {"speed": 1000.0}, "simulation": {"output_interval": 0.5}},
     "simulation.output_interval: must be <= the derived end time (0.1 s)"),
    ({"load": {"speed": 1.0, "x0": 100.0}}, "simulation.t_end: 0 means 'until the load leaves"),
    (with_(MINIMAL, solver={"max_step": 1e-3, "initial_step": 1e-2}),
     "solver.initial_step: must be <= solver.max_step"),
])
def test_cross_field_checks(data, expected):
    assert expected in str(errors_of(data))


def test_all_errors_reported_together_one_line_each():
    exc = errors_of({"load": {"speed": "fast"}, "busbar": {"EI": -1.0, "foo": 2},
                     "solver": {"rtol": math.nan}})
    lines = str(exc).splitlines()
    assert len(lines) == len(exc.errors) == 4
    assert {key for key, _ in exc.errors} == {"load.speed", "busbar.EI", "busbar.foo", "solver.rtol"}
    assert all(line.startswith(key + ": ") for line, (key, _) in zip(lines, exc.errors))
    assert isinstance(exc, ValueError)


def test_no_cascade_from_a_bad_value():
    # n_spans is invalid, so the probe range check (which needs it) stays silent.
    exc = errors_of(with_(MINIMAL, busbar={"n_spans": 0, "probes": [500.0]}))
    assert [key for key, _ in exc.errors] == ["busbar.n_spans"]


def test_present_optional_section_is_validated_and_kept():
    data = with_(OSCILLATOR, load={"kind": "moving_force"})
    assert load_config_dict(data).get("oscillator.masses") == [10.0, 7.0]
    exc = errors_of(with_(MINIMAL, oscillator={"masses": [1.0]}))
    assert "oscillator.stiffness: required" in str(exc)


# -- alternative units ----------------------------------------------------------

def test_speed_kmh_is_converted_to_speed():
    cfg = load_config_dict({"load": {"speed_kmh": 72.0}})
    assert cfg.get("load.speed") == 72.0 / 3.6 == 20.0
    assert "speed_kmh" not in cfg.to_dict()["load"]
    with pytest.raises(KeyError, match="read load.speed"):
        cfg.get("load.speed_kmh")


# -- overrides --------------------------------------------------------------------

def test_with_overrides():
    cfg = load_config_dict(MINIMAL)
    faster = cfg.with_overrides({"load.speed": 25.0, "busbar.n_spans": 3})
    assert faster.get("load.speed") == 25.0 and faster.get("busbar.n_spans") == 3
    assert cfg.get("load.speed") == 20.0  # the original is unchanged
    assert cfg.with_overrides({"load.speed_kmh": 36.0}).get("load.speed") == 10.0
    with pytest.raises(ConfigError, match="load.speed: expected a number, got 'x'"):
        cfg.with_overrides({"load.speed": "x"})
    with pytest.raises(ConfigError, match="speed: override keys must look like 'section.key'"):
        cfg.with_overrides({"speed": 1.0})
    with pytest.raises(ConfigError, match="give only one of"):
        cfg.with_overrides({"load.speed": 1.0, "load.speed_kmh": 3.6})
    with pytest.raises(ConfigError, match="oscillator.masses: required"):
        cfg.with_overrides({"load.kind": "oscillator"})


def test_load_config_with_overrides_can_repair_a_file(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("[load]\nspeed = 0.0\n")
    with pytest.raises(ConfigError):
        load_config(path)
    assert load_config(path, overrides={"load.speed_kmh": 50.0}).get("load.speed") == 50.0 / 3.6


@pytest.mark.parametrize("text, expected", [
    ("load.speed=20", ("load.speed", 20)),
    ("load.speed = 2.5", ("load.speed", 2.5)),
    ("busbar.rigid_supports=true", ("busbar.rigid_supports", True)),
    ("busbar.probes=[1.0, 2]", ("busbar.probes", [1.0, 2])),
    ("load.kind=oscillator", ("load.kind", "oscillator")),
    ('load.kind="oscillator"', ("load.kind", "oscillator")),
    ("load.speed=fast", ("load.speed", "fast")),
    ("a.b=1\nc = 2", ("a.b", "1\nc = 2")),
])
def test_parse_override(text, expected):
    assert parse_override(text) == expected


def test_parse_override_needs_equals():
    with pytest.raises(ValueError, match="key=value"):
        parse_override("load.speed")


# -- files and TOML --------------------------------------------------------------

@pytest.mark.parametrize("data", [MINIMAL, OSCILLATOR])
def test_toml_round_trip(data, tmp_path):
    cfg = load_config_dict(data)
    text = cfg.to_toml()
    assert load_config_dict(tomllib.loads(text)) == cfg
    path = tmp_path / "resolved.toml"
    path.write_text(text)
    again = load_config(path)
    assert again == cfg and again.source == str(path)
    assert again.to_dict() == cfg.to_dict()


def test_toml_writer_round_trips_awkward_values():
    tables = {"t": {"s": 'quote " backslash \\ newline \n tab \t \x01 µ', "f": [1e-300, -0.0, 1.5e17],
                    "i": -3, "b": False, "empty": [], "key with space": 1.0}}
    parsed = tomllib.loads(dumps(tables, header="two\nlines", comments={"t.f": "m"}))
    assert parsed == tables


def test_load_config_file_errors(tmp_path):
    with pytest.raises(ConfigError, match="cannot read file"):
        load_config(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[load\nspeed = 1\n")
    with pytest.raises(ConfigError, match=r"bad.toml: invalid TOML"):
        load_config(bad)
    bad.write_text("[busbar]\nEI = -1.0\n[load]\nspeed = 1.0\n")
    with pytest.raises(ConfigError) as info:
        load_config(bad)
    assert info.value.source == str(bad)
    assert str(info.value) == "busbar.EI: must be > 0 N m^2, got -1.0"


# -- declarations and docs -------------------------------------------------------

def test_declarations_reject_inconsistent_params():
    with pytest.raises(TypeError, match="invalid default"):
        Param("x", float, "m", doc="", default=-1.0, gt=0.0)
    with pytest.raises(TypeError, match="choices"):
        Param("x", str, "-", doc="", default="a")
    with pytest.raises(TypeError, match="unsupported"):
        Param("x", dict, "-", doc="", default={})


def test_every_parameter_has_unit_and_doc():
    for key in SCHEMA.keys():
        p = SCHEMA.param(key)
        assert p.unit and p.doc.strip(), key


def test_docs_cover_every_parameter_and_check():
    md = config_reference_markdown()
    for key in SCHEMA.keys():
        assert f"`{key}`" in md, key
    for section in SCHEMA.sections:
        assert f"## [{section.name}]" in md
        for check in section.checks:
            assert " ".join(check.__doc__.split()) in md
    assert "speed_kmh / 3.6" in md


def test_docs_file_is_up_to_date():
    path = REPO / "docs" / "config.md"
    assert path.read_text(encoding="utf-8") == config_reference_markdown(), (
        "docs/config.md is stale: run `python -m pcsim.config docs/config.md`")
