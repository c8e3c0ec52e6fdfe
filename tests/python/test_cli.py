"""Command-line interface, with a fake ``pcsim.model`` instead of the C++ core."""

import io
import math
import os
import subprocess
import sys
import tomllib
import types
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from pcsim import cli
from pcsim.config import Config, load_config_dict
from pcsim.io import read_results, read_summary

PYTHON_DIR = Path(cli.__file__).resolve().parents[1]
CONFIG = """\
[simulation]
t_end = 2.0

[load]
speed_kmh = 72.0
"""


@dataclass
class FakeResult:
    time: np.ndarray
    signals: dict
    units: dict
    stats: dict = field(default_factory=lambda: {"steps": 321, "residual_evals": 999})
    status: str = "ok"
    message: str = "finished"
    wall_time: float = 0.5


def make_result(cfg, **kwargs):
    t = np.arange(0.0, cfg.end_time + 1e-12, cfg.get("simulation.output_interval"))
    force = 100.0 + 20.0 * np.sin(2 * np.pi * 5.0 * t)
    return FakeResult(time=t, signals={"contact_force": force, "probe_0": 1e-3 * t},
                      units={"contact_force": "N", "probe_0": "m"}, **kwargs)


@pytest.fixture
def fake_model(monkeypatch):
    """Install a fake ``pcsim.model``; ``fake.behaviour`` decides what simulate does."""
    fake = types.ModuleType("pcsim.model")
    fake.calls = []
    fake.behaviour = lambda cfg: make_result(cfg)

    def simulate(cfg, progress=None):
        fake.calls.append(cfg)
        for frac in (0.0, 0.5, 1.0):
            progress(frac * cfg.end_time, frac)
        return fake.behaviour(cfg)

    fake.simulate = simulate
    monkeypatch.setitem(sys.modules, "pcsim.model", fake)
    return fake


@pytest.fixture
def config_file(tmp_path):
    path = tmp_path / "case.toml"
    path.write_text(CONFIG)
    return path


