"""Configuration fuzzing (Hypothesis): random, malformed and extreme configurations.

Every case must end in either
* a ``ConfigError`` whose every entry names a configuration key (a declared ``section.key``,
  a section, or the unknown key that was given), or
* a run with status ``ok`` / ``failed`` (``failed`` with the simulation time and the reason
  in the message), or one the harness stopped at an output time because it was long,
never in another exception, a crash (the suite runs under ASan/UBSan in ``make
test-sanitize``) or a hang (a watchdog aborts the process after ``HANG_S`` s in one case).

Cases start from a small valid model (1-3 spans, a few elements, t_end <= 0.05 s) and
replace, delete or add keys and sections with wrong types, NaN, +-inf, zero, negative,
denormal and huge values, huge element counts, huge integers, empty and over-long lists,
unknown keys and non-table sections. The harness runs nothing whose memory estimate exceeds
``HARNESS_MEMORY_GB`` even where the fuzzed ``limits.max_memory_gb`` would allow it.

The CI part is derandomized (the same examples every run) and bounded (``max_examples``,
a deadline per example, short runs); ``pytest -m slow`` runs a longer random campaign
(``PCSIM_FUZZ_EXAMPLES``, default 3000). Outcome counts are printed at the end of the module
(``pytest -s``) and written to ``$PCSIM_FUZZ_REPORT`` if set.
"""

from __future__ import annotations

import collections
import contextlib
import copy
import datetime
import faulthandler
import io
import json
import math
import os
import re
import sys
import tempfile
import time

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import pcsim  # noqa: E402
from pcsim import cli  # noqa: E402
from pcsim.config import SCHEMA, ConfigError, load_config_dict  # noqa: E402
from pcsim.config.toml_writer import format_toml_value  # noqa: E402
from pcsim.io import STATUSES, read_summary  # noqa: E402
from pcsim.resources import estimate_memory  # noqa: E402

HARNESS_MEMORY_GB = 0.2   # never run a case estimated above this, whatever its own limit
HARNESS_WALL_S = 3.0      # stop a long run at its next output time (status 'interrupted')
HANG_S = float(os.environ.get("PCSIM_FUZZ_HANG_S", "120"))  # one case longer: a hang (abort)
CASE_LOG = os.environ.get("PCSIM_FUZZ_LOG")  # each case is written here before it runs
MAX_STEPS = 20000         # solver.max_steps capped by the harness (steps per output interval)
CI_EXAMPLES = 1500
IN_RANGE_EXAMPLES = 600
CLI_EXAMPLES = 100

OUTCOMES: collections.Counter = collections.Counter()   # kind of ending
ERROR_KEYS: collections.Counter = collections.Counter()  # the keys errors named

OSCILLATOR = {"masses": [10.0, 5.0], "stiffness": [100.0, 5000.0], "damping": [30.0, 20.0],
              "static_force": [58.68, 0.0]}

# -- value strategies ----------------------------------------------------------------

EXTREME = [5e-324, 1e-300, 1e-12, 1e-6, 1e-3, 0.5, 1e3, 1e6, 1e12, 1e20, 1e300,
           1.7976931348623157e308, 2.0 ** 63, 0.0, -1e-300, -1e6, -1e300]
BAD_FLOATS = st.sampled_from([math.nan, math.inf, -math.inf, -0.0, -1.0, -5e-324, -1e300])
ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True, width=64)
HUGE_INTS = [2 ** 31, 10 ** 6, 10 ** 9, 2 ** 62, 2 ** 63 - 1]
BAD_INTS = st.sampled_from([-1, -(2 ** 63), 2 ** 63, 2 ** 70, 10 ** 400])
WRONG_TYPES = st.one_of(
    st.text(max_size=6), st.booleans(), st.none(),
    st.lists(st.one_of(ANY_FLOAT, st.text(max_size=2)), max_size=3),
    st.dictionaries(st.text(max_size=3), st.integers(-3, 3), max_size=2),
    st.integers(-(2 ** 64), 2 ** 64))


def _accepts(param, v) -> bool:
    """Whether a scalar parameter, or one element of a list parameter, accepts ``v``."""
    if param.type is list:
        return not param._check_scalar_number(v)[1]
    return not param.validate(v)[1]


def _in_range(param, values):
    return [v for v in values if _accepts(param, v)]


def _scalar_near(param):
    """Values around the default (1 where there is none), within the bounds."""
    d = 1.0 if param.required or isinstance(param.default, tuple) else abs(float(param.default))
    lo, hi = (d / 30, d * 30) if d > 0 else (1e-3, 1.0)
    return st.floats(min_value=lo, max_value=hi).filter(lambda v: _accepts(param, v))


