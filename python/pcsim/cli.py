"""Command-line interface: ``pcsim run CONFIG --out DIR``, ``pcsim check CONFIG``,
``pcsim modes CONFIG``, ``pcsim study STUDY --out DIR``, ``pcsim sweep SWEEP --out DIR``,
``pcsim sweep-plot DIR --x PARAM --y METRIC`` and ``pcsim export RUN --csv|--mat``.

Exit codes of ``run``: 0 ok, 1 simulation failed (output files are still
written), 2 invalid configuration or usage (also a configuration whose memory
estimate exceeds ``limits.max_memory_gb``, refused before anything is written,
and one the C++ core refuses), 130 interrupted (Ctrl-C).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
import traceback
from typing import Any, TextIO

from pcsim.config import Config, ConfigError, load_config, parse_override
from pcsim.io import STATUSES, write_results, write_summary
from pcsim.errors import config_error_from_core
from pcsim.resources import check_resources, estimate_memory

__all__ = ["ProgressBar", "main", "run_to_directory"]

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
_EXIT_CODES = {"ok": EXIT_OK, "failed": EXIT_FAILED, "interrupted": EXIT_INTERRUPTED}

RESULTS_NAME = "results.nc"
SUMMARY_NAME = "summary.json"


def _version() -> str:
    try:
        from pcsim import __version__
    except ImportError:
        return "unknown"
    return str(__version__)


class ProgressBar:
    """Single-line progress bar, redrawn in place at most every ``min_interval`` s.

    ``update(t, fraction)`` matches the ``progress`` callback of
    :func:`pcsim.model.simulate`.  A disabled bar does nothing.
    """

    def __init__(self, stream: TextIO | None = None, enabled: bool = True, width: int = 30,
                 min_interval: float = 0.1, clock=time.monotonic):
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        self.width = width
        self.min_interval = min_interval
        self._clock = clock
        self._start = clock()
        self._last_draw = -math.inf
        self._last_len = 0
        self._finished = False

    def update(self, t: float, fraction: float, text: str | None = None) -> None:
        """Redraw for simulated time ``t`` at ``fraction`` done; ``text`` replaces the
        ``t = ... s`` part (e.g. ``"3/8 cases done"``)."""
        if not self.enabled:
            return
        now = self._clock()
        fraction = min(max(float(fraction), 0.0), 1.0)
        # Throttle redraws (terminal output is slow), but always show 100 %.
        if now - self._last_draw < self.min_interval and fraction < 1.0:
            return
        self._last_draw = now
        elapsed = now - self._start
        filled = int(round(fraction * self.width))
        what = f"t = {t:.4g} s" if text is None else text
        line = (f"[{'#' * filled}{'-' * (self.width - filled)}] {100 * fraction:5.1f}%"
                f"  {what}  {elapsed:.1f} s")
        if 0.0 < fraction < 1.0:
            line += f", ~{elapsed * (1.0 - fraction) / fraction:.0f} s left"
        # Pad with blanks to wipe the rest of a longer previous line.
        self.stream.write("\r" + line.ljust(self._last_len))
        self.stream.flush()
        self._last_len = len(line)

    def close(self) -> None:
        """End the bar's line (once), so later messages start on a new line."""
        if self.enabled and self._last_len and not self._finished:
            self.stream.write("\n")
            self.stream.flush()
        self._finished = True


