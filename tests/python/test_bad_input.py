"""Every bad input of issue 15: a clear error naming the key (exit 2, nothing written), or,
where the input is legal but suspect, a warning printed and recorded in summary.json.

``BAD`` is the table of inputs tried: (id, how it is given, expected exit code, text the
message must hold).  Refusals run in this process through ``cli.main`` and never reach the
core; the warnings run short oscillator cases on the core."""

import json
import os

import pytest

from pcsim import cli
from pcsim.config import ConfigError, load_config
from pcsim.config.core import MAX_CONFIG_BYTES, MAX_NESTING
from pcsim.io import read_summary

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
OSC = os.path.join(ROOT, "examples", "oscillator_multispan.toml")

CASE = """\
[simulation]
t_end = 0.2
[load]
speed_kmh = 72.0
"""
VEHICLE = """\
[simulation]
t_end = 0.5
[load]
kind = "vehicle"
speed_kmh = 40.0
"""
STUDY = f"""\
[study]
base = {json.dumps(OSC)}
speeds_kmh = [80.0]
models = ["a", "b"]
seeds = [1, 2]
[study.model.a]
[study.model.b.oscillator]
stiffness = [100.0, 4000.0]
[simulation]
t_end = 0.2
[evaluation]  # the first span, the one the 0.2 s run reaches (was window_start_s)
exclude_start_spans = 0
exclude_end_spans = 1
[busbar]
n_spans = 2
probes = []
"""
SWEEP = f"""\
[sweep]
base = {json.dumps(OSC)}
seeds = [1, 2]
[sweep.axes]
"load.speed_kmh" = [60.0, 80.0]
busbar.span_length = [8.0, 10.0]
[simulation]
t_end = 0.2
[evaluation]  # the first span, the one the 0.2 s run reaches (was window_start_s)
exclude_start_spans = 0
exclude_end_spans = 1
[busbar]
n_spans = 2
probes = []
"""


def _nested(depth):
    return "[load]\nspeed_kmh = 72.0\n[busbar]\nprobes = " + "[" * depth + "]" * depth + "\n"