def _in_range_value(param, n_masses):
    """An accepted value: near the default or extreme (denormal, huge, zero...)."""
    if param.type is bool:
        return st.booleans()
    if param.type is str:  # an enumeration, or free text (signal names: the default)
        return st.sampled_from(param.choices) if param.choices else st.just(param.default)
    if param.type is int:
        small = [v for v in range(0, 9) if not param.validate(v)[1]]
        return st.sampled_from(small + _in_range(param, HUGE_INTS))
    element = st.one_of(_scalar_near(param), st.sampled_from(_in_range(param, EXTREME)))
    if param.type is float:
        return element
    if param.name == "probes":  # positions on the busbar; long lists too
        return st.lists(st.floats(0.0, 10.0), max_size=3) | st.lists(
            st.floats(0.0, 10.0), min_size=50, max_size=300)
    return st.lists(element, min_size=n_masses, max_size=n_masses)


def _bad_value(param):
    """A value of the wrong type, not finite, out of range or of the wrong length."""
    if param.type is float:
        return st.one_of(BAD_FLOATS, ANY_FLOAT, WRONG_TYPES)
    if param.type is int:
        return st.one_of(BAD_INTS, st.integers(-10, 0), WRONG_TYPES)
    if param.type is list:
        return st.one_of(st.lists(st.one_of(BAD_FLOATS, ANY_FLOAT, st.integers(-3, 3),
                                            st.text(max_size=2)), max_size=4),
                         st.just([]), WRONG_TYPES)
    if param.type is str:
        return st.one_of(st.text(max_size=12), WRONG_TYPES)
    return st.sampled_from([0, 1, "true", 1.0, None])


PARAMS = [(s.name, p) for s in SCHEMA.sections for p in s.params]


@st.composite
def configs(draw, bad_share=0.25):
    """A raw (unvalidated) configuration: a small valid base, then 1 to 4 mutations, each
    an accepted (near-default or extreme) value, or with probability ``bad_share`` a bad
    value or a structural change (key or section deleted, section not a table, unknown key
    or section)."""
    kind = draw(st.sampled_from(["oscillator", "moving_force"]))
    data = {
        "simulation": {"t_end": draw(st.sampled_from([0.005, 0.02, 0.05])),
                       "output_interval": draw(st.sampled_from([1e-3, 5e-4, 2e-3]))},
        "busbar": {"n_spans": draw(st.integers(1, 3)),
                   "elements_per_span": draw(st.integers(1, 6)),
                   "left_end": draw(st.sampled_from(["free", "pinned", "clamped"])),
                   "right_end": draw(st.sampled_from(["free", "pinned", "clamped"]))},
        "load": {"kind": kind, "speed_kmh": draw(st.sampled_from([20.0, 80.0, 300.0])),
                 "x0": 0.5},
        "limits": {"max_memory_gb": HARNESS_MEMORY_GB},
    }
    n_masses = draw(st.sampled_from([1, 2]))
    if kind == "oscillator":
        data["oscillator"] = {k: v[-n_masses:] for k, v in OSCILLATOR.items()}
    for _ in range(draw(st.integers(1, 4))):
        if draw(st.floats(0.0, 1.0)) >= bad_share:
            section, param = draw(st.sampled_from(PARAMS))
            if section == "oscillator" or (section, param.name) == ("load", "kind"):
                data.setdefault("oscillator", {k: v[-n_masses:] for k, v in OSCILLATOR.items()})
            table = data.setdefault(section, {})
            if isinstance(table, dict):
                if section == "load" and param.name in ("speed", "speed_kmh"):
                    table.pop("speed", None), table.pop("speed_kmh", None)
                table[param.name] = draw(_in_range_value(param, n_masses))
            continue
        op = draw(st.sampled_from(["bad"] * 6 + ["delete", "section", "unknown"]))
        if op == "bad":
            section, param = draw(st.sampled_from(PARAMS))
            table = data.setdefault(section, {})
            if isinstance(table, dict):
                table[param.name] = draw(_bad_value(param))
        elif op == "delete":
            section = draw(st.sampled_from(sorted(data)))
            if isinstance(data[section], dict) and data[section] and draw(st.booleans()):
                del data[section][draw(st.sampled_from(sorted(data[section])))]
            else:
                del data[section]
        elif op == "section":
            section = draw(st.sampled_from([s.name for s in SCHEMA.sections]))
            data[section] = draw(st.one_of(st.just({}), WRONG_TYPES))
        else:
            where = draw(st.sampled_from(["top", "section", "key"]))
            name = draw(st.sampled_from(["EIx", "speed_kph", "busbar", "load.speed", "",
                                         "limits_", "x"]))
            if where == "key":
                table = data.setdefault(draw(st.sampled_from(sorted(data))), {})
                if isinstance(table, dict):
                    table[name] = 1.0
            elif where == "section":
                data[name or "extra"] = {"a": 1}
            else:
                data[name or "extra"] = 2.0
    return data


