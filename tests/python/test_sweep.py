"""`pcsim sweep`: description errors, local against Dask distributed (bit for bit), resume
after SIGKILL, failed and invalid cases, plots.  Short oscillator cases (2 spans, 0.3 s)."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from pcsim.config import ConfigError
from pcsim.io import read_results
from pcsim.sweep import case_hash, load_sweep, plot_sweep
from pcsim.sweep.spec import expand_range

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BASE = os.path.join(ROOT, "examples", "oscillator_multispan.toml")

# 2 speeds x 2 span lengths x 5 seeds = 20 cases (the oscillator has no irregularity, so
# the seeds only make distinct cases here; the mechanism is the same as with track.seed).
SWEEP = f"""
[sweep]
base = {json.dumps(BASE)}
seeds = {{start = 1, stop = 5}}
workers = 2

[sweep.axes]
"load.speed_kmh" = [60, 80.0]
busbar.span_length = {{start = 8.0, stop = 10.0, step = 2.0}}

[simulation]
t_end = 0.0

[busbar]
n_spans = 2
probes = [5.0]

[evaluation]        # the second span: the only whole one the contact point crosses
exclude_start_spans = 1
exclude_end_spans = 0
"""

TIMEOUT = 120


def write(tmp_path, text, name="sweep.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def pcsim(*args, timeout=TIMEOUT):
    return subprocess.run([sys.executable, "-m", "pcsim", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)


def read_csv(path):
    """Rows keyed by column name: the headers carry units ("mean [N]"), stripped here."""
    from pcsim.study.report import read_csv as read

    return read(path)


def without_timing(rows):
    return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The sweep run uninterrupted on two local processes."""
    tmp = tmp_path_factory.mktemp("sweep_ref")
    path = write(tmp, SWEEP)
    out = tmp / "out"
    p = pcsim("sweep", path, "--out", out, "--workers", 2)
    assert p.returncode == 0, p.stderr
    return path, out


# -- the description --------------------------------------------------------------------

def test_expansion_ids_and_ranges(tmp_path):
    s = load_sweep(write(tmp_path, SWEEP))
    assert len(s.cases) == 20 and s.keys == ["load.speed_kmh", "busbar.span_length"]
    first = s.cases[0]
    assert first.overrides == {"load.speed_kmh": 60.0, "busbar.span_length": 8.0,
                               "track.seed": 1}  # 60 read as the float parameter it is
    assert first.config["busbar.span_length"] == 8.0 and first.config["track.seed"] == 1
    assert [c.seed for c in s.cases[:6]] == [1, 2, 3, 4, 5, 1]  # seeds vary fastest
    assert s.cases[-1].overrides["load.speed_kmh"] == 80.0
    # the id is the hash of the values, not of their order or spelling
    assert first.id == case_hash(dict(reversed(list(first.overrides.items()))))
    assert [c.id for c in load_sweep(write(tmp_path, SWEEP, "again.toml")).cases] == \
        [c.id for c in s.cases]
    assert len({c.id for c in s.cases}) == 20
    assert expand_range({"start": 0.1, "stop": 0.5, "step": 0.1}, "k")[0] == \
        [0.1, 0.2, 0.3, 0.4, 0.5]
    assert expand_range({"start": 2.0, "stop": 3.0, "num": 5}, "k")[0] == \
        [2.0, 2.25, 2.5, 2.75, 3.0]
    assert expand_range({"start": 1, "stop": 7, "step": 3}, "k")[0] == [1, 4, 7]
    assert expand_range({"start": 1, "stop": 8, "step": 3}, "k")[0] == [1, 4, 7]


def test_zip_and_list_modes(tmp_path):
    z = load_sweep(write(tmp_path, SWEEP.replace("workers = 2", 'workers = 2\nmode = "zip"')))
    assert [(c.overrides["load.speed_kmh"], c.overrides["busbar.span_length"])
            for c in z.cases[::5]] == [(60.0, 8.0), (80.0, 10.0)]
    listed = SWEEP.split("[sweep.axes]")[0].replace("seeds = {start = 1, stop = 5}", "") + """
[[sweep.case]]
"pantograph.head_mass" = 2.0
[[sweep.case]]
load.speed_kmh = 70.0
"solver.max_steps" = 50000
[simulation]
t_end = 0.3
"""
    s = load_sweep(write(tmp_path, listed.replace("workers = 2", 'workers = 2\nmode = "list"')))
    assert s.keys == ["pantograph.head_mass", "load.speed_kmh", "solver.max_steps"]
    assert [c.overrides for c in s.cases] == [{"pantograph.head_mass": 2.0},
                                              {"load.speed_kmh": 70.0,
                                               "solver.max_steps": 50000}]
    assert s.cases[0].seed is None  # no seeds, and the oscillator base has no [track]