def test_run_ok_writes_results_and_summary(fake_model, config_file, tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main(["run", str(config_file), "--out", str(out), "--quiet"]) == 0
    cfg = fake_model.calls[0]
    assert isinstance(cfg, Config) and cfg.get("load.speed") == 20.0

    time, signals, attrs = read_results(out / "results.nc")
    assert set(signals) == {"contact_force", "probe_0"}
    assert attrs["status"] == "ok" and attrs["message"] == "finished"
    assert load_config_dict(tomllib.loads(attrs["config"])) == cfg  # full config inside

    summary = read_summary(out / "summary.json")
    assert summary["status"] == "ok" and summary["message"] == "finished"
    assert summary["solver_stats"] == {"steps": 321, "residual_evals": 999}
    assert summary["wall_time_s"] == 0.5
    assert summary["config_path"] == str(config_file.resolve())
    import pcsim
    assert summary["pcsim_version"] == pcsim.__version__
    stats = summary["contact_force"]
    # by position ([evaluation] defaults): the 2 s at 20 m/s reach x = 40 m of the 10 m
    # spans; the first span is left out, so spans 2-4, entered at t = 0.5 s
    assert stats["section"]["first_span"] == 2 and stats["section"]["last_span"] == 4
    assert stats["window"] == pytest.approx([0.5, 2.0])
    # 7.5 periods of the 5 Hz sine in the section: its mean is 100 - 40 / (15 pi) N
    assert stats["mean"] == pytest.approx(100.0 - 40.0 / (15.0 * math.pi), abs=0.1)
    assert stats["std"] == pytest.approx(20.0 / math.sqrt(2), rel=1e-2)
    assert "exclude_start_spans = 1" in stats["note"] and "low-pass 20 Hz" in stats["note"]
    assert capsys.readouterr().err == ""  # --quiet


def test_set_overrides_reach_simulate(fake_model, config_file, tmp_path):
    out = tmp_path / "out"
    code = cli.main(["run", str(config_file), "-o", str(out), "-q",
                     "--set", "load.speed=10", "--set", "busbar.probes=[1.0, 2.0]"])
    assert code == 0
    cfg = fake_model.calls[0]
    assert cfg.get("load.speed") == 10.0 and cfg.get("busbar.probes") == [1.0, 2.0]
    assert read_summary(out / "summary.json")["overrides"] == {
        "load.speed": 10, "busbar.probes": [1.0, 2.0]}


def test_bad_config_exits_2_without_traceback(fake_model, config_file, tmp_path, capsys):
    config_file.write_text(CONFIG + "\n[busbar]\nEI = -1.0\nfoo = 3\n")
    out = tmp_path / "out"
    assert cli.main(["run", str(config_file), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "busbar.EI: must be > 0 N m^2, got -1.0" in err
    assert "busbar.foo: unknown key" in err
    assert "Traceback" not in err
    assert not fake_model.calls and not out.exists()


def test_bad_override_value_exits_2(fake_model, config_file, tmp_path, capsys):
    assert cli.main(["run", str(config_file), "--out", str(tmp_path / "o"),
                     "--set", "load.speed=fast"]) == 2
    assert "load.speed: expected a number, got 'fast'" in capsys.readouterr().err


def test_malformed_set_is_a_usage_error(fake_model, config_file, tmp_path):
    with pytest.raises(SystemExit) as info:
        cli.main(["run", str(config_file), "--out", str(tmp_path), "--set", "load.speed"])
    assert info.value.code == 2


def test_missing_config_file_exits_2(fake_model, tmp_path, capsys):
    assert cli.main(["run", str(tmp_path / "nope.toml"), "--out", str(tmp_path)]) == 2
    assert "cannot read file" in capsys.readouterr().err


def test_failed_run_exits_1_and_still_writes_files(fake_model, config_file, tmp_path, capsys):
    def failing(cfg):
        res = make_result(cfg, status="failed", message="IDA_CONV_FAIL at t = 1.2 s")
        res.signals["contact_force"][-10:] = np.nan  # garbage at the failure point
        return res

    fake_model.behaviour = failing
    out = tmp_path / "out"
    assert cli.main(["run", str(config_file), "--out", str(out), "-q"]) == 1
    assert "IDA_CONV_FAIL" in capsys.readouterr().err  # shown even with --quiet
    _, signals, attrs = read_results(out / "results.nc")
    assert attrs["status"] == "failed"
    assert np.isnan(signals["contact_force"][-1])
    summary = read_summary(out / "summary.json")
    assert summary["status"] == "failed" and summary["contact_force"] is None
    assert "finite" in summary["contact_force_error"]


def test_interrupted_status_exits_130(fake_model, config_file, tmp_path):
    fake_model.behaviour = lambda cfg: make_result(cfg, status="interrupted", message="SIGINT")
    out = tmp_path / "out"
    assert cli.main(["run", str(config_file), "--out", str(out), "-q"]) == 130
    assert read_results(out / "results.nc")[2]["status"] == "interrupted"
    assert read_summary(out / "summary.json")["status"] == "interrupted"


def test_keyboard_interrupt_in_core_exits_130(fake_model, config_file, tmp_path):
    def interrupt(cfg):
        raise KeyboardInterrupt

    fake_model.behaviour = interrupt
    out = tmp_path / "out"
    assert cli.main(["run", str(config_file), "--out", str(out), "-q"]) == 130
    assert read_summary(out / "summary.json")["status"] == "interrupted"
    assert not (out / "results.nc").exists()


def test_exception_in_core_exits_1(fake_model, config_file, tmp_path, capsys):
    def broken(cfg):
        raise RuntimeError("bad model")

    fake_model.behaviour = broken
    out = tmp_path / "out"
    assert cli.main(["run", str(config_file), "--out", str(out), "-q"]) == 1
    summary = read_summary(out / "summary.json")
    assert summary["status"] == "failed" and "RuntimeError: bad model" in summary["message"]
    assert "RuntimeError" in capsys.readouterr().err


def test_missing_core_exits_1(monkeypatch, config_file, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "pcsim.model", None)  # import now raises ImportError
    out = tmp_path / "out"
    assert cli.main(["run", str(config_file), "--out", str(out)]) == 1
    assert "simulation core not available" in capsys.readouterr().err
    assert read_summary(out / "summary.json")["status"] == "failed"


def test_unwritable_result_still_writes_summary(fake_model, config_file, tmp_path):
    def bad_units(cfg):
        res = make_result(cfg)
        res.units.pop("probe_0")
        return res

    fake_model.behaviour = bad_units
    out = tmp_path / "out"
    assert cli.main(["run", str(config_file), "--out", str(out), "-q"]) == 1
    summary = read_summary(out / "summary.json")
    assert "units: missing" in summary["results_error"] and summary["results_file"] is None


def test_states_and_descriptions_are_written(fake_model, config_file, tmp_path):
    def with_states(cfg):
        res = make_result(cfg)
        res.states = np.column_stack([res.time, -res.time])
        res.descriptions = {"probe_0": "deflection at x = 5 m"}
        res.events = [(1.0, "contact", "contact lost")]
        return res

    fake_model.behaviour = with_states
    out = tmp_path / "out"
    assert cli.main(["run", str(config_file), "--out", str(out), "-q"]) == 0
    _, signals, _ = read_results(out / "results.nc")
    assert signals["state"].shape == (signals["probe_0"].size, 2)
    from scipy.io import netcdf_file
    with netcdf_file(out / "results.nc", "r", mmap=False) as nc:
        assert nc.variables["probe_0"].long_name == b"deflection at x = 5 m"
    assert read_summary(out / "summary.json")["events"] == [[1.0, "contact", "contact lost"]]


def test_progress_bar_shown_when_forced(fake_model, config_file, tmp_path, capsys):
    assert cli.main(["run", str(config_file), "--out", str(tmp_path / "o"), "--progress"]) == 0
    err = capsys.readouterr().err
    assert "100.0%" in err and "[" + "#" * 30 + "]" in err
    # Not a terminal and not forced: no bar.
    assert cli.main(["run", str(config_file), "--out", str(tmp_path / "o2")]) == 0
    assert "%" not in capsys.readouterr().err


def test_progress_bar_throttles_and_always_draws_completion():
    now = [0.0]
    stream = io.StringIO()
    bar = cli.ProgressBar(stream=stream, width=10, min_interval=0.1, clock=lambda: now[0])
    for t, frac, clock in [(0.0, 0.0, 0.0), (0.1, 0.1, 0.05), (0.2, 0.2, 0.2), (1.0, 1.0, 0.21)]:
        now[0] = clock
        bar.update(t, frac)
    bar.close()
    bar.close()
    draws = stream.getvalue().split("\r")[1:]
    assert len(draws) == 3  # the 0.05 s update was skipped; 100 % drawn despite throttling
    assert draws[-1].startswith("[##########] 100.0%")
    assert stream.getvalue().endswith("\n") and stream.getvalue().count("\n") == 1

    silent = io.StringIO()
    off = cli.ProgressBar(stream=silent, enabled=False)
    off.update(0.5, 0.5)
    off.close()
    assert silent.getvalue() == ""


def test_check_prints_resolved_toml(config_file, capsys):
    assert cli.main(["check", str(config_file), "--set", "busbar.n_spans=3"]) == 0
    data = tomllib.loads(capsys.readouterr().out)
    assert data["busbar"]["n_spans"] == 3 and data["load"]["speed"] == 20.0


def test_no_command_prints_help():
    assert cli.main([]) == 2


def test_python_dash_m_pcsim(config_file):
    env = dict(os.environ, PYTHONPATH=str(PYTHON_DIR))
    proc = subprocess.run([sys.executable, "-m", "pcsim", "check", str(config_file)],
                          capture_output=True, text=True, env=env, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert tomllib.loads(proc.stdout)["load"]["speed"] == 20.0