# -- the checks -----------------------------------------------------------------------

def _named_keys(data) -> set[str]:
    """Every key an error may name: declared keys and sections, and the given ones."""
    names = {"<config>"} | set(SCHEMA.keys()) | {s.name for s in SCHEMA.sections}
    if isinstance(data, dict):
        for section, table in data.items():
            names.add(str(section))
            if isinstance(table, dict):
                names |= {f"{section}.{k}" for k in table}
    return names


_INDEX = re.compile(r"\[\d+\]$")


def _assert_names_fields(err: ConfigError, data) -> None:
    assert err.errors, "a ConfigError without entries"
    names = _named_keys(data)
    for key, reason in err.errors:
        base = _INDEX.sub("", key)  # list elements: busbar.probes[2]
        assert base in names, f"error key {key!r} names no field ({reason})"
        assert reason and "std::" not in reason and "basic_string" not in reason


def _stopper(limit_s: float):
    t_stop = time.monotonic() + limit_s
    return lambda t, frac: time.monotonic() < t_stop


def run_case(data) -> str:
    """Validate and (if small enough) run one raw configuration; returns the outcome."""
    if CASE_LOG:  # the last case is the one to look at after a crash or a hang
        with open(CASE_LOG, "w", encoding="utf-8") as fh:
            fh.write(repr(data) + "\n")
    try:
        cfg = load_config_dict(data)
    except ConfigError as err:
        _assert_names_fields(err, data)
        ERROR_KEYS.update({_INDEX.sub("", k) for k, _ in err.errors})
        return "config error"
    if cfg["solver.max_steps"] > MAX_STEPS:  # bounds the work between two output times
        cfg = cfg.with_overrides({"solver.max_steps": MAX_STEPS})
    est = estimate_memory(cfg)
    limit = cfg["limits.max_memory_gb"]
    if est.total_bytes > HARNESS_MEMORY_GB * 1e9 and (limit == 0 or est.total_bytes <= limit * 1e9):
        return "not run: above the harness memory cap"
    try:
        res = pcsim.simulate(cfg, progress=_stopper(HARNESS_WALL_S))
    except ConfigError as err:
        _assert_names_fields(err, data)
        key = err.errors[0][0]
        ERROR_KEYS[key] += 1
        if "refused by the simulation core" in err.errors[0][1]:
            return "refused by the core: " + key
        return "refused: " + key
    assert res.status in STATUSES, res.status
    assert len(res.time) == len(next(iter(res.signals.values())))
    if res.status == "failed":
        assert "t = " in res.message, res.message
        assert "std::" not in res.message
        return "run failed: " + _reason(res.message)
    if res.status == "interrupted":
        assert "stopped by the progress callback" in res.message, res.message
        return "run stopped by the harness (long)"
    return "run ok"


def _reason(message: str) -> str:
    for words, label in (("too many internal steps", "too much work"),
                         ("static equilibrium", "static equilibrium"),
                         ("consistent initial values", "initial conditions"),
                         ("illegal input", "illegal input"),
                         ("contact switches", "contact chatter"),
                         ("non-finite", "non-finite values"),
                         ("Newton iteration did not converge", "Newton convergence"),
                         ("error-test", "error test"),
                         ("accuracy", "accuracy")):
        if words in message:
            return label
    return message[:60]


@pytest.fixture(scope="module", autouse=True)
def report_outcomes():
    faulthandler.dump_traceback_later(HANG_S, repeat=True, exit=True)
    yield
    faulthandler.cancel_dump_traceback_later()
    total = sum(OUTCOMES.values())
    lines = [f"config fuzzing: {total} cases"] + [
        f"  {n:5d}  {k}" for k, n in sorted(OUTCOMES.items(), key=lambda kv: -kv[1])]
    lines += ["keys named by the errors (cases):", "  " + ", ".join(
        f"{k} {n}" for k, n in sorted(ERROR_KEYS.items(), key=lambda kv: -kv[1])[:40])]
    print("\n" + "\n".join(lines))
    path = os.environ.get("PCSIM_FUZZ_REPORT")
    if path:
        with open(path, "w", encoding="utf-8") as fh:
            json.dump({"total": total, "outcomes": dict(OUTCOMES),
                       "error_keys": dict(ERROR_KEYS)}, fh, indent=1)


