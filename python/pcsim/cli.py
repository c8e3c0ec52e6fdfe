"""Command-line interface: ``pcsim run CONFIG --out DIR``, ``pcsim check CONFIG``,
``pcsim modes CONFIG``, ``pcsim study STUDY --out DIR``, ``pcsim sweep SWEEP --out DIR``,
``pcsim sweep-plot DIR --x PARAM --y METRIC`` and ``pcsim export RUN --csv|--mat``.

Exit codes of ``run``: 0 ok, 1 simulation failed (output files are still
written), 2 invalid configuration or usage (also a configuration whose memory
estimate exceeds ``limits.max_memory_gb``, an ``--out`` that holds results or cannot
be written, all refused before anything is written, and one the C++ core refuses),
130 interrupted (Ctrl-C).  Only this module maps run records to exit codes; the work
is done by :mod:`pcsim.run` (one case) and :mod:`pcsim.cases` (many).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import signal
import sys
import threading
import time
from typing import Any, Callable, TextIO

from pcsim.config import Config, ConfigError, load_config, parse_override
from pcsim.config.advice import config_warnings
from pcsim.errors import config_error_from_core
from pcsim.io.outdir import OutputDirError, claim_output, prepare_output_dir
from pcsim.resources import check_resources
from pcsim.run import RESULTS_NAME, SUMMARY_NAME, run_to_directory

__all__ = ["ProgressBar", "main"]

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
_EXIT_CODES = {"ok": EXIT_OK, "failed": EXIT_FAILED, "interrupted": EXIT_INTERRUPTED,
               "invalid": EXIT_USAGE}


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


def _print_warnings(warnings: list[tuple[str, str]]) -> None:
    for key, message in warnings:
        print(f"pcsim: warning: {key}: {message}", file=sys.stderr)


def _case_warnings(configs: list[Config]) -> list[tuple[str, str]]:
    """The distinct warnings of many case configurations, each with its count."""
    seen: dict[tuple[str, str], int] = {}
    for cfg in configs:
        for w in config_warnings(cfg):
            seen[w] = seen.get(w, 0) + 1
    return [(k, f"{m} ({n} of {len(configs)} cases)" if len(configs) > 1 else m)
            for (k, m), n in seen.items()]


def _prepare_out(out: str, kind: str, overwrite: bool) -> str | None:
    """The checked output directory, or None after printing why it cannot be used."""
    try:
        if kind == "run":
            claim_output(out, kind, None, overwrite)
        return prepare_output_dir(out)
    except OutputDirError as exc:
        print(f"pcsim: {exc}", file=sys.stderr)
        return None


def _check_scheduler(address: str | None) -> bool:
    if address is None:
        return True
    from pcsim.cases import check_scheduler_address

    why = check_scheduler_address(address)
    if why:
        print(f"pcsim: --scheduler: {why}", file=sys.stderr)
        return False
    try:
        import distributed  # noqa: F401
    except ImportError:
        print("pcsim: --scheduler needs Dask distributed: "
              "pip install 'dask[distributed]' (or pcsim[sweep])", file=sys.stderr)
        return False
    return True


@contextlib.contextmanager
def _no_second_interrupt():
    """After the first Ctrl-C, further ones are ignored while the command winds up."""
    main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        yield
    finally:
        if main:
            signal.signal(signal.SIGINT, old)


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
    _print_warnings(config_warnings(cfg))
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
    out = _prepare_out(args.out, "run", args.overwrite)
    if out is None:
        return EXIT_USAGE
    _print_warnings(config_warnings(cfg))
    bar = ProgressBar(enabled=not args.quiet and (args.progress or sys.stderr.isatty()))
    try:
        rec = run_to_directory(cfg, out, config_path=args.config, overrides=args.set,
                               progress=bar.update)
    except KeyboardInterrupt:  # between the solve and the files: they say 'running'
        bar.close()
        print("pcsim: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    bar.close()
    if rec.traceback:
        sys.stderr.write(rec.traceback)
    if rec.config_error is not None:
        _report_config_error(rec.config_error)
    elif rec.status != "ok":
        print(f"pcsim: simulation {rec.status}: {rec.message}", file=sys.stderr)
    elif not args.quiet:
        print(f"pcsim: ok in {rec.summary['wall_time_s']:.1f} s; wrote {rec.results_path} "
              f"and {rec.summary_path}", file=sys.stderr)
    if "results_error" in rec.summary:
        print(f"pcsim: {rec.summary['results_error']}", file=sys.stderr)
    return _EXIT_CODES[rec.status]


def _interrupted(what: str) -> int:
    print(f"pcsim: {what} interrupted; finished cases are kept, the same command runs the "
          "rest", file=sys.stderr)
    return EXIT_INTERRUPTED


def _list_ids(what: str, ids: list[str], where: str) -> None:
    shown = ", ".join(ids[:10]) + (f" and {len(ids) - 10} more" if len(ids) > 10 else "")
    print(f"pcsim: {what} case(s): {shown} (see {where})", file=sys.stderr)


def _batch_out(args: argparse.Namespace, kind: str) -> str | None:
    """The checked output directory of a study, sweep or identification (after --workers
    and --scheduler are checked), or None after printing why not."""
    if args.workers is not None and args.workers < 1:
        print(f"pcsim: --workers: must be >= 1, got {args.workers}", file=sys.stderr)
        return None
    if not _check_scheduler(args.scheduler):
        return None
    return _prepare_out(args.out, kind, args.overwrite)


def _cmd_study(args: argparse.Namespace) -> int:
    from pcsim.study import load_study, run_study
    from pcsim.study.report import format_table

    try:
        study = load_study(args.config, overrides=dict(args.set))
    except ConfigError as exc:
        _report_config_error(exc)
        return EXIT_USAGE
    try:
        selected = study.select(args.speed, args.model, args.seed)
    except ValueError as exc:
        print(f"pcsim: {exc}", file=sys.stderr)
        return EXIT_USAGE
    out = _batch_out(args, "study")
    if out is None:
        return EXIT_USAGE
    if not args.report_only:
        _print_warnings(_case_warnings([c.config for c in selected]))
    bar = ProgressBar(enabled=not args.quiet and (args.progress or sys.stderr.isatty()))
    res, code = _run_batch("study", bar, lambda: run_study(
        study, out, speeds=args.speed, models=args.model, seeds=args.seed,
        workers=args.workers, scheduler=args.scheduler, run=not args.report_only,
        overwrite=args.overwrite, progress=lambda frac, text: bar.update(0.0, frac, text)))
    if code is not None:
        return code
    if not args.quiet:
        print(format_table(res["summary"]))
        print(f"\npcsim: {len(selected) if not args.report_only else 0} case(s) selected, "
              f"{res['n_done_before']} already done, {res['n_run']} run in "
              f"{res['wall_s']:.1f} s; wrote {os.path.join(args.out, 'summary.csv')} and "
              "report.md", file=sys.stderr)
    code = EXIT_OK
    cases_csv = os.path.join(args.out, "cases.csv")
    for what, ids in (("failed", res["failed"]), ("not finished", res["missing"]),
                      ("busy (run elsewhere)", res["busy"])):
        if ids:
            _list_ids(what, ids, cases_csv)
            code = EXIT_FAILED
    return code


def _run_batch(kind: str, bar: Any, run: Callable[[], Any]) -> tuple[Any, int | None]:
    """Run a study or sweep under its progress bar: (result, None), or (None, exit code)
    with the reason printed (interrupted, a bad output directory, a scheduler that cannot be
    reached). The bar is closed either way."""
    try:
        res = run()
    except KeyboardInterrupt:
        with _no_second_interrupt():
            bar.close()
            return None, _interrupted(kind)
    except OutputDirError as exc:
        bar.close()
        print(f"pcsim: {exc}", file=sys.stderr)
        return None, EXIT_USAGE
    except OSError as exc:  # e.g. the scheduler cannot be reached
        bar.close()
        print(f"pcsim: {exc}", file=sys.stderr)
        return None, EXIT_FAILED
    bar.close()
    return res, None


def _cmd_sweep(args: argparse.Namespace) -> int:
    from pcsim.sweep import load_sweep, run_sweep

    try:
        sweep = load_sweep(args.config, overrides=dict(args.set))
    except ConfigError as exc:
        _report_config_error(exc)
        return EXIT_USAGE
    out = _batch_out(args, "sweep")
    if out is None:
        return EXIT_USAGE
    _print_warnings(_case_warnings([c.config for c in sweep.cases if c.config is not None]))
    bar = ProgressBar(enabled=not args.quiet and (args.progress or sys.stderr.isatty()))
    res, code = _run_batch("sweep", bar, lambda: run_sweep(
        sweep, out, workers=args.workers, scheduler=args.scheduler, overwrite=args.overwrite,
        progress=lambda frac, text: bar.update(0.0, frac, text)))
    if code is not None:
        return code
    catalog = os.path.join(args.out, "catalog.csv")
    if not args.quiet:
        print(f"pcsim: {len(sweep.cases)} case(s), {res['n_done_before']} already done, "
              f"{res['n_run']} run in {res['wall_s']:.1f} s; wrote {catalog}", file=sys.stderr)
    code = EXIT_OK
    for what, ids in (("failed", res["failed"]), ("invalid", res["invalid"]),
                      ("not finished", res["missing"])):
        if ids:
            _list_ids(what, ids, catalog)
            code = EXIT_FAILED
    if res["busy"]:
        print("pcsim: some cases are being run by another process (a lock is held); run "
              "the same command again once it has finished", file=sys.stderr)
    elif res["missing"]:
        print("pcsim: re-run the same command to run the cases not finished", file=sys.stderr)
    return code


def _cmd_identify(args: argparse.Namespace) -> int:
    from pcsim.identify import load_identification, run_identification

    try:
        ident = load_identification(args.config)
    except ConfigError as exc:
        _report_config_error(exc)
        return EXIT_USAGE
    out = _batch_out(args, "identify")
    if out is None:
        return EXIT_USAGE
    bar = ProgressBar(enabled=not args.quiet and (args.progress or sys.stderr.isatty()))

    def log(text: str) -> None:
        if not args.quiet:
            bar.close()
            print(f"pcsim identify: {text}", file=sys.stderr)

    try:
        res, code = _run_batch("identification", bar, lambda: run_identification(
            ident, out, workers=args.workers, scheduler=args.scheduler,
            overwrite=args.overwrite, log=log, preset=args.preset,
            progress=lambda frac, text: bar.update(0.0, frac, text)))
    except RuntimeError as exc:  # no parameter set ran at every target
        bar.close()
        print(f"pcsim: identification failed: {exc} (see {out}/identify.json)", file=sys.stderr)
        return EXIT_FAILED
    if code is not None:
        return code
    if not args.quiet:
        sm = res["summary"]
        for k, v in sm["identified"].items():
            fixed = "" if sm["fixed_by_data"][k] else "  (not fixed by the targets)"
            print(f"{k} = {v:.6g} +- {sm['se'][k]:.3g}{fixed}")
        print(f"\npcsim: objective {sm['objective']:.4g}; wrote {os.path.join(args.out, 'report.md')} "
              f"and the preset {args.preset or os.path.join(args.out, 'identified.toml')}",
              file=sys.stderr)
    return EXIT_FAILED if res["evaluator"].failures else EXIT_OK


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

    def add_batch_args(p: argparse.ArgumentParser, kind: str) -> None:
        """The options study, sweep and identify share: workers, scheduler, overwrite,
        quiet, progress."""
        p.add_argument("--workers", "-j", type=int, metavar="N",
                       help=f"parallel local processes (default: {kind}.workers; not used "
                            "with --scheduler)")
        p.add_argument("--scheduler", metavar="ADDRESS",
                       help="run the cases on this Dask distributed scheduler, "
                            "e.g. tcp://10.0.0.5:8786")
        p.add_argument("--overwrite", action="store_true",
                       help=f"replace what OUT holds of another {kind} or run (cases whose "
                            "configuration is unchanged are kept)")
        p.add_argument("--quiet", "-q", action="store_true",
                       help="no progress bar or final message (errors are still shown)")
        p.add_argument("--progress", action="store_true",
                       help="show the progress bar even when stderr is not a terminal")

    run = commands.add_parser(
        "run", help="run a simulation",
        description=f"Run a simulation; writes OUT/{RESULTS_NAME} and OUT/{SUMMARY_NAME}. "
                    "Exit codes: 0 ok, 1 failed, 2 bad configuration, 130 interrupted.")
    add_config_args(run)
    run.add_argument("--out", "-o", metavar="DIR", required=True, help="output directory")
    run.add_argument("--overwrite", action="store_true",
                     help="replace the results OUT already holds (refused without it)")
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
        description="Run the cases of a study file that OUT does not hold yet, in parallel "
                    "(each like `pcsim run` into OUT/cases/ID/; locally or on a Dask "
                    "scheduler), then write OUT/summary.csv, OUT/cases.csv, OUT/plots/ and "
                    "OUT/report.md over every case OUT holds. Re-running the same command "
                    "runs only the missing cases; another study into the same OUT is "
                    "refused unless --overwrite. Exit codes: 0 ok, 1 a case failed or is not "
                    "finished, 2 bad configuration or OUT, 130 interrupted.")
    add_config_args(study)
    study.add_argument("--out", "-o", metavar="DIR", required=True, help="output directory")
    study.add_argument("--speed", type=float, action="append", metavar="KMH",
                       help="run only this speed (km/h; repeatable)")
    study.add_argument("--model", action="append", metavar="NAME",
                       help="run only this model (repeatable)")
    study.add_argument("--seed", type=int, action="append", metavar="N",
                       help="run only this seed (repeatable)")
    study.add_argument("--report-only", action="store_true",
                       help="run nothing; re-evaluate the cases OUT holds")
    add_batch_args(study, "study")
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
    add_batch_args(sweep, "sweep")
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

    ident = commands.add_parser(
        "identify", help="fit free parameters to target statistics (runs the study's cases)",
        description="Fit the free parameters of IDENT ([identify.parameters], with bounds) so "
                    "that the cases of its study reproduce the targets: a space-filling design, "
                    "surrogate rounds of a global optimizer, sensitivities, identifiability, "
                    "cross-validation; writes OUT/report.md, the tables, plots and the "
                    "identified preset OUT/identified.toml. Every run is a study case under "
                    "OUT/cases/; the same command resumes. Exit codes: 0 ok, 1 a case failed, "
                    "2 bad configuration or OUT, 130 interrupted.")
    ident.add_argument("config", metavar="IDENT", help="identification file (TOML)")
    ident.add_argument("--out", "-o", metavar="DIR", required=True, help="output directory")
    ident.add_argument("--preset", metavar="FILE",
                       help="also write the identified preset (a study file) to FILE, its "
                            "paths relative to FILE (OUT/identified.toml is always written)")
    add_batch_args(ident, "identify")
    ident.set_defaults(func=_cmd_identify)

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