# (id, kind, payload, exit code, text in stderr).  kind: "bytes" (a case file), "path"
# (an existing path as the case file), "case" (CASE plus a TOML snippet), "vehicle"
# (VEHICLE plus a snippet), "study"/"sweep" (file, extra CLI args), "scheduler".
BAD = [
    ("bom", "bytes", b"\xef\xbb\xbf" + CASE.encode(), 0, ""),
    ("non-utf8 byte in a comment", "bytes", CASE.encode() + b"# caf\xe9\n", 2,
     "not UTF-8 text: byte 0xe9 at line 5, column 6"),
    ("latin-1 string value", "bytes", b"[load]\nspeed_kmh = 72.0\nkind = \"\xe9\"\n", 2,
     "byte 0xe9 at line 3"),
    ("NUL byte", "bytes", CASE.encode() + b"\x00\n", 2, "invalid TOML"),
    ("binary garbage", "bytes", bytes(range(256)), 2, "not UTF-8"),
    ("empty file", "bytes", b"", 2, "load.speed: required"),
    ("array nested 2000 deep", "bytes", _nested(2000).encode(), 2,
     f"nested more than {MAX_NESTING} deep"),
    ("array nested 50 deep", "bytes", _nested(50).encode(), 2,
     f"busbar.probes: nested more than {MAX_NESTING} deep"),
    ("file over the size cap", "bytes", CASE.encode() + b"#" * MAX_CONFIG_BYTES + b"\n", 2,
     "larger than 4 MiB"),
    ("/dev/zero", "path", "/dev/zero", 2, "larger than 4 MiB"),
    ("a directory", "path", "/", 2, "cannot read file"),
    ("missing file", "path", "/nonexistent/case.toml", 2, "cannot read file"),
    ("track.dx = 1e-7", "vehicle", "[track]\ndx = 1e-7", 2, "track.dx"),
    ("track.n_min = 1e-9", "vehicle", "[track]\nn_min = 1e-9", 2, "track.n_min"),
    ("pantograph.knee = [10, 10]", "vehicle", "[pantograph]\nknee = [10.0, 10.0]", 2,
     "pantograph.knee: is 14.1 m from the pivot A"),
    ("pantograph.damper_base far", "vehicle", "[pantograph]\ndamper_base = [0.0, 100.0]", 2,
     "pantograph.damper_base"),
    ("pantograph.strip_height = 5", "vehicle", "[pantograph]\nstrip_height = 5.0", 2,
     "pantograph.strip_height: must be <= 1.5 m"),
    ("vehicle.busbar_y = -50", "vehicle", "[vehicle]\nbusbar_y = -50.0", 2,
     "vehicle.busbar_y: must lie outside the beam face"),
    ("vehicle.busbar_y inside the beam", "vehicle", "[vehicle]\nbusbar_y = -0.1", 2,
     "vehicle.busbar_y"),
    ("pantograph base outside the car", "vehicle",
     "[vehicle]\nbusbar_y = -1.2\n[pantograph]\nhead_pivot = [0.02, 0.9]", 2,
     "puts the pantograph base at y"),
    ("vehicle.pantograph_x = 20", "vehicle", "[vehicle]\npantograph_x = 20.0", 2,
     "vehicle.pantograph_x"),
    ("vehicle.pantograph_z = 3", "vehicle", "[vehicle]\npantograph_z = 3.0", 2,
     "vehicle.pantograph_z"),
    ("busbar.mass_per_length = 5e-324", "case", "[busbar]\nmass_per_length = 5e-324", 2,
     "busbar.mass_per_length: must be 0 or at least 2.23e-308"),
    ("contact.stiffness = 1e-310", "case", "[contact]\nstiffness = 1e-310", 2,
     "contact.stiffness"),
    ("busbar.EI = -5e-324", "case", "[busbar]\nEI = -5e-324", 2, "busbar.EI"),
    ("study: non-UTF-8 file", "study", ("bytes", STUDY.encode() + b"# \xff\n"), 2,
     "not UTF-8 text: byte 0xff"),
    ("study: base /dev/zero", "study", (STUDY.replace(json.dumps(OSC), '"/dev/zero"'),), 2,
     "study.base: /dev/zero: larger than 4 MiB"),
    ("study --set on the speed key", "study", (STUDY, "--set", "load.speed_kmh=50"), 2,
     "load.speed_kmh: set per case by the study (study.speeds_kmh)"),
    ("study --set on the speed in m/s", "study", (STUDY, "--set", "load.speed=14"), 2,
     "load.speed: set per case by the study (study.speeds_kmh)"),
    ("study --set on a model's key", "study", (STUDY, "--set", "oscillator.stiffness=[1.0, 2.0]"),
     2, "oscillator.stiffness: set per case by the study ([study.model.b])"),
    ("study over the memory limit", "study", (STUDY, "--set", "limits.max_memory_gb=1e-6"), 2,
     "limits.max_memory_gb: the run needs an estimated"),
    ("sweep --set on an axis", "sweep", (SWEEP, "--set", "busbar.span_length=9.0"), 2,
     "busbar.span_length: swept by the sweep"),
    ("sweep --set on the seed key", "sweep", (SWEEP, "--set", "track.seed=3"), 2,
     "track.seed: swept by the sweep"),
    ("sweep --set on the speed in m/s", "sweep", (SWEEP, "--set", "load.speed=20.0"), 2,
     "load.speed: swept by the sweep (load.speed_kmh"),
    ("sweep: base /dev/zero", "sweep", (SWEEP.replace(json.dumps(OSC), '"/dev/zero"'),), 2,
     "sweep.base: /dev/zero: larger than 4 MiB"),
    ("--out empty", "out", "", 2, "--out: empty path"),
    ("--out /dev/null", "out", "/dev/null", 2, "exists and is not a directory"),
    ("--out under a file", "out", "/dev/null/x", 2, "cannot write there"),
    ("--out in /proc", "out", "/proc/pcsim-out", 2, "cannot write there"),
    ("--scheduler with two ports", "scheduler", "tcp://10.0.0.5:8786:1", 2, "--scheduler"),
    ("--scheduler text", "scheduler", "not an address!", 2, "not a scheduler address"),
    ("--scheduler port 99999", "scheduler", "tcp://127.0.0.1:99999", 2, "must be 1 to 65535"),
    ("--scheduler without port", "scheduler", "tcp://127.0.0.1", 2, "has no port"),
    ("--scheduler empty", "scheduler", "", 2, "not a scheduler address"),
    ("study --scheduler malformed", "study", (STUDY, "--scheduler", "tcp://a:b:c"), 2,
     "--scheduler: 'tcp://a:b:c' is not a scheduler address"),
]


def _case_file(tmp_path, kind, payload):
    if kind == "path":
        return payload
    path = tmp_path / "case.toml"
    if kind == "bytes":
        path.write_bytes(payload)
    else:
        path.write_text((CASE if kind == "case" else VEHICLE) + payload + "\n")
    return str(path)