def _rearm_watchdog():
    faulthandler.cancel_dump_traceback_later()
    faulthandler.dump_traceback_later(HANG_S, repeat=True, exit=True)


COMMON = dict(deadline=datetime.timedelta(seconds=30), database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                     HealthCheck.filter_too_much])


@settings(max_examples=CI_EXAMPLES, derandomize=True, **COMMON)
@given(configs())
def test_fuzz_simulate(data):
    _rearm_watchdog()
    OUTCOMES["simulate: " + run_case(data)] += 1


@settings(max_examples=IN_RANGE_EXAMPLES, derandomize=True, **COMMON)
@given(configs(bad_share=0.0))
def test_fuzz_simulate_accepted_extremes(data):
    """Only values each key accepts on its own (extreme ones included), so that most cases
    reach the core: denormal, huge and zero stiffnesses, masses, forces, speeds, lengths."""
    _rearm_watchdog()
    OUTCOMES["simulate (accepted values): " + run_case(data)] += 1


# -- through the command line ------------------------------------------------------

def _toml(data) -> str | None:
    """TOML text of raw data, or None where TOML cannot express it (None, odd keys)."""
    lines = []
    try:
        for section, table in data.items():
            if isinstance(table, dict):
                lines.append(f"[{format_toml_value(str(section))}]" if not str(section).isidentifier()
                             else f"[{section}]")
                for k, v in table.items():
                    lines.append(f"{format_toml_value(str(k))} = {_toml_value(v)}")
            else:
                lines.insert(0, f"{format_toml_value(str(section))} = {_toml_value(table)}")
    except TypeError:
        return None
    return "\n".join(lines) + "\n"


def _toml_value(v) -> str:
    if isinstance(v, dict):
        return "{" + ", ".join(f"{format_toml_value(str(k))} = {_toml_value(x)}"
                               for k, x in v.items()) + "}"
    if isinstance(v, int) and not isinstance(v, bool) and not -(2 ** 63) <= v < 2 ** 63:
        raise TypeError("TOML integers are 64-bit")
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return format_toml_value(v)


@st.composite
def cli_configs(draw):
    data = draw(configs())
    # [simulation] and [limits] stay short and small: the CLI has no harness time limit.
    data["simulation"] = {"t_end": 0.02, "output_interval": 1e-3}
    data["limits"] = {"max_memory_gb": HARNESS_MEMORY_GB}
    return data


@settings(max_examples=CLI_EXAMPLES, derandomize=True, **COMMON)
@given(cli_configs())
def test_fuzz_cli_run(data):
    import tomllib

    _rearm_watchdog()
    text = _toml(data)
    if text is None:
        OUTCOMES["cli: not expressible in TOML"] += 1
        return
    try:
        tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        OUTCOMES["cli: not expressible in TOML"] += 1
        return
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "case.toml")
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(text)
        out = os.path.join(tmp, "out")
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = cli.main(["run", path, "--out", out, "--quiet"])
        stderr = err.getvalue()
        assert "Traceback" not in stderr, stderr
        assert code in (0, 1, 2), (code, stderr)
        if code == 2:
            assert "pcsim: invalid configuration" in stderr, stderr
            OUTCOMES["cli: exit 2 (invalid configuration)"] += 1
        else:
            summary = read_summary(os.path.join(out, "summary.json"))
            assert summary["status"] == ("ok" if code == 0 else "failed")
            if code == 1:
                assert "t = " in summary["message"] and "pcsim: simulation failed" in stderr
            assert summary["results_file"] == "results.nc"
            OUTCOMES[f"cli: exit {code} (run {summary['status']})"] += 1


@pytest.mark.slow
def test_fuzz_simulate_long():
    """The long random campaign: PCSIM_FUZZ_EXAMPLES cases (default 3000)."""
    n = int(os.environ.get("PCSIM_FUZZ_EXAMPLES", "3000"))

    @settings(max_examples=n, **COMMON)
    @given(st.one_of(configs(), configs(bad_share=0.0)))
    def campaign(data):
        _rearm_watchdog()
        OUTCOMES["slow simulate: " + run_case(data)] += 1

    campaign()
