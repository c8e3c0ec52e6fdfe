"""Nothing lost, one case engine (issue 15): a killed run says 'running', --out holding
results is refused, one Ctrl-C stops a study of many cases in under 5 s with exit 130, an
interrupted study resumes with only the missing cases and the report of an uninterrupted
one, local workers die with their client, a case is never run twice at once.

Short oscillator cases (2-3 spans); every subprocess is bounded in time."""

import contextlib
import csv
import fcntl
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from pcsim.cases import Local, case_spec, run_case, run_cases
from pcsim.config import load_config
from pcsim.io import read_summary

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
OSC = os.path.join(ROOT, "examples", "oscillator_multispan.toml")
TIMEOUT = 180


def _default_sigint():
    # a test suite started in the background inherits SIGINT ignored; give the child the
    # disposition a terminal user has
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def popen(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "pcsim", *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_sigint, **kw)


def pcsim(*args):
    return subprocess.run([sys.executable, "-m", "pcsim", *map(str, args)],
                          capture_output=True, text=True, timeout=TIMEOUT,
                          preexec_fn=_default_sigint)


def read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def wait_for(pred, timeout=60.0, what=""):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return
        time.sleep(0.02)
    raise AssertionError(f"timed out waiting for {what}")


def statuses(out):
    got = {}
    for d in sorted((out / "cases").glob("*")):
        try:
            got[d.name] = read_summary(d / "summary.json")
        except (OSError, ValueError):
            pass
    return got