@pytest.mark.parametrize("edit, key, reason", [
    (('busbar.span_length =', 'busbar.span_lenght ='),
     "sweep.axes.busbar.span_lenght", "did you mean 'span_length'"),
    (('"load.speed_kmh" =', '"lode.speed_kmh" ='), "sweep.axes.lode.speed_kmh",
     "unknown section"),
    (('[60, 80.0]', '[]'), "sweep.axes.load.speed_kmh", "empty axis"),
    (('stop = 10.0, step = 2.0', 'stop = 7.0, step = 2.0'),
     "sweep.axes.busbar.span_length.step", "towards stop (7.0)"),
    (('step = 2.0', 'step = 0.0'), "sweep.axes.busbar.span_length.step", "nonzero"),
    (('step = 2.0', 'stride = 2.0'), "sweep.axes.busbar.span_length", "a range is a table"),
    (('[60, 80.0]', '[60, -80.0]'), "sweep.axes.load.speed_kmh[1]", "must be > 0 km/h"),
    (('[60, 80.0]', '[60, "fast"]'), "sweep.axes.load.speed_kmh[1]", "expected a number"),
    (('[60, 80.0]', '[60, 60.0]'), "sweep.axes.load.speed_kmh", "repeated"),
    (('seeds = {start = 1, stop = 5}', 'seeds = [-1, 2]'), "sweep.seeds[0]", "must be >= 0"),
    (('seeds = {start = 1, stop = 5}', 'seeds = [1, 1]'), "sweep.seeds", "repeated: 1"),
    (('workers = 2', 'workers = 2\nmode = "zip"\n"sweep.x" = 1'), "sweep.sweep.x",
     "unknown key"),
    (('workers = 2', 'workerz = 2'), "sweep.workerz", "did you mean 'workers'"),
    (('workers = 2', 'workers = 2\nmode = "zip"\n[sweep.axes.pantograph]\nhead_mass = [2.0]'),
     "sweep.axes", "pantograph.head_mass: 1"),
    (('workers = 2', 'workers = 2\nmode = "list"'), "sweep.axes", "not used with"),
    (('workers = 2', 'workers = 2\nseed_key = "track.sead"'), "sweep.seed_key", "unknown key"),
    (('workers = 2', 'workers = 2\nmax_cases = 10'), "sweep.axes", "more than sweep.max_cases"),
])
def test_description_errors_name_the_key(tmp_path, edit, key, reason):
    old, new = edit
    assert old in SWEEP
    with pytest.raises(ConfigError) as info:
        load_sweep(write(tmp_path, SWEEP.replace(old, new)))
    assert any(k == key and reason in r for k, r in info.value.errors), info.value.errors


def test_cli_config_error_exit_2(tmp_path):
    p = pcsim("sweep", write(tmp_path, SWEEP.replace("[60, 80.0]", "[60, -80.0]")),
              "--out", tmp_path / "o")
    assert p.returncode == 2 and "sweep.axes.load.speed_kmh[1]" in p.stderr, p.stderr
    assert not (tmp_path / "o" / "catalog.csv").exists()


# -- running ------------------------------------------------------------------------------

def test_local_sweep_catalog(reference):
    _, out = reference
    rows = read_csv(out / "catalog.csv")
    assert len(rows) == 20 and {r["status"] for r in rows} == {"ok"}
    assert [int(r["index"]) for r in rows] == list(range(20))
    assert list(rows[0])[:7] == ["index", "id", "status", "message", "load.speed_kmh",
                                 "busbar.span_length", "track.seed"]
    for r in rows:
        assert 40.0 < float(r["mean"]) < 70.0 and float(r["std"]) > 0
        s = json.loads((out / "cases" / r["id"] / "summary.json").read_text())
        assert s["status"] == "ok" and s["case"]["metrics"]["mean"] == float(r["mean"])
        assert s["case"]["config"]["busbar"]["span_length"] == float(r["busbar.span_length"])
    info = json.loads((out / "sweep.json").read_text())
    assert info["state"] == "finished" and info["n_run"] == 20
    # the same command again runs nothing (other workers or a description do not matter)
    p = pcsim("sweep", reference[0], "--out", out, "--set", "sweep.workers=1",
              "--set", "sweep.description=again")
    assert p.returncode == 0 and "20 already done, 0 run" in p.stderr, p.stderr