@pytest.mark.parametrize("name, kind, payload, code, text", BAD, ids=[b[0] for b in BAD])
def test_bad_input_is_refused_naming_the_key(name, kind, payload, code, text, tmp_path, capsys,
                                            monkeypatch):
    monkeypatch.chdir(tmp_path)  # --out "" would mean here
    out = tmp_path / "out"
    if kind in ("study", "sweep"):
        path = tmp_path / f"{kind}.toml"
        if payload[0] == "bytes":
            path.write_bytes(payload[1])
            extra = list(payload[2:])
        else:
            path.write_text(payload[0])
            extra = list(payload[1:])
        argv = [kind, str(path), "--out", str(out), "--quiet", *extra]
    elif kind == "out":
        argv = ["run", _case_file(tmp_path, "case", ""), "--out", payload]
        out = tmp_path / "none"  # nothing may appear in tmp_path but the case file
    elif kind == "scheduler":
        path = tmp_path / "sweep.toml"
        path.write_text(SWEEP)
        argv = ["sweep", str(path), "--out", str(out), "--scheduler", payload]
    else:
        argv = ["check" if code == 0 else "run", _case_file(tmp_path, kind, payload)]
        if code:
            argv += ["--out", str(out)]
    got = cli.main(argv)
    err = capsys.readouterr().err
    assert got == code, err
    assert text in err, err
    assert "Traceback" not in err
    if code:
        assert not out.exists()  # nothing written
        assert not (tmp_path / "summary.json").exists()


def test_config_loader_reports_bom_free_text(tmp_path):
    """The byte-order mark is dropped and the rest read as usual."""
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + CASE.encode())
    assert load_config(path)["load.speed"] == pytest.approx(20.0)
    with pytest.raises(ConfigError) as info:
        load_config("/dev/zero")
    assert info.value.errors[0][0] == "/dev/zero"


# -- legal but suspect: warnings --------------------------------------------------------

WARN = [
    ("output interval giving 3 samples", ["--set", "simulation.t_end=0.2",
                                          "--set", "simulation.output_interval=0.08"],
     "simulation.output_interval", "gives 3 output samples"),
    ("oscillator leaves the busbar", ["--set", "simulation.t_end=1.5"],
     "simulation.t_end", "the oscillator leaves the busbar at t = 0.877"),
    ("oscillator starts off the busbar", ["--set", "simulation.t_end=0.2",
                                          "--set", "load.x0=-5.0"],
     "load.x0", "is off the busbar"),
]


@pytest.mark.parametrize("name, args, key, text", WARN, ids=[w[0] for w in WARN])
def test_suspect_input_is_warned_and_recorded(name, args, key, text, tmp_path, capsys):
    out = tmp_path / "out"
    code = cli.main(["run", OSC, "--out", str(out), "--quiet", "--set", "busbar.n_spans=2",
                     "--set", "busbar.probes=[]", "--set", "busbar.elements_per_span=10",
                     *args])
    err = capsys.readouterr().err
    assert code == 0, err
    assert f"pcsim: warning: {key}: " in err and text in err, err
    s = read_summary(out / "summary.json")
    assert s["status"] == "ok"
    assert any(w["key"] == key and text in w["message"] for w in s["warnings"]), s["warnings"]


def test_no_warning_for_the_examples(capsys):
    from pcsim.config.advice import config_warnings

    for name in ("oscillator_multispan.toml", "chongqing_line3.toml", "ss_beam_moving_force.toml"):
        assert config_warnings(load_config(os.path.join(ROOT, "examples", name))) == [], name


def test_sweep_case_over_the_memory_limit_is_an_invalid_case(tmp_path):
    from pcsim.sweep import load_sweep

    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP.replace("busbar.span_length = [8.0, 10.0]",
                                  'busbar.elements_per_span = [10, 100000000]'))
    s = load_sweep(path)
    bad = [c for c in s.cases if c.config is None]
    assert len(bad) == 4 and all("limits.max_memory_gb" in c.error for c in bad)


def test_track_profile_estimate_bounds_the_measured_peak():
    """The irregularity term of the memory estimate (track.dx = 1e-7 was killed by the OS at
    24 GB, unestimated) against the peak Python allocation of the profiles it stands for."""
    import tracemalloc

    from pcsim.config import load_config_dict
    from pcsim.model import track_profiles
    from pcsim.resources import BYTES_PER_PROFILE_SAMPLE, estimate_memory

    cfg = load_config_dict({"load": {"kind": "vehicle", "speed_kmh": 40.0},
                            "simulation": {"t_end": 2.0}, "track": {"dx": 0.002}})
    est = estimate_memory(cfg)
    v = cfg.to_dict()
    tracemalloc.start()
    try:
        profiles = track_profiles(v, 0.0, v["load"]["speed"] * 2.0 + 1.0)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    n = sum(p.values.size for p in profiles.values())
    assert est.profile_samples == pytest.approx(n, rel=0.05)
    # the Python side is half the per-sample figure (the core's copy is the other half)
    assert peak <= 0.5 * BYTES_PER_PROFILE_SAMPLE * n * 1.2
    assert est.profile_bytes >= peak
