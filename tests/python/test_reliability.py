"""Reliability (issue 7): solver failure paths with absurd parameters, resource limits,
configurations the C++ core refuses, degenerate inputs straight on the core, a leak check
(1000 runs in one process) and bit-for-bit determinism.

The sanitizer build (``make test-sanitize``) runs this module too; the resident-memory
measurements are skipped there (ASan's quarantine and shadow memory change the figures).
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import time

import numpy as np
import pytest

import pcsim
from pcsim import _core, cli
from pcsim.config import ConfigError, load_config, load_config_dict
from pcsim.errors import config_error_from_core
from pcsim.io import read_results, read_summary
from pcsim.model import build_model
from pcsim.resources import (BYTES_PER_NNZ, BYTES_PER_OUTPUT_VALUE, BYTES_PER_UNKNOWN,
                             check_resources, estimate_memory)

from fe_cases import beam_params, options, uniform_nodes

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXAMPLE = os.path.join(ROOT, "examples", "oscillator_multispan.toml")
SHORT = {"busbar.n_spans": 3, "busbar.probes": [15.0]}
SANITIZED = bool(os.environ.get("PCSIM_SANITIZE"))
no_sanitizer = pytest.mark.skipif(SANITIZED, reason="memory figures differ under ASan")


def small(**overrides):
    """The two-mass pantograph on 3 short spans; `overrides` in dotted form."""
    data = {
        "simulation": {"t_end": 0.05, "output_interval": 1e-3},
        "busbar": {"n_spans": 2, "elements_per_span": 4, "left_end": "pinned",
                   "right_end": "pinned"},
        "load": {"kind": "oscillator", "speed_kmh": 80.0, "x0": 0.5},
        "oscillator": {"masses": [10.0, 5.0], "stiffness": [100.0, 5000.0],
                       "damping": [30.0, 20.0], "static_force": [58.68, 0.0]},
    }
    for key, value in overrides.items():
        section, _, name = key.partition(".")
        data.setdefault(section, {})[name] = value
    return load_config_dict(data)


def run_cli(tmp_path, *sets, name="out"):
    out = tmp_path / name
    args = ["run", EXAMPLE, "--out", str(out), "--quiet"]
    for k, v in {**SHORT, **dict(sets)}.items():
        args += ["--set", f"{k}={json.dumps(v)}"]
    return cli.main(args), out


# -- solver failure paths -----------------------------------------------------------------

# (overrides, words expected in the message: one, or a tuple of alternatives); each run is
# short or fails early
ABSURD = {
    "contact stiffness 1e20 N/m": ({"contact.stiffness": 1e20}, "too many internal steps"),
    "contact stiffness 1e300 N/m": ({"contact.stiffness": 1e300}, "static equilibrium"),
    "max_step 1e-9 s": ({"solver.max_step": 1e-9}, "too many internal steps"),
    "max_steps 3": ({"solver.max_steps": 3}, "too many internal steps"),
    "no base spring, pulled away": ({"oscillator.stiffness": [0.0, 5000.0],
                                     "oscillator.static_force": [-100.0, 0.0]},
                                    "stiffness matrix is singular"),
    "static force 1e300 N": ({"oscillator.static_force": [1e300, 0.0]}, "IDA"),
    "contact damping 1e20 N s/m": ({"contact.damping": 1e20, "solver.max_steps": 2000},
                                   ("contact switches", "consistent initial values")),
    "span length 1e-300 m": ({"busbar.span_length": 1e-300, "busbar.probes": [],
                              "load.x0": 0.0, "simulation.t_end": 0.05}, "non-finite"),
}


def test_an_absurdly_stiff_busbar_is_a_rigid_one(tmp_path):
    """EI = 1e300 N m^2 used to fail in the static solve (KLU pivoting around the zeros the
    run's pattern holds at cj = 0); on the static matrix's own pattern it is solved, and the
    answer is the rigid busbar's: the contact force of EI = 1e12 (deflections 1e-8 of the
    default's), constant in time, to 1e-6."""
    forces = {}
    for ei in (1e300, 1e12):
        code, out = run_cli(tmp_path, ("busbar.EI", ei), ("simulation.t_end", 0.2),
                            ("busbar.probes", []), name=f"ei{ei:g}")
        assert code == 0
        forces[ei] = read_results(out / "results.nc")[1]["contact_force"]
    assert np.all(np.isfinite(forces[1e300]))
    assert np.ptp(forces[1e300]) < 1e-6 * forces[1e12].mean()
    assert abs(forces[1e300].mean() / forces[1e12].mean() - 1) < 1e-6


@pytest.mark.parametrize("case", sorted(ABSURD))
def test_absurd_parameters_fail_cleanly_with_partial_results(case, tmp_path, capsys):
    """exit 1, the simulation time and IDA's (or the static solve's) reason in the message,
    results.nc with the samples computed up to the failure, status 'failed' in both files."""
    overrides, words = ABSURD[case]
    code, out = run_cli(tmp_path, *overrides.items())
    err = capsys.readouterr().err
    assert code == 1, err
    assert "Traceback" not in err and "pcsim: simulation failed" in err
    s = read_summary(out / "summary.json")
    assert s["status"] == "failed"
    words = (words,) if isinstance(words, str) else words
    assert "t = " in s["message"] and any(w in s["message"] for w in words), s["message"]
    t, sig, attrs = read_results(out / "results.nc")
    assert attrs["status"] == "failed" and attrs["message"] == s["message"]
    assert len(t) == s["n_output_samples"] and set(sig) >= {"contact_force"}
    if len(t):  # partial: everything up to the failure time, never past it
        t_fail = float(s["message"].split("t = ", 1)[1].split(" s", 1)[0])
        assert t[-1] <= t_fail + 1e-12 and np.all(np.isfinite(sig["contact_force"]))


def test_absurd_contact_stiffness_end_to_end(tmp_path):
    """As a user runs it: a subprocess, no traceback, the failure time in the message."""
    p = subprocess.run([sys.executable, "-m", "pcsim", "run", EXAMPLE, "--out", str(tmp_path),
                        "--set", "busbar.n_spans=3", "--set", "busbar.probes=[]",
                        "--set", "contact.stiffness=1e20"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 1 and "Traceback" not in p.stderr
    assert "IDA stopped at t = " in p.stderr
    assert "largest local error estimate at busbar " in p.stderr  # where to look: an unknown
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "failed" and s["results_file"] == "results.nc"
    t, _, _ = read_results(tmp_path / "results.nc")
    assert 1 <= len(t) < 1329  # partial: the full run has 1329 samples


def test_contact_chatter_is_bounded():
    """Absurd contact damping makes the force root g = k d + c d' chatter: pairs of
    contact_force_zero / contact_force_positive events 1e-15 s apart, each restarting IDA, so
    IDA's per-call step limit never triggers (before the bound: 87 000 restarts in 0.1 ms
    here; the fuzzer found a case that ran for > 2 min for 0.02 s). The run stops with
    status 'failed' once the switches between two output times exceed solver.max_steps."""
    data = {"simulation": {"t_end": 1e-4, "output_interval": 5e-5},
            "busbar": {"n_spans": 1, "elements_per_span": 2, "left_end": "clamped"},
            "load": {"kind": "oscillator", "speed_kmh": 20.0, "x0": 0.5},
            "oscillator": {"masses": [10.0, 5.0], "stiffness": [100.0, 5000.0],
                           "damping": [30.0, 20.0], "static_force": [58.68, 0.0]},
            "contact": {"damping": 1e20}, "solver": {"max_steps": 1000}}
    res = pcsim.simulate(load_config_dict(data))
    assert res.stats["root_returns"] <= 2 * 1000 + 10
    assert res.status == "failed" and "t = " in res.message
    assert "contact switches" in res.message and "contact.damping" in res.message


# -- resource limits ----------------------------------------------------------------------

def test_estimate_counts_match_the_assembled_model():
    for kind in ("oscillator", "moving_force"):
        for ns, eps, end in ((1, 1, "free"), (2, 5, "pinned"), (5, 20, "clamped")):
            cfg = small(**{"load.kind": kind, "busbar.n_spans": ns,
                           "busbar.elements_per_span": eps, "busbar.left_end": end,
                           "busbar.right_end": end})
            est = estimate_memory(cfg)
            m = build_model(cfg)
            m.finalize()
            assert m.size <= est.unknowns <= m.size + 8
            assert m.nnz <= est.jacobian_nnz <= 1.1 * m.nnz + 60
            assert est.output_signals == len(m.output_names)
            assert est.output_samples == 52  # 0.05 s at 1 ms: 51, plus 1 in reserve


def test_estimate_formula_documented():
    est = estimate_memory(small(**{"busbar.elements_per_span": 10, "output.state": True}))
    assert est.unknowns == 4 * (2 * 10 + 1) + 2 * 2
    assert est.model_bytes == BYTES_PER_NNZ * est.jacobian_nnz + BYTES_PER_UNKNOWN * est.unknowns
    assert est.output_signals == 9 + est.unknowns
    assert est.output_bytes == BYTES_PER_OUTPUT_VALUE * est.output_samples * est.output_signals


MEASURE = r"""
import json, sys
import pcsim
from pcsim.config import load_config_dict
from pcsim.resources import estimate_memory

def peak_rss():  # VmHWM: peak resident memory of this process image (ru_maxrss would
    # include the parent's at fork)
    with open("/proc/self/status") as fh:
        return next(int(l.split()[1]) * 1024 for l in fh if l.startswith("VmHWM:"))

cfg = load_config_dict(json.loads(sys.argv[1]))
import pcsim.model  # the core and its libraries, before the baseline
before = peak_rss()
r = pcsim.simulate(cfg)
print(json.dumps({"status": r.status, "measured": peak_rss() - before,
                  "estimated": estimate_memory(cfg).total_bytes}))
"""


@no_sanitizer
@pytest.mark.parametrize("what", ["model", "output"])
def test_estimate_bounds_the_measured_peak_memory(what):
    """The estimate is an upper bound of the measured peak resident memory of the run, and
    within a factor 3 of it (model-dominated: 20000 elements; output-dominated: 20001
    samples of the full state)."""
    osc = {"masses": [10.0, 5.0], "stiffness": [100.0, 5000.0], "damping": [30.0, 20.0],
           "static_force": [58.68, 0.0]}
    if what == "model":
        data = {"simulation": {"t_end": 0.002}, "busbar": {"n_spans": 40,
                "elements_per_span": 500}, "load": {"kind": "oscillator", "speed": 20.0},
                "oscillator": osc}
    else:
        data = {"simulation": {"t_end": 2.0, "output_interval": 1e-4},
                "busbar": {"n_spans": 4, "elements_per_span": 20},
                "load": {"kind": "oscillator", "speed": 20.0}, "oscillator": osc,
                "output": {"state": True}}
    p = subprocess.run([sys.executable, "-c", MEASURE, json.dumps(data)], capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert r["status"] == "ok"
    assert r["measured"] <= r["estimated"] <= 3 * r["measured"], r


def test_over_the_limit_is_refused_before_anything_is_written(tmp_path, capsys):
    t0 = time.perf_counter()
    code, out = run_cli(tmp_path, ("busbar.elements_per_span", 10 ** 6))
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    assert "limits.max_memory_gb" in err and "estimated 20.4 GB" in err
    assert "3,000,000 busbar elements" in err and "busbar.elements_per_span" in err
    assert not out.exists()
    assert time.perf_counter() - t0 < 5  # refused from the sizes, nothing allocated


def test_check_command_applies_the_limit(capsys):
    assert cli.main(["check", EXAMPLE, "--set", "busbar.elements_per_span=1000000"]) == 2
    assert "limits.max_memory_gb" in capsys.readouterr().err
    assert cli.main(["check", EXAMPLE]) == 0


def test_output_heavy_run_is_refused_and_names_the_output_keys(tmp_path, capsys):
    code, out = run_cli(tmp_path, ("output.state", True), ("simulation.output_interval", 1e-6))
    err = capsys.readouterr().err
    assert code == 2 and "output.state" in err and "samples x" in err and not out.exists()


def test_limit_is_configurable_and_zero_disables_it():
    cfg = small(**{"busbar.elements_per_span": 10 ** 5})
    est = check_resources(cfg)  # 200 000 elements: 1.2 GB, under the default 4 GB
    assert 1e9 < est.total_bytes < 4e9
    with pytest.raises(ConfigError) as info:
        check_resources(small(**{"busbar.elements_per_span": 10 ** 5,
                                 "limits.max_memory_gb": 1.0}))
    assert info.value.errors[0][0] == "limits.max_memory_gb"
    huge = small(**{"busbar.elements_per_span": 10 ** 9, "limits.max_memory_gb": 0.0})
    assert check_resources(huge).total_bytes > 1e13  # estimated, not refused, never run


def test_simulate_refuses_over_the_limit():
    with pytest.raises(ConfigError, match="limits.max_memory_gb"):
        pcsim.simulate(small(**{"busbar.elements_per_span": 10 ** 6}))


def test_modes_command_checks_the_model_only(tmp_path, capsys):
    base = ["modes", EXAMPLE, "-n", "2", "--set", "busbar.probes=[]"]
    assert cli.main(base + ["--set", "busbar.elements_per_span=1000000"]) == 2
    assert "limits.max_memory_gb" in capsys.readouterr().err
    # a huge output does not matter to a modal analysis
    assert cli.main(base + ["--set", "busbar.n_spans=2", "--set", "output.state=true",
                            "--set", "simulation.output_interval=1e-7"]) == 0
    assert cli.main(["modes", EXAMPLE, "-n", "0"]) == 2


# -- configurations the core refuses --------------------------------------------------------

@pytest.mark.parametrize("message, key", [
    ("busbar: EI must be > 0", "busbar.EI"),
    ("busbar: mass_per_length must be > 0", "busbar.mass_per_length"),
    ("busbar: every dof is fixed", "busbar"),
    ("busbar window: supports are not periodic with the shift length", "busbar.window_spans"),
    ("oscillator: masses must be > 0", "oscillator.masses"),
    ("contact: stiffness must be > 0", "contact.stiffness"),
    ("moving force: x0, speed and force must be finite", "load.x0"),
    ("solver.rtol: must be a finite value > 0, got nan", "solver.rtol"),
    ("simulation.output_interval: more than 5e7 output samples requested",
     "simulation.output_interval"),
    ("output_times: must be finite, increasing and >= t0", "simulation.output_interval"),
    ("model has no unknowns", "<model>"),
])
def test_core_messages_map_to_keys(message, key):
    err = config_error_from_core(ValueError(message), "case.toml")
    assert err.errors[0][0] == key and err.source == "case.toml"
    assert "refused by the simulation core" in err.errors[0][1]


def test_core_refusal_is_a_clean_exit_2(tmp_path):
    """A configuration that passes validation but that the core refuses (here: more output
    samples than the core accepts, with the memory limit switched off): exit 2, the key
    named, no traceback, the reason in summary.json."""
    p = subprocess.run([sys.executable, "-m", "pcsim", "run", EXAMPLE, "--out", str(tmp_path),
                        "--set", "limits.max_memory_gb=0", "--set", "simulation.t_end=1.0",
                        "--set", "simulation.output_interval=1e-9"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr
    assert "simulation.output_interval: more than 5e7 output samples" in p.stderr
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "failed" and "invalid configuration" in s["message"]


def test_core_value_error_in_cli_names_the_key(monkeypatch, tmp_path, capsys):
    import types

    fake = types.ModuleType("pcsim.model")

    def simulate(cfg, progress=None):
        raise ValueError("busbar: EI must be > 0")

    fake.simulate = simulate
    monkeypatch.setitem(sys.modules, "pcsim.model", fake)
    code, _ = run_cli(tmp_path)
    err = capsys.readouterr().err
    assert code == 2 and "busbar.EI: EI must be > 0" in err and "Traceback" not in err


def test_memory_error_in_cli_is_reported_without_traceback(monkeypatch, tmp_path, capsys):
    import types

    fake = types.ModuleType("pcsim.model")

    def simulate(cfg, progress=None):
        raise MemoryError

    fake.simulate = simulate
    monkeypatch.setitem(sys.modules, "pcsim.model", fake)
    code, out = run_cli(tmp_path)
    err = capsys.readouterr().err
    assert code == 1 and "out of memory" in err and "Traceback" not in err
    assert read_summary(out / "summary.json")["status"] == "failed"


@pytest.mark.parametrize("overrides, key", [
    ({"busbar.n_spans": 1, "busbar.elements_per_span": 1, "busbar.left_end": "clamped",
      "busbar.right_end": "clamped"}, "busbar.elements_per_span"),
    ({"busbar.span_length": 5e-324}, "busbar.span_length"),  # subnormal: refused as such
    ({"busbar.span_length": 1e308, "busbar.n_spans": 10}, "busbar.span_length"),
    ({"solver.max_step": 1e-300}, "solver.max_step"),
    ({"solver.initial_step": 5e-324}, "solver.initial_step"),
    ({"solver.max_steps": 2 ** 70}, "solver.max_steps"),
    ({"contact.stiffness": 10 ** 400}, "contact.stiffness"),
])
def test_inputs_the_core_would_refuse_are_config_errors(overrides, key):
    with pytest.raises(ConfigError) as info:
        small(**overrides)
    assert [k for k, _ in info.value.errors] == [key], info.value


# -- degenerate inputs straight on the core -----------------------------------------------

@pytest.mark.parametrize("nodes, match", [
    ([], "at least one element"),
    ([0.0], "at least one element"),
    ([0.0, 1.0, 1.0, 2.0], "strictly increasing"),
    ([0.0, float("nan"), 2.0], "strictly increasing"),
    ([0.0, 1.0, float("inf")], "finite"),
])
def test_core_refuses_empty_and_broken_meshes(nodes, match):
    with pytest.raises(ValueError, match=match):
        _core.Model().add_busbar("b", beam_params(nodes, 1.61e5, 7.2))


def test_core_overlapping_and_misplaced_supports():
    """Two supports on one node add up (the same matrices and run as one support of twice
    the stiffness); a support away from every node, or a negative one, is refused."""
    nodes = uniform_nodes(10.0, 4)

    def model(supports):
        m = _core.Model()
        beam = m.add_busbar("b", beam_params(nodes, 1.61e5, 7.2, left="free", right="free",
                                             supports=supports, probes=[5.0]))
        m.add_moving_force("f", beam, 0.0, 200.0, 100.0)
        m.finalize()
        return m

    twice = model([dict(x=0.0, stiffness=1e7), dict(x=0.0, stiffness=1e7),
                   dict(x=10.0, stiffness=2e7)])
    once = model([dict(x=0.0, stiffness=2e7), dict(x=10.0, stiffness=2e7)])
    for (da, ia, pa), (db, ib, pb) in zip(twice.linear_matrices(), once.linear_matrices()):
        assert np.array_equal(ia, ib) and np.array_equal(pa, pb) and np.array_equal(da, db)
    ra = _core.Integrator(twice, options(0.01, 1e-3)).run()
    rb = _core.Integrator(once, options(0.01, 1e-3)).run()
    assert ra.status == rb.status == "ok" and np.array_equal(ra.outputs, rb.outputs)
    with pytest.raises(ValueError, match="not at a mesh node"):
        _core.Model().add_busbar("b", beam_params(nodes, 1.61e5, 7.2,
                                                  supports=[dict(x=1.3, stiffness=1e7)]))
    with pytest.raises(ValueError, match="negative"):
        _core.Model().add_busbar("b", beam_params(nodes, 1.61e5, 7.2,
                                                  supports=[dict(x=0.0, stiffness=-1.0)]))


def test_core_refuses_bad_solver_options():
    m = _core.Model()
    m.add_busbar("b", beam_params(uniform_nodes(10.0, 4), 1.61e5, 7.2))
    for name, value in (("rtol", float("nan")), ("atol", -1.0), ("t_end", -1.0),
                        ("output_interval", 0.0), ("max_order", 9), ("max_steps", 0)):
        o = options(0.01, 1e-3)
        setattr(o, name, value)
        with pytest.raises(ValueError, match=name):
            _core.Integrator(m, o)


# -- leak check -----------------------------------------------------------------------------

def _rss_bytes() -> int:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * resource.getpagesize()


@no_sanitizer
def test_1000_runs_keep_resident_memory_flat():
    """Build and run a small model 1000 times in one process (each with contact events,
    every 10th a failing run and a model the core refuses): the resident memory after the
    warm-up stays flat."""
    ok = small(**{"simulation.t_end": 0.02, "busbar.elements_per_span": 8})
    failing = small(**{"simulation.t_end": 0.02, "solver.max_steps": 2})
    bad = _core.BusbarParams()
    t0 = time.perf_counter()
    rss = []
    for i in range(1000):
        res = pcsim.simulate(ok)
        assert res.ok and len(res.time) == 21
        if i % 10 == 0:
            assert pcsim.simulate(failing).status == "failed"
            with pytest.raises(ValueError):
                _core.Model().add_busbar("b", bad)
        if i % 100 == 99:
            rss.append(_rss_bytes())
    elapsed = time.perf_counter() - t0
    growth = rss[-1] - rss[1]  # after 200 runs -> after 1000 runs
    print(f"\n1000 runs in {elapsed:.1f} s; RSS after 100, 200, ..., 1000 runs (MB): "
          + ", ".join(f"{r / 1e6:.1f}" for r in rss) + f"; growth 200 -> 1000: "
          f"{growth / 1e3:.0f} kB")
    assert growth < 1e6, rss
    assert elapsed < 60


# -- determinism ----------------------------------------------------------------------------

DETERMINISM = r"""
import hashlib, json, sys
import numpy as np
import pcsim
from pcsim.config import load_config
cfg = load_config(sys.argv[1], overrides={"busbar.n_spans": 3, "busbar.probes": [15.0],
                                            "output.state": True})
r = pcsim.simulate(cfg)
h = hashlib.sha256(np.ascontiguousarray(r.time).tobytes())
for k in sorted(r.signals):
    h.update(k.encode()); h.update(np.ascontiguousarray(r.signals[k]).tobytes())
h.update(np.ascontiguousarray(r.states).tobytes())
stats = {k: v for k, v in r.stats.items() if not k.startswith("wall")}
print(json.dumps({"hash": h.hexdigest(), "stats": stats, "events": r.events,
                  "status": r.status}))
"""


def test_same_config_gives_bit_identical_results_in_one_process():
    cfg = load_config(EXAMPLE, overrides={**SHORT, "output.state": True})
    a, b = pcsim.simulate(cfg), pcsim.simulate(cfg)
    assert a.ok and b.ok
    assert a.time.tobytes() == b.time.tobytes()
    for k in a.signals:
        assert a.signals[k].tobytes() == b.signals[k].tobytes(), k
    assert a.states.tobytes() == b.states.tobytes()
    assert a.events == b.events
    assert ({k: v for k, v in a.stats.items() if not k.startswith("wall")}
            == {k: v for k, v in b.stats.items() if not k.startswith("wall")})


def test_same_config_gives_bit_identical_results_across_processes():
    """Two fresh interpreters (e.g. different address-space layouts): identical bytes of
    time, every signal and the full state, identical solver counters and events. The model
    has no random input yet; a seeded track irregularity must keep this test passing."""
    runs = []
    for _ in range(2):
        p = subprocess.run([sys.executable, "-c", DETERMINISM, EXAMPLE], capture_output=True,
                           text=True, timeout=300)
        assert p.returncode == 0, p.stderr
        runs.append(json.loads(p.stdout))
    assert runs[0]["status"] == "ok"
    assert runs[0] == runs[1]
