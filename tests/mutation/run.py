"""Mutation campaign: apply each curated physical mutation (mutants.toml) to a scratch copy of
pcsim, run the tests that must catch it, and report which test killed it.

Python mutants are applied to a copy of the built package (BUILD/python, with its compiled
core); C++ mutants to a copy of the source tree, rebuilt incrementally in a scratch build
directory (configured and built once, a few minutes; then one translation unit per mutant).
The repository itself is never modified. Before any mutant, the listed tests run on the
unmutated copies: a "kill" only counts against a suite that passes. Only tests marked
`independent` (pyproject.toml) run: a self-comparison can never count as a kill.

    python tests/mutation/run.py [--only ID ...] [--build-dir build] [--out out/mutation]

Prints one line per mutant and writes report.md and report.json to --out. Exit status 1 if a
mutant survived or a baseline failed; a mutant listed with `known_gap` (the reason no test
resolves it yet) is reported as such instead.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
MUTANTS = Path(__file__).with_name("mutants.toml")


def load_mutants(path: Path = MUTANTS) -> list[dict]:
    mutants = tomllib.loads(path.read_text())["mutant"]
    seen = set()
    for m in mutants:
        missing = {"id", "part", "file", "old", "new", "kills"} - set(m)
        if missing:
            raise ValueError(f"mutant {m.get('id', '?')}: missing {sorted(missing)}")
        if m["id"] in seen:
            raise ValueError(f"mutant {m['id']}: duplicate id")
        seen.add(m["id"])
        n = (ROOT / m["file"]).read_text().count(m["old"])
        if n != 1:
            raise ValueError(f"mutant {m['id']}: `old` occurs {n} times in {m['file']}, "
                             "expected exactly once")
    return mutants


def is_cpp(m: dict) -> bool:
    return m["file"].startswith("cpp/")


class Scratch:
    """The scratch copies: a Python package for Python mutants, a source tree and build
    directory for C++ ones."""

    def __init__(self, work: Path, build_dir: Path, python: str):
        self.work, self.build_dir, self.python = work, build_dir, python
        self.pkg = work / "python"
        self.src = work / "src"
        self.cpp_build = work / "build"
        self.cpp_ready = False

    def prepare_python(self):
        if self.pkg.exists():
            shutil.rmtree(self.pkg)
        shutil.copytree(self.build_dir / "python", self.pkg)

    def prepare_cpp(self, log):
        if self.cpp_ready:
            return
        files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                               check=True).stdout.split()
        for f in files:
            if f.startswith(("cpp/", "python/", "tests/cpp/")) or f == "CMakeLists.txt":
                dst = self.src / f
                dst.parent.mkdir(parents=True, exist_ok=True)
                if not dst.exists() or dst.read_bytes() != (ROOT / f).read_bytes():
                    shutil.copy2(ROOT / f, dst)
        log(f"configuring and building the scratch C++ tree in {self.cpp_build} (once)")
        subprocess.run(["cmake", "-S", str(self.src), "-B", str(self.cpp_build),
                        "-DCMAKE_BUILD_TYPE=Release", "-DPCSIM_PYTHON=ON",
                        f"-DPython_EXECUTABLE={self.python}"], check=True,
                       stdout=subprocess.DEVNULL)
        self.build()
        self.cpp_ready = True

    def build(self):
        p = subprocess.run(["cmake", "--build", str(self.cpp_build), "-j",
                            os.environ.get("JOBS", "2")], capture_output=True, text=True)
        if p.returncode != 0:
            raise RuntimeError("scratch build failed:\n" + p.stdout[-3000:] + p.stderr[-3000:])

    def target(self, m: dict) -> Path:
        if is_cpp(m):
            return self.src / m["file"]
        return self.pkg / Path(m["file"]).relative_to("python")

    def pythonpath(self, m: dict) -> Path:
        return self.cpp_build / "python" if is_cpp(m) else self.pkg


def run_tests(tests: list[str], pythonpath: Path, python: str, cpp_build: Path | None,
              timeout: float) -> tuple[bool, str, float]:
    """(all passed, the first failing test or '', seconds)."""
    t0 = time.perf_counter()
    for t in [t for t in tests if t.startswith("ctest:")]:
        exe = cpp_build / "tests" / "cpp" / t.split(":", 1)[1]
        p = subprocess.run([str(exe)], capture_output=True, text=True, timeout=timeout,
                           cwd=ROOT / "tests" / "cpp")  # where ctest runs them: their data
        if p.returncode != 0:
            return False, t, time.perf_counter() - t0
    py = [str(ROOT / t) for t in tests if not t.startswith("ctest:")]
    if py:
        env = dict(os.environ, PYTHONPATH=str(pythonpath), OPENBLAS_NUM_THREADS="1",
                   OMP_NUM_THREADS="1")
        try:
            p = subprocess.run([python, "-m", "pytest", "-x", "-q", "-rf",
                                "-m", "independent and not slow",
                                "-p", "no:cacheprovider", *py], cwd=ROOT, env=env,
                               capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            return False, "timeout", time.perf_counter() - t0
        if p.returncode == 5:  # nothing collected: a listed test lacks the marker
            return False, "no test marked independent among " + " ".join(tests), \
                time.perf_counter() - t0
        if p.returncode != 0:
            failed = re.findall(r"^FAILED (\S+)", p.stdout, flags=re.M)
            errors = re.findall(r"^ERROR (\S+)", p.stdout, flags=re.M)
            first = (failed or errors or [f"pytest exit {p.returncode}"])[0]
            return False, first.replace(str(ROOT) + "/", ""), time.perf_counter() - t0
    return True, "", time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", nargs="*", help="mutant ids to run (default: all)")
    ap.add_argument("--build-dir", default=os.environ.get("PCSIM_BUILD_DIR", str(ROOT / "build")))
    ap.add_argument("--work", default=None, help="scratch directory (default: OUT/work)")
    ap.add_argument("--out", default=str(ROOT / "out" / "mutation"))
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per test run")
    ap.add_argument("--list", action="store_true", help="list the mutants and exit")
    args = ap.parse_args(argv)

    mutants = load_mutants()
    if args.only:
        unknown = set(args.only) - {m["id"] for m in mutants}
        if unknown:
            ap.error(f"unknown mutant ids: {sorted(unknown)}")
        mutants = [m for m in mutants if m["id"] in args.only]
    if args.list:
        for m in mutants:
            print(f"{m['id']:<36} {m['part']}")
        return 0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    work = Path(args.work) if args.work else out / "work"
    scratch = Scratch(work, Path(args.build_dir), sys.executable)

    def log(msg):
        print(msg, flush=True)

    scratch.prepare_python()
    if any(is_cpp(m) for m in mutants):
        scratch.prepare_cpp(log)
    # Baseline: every listed test passes on the unmutated copies.
    baseline = {}
    for kind in ("python", "cpp"):
        group = [m for m in mutants if is_cpp(m) == (kind == "cpp")]
        tests = sorted({t for m in group for t in m["kills"]})
        if not tests:
            continue
        ok, first, secs = run_tests(tests, scratch.pythonpath(group[0]), sys.executable,
                                    scratch.cpp_build, args.timeout * 4)
        baseline[kind] = ok
        log(f"baseline ({kind}, {len(tests)} test ids): {'pass' if ok else 'FAIL ' + first} "
            f"({secs:.0f} s)")
    rows = []
    for m in mutants:
        kind = "cpp" if is_cpp(m) else "python"
        if not baseline.get(kind, False):
            rows.append({**m, "result": "baseline failed", "killed_by": "", "seconds": 0.0})
            continue
        target = scratch.target(m)
        original = target.read_text()
        target.write_text(original.replace(m["old"], m["new"], 1))
        try:
            if is_cpp(m):
                scratch.build()
            ok, first, secs = run_tests(m["kills"], scratch.pythonpath(m), sys.executable,
                                        scratch.cpp_build, args.timeout)
        except RuntimeError as e:
            ok, first, secs = False, f"build failed: {str(e)[:200]}", 0.0
        finally:
            target.write_text(original)
        result = ("known gap" if m.get("known_gap") else "survived") if ok else "killed"
        rows.append({**m, "result": result, "killed_by": first, "seconds": round(secs, 1)})
        log(f"{m['id']:<36} {result:<9} {first}  ({secs:.0f} s)")
    if any(is_cpp(m) for m in mutants):
        scratch.build()  # leave the scratch build unmutated

    killed = sum(r["result"] == "killed" for r in rows)
    gaps = [r for r in rows if r["result"] == "known gap"]
    lines = ["# Mutation campaign (curated physical mutations)", "",
             f"{killed} of {len(rows)} killed by a test against an independent answer; "
             f"{len(gaps)} known gap(s), listed below with the reason.", "",
             "| mutant | model part | mutation | result | killed by | s |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        change = f"`{r['old']}` -> `{r['new']}`".replace("|", "\\|")
        lines.append(f"| {r['id']} | {r['part']} | {change} | {r['result']} | "
                     f"{r['killed_by']} | {r['seconds']} |")
    for r in gaps:
        lines += ["", f"- **{r['id']}** survives, a known gap: {r['known_gap']}"]
    (out / "report.md").write_text("\n".join(lines) + "\n")
    (out / "report.json").write_text(json.dumps(rows, indent=1))
    log(f"\n{killed} of {len(rows)} mutants killed, {len(gaps)} known gap(s); report in "
        f"{out / 'report.md'}")
    return 0 if killed + len(gaps) == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