def test_dask_local_cluster_matches_local_processes(reference, tmp_path):
    distributed = pytest.importorskip("distributed")
    path, ref = reference
    out = tmp_path / "dask"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None, host="127.0.0.1") as cluster:
        p = pcsim("sweep", path, "--out", out, "--scheduler", cluster.scheduler_address)
        assert p.returncode == 0, p.stderr
        pids = {json.loads((out / "cases" / r["id"] / "summary.json").read_text())
                ["pid"] for r in read_csv(out / "catalog.csv")}
        with distributed.Client(cluster) as client:
            worker_pids = set(client.run(os.getpid).values())
    assert pids <= worker_pids and len(pids) >= 1  # ran on the cluster's worker processes
    a, b = read_csv(ref / "catalog.csv"), read_csv(out / "catalog.csv")
    assert without_timing(a) == without_timing(b)  # metrics as exact reprs
    for r in a:
        t1, s1, _ = read_results(ref / r["results_file"])
        t2, s2, _ = read_results(out / r["results_file"])
        assert t1.tobytes() == t2.tobytes()
        assert s1.keys() == s2.keys()
        assert all(s1[k].tobytes() == s2[k].tobytes() for k in s1)


def _done(out):
    n = 0
    for d in (out / "cases").glob("*"):
        try:
            n += json.loads((d / "summary.json").read_text()).get("case", {}).get("complete", False)
        except (OSError, ValueError):
            pass
    return n


def test_sigkill_then_resume_runs_only_the_missing_cases(reference, tmp_path):
    path, ref = reference
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "pcsim", "sweep", str(path), "--out",
                             str(out), "--workers", "1", "--quiet"], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    try:
        while _done(out) < 3 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.005)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the client and its worker process
        proc.wait(timeout=30)
    n_killed = _done(out)
    assert 3 <= n_killed < 20, f"kill did not land mid-way ({n_killed} cases done)"
    before = {d.name: (d / "summary.json").stat().st_mtime_ns
              for d in (out / "cases").glob("*") if (d / "summary.json").exists()
              and '"complete": true' in (d / "summary.json").read_text()}

    p = pcsim("sweep", path, "--out", out, "--workers", 2)
    assert p.returncode == 0, p.stderr
    info = json.loads((out / "sweep.json").read_text())
    assert info["n_done_before"] == n_killed and info["n_run"] == 20 - n_killed
    for name, mtime in before.items():  # finished cases were not run again
        assert (out / "cases" / name / "summary.json").stat().st_mtime_ns == mtime
    rows = read_csv(out / "catalog.csv")
    assert sorted(r["id"] for r in rows) == sorted({r["id"] for r in rows})  # once each
    assert without_timing(rows) == without_timing(read_csv(ref / "catalog.csv"))
    assert len(list((out / "cases").glob("*"))) == 20
    for r in rows[:3]:
        _, s1, _ = read_results(ref / r["results_file"])
        _, s2, _ = read_results(out / r["results_file"])
        assert s1["contact_force"].tobytes() == s2["contact_force"].tobytes()


def test_failed_and_invalid_cases_are_recorded_and_the_others_go_on(tmp_path):
    text = SWEEP.split("[sweep.axes]")[0].replace("seeds = {start = 1, stop = 5}", "") + """
[[sweep.case]]
"solver.max_steps" = 5          # the solver gives up: failed
[[sweep.case]]
"busbar.span_length" = 2.0      # probe at 5 m beyond the 4 m busbar: invalid
[[sweep.case]]
"load.speed_kmh" = 70.0         # fine
[simulation]
t_end = 0.0
[busbar]
n_spans = 2
probes = [5.0]
[evaluation]
exclude_start_spans = 1
exclude_end_spans = 0
"""
    text = text.replace("workers = 2", 'workers = 1\nmode = "list"')
    out = tmp_path / "out"
    p = pcsim("sweep", write(tmp_path, text), "--out", out)
    assert p.returncode == 1, p.stderr
    rows = read_csv(out / "catalog.csv")
    assert [r["status"] for r in rows] == ["failed", "invalid", "ok"]
    assert "max_steps" in rows[0]["message"] and rows[0]["id"] in p.stderr
    assert "busbar.probes" in rows[1]["message"] and rows[1]["id"] in p.stderr
    assert float(rows[2]["mean"]) > 0 and rows[2]["load.speed_kmh"] == "70.0"
    # a re-run does not retry the failed case (it is done: deterministic), nor the invalid one
    p = pcsim("sweep", out.parent / "sweep.toml", "--out", out)
    assert p.returncode == 1 and "2 already done, 0 run" in p.stderr, p.stderr


