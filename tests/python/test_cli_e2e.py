"""`pcsim run` end to end with the compiled core, in a subprocess as a user runs it."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from pcsim.io import read_results

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXAMPLE = os.path.join(ROOT, "examples", "oscillator_multispan.toml")
SHORT = ["--set", "busbar.n_spans=3", "--set", "busbar.probes=[15.0]"]


def pcsim(*args, env=None):
    return subprocess.run([sys.executable, "-m", "pcsim", *args], capture_output=True,
                          text=True, timeout=300, env=env)


def test_run_writes_results_and_summary(tmp_path):
    p = pcsim("run", EXAMPLE, "--out", str(tmp_path), "--quiet", *SHORT)
    assert p.returncode == 0, p.stderr
    t, sig, attrs = read_results(tmp_path / "results.nc")
    assert {"contact_force", "busbar_deflection_0", "pantograph_y1"} <= set(sig)
    assert t[0] == 0.0 and t[-1] == pytest.approx((30.0 - 0.5) / (80 / 3.6), abs=1e-3)
    assert attrs["status"] == "ok" and "[oscillator]" in attrs["config"]
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "ok"
    assert s["solver_stats"]["klu_symbolic"] == 1
    # the static start: the chain's force balance, contact = static force - base spring force
    y0 = sig["pantograph_y0"][0]
    assert sig["contact_force"][0] == pytest.approx(58.68 - 100.0 * y0, rel=1e-9)
    assert np.abs(sig["pantograph_v0"][0]) < 1e-12
    cf = s["contact_force"]
    f = sig["contact_force"]
    assert cf["max"] <= f.max() and cf["min"] >= f.min()


def test_bad_config_names_the_key(tmp_path):
    p = pcsim("run", EXAMPLE, "--out", str(tmp_path), "--set", "oscillator.masses=[-5.0, 5.0]")
    assert p.returncode == 2
    assert "oscillator.masses" in p.stderr
    p = pcsim("run", EXAMPLE, "--out", str(tmp_path), "--set", "busbar.EIx=1.0")
    assert p.returncode == 2 and "busbar.EIx" in p.stderr and "unknown" in p.stderr


def test_solver_failure_keeps_partial_results(tmp_path):
    p = pcsim("run", EXAMPLE, "--out", str(tmp_path), "--quiet", *SHORT,
              "--set", "solver.max_steps=5")
    assert p.returncode == 1
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "failed"
    assert "t = " in s["message"] and "max_steps" in s["message"]
    t, sig, attrs = read_results(tmp_path / "results.nc")
    assert attrs["status"] == "failed" and len(t) >= 1


@pytest.mark.skipif(not os.environ.get("PCSIM_BUILD_DIR"), reason="plain CMake build not given")
def test_plain_cmake_build_tree_imports_and_agrees(tmp_path):
    """The plain CMake route (configure, build, import from the build tree) gives the same
    result as the pip-installed package, bit for bit."""
    code = ("import pcsim, numpy as np, sys; from pcsim.config import load_config; "
            f"c = load_config({EXAMPLE!r}).with_overrides({{'busbar.n_spans': 2, "
            "'busbar.probes': []}); r = pcsim.simulate(c); "
            "print(pcsim.__file__); np.save(sys.argv[1], r.signals['contact_force'])")
    env = dict(os.environ, PYTHONPATH=os.path.join(os.environ["PCSIM_BUILD_DIR"], "python"))
    a, b = tmp_path / "tree.npy", tmp_path / "installed.npy"
    p1 = subprocess.run([sys.executable, "-c", code, str(a)], env=env, capture_output=True,
                        text=True, cwd=tmp_path)
    assert p1.returncode == 0, p1.stderr
    assert os.environ["PCSIM_BUILD_DIR"] in p1.stdout
    env2 = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    p2 = subprocess.run([sys.executable, "-c", code, str(b)], env=env2, capture_output=True,
                        text=True, cwd=tmp_path)
    assert p2.returncode == 0, p2.stderr
    assert np.array_equal(np.load(a), np.load(b))


def test_ctrl_c_stops_cleanly_and_keeps_results(tmp_path):
    """SIGINT during the solve (GIL released) stops at the next output time: exit 130,
    status 'interrupted', the samples computed so far in results.nc."""
    import signal
    import time

    p = subprocess.Popen([sys.executable, "-m", "pcsim", "run", EXAMPLE, "--out", str(tmp_path),
                          "--progress", "--set", "busbar.n_spans=60", "--set", "busbar.probes=[]"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         # a test suite started in the background inherits SIGINT ignored,
                         # and Python then installs no KeyboardInterrupt handler: give the
                         # child the default disposition a terminal user has
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    # interrupt once the solve is under way (the progress bar has drawn), not after a fixed
    # sleep, which on a loaded machine may land before the solve or after the end
    seen, t_wait = "", time.monotonic()
    while "%" not in seen and time.monotonic() - t_wait < 120:
        ch = p.stderr.read(1)
        if not ch:
            break
        seen += ch
    assert "%" in seen, seen
    time.sleep(0.5)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=120)
    assert p.returncode == 130, seen + err
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "interrupted" and "Ctrl-C" in s["message"]
    t, sig, attrs = read_results(tmp_path / "results.nc")
    assert attrs["status"] == "interrupted"
    assert 10 < len(t) < 27000 and np.all(np.isfinite(sig["contact_force"]))