def _override_arg(text: str) -> tuple[str, Any]:
    try:
        return parse_override(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _load(path: str, overrides: list[tuple[str, Any]]) -> Config:
    # Overrides are merged before validation, so --set can also repair a file.
    return load_config(path, overrides=dict(overrides))


def _report_config_error(exc: ConfigError) -> None:
    lines = str(exc).splitlines()
    print(f"pcsim: invalid configuration ({exc.source}):", file=sys.stderr)
    for line in lines:
        print(f"  {line}", file=sys.stderr)


def _contact_statistics(t: Any, signals: dict, cfg: Config) -> tuple[dict | None, str | None]:
    """The run's evaluation ([evaluation]: the busbar section, 20 Hz low-pass, indices,
    acceptance, spectral peaks) for the summary, or (None, reason); as study and sweep."""
    from pcsim.metrics.evaluation import summary_evaluation

    return summary_evaluation(t, signals, cfg)


def _load_or_report(args: argparse.Namespace, limits: str | None = None) -> Config | None:
    """The validated configuration of a command, or None after printing why it is invalid.

    ``limits``: also refuse a configuration whose memory estimate exceeds
    ``limits.max_memory_gb`` ("run": model and output, "model": the model alone).
    """
    try:
        cfg = _load(args.config, args.set)
        if limits == "run":
            check_resources(cfg)
        elif limits == "model":  # the whole busbar, without a moving window or output
            v = cfg.to_dict()
            v["busbar"]["window_spans"] = 0
            check_resources(v, source=cfg.source, include_output=False)
        return cfg
    except ConfigError as exc:
        _report_config_error(exc)
        return None


def _cmd_check(args: argparse.Namespace) -> int:
    cfg = _load_or_report(args, limits="run")  # what `run` would refuse, `check` refuses
    if cfg is None:
        return EXIT_USAGE
    sys.stdout.write(cfg.to_toml())
    return EXIT_OK


def _cmd_modes(args: argparse.Namespace) -> int:
    if args.n < 1:
        print(f"pcsim: -n: must be >= 1, got {args.n}", file=sys.stderr)
        return EXIT_USAGE
    cfg = _load_or_report(args, limits="model")
    if cfg is None:
        return EXIT_USAGE
    from pcsim.analysis import busbar_frequencies  # needs the compiled core

    try:
        f = busbar_frequencies(cfg, args.n)
    except ValueError as exc:  # refused by the core (std::invalid_argument)
        _report_config_error(config_error_from_core(exc, cfg.source))
        return EXIT_USAGE
    except MemoryError:
        print("pcsim: out of memory in the eigenvalue analysis; use fewer busbar elements, "
              "or a lower limits.max_memory_gb to refuse such models up front",
              file=sys.stderr)
        return EXIT_FAILED
    print("mode  frequency_Hz")
    for i, fi in enumerate(f, 1):
        print(f"{i:4d}  {fi:.6f}")
    return EXIT_OK


def _cmd_run(args: argparse.Namespace) -> int:
    cfg = _load_or_report(args, limits="run")  # refused before anything is written
    if cfg is None:
        return EXIT_USAGE
    try:
        os.makedirs(args.out, exist_ok=True)
    except OSError as exc:
        print(f"pcsim: cannot create output directory {args.out!r}: {exc}", file=sys.stderr)
        return EXIT_USAGE

    bar = ProgressBar(enabled=not args.quiet and (args.progress or sys.stderr.isatty()))
    return run_to_directory(cfg, args.out, config_path=args.config, overrides=args.set,
                            bar=bar, quiet=args.quiet)


def run_to_directory(cfg: Config, out: str, *, config_path: str,
                     overrides: Any = (), bar: Any = None, quiet: bool = True) -> int:
    """Run ``cfg`` and write ``out/results.nc`` and ``out/summary.json`` (the directory
    must exist); returns the exit code of ``pcsim run``.  ``bar`` is a :class:`ProgressBar`
    or anything with ``update(t, fraction)`` and ``close()``; ``overrides`` (key, value)
    pairs are recorded in the summary.  Used by ``pcsim run`` and by each case of
    ``pcsim study``."""
    if bar is None:
        bar = ProgressBar(enabled=False)
    summary: dict[str, Any] = {
        "status": "failed",
        "message": "",
        "pcsim_version": _version(),
        "config_path": os.path.abspath(config_path),
        "overrides": dict(overrides),
        "wall_time_s": None,
        "results_file": None,
        "contact_force": None,
        "solver_stats": {},
    }
    summary_path = os.path.join(out, SUMMARY_NAME)

    try:
        # Lazy: the compiled core is only needed (and only loaded) to run.
        from pcsim.model import simulate
    except ImportError as exc:
        summary["message"] = f"simulation core not available: {exc}"
        print(f"pcsim: {summary['message']}", file=sys.stderr)
        write_summary(summary_path, summary)
        return EXIT_FAILED

    started = time.perf_counter()
    try:
        res = simulate(cfg, progress=bar.update)
    except KeyboardInterrupt:
        bar.close()
        summary.update(status="interrupted", wall_time_s=time.perf_counter() - started,
                       message="interrupted before the core returned any results")
        print(f"pcsim: {summary['message']}", file=sys.stderr)
        write_summary(summary_path, summary)
        return EXIT_INTERRUPTED
    except ValueError as exc:  # the core refused the configuration (std::invalid_argument)
        bar.close()
        err = config_error_from_core(exc, cfg.source)
        _report_config_error(err)
        summary.update(wall_time_s=time.perf_counter() - started,
                       message=f"invalid configuration: {err}")
        write_summary(summary_path, summary)
        return EXIT_USAGE
    except MemoryError:
        bar.close()
        summary.update(wall_time_s=time.perf_counter() - started,
                       message=(f"out of memory (estimated need {estimate_memory(cfg).describe()}); "
                                "use fewer busbar elements or output samples, or a lower "
                                "limits.max_memory_gb to refuse such runs up front"))
        print(f"pcsim: {summary['message']}", file=sys.stderr)
        write_summary(summary_path, summary)
        return EXIT_FAILED
    except Exception as exc:  # a bug or unexpected failure in the core
        bar.close()
        traceback.print_exc()
        summary.update(wall_time_s=time.perf_counter() - started,
                       message=f"simulate() raised {type(exc).__name__}: {exc}")
        write_summary(summary_path, summary)
        return EXIT_FAILED
    bar.close()

    status, message = res.status, str(res.message)
    if status not in STATUSES:
        status, message = "failed", f"core returned unknown status {status!r}: {message}"
    summary.update(status=status, message=message, wall_time_s=res.wall_time,
                   solver_stats=dict(res.stats), n_output_samples=len(res.time))
    events = getattr(res, "events", None)
    if events:
        summary["events"] = [list(e) for e in events]
    stats, reason = _contact_statistics(res.time, res.signals, cfg)
    summary["contact_force"] = stats
    if reason:
        summary["contact_force_error"] = reason

    code = _EXIT_CODES[status]
    results_path = os.path.join(out, RESULTS_NAME)
    signals, units = dict(res.signals), dict(res.units)
    long_names = dict(getattr(res, "descriptions", None) or {})
    states = getattr(res, "states", None)
    if states is not None:  # present when output.state = true
        signals["state"], units["state"] = states, "SI (per state component)"
        long_names["state"] = "full state vector"
    try:
        write_results(results_path, res.time, signals, units, long_names=long_names,
                      solver_stats=dict(res.stats), attrs={
            "status": status,
            "message": message,
            "config": cfg.to_toml(),
            "config_path": summary["config_path"],
            "pcsim_version": summary["pcsim_version"],
            "wall_time_s": float(res.wall_time),
        })
        summary["results_file"] = RESULTS_NAME
    except (ValueError, OSError) as exc:
        summary["results_error"] = str(exc)
        print(f"pcsim: could not write {results_path}: {exc}", file=sys.stderr)
        code = code or EXIT_FAILED
    write_summary(summary_path, summary)

    if status != "ok":
        print(f"pcsim: simulation {status}: {message}", file=sys.stderr)
    elif not quiet:
        print(f"pcsim: ok in {res.wall_time:.1f} s; wrote {results_path} and {summary_path}",
              file=sys.stderr)
    return code


def _cmd_study(args: argparse.Namespace) -> int:
    from pcsim.study import load_study, run_study
    from pcsim.study.report import format_table

    try:
        study = load_study(args.config, overrides=dict(args.set))
    except ConfigError as exc:
        _report_config_error(exc)
        return EXIT_USAGE
    try:
        study.select(args.speed, args.model, args.seed)
    except ValueError as exc:
        print(f"pcsim: {exc}", file=sys.stderr)
        return EXIT_USAGE
    if args.workers is not None and args.workers < 1:
        print(f"pcsim: --workers: must be >= 1, got {args.workers}", file=sys.stderr)
        return EXIT_USAGE
    try:
        os.makedirs(args.out, exist_ok=True)
    except OSError as exc:
        print(f"pcsim: cannot create output directory {args.out!r}: {exc}", file=sys.stderr)
        return EXIT_USAGE
    bar = ProgressBar(enabled=not args.quiet and (args.progress or sys.stderr.isatty()))
    try:
        out = run_study(study, args.out, speeds=args.speed, models=args.model,
                        seeds=args.seed, workers=args.workers, run=not args.report_only,
                        progress=lambda frac, text: bar.update(0.0, frac, text))
    except KeyboardInterrupt:
        bar.close()
        print("pcsim: study interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    bar.close()
    if not args.quiet:
        print(format_table(out["summary"]))
        print(f"\npcsim: {out['n_run']} case(s) run in {out['wall_s']:.1f} s; wrote "
              f"{os.path.join(args.out, 'summary.csv')} and report.md", file=sys.stderr)
    if out["failed"]:
        print(f"pcsim: failed case(s): {', '.join(out['failed'])} (see cases.csv)",
              file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _cmd_sweep(args: argparse.Namespace) -> int:
    from pcsim.sweep import load_sweep, run_sweep

    try:
        sweep = load_sweep(args.config, overrides=dict(args.set))
    except ConfigError as exc:
        _report_config_error(exc)
        return EXIT_USAGE
    if args.workers is not None and args.workers < 1:
        print(f"pcsim: --workers: must be >= 1, got {args.workers}", file=sys.stderr)
        return EXIT_USAGE
    if args.scheduler is not None:
        try:
            import distributed  # noqa: F401
        except ImportError:
            print("pcsim: --scheduler needs Dask distributed: "
                  "pip install 'dask[distributed]' (or pcsim[sweep])", file=sys.stderr)
            return EXIT_USAGE
    try:
        os.makedirs(args.out, exist_ok=True)
    except OSError as exc:
        print(f"pcsim: cannot create output directory {args.out!r}: {exc}", file=sys.stderr)
        return EXIT_USAGE
    bar = ProgressBar(enabled=not args.quiet and (args.progress or sys.stderr.isatty()))
    try:
        out = run_sweep(sweep, args.out, workers=args.workers, scheduler=args.scheduler,
                        progress=lambda frac, text: bar.update(0.0, frac, text))
    except KeyboardInterrupt:
        bar.close()
        print("pcsim: sweep interrupted; finished cases are kept, the same command runs "
              "the rest", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as exc:  # e.g. the scheduler cannot be reached
        bar.close()
        print(f"pcsim: {exc}", file=sys.stderr)
        return EXIT_FAILED
    bar.close()
    catalog = os.path.join(args.out, "catalog.csv")
    if not args.quiet:
        print(f"pcsim: {len(sweep.cases)} case(s), {out['n_done_before']} already done, "
              f"{out['n_run']} run in {out['wall_s']:.1f} s; wrote {catalog}", file=sys.stderr)
    code = EXIT_OK
    for what, ids in (("failed", out["failed"]), ("invalid", out["invalid"]),
                      ("not finished", out["missing"])):
        if ids:
            shown = ", ".join(ids[:10]) + (f" and {len(ids) - 10} more" if len(ids) > 10 else "")
            print(f"pcsim: {what} case(s): {shown} (see {catalog})", file=sys.stderr)
            code = EXIT_FAILED
    if out["missing"]:
        print("pcsim: re-run the same command to run the cases not finished", file=sys.stderr)
    return code


def _cmd_export(args: argparse.Namespace) -> int:
    from pcsim.io.export import export_run

    try:
        res = export_run(args.run, to_csv=args.csv, to_mat=args.mat, out_dir=args.out)
    except (OSError, ValueError) as exc:
        print(f"pcsim: {exc}", file=sys.stderr)
        return EXIT_USAGE
    for key in ("csv", "mat"):
        if res[key]:
            print(res[key])
    if res["left_out"]:
        print(f"pcsim: not in the CSV (2-D): {', '.join(res['left_out'])}; see --mat",
              file=sys.stderr)
    return EXIT_OK


def _cmd_sweep_plot(args: argparse.Namespace) -> int:
    from pcsim.sweep import plot_sweep

    if not os.path.exists(os.path.join(args.dir, "catalog.csv")):
        print(f"pcsim: {args.dir}: no catalog.csv (run `pcsim sweep ... --out {args.dir}`)",
              file=sys.stderr)
        return EXIT_USAGE
    try:
        res = plot_sweep(args.dir, args.x, args.y, where=dict(args.where), path=args.output,
                         band=args.band)
    except ValueError as exc:
        print(f"pcsim: {exc}", file=sys.stderr)
        return EXIT_USAGE
    print(res["path"])
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pcsim", description="Pantograph - rigid catenary (busbar) simulator.")
    parser.add_argument("--version", action="version", version=f"pcsim {_version()}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")

    def add_config_args(p: argparse.ArgumentParser) -> None:
        p.add_argument("config", metavar="CONFIG", help="TOML configuration file")
        p.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                       type=_override_arg,
                       help="override one parameter, e.g. --set load.speed_kmh=90 "
                            "(value read as TOML; repeatable)")

    run = commands.add_parser(
        "run", help="run a simulation",
        description=f"Run a simulation; writes OUT/{RESULTS_NAME} and OUT/{SUMMARY_NAME}. "
                    "Exit codes: 0 ok, 1 failed, 2 bad configuration, 130 interrupted.")
    add_config_args(run)
    run.add_argument("--out", "-o", metavar="DIR", required=True, help="output directory")
    run.add_argument("--quiet", "-q", action="store_true",
                     help="no progress bar or final message (errors are still shown)")
    run.add_argument("--progress", action="store_true",
                     help="show the progress bar even when stderr is not a terminal")
    run.set_defaults(func=_cmd_run)

    check = commands.add_parser(
        "check", help="validate a configuration and print it fully resolved",
        description="Validate CONFIG and print it as TOML with all defaults filled in.")
    add_config_args(check)
    check.set_defaults(func=_cmd_check)

    study = commands.add_parser(
        "study", help="run a study (speeds x models x seeds) and write tables, plots, report",
        description="Run the cases of a study file in parallel (each like `pcsim run` into "
                    "OUT/cases/ID/), then write OUT/summary.csv, OUT/cases.csv, OUT/plots/ "
                    "and OUT/report.md over every case OUT holds. Exit codes: 0 ok, "
                    "1 a case failed, 2 bad configuration, 130 interrupted.")
    add_config_args(study)
    study.add_argument("--out", "-o", metavar="DIR", required=True, help="output directory")
    study.add_argument("--speed", type=float, action="append", metavar="KMH",
                       help="run only this speed (km/h; repeatable)")
    study.add_argument("--model", action="append", metavar="NAME",
                       help="run only this model (repeatable)")
    study.add_argument("--seed", type=int, action="append", metavar="N",
                       help="run only this seed (repeatable)")
    study.add_argument("--workers", "-j", type=int, metavar="N",
                       help="parallel processes (default: study.workers)")
    study.add_argument("--report-only", action="store_true",
                       help="run nothing; re-evaluate the cases OUT holds")
    study.add_argument("--quiet", "-q", action="store_true",
                       help="no progress bar or table (errors are still shown)")
    study.add_argument("--progress", action="store_true",
                       help="show the progress bar even when stderr is not a terminal")
    study.set_defaults(func=_cmd_study)

    sweep = commands.add_parser(
        "sweep", help="run a parameter sweep (locally or on a Dask scheduler) into a catalog",
        description="Run the cases of a sweep file that OUT does not hold yet (each like "
                    "`pcsim run` into OUT/cases/ID/), on local processes or, with "
                    "--scheduler, on a running Dask distributed scheduler (shared file "
                    "system), and write OUT/catalog.csv (every case's parameters, status and "
                    "metrics) as cases finish. Re-running the same command runs only the "
                    "missing cases. Exit codes: 0 ok, 1 a case failed or is not finished, "
                    "2 bad configuration, 130 interrupted.")
    add_config_args(sweep)
    sweep.add_argument("--out", "-o", metavar="DIR", required=True, help="output directory")
    sweep.add_argument("--workers", "-j", type=int, metavar="N",
                       help="local processes (default: sweep.workers; not used with --scheduler)")
    sweep.add_argument("--scheduler", metavar="ADDRESS",
                       help="Dask distributed scheduler, e.g. tcp://10.0.0.5:8786")
    sweep.add_argument("--quiet", "-q", action="store_true",
                       help="no progress bar or final message (errors are still shown)")
    sweep.add_argument("--progress", action="store_true",
                       help="show the progress bar even when stderr is not a terminal")
    sweep.set_defaults(func=_cmd_sweep)

    splot = commands.add_parser(
        "sweep-plot", help="plot a metric against a swept parameter (seed spread as a band)",
        description="Plot METRIC against PARAM over the finished cases of a sweep in DIR: the "
                    "mean over the seeds, a band of their spread, one line per combination of "
                    "the other swept parameters. Prints the written file.")
    splot.add_argument("dir", metavar="DIR", help="the sweep's output directory")
    splot.add_argument("--x", required=True, metavar="PARAM", help="swept key, e.g. load.speed_kmh")
    splot.add_argument("--y", required=True, metavar="METRIC", help="catalog metric, e.g. std")
    splot.add_argument("--where", metavar="KEY=VALUE", action="append", default=[],
                       type=_override_arg, help="only cases with this value (repeatable)")
    splot.add_argument("--band", choices=("sd", "range"), default="sd",
                       help="seed band: mean +- 1 SD (default) or min to max")
    splot.add_argument("--output", "-o", metavar="FILE",
                       help="image file (.png or .svg; default DIR/plots/METRIC_vs_PARAM.png)")
    splot.set_defaults(func=_cmd_sweep_plot)

    export = commands.add_parser(
        "export", help="write a run's results as CSV (units in the headers) or MATLAB .mat",
        description="Export RUN (a `pcsim run` output directory or its results.nc) as "
                    "results.csv (one column per signal, header 'name [unit]') and/or "
                    "results.mat (scipy.io.savemat: signals, time, units, attributes).")
    export.add_argument("run", metavar="RUN", help="run directory or results.nc")
    export.add_argument("--csv", action="store_true", help="write results.csv")
    export.add_argument("--mat", action="store_true", help="write results.mat")
    export.add_argument("--out", "-o", metavar="DIR", help="directory (default: RUN's)")
    export.set_defaults(func=_cmd_export)

    modes = commands.add_parser(
        "modes", help="natural frequencies of the configured busbar on its supports",
        description="Print the lowest undamped natural frequencies of the busbar FE model.")
    add_config_args(modes)
    modes.add_argument("-n", type=int, default=10, help="number of modes (default 10)")
    modes.set_defaults(func=_cmd_modes)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``pcsim`` command; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    return args.func(args)


if __name__ == "__main__":
    raise SystemExit(main())