def alive(pid):
    """Whether pid is a live process (a zombie waiting for a parent's wait counts as dead)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except OSError:
        return False


def group_members(pgid):
    """Live processes of process group ``pgid`` (zombies not counted)."""
    found = []
    for d in os.listdir("/proc"):
        if d.isdigit() and alive(int(d)):
            with contextlib.suppress(OSError, IndexError, ValueError):
                with open(f"/proc/{d}/stat") as fh:
                    if int(fh.read().rsplit(")", 1)[1].split()[2]) == pgid:
                        found.append(int(d))
    return found


def group_members_after_exit(pgid, grace=1.0):
    """group_members once the processes that are already exiting have gone: a process seen
    in the middle of its exit (empty command line, memory released) is not left over, but the
    kernel may take a moment to turn it into a zombie under load (measured: one, ~1 in 3 runs
    on a loaded 2-core machine)."""
    deadline = time.monotonic() + grace
    while True:
        left = group_members(pgid)
        if not left or time.monotonic() > deadline:
            return left
        time.sleep(0.02)


# -- pcsim run: nothing lost -------------------------------------------------------------

def test_kill_9_mid_run_leaves_running_and_a_second_run_is_refused(tmp_path):
    out = tmp_path / "out"
    p = popen("run", OSC, "--out", out, "--progress", "--set", "busbar.n_spans=60",
              "--set", "busbar.probes=[]")
    try:
        seen, t0 = "", time.monotonic()
        while "%" not in seen and time.monotonic() - t0 < 120:
            ch = p.stderr.read(1)
            if not ch:
                break
            seen += ch
        assert "%" in seen, seen
        time.sleep(0.3)
        p.kill()  # SIGKILL: nothing of pcsim runs any more
    finally:
        p.kill()
        p.wait(timeout=30)
    s = read_summary(out / "summary.json")
    assert s["status"] == "running" and s["pid"] == p.pid and "killed" in s["message"]
    assert not (out / "results.nc").exists()
    assert [f for f in os.listdir(out) if f.endswith(".tmp")] == []  # no half-written file

    before = (out / "summary.json").read_bytes()
    q = pcsim("run", OSC, "--out", out, "--set", "busbar.n_spans=2", "--set", "busbar.probes=[]")
    assert q.returncode == 2 and "already holds results (summary.json)" in q.stderr, q.stderr
    assert "--overwrite" in q.stderr and (out / "summary.json").read_bytes() == before
    q = pcsim("run", OSC, "--out", out, "--set", "busbar.n_spans=2", "--set", "busbar.probes=[]",
              "--overwrite", "--quiet")
    assert q.returncode == 0, q.stderr
    assert read_summary(out / "summary.json")["status"] == "ok" and (out / "results.nc").exists()


def test_unusable_out_is_refused_before_the_run(tmp_path):
    case = tmp_path / "case.toml"
    case.write_text("[load]\nspeed_kmh = 72.0\n[simulation]\nt_end = 0.1\n")
    bad = os.fsencode(str(tmp_path)) + b"/out\xff"
    p = subprocess.run([sys.executable, "-m", "pcsim", "run", str(case), "--out", bad],
                       capture_output=True, timeout=TIMEOUT)
    err = p.stderr.decode("utf-8", "replace")
    assert p.returncode == 2 and "--out" in err and "not valid UTF-8" in err, err
    assert not os.path.exists(bad)
    for out, why in (("/proc/pcsim-out", "cannot write there"),
                     (str(case), "exists and is not a directory")):
        p = pcsim("run", case, "--out", out)
        assert p.returncode == 2 and why in p.stderr and "Traceback" not in p.stderr, p.stderr
    # a study checks its --out before any case runs
    p = pcsim("study", os.path.join(ROOT, "examples", "four_speeds.toml"), "--out",
              "/proc/pcsim-out")
    assert p.returncode == 2 and "cannot write there" in p.stderr, p.stderr


def test_non_utf8_config_path_is_recorded(tmp_path):
    """A config file whose name is not UTF-8 runs, and results.nc is written."""
    name = os.fsencode(str(tmp_path)) + b"/case\xff.toml"
    with open(name, "w") as fh:
        fh.write("[load]\nspeed_kmh = 72.0\n[simulation]\nt_end = 0.1\n"
                 "[busbar]\nn_spans = 1\nelements_per_span = 4\n")
    p = subprocess.run([sys.executable, "-m", "pcsim", "run", name, "--out", str(tmp_path / "o"),
                        "--quiet"], capture_output=True, timeout=TIMEOUT)
    assert p.returncode == 0, p.stderr
    s = read_summary(tmp_path / "o" / "summary.json")
    assert s["status"] == "ok" and s["results_file"] == "results.nc"
    assert s["config_path"].endswith("case\\xff.toml")


# -- the engine: one case never twice at once -------------------------------------------

def test_a_locked_case_is_busy_and_left_alone(tmp_path):
    cfg = load_config(OSC, overrides={"busbar.n_spans": 2, "busbar.probes": [],
                                      "simulation.t_end": 0.05})
    d = tmp_path / "case"
    d.mkdir()
    spec = case_spec("c1", cfg, str(d), config_path=OSC, overrides={}, params={"k": 1})
    with open(d / ".lock", "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)  # another process runs this case
        fh.write("pid 4242 on elsewhere\n")
        fh.flush()
        r = run_case(spec)
    assert r["summary"] is None and not r["ran"] and "busy" in r["note"]
    assert "pid 4242 on elsewhere" in r["note"]
    assert not (d / "summary.json").exists()
    r = run_case(spec)  # the lock is free again
    assert r["ran"] and r["summary"]["status"] == "ok" and r["summary"]["case"]["complete"]
    r = run_case(spec)  # done: not run again
    assert not r["ran"] and r["summary"]["status"] == "ok"


@pytest.mark.parametrize("where", ["after the running summary", "in the evaluation"])
def test_a_ctrl_c_at_any_point_of_a_case_leaves_it_interrupted(tmp_path, monkeypatch, where):
    # the windows CI once hit: a worker's Ctrl-C outside the solve left 'running' behind
    import pcsim.cases
    import pcsim.run

    cfg = load_config(OSC, overrides={"busbar.n_spans": 2, "busbar.probes": [],
                                      "simulation.t_end": 0.05})
    d = tmp_path / "case"
    spec = case_spec("c1", cfg, str(d), config_path=OSC, overrides={}, params={"k": 1})
    evaluate = None

    def ctrl_c(*args, **kw):
        pcsim.cases._worker_interrupted = True
        raise KeyboardInterrupt

    if where == "after the running summary":
        monkeypatch.setattr(pcsim.run.os.path, "lexists", ctrl_c)
    else:
        evaluate = ctrl_c
    monkeypatch.setattr(pcsim.cases, "_worker_interrupted", False)
    r = run_case(spec, evaluate)
    assert r["note"] == "interrupted" and r["summary"] is None
    st = read_summary(d / "summary.json")
    assert st["status"] == "interrupted", st
    monkeypatch.setattr(pcsim.cases, "_worker_interrupted", False)
    monkeypatch.undo()
    r = run_case(spec)  # resumed: it runs again
    assert r["ran"] and r["summary"]["status"] == "ok"


def test_cases_run_longest_first(tmp_path):
    # one worker runs them in the order it takes them: the longest crossing first
    specs = []
    for i, t_end in enumerate((0.02, 0.08, 0.05)):
        cfg = load_config(OSC, overrides={"busbar.n_spans": 2, "busbar.probes": [],
                                          "simulation.t_end": t_end})
        specs.append(case_spec(f"c{i}", cfg, str(tmp_path / f"c{i}"), config_path=OSC,
                               overrides={}, params={}))
    got = [r.spec["id"] for r in run_cases(specs, Local(workers=1))]
    assert got == ["c1", "c2", "c0"], got
    started = [read_summary(tmp_path / c / "summary.json")["started"] for c in got]
    assert started == sorted(started)


# -- studies: one Ctrl-C, resume, the same report ----------------------------------------

def study_text(seeds):
    return f"""