def test_changed_base_makes_cases_stale_and_reruns_them(reference, tmp_path):
    path, ref = reference
    out = tmp_path / "stale"
    one = SWEEP.replace("seeds = {start = 1, stop = 5}", "seeds = [1]").replace(
        "[60, 80.0]", "[60]")
    p = pcsim("sweep", write(tmp_path, one), "--out", out)
    assert p.returncode == 0, p.stderr
    one = one.replace("t_end = 0.0", "t_end = 1.2")  # past the busbar end: allowed here
    # another sweep into the same --out: refused, nothing touched
    before = sorted((d.name, (d / "summary.json").stat().st_mtime_ns)
                    for d in (out / "cases").glob("*"))
    p = pcsim("sweep", write(tmp_path, one), "--out", out)
    assert p.returncode == 2 and "another sweep" in p.stderr and "--overwrite" in p.stderr
    assert sorted((d.name, (d / "summary.json").stat().st_mtime_ns)
                  for d in (out / "cases").glob("*")) == before
    p = pcsim("sweep", write(tmp_path, one), "--out", out, "--overwrite")
    assert p.returncode == 0 and "0 already done, 2 run" in p.stderr, p.stderr
    # another evaluation ([evaluation], part of the case config) also makes them stale
    p = pcsim("sweep", write(tmp_path, one), "--out", out, "--set", "evaluation.lowpass_hz=10",
              "--overwrite")
    assert p.returncode == 0 and "0 already done, 2 run" in p.stderr, p.stderr


# -- plots ----------------------------------------------------------------------------------

def test_sweep_plot_cli_and_function(reference, tmp_path):
    _, out = reference
    p = pcsim("sweep-plot", out, "--x", "load.speed_kmh", "--y", "std")
    assert p.returncode == 0, p.stderr
    png = out / "plots" / "std_vs_load.speed_kmh.png"
    assert p.stdout.strip() == str(png) and png.stat().st_size > 5000
    res = plot_sweep(str(out), "busbar.span_length", "mean", where={"load.speed_kmh": 80.0},
                     path=str(tmp_path / "m.svg"))
    (line,) = res["lines"].values()
    assert line["x"] == [8.0, 10.0] and line["n"] == [5, 5]
    assert np.allclose(line["low"], line["mean"])  # no irregularity: no spread
    assert (tmp_path / "m.svg").stat().st_size > 5000
    p = pcsim("sweep-plot", out, "--x", "load.speed_kmh", "--y", "nope")
    assert p.returncode == 2 and "--y nope" in p.stderr


def test_paired_csv_compares_each_combination_with_the_first_seed_by_seed(reference):
    from pcsim.metrics import paired_difference

    _, out = reference
    cat = read_csv(out / "catalog.csv")
    pairs = read_csv(out / "paired.csv")
    assert len(pairs) == 3  # 2 speeds x 2 spans, the first is the reference
    header = (out / "paired.csv").read_text().splitlines()[0]
    assert "std_paired_ci95_low [N]" in header and "load.speed_kmh [km/h]" in header
    first = (cat[0]["load.speed_kmh"], cat[0]["busbar.span_length"])
    for p in pairs:
        assert (p["ref load.speed_kmh"], p["ref busbar.span_length"]) == first
        a = {r["track.seed"]: float(r["std"]) for r in cat
             if (r["load.speed_kmh"], r["busbar.span_length"]) == first}
        b = {r["track.seed"]: float(r["std"]) for r in cat
             if (r["load.speed_kmh"], r["busbar.span_length"]) ==
             (p["load.speed_kmh"], p["busbar.span_length"])}
        seeds = sorted(a)
        d = paired_difference([a[s] for s in seeds], [b[s] for s in seeds])
        assert int(p["std_paired_n"]) == 5
        assert float(p["std_paired_diff"]) == pytest.approx(d["mean_diff"], rel=1e-12)
        assert int(p["std_paired_n_larger"]) == d["n_pos"]