[study]
base = {json.dumps(OSC)}
speeds_kmh = [80.0]
models = ["rigid", "soft"]
seeds = {list(seeds)}
workers = 2

[study.model.rigid]
[study.model.soft.oscillator]
stiffness = [100.0, 4000.0]

[evaluation]  # the middle span (was study/sweep.window_start_s = 0.1)
exclude_start_spans = 1
exclude_end_spans = 1
[busbar]
n_spans = 3
elements_per_span = 20
probes = []
"""


def _strip_timing(rows):
    return [{k: v for k, v in r.items() if not k.startswith("wall_time_s")} for r in rows]


def _report_without_timing(path):
    # timings, and how many cases this invocation ran, differ between the two
    return [line for line in path.read_text().splitlines()
            if "wall time" not in line and "invocation" not in line
            and not line.startswith("- written:")
            and not line.startswith("| v80_")]


@pytest.fixture(scope="module")
def reference_study(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("study_ref")
    path = tmp / "study.toml"
    path.write_text(study_text(range(1, 11)))
    p = pcsim("study", path, "--out", tmp / "out", "--quiet")
    assert p.returncode == 0, p.stderr
    return path, tmp / "out"


def test_one_ctrl_c_stops_a_study_then_it_resumes_to_the_same_report(reference_study, tmp_path):
    path, ref = reference_study
    out = tmp_path / "out"
    # a terminal's Ctrl-C goes to the whole process group: client and workers
    p = popen("study", path, "--out", out, "--quiet", start_new_session=True)
    try:
        # done = run and evaluated: a case interrupted between the two says interrupted
        wait_for(lambda: sum(s["status"] == "ok" and s["case"]["complete"]
                             for s in statuses(out).values()) >= 2
                 and any(s["status"] == "running" for s in statuses(out).values()),
                 what="two cases done and one running")
        workers = {s["pid"] for s in statuses(out).values() if s["status"] == "running"}
        t0 = time.monotonic()
        os.killpg(p.pid, signal.SIGINT)
        _, err = p.communicate(timeout=30)
        took = time.monotonic() - t0
    finally:
        p.kill()
    left = group_members_after_exit(p.pid)
    with contextlib.suppress(ProcessLookupError):
        os.killpg(p.pid, signal.SIGKILL)
    assert left == [], left  # nothing of the client's process group is left
    assert p.returncode == 130, err
    assert took < 5.0, took
    assert "Traceback" not in err and "interrupted" in err, err
    assert not any(alive(pid) for pid in workers)
    st = statuses(out)
    assert 2 <= sum(s["status"] == "ok" for s in st.values()) < 20
    assert "running" not in {s["status"] for s in st.values()}  # interrupted ones say so
    assert json.loads((out / "study.json").read_text())["state"] == "interrupted"
    done = {k for k, s in st.items() if s["status"] == "ok" and s["case"]["complete"]}
    mtimes = {k: (out / "cases" / k / "results.nc").stat().st_mtime_ns for k in done}

    q = pcsim("study", path, "--out", out, "--quiet")
    assert q.returncode == 0, q.stderr
    info = json.loads((out / "study.json").read_text())
    assert info["n_done_before"] == len(done) and info["n_run"] == 20 - len(done)
    assert sorted(info["run"]) == sorted(set(info["selected"]) - done)
    assert {k: (out / "cases" / k / "results.nc").stat().st_mtime_ns for k in done} == mtimes
    for name in ("cases.csv", "summary.csv"):
        assert _strip_timing(read_csv(out / name)) == _strip_timing(read_csv(ref / name)), name
    assert _report_without_timing(out / "report.md") == _report_without_timing(ref / "report.md")

    # a run into the study's directory or into one of its cases is refused, nothing touched
    case = out / "cases" / "v80_rigid_s1"
    before = (case / "summary.json").read_bytes()
    for target in (case, out):
        q = pcsim("run", OSC, "--out", target, "--set", "busbar.n_spans=2", "--set", "busbar.probes=[]")
        assert q.returncode == 2 and "already holds results" in q.stderr, q.stderr
    assert (case / "summary.json").read_bytes() == before
    # and so is a sweep into the study's directory
    q = pcsim("sweep", os.path.join(ROOT, "examples", "sweep_speed_headmass.toml"), "--out", out)
    assert q.returncode == 2 and "not a sweep's" in q.stderr, q.stderr


def test_sigint_to_the_sweep_client_alone_stops_its_workers(tmp_path):
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(f"""
[sweep]
base = {json.dumps(OSC)}
seeds = {{start = 1, stop = 12}}
workers = 2
[sweep.axes]
"load.speed_kmh" = [60.0, 80.0]
[evaluation]  # the middle span (was study/sweep.window_start_s = 0.1)
exclude_start_spans = 1
exclude_end_spans = 1
[busbar]
n_spans = 3
probes = []
""")
    out = tmp_path / "out"
    p = popen("sweep", sweep, "--out", out, "--quiet")
    try:
        wait_for(lambda: any(s["status"] == "running" for s in statuses(out).values()),
                 what="a running case")
        workers = {s["pid"] for s in statuses(out).values() if s["status"] == "running"}
        t0 = time.monotonic()
        p.send_signal(signal.SIGINT)  # the client only: it must stop its workers itself
        time.sleep(0.3)
        with contextlib.suppress(ProcessLookupError):
            p.send_signal(signal.SIGINT)  # an impatient second Ctrl-C: still no traceback
        _, err = p.communicate(timeout=30)
        took = time.monotonic() - t0
    finally:
        p.kill()
    assert p.returncode == 130 and took < 5.0 and "Traceback" not in err, (took, err)
    wait_for(lambda: not any(alive(pid) for pid in workers), 5, "the workers to exit")
    rows = read_csv(out / "catalog.csv")
    assert len(rows) == 24 and any(r["status"] == "missing" for r in rows)


def test_local_workers_die_with_a_killed_client_and_no_case_runs_twice(tmp_path):
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(f"""
[sweep]
base = {json.dumps(OSC)}
seeds = {{start = 1, stop = 6}}
workers = 2
[sweep.axes]
"load.speed_kmh" = [80.0]
[evaluation]  # the middle span (was study/sweep.window_start_s = 0.1)
exclude_start_spans = 1
exclude_end_spans = 1
[busbar]
n_spans = 3
probes = []
""")
    out = tmp_path / "out"
    p = popen("sweep", sweep, "--out", out, "--quiet")
    try:
        wait_for(lambda: any(s["status"] == "running" for s in statuses(out).values()),
                 what="a running case")
        workers = {s["pid"] for s in statuses(out).values() if s["status"] == "running"}
        p.kill()  # SIGKILL of the client alone: no chance to stop anything itself
        p.wait(timeout=30)
    finally:
        p.kill()
    wait_for(lambda: not any(alive(pid) for pid in workers), 5, "orphaned workers to die")
    q = pcsim("sweep", sweep, "--out", out, "--quiet")
    assert q.returncode == 0, q.stderr
    st = statuses(out)
    assert len(st) == 6 and all(s["status"] == "ok" and s["case"]["complete"]
                                for s in st.values())


def test_study_on_a_dask_scheduler_matches_local_processes(reference_study, tmp_path):
    distributed = pytest.importorskip("distributed")
    path, ref = reference_study
    short = tmp_path / "study.toml"
    short.write_text(path.read_text().replace("seeds = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]",
                                              "seeds = [1, 2]"))
    out = tmp_path / "out"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None, host="127.0.0.1") as cluster:
        p = pcsim("study", short, "--out", out, "--quiet", "--scheduler",
                  cluster.scheduler_address)
        assert p.returncode == 0, p.stderr
        with distributed.Client(cluster) as client:
            worker_pids = set(client.run(os.getpid).values())
    pids = {s["pid"] for s in statuses(out).values()}
    assert len(pids) >= 1 and pids <= worker_pids
    mine = {r["id"]: r for r in _strip_timing(read_csv(out / "cases.csv"))}
    theirs = {r["id"]: r for r in _strip_timing(read_csv(ref / "cases.csv"))}
    assert mine and all(mine[k] == theirs[k] for k in mine)
