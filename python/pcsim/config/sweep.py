"""The [sweep] section of a sweep description (``pcsim sweep``), declared once.

A sweep file is a TOML file with

* ``[sweep]``: the keys below;
* ``[sweep.axes]``: one entry per swept case-config key, by its dotted name
  (``"busbar.span_length" = [8.0, 10.0, 12.0]``, or nested tables such as
  ``[sweep.axes.pantograph]`` ``head_mass = {start = 2.0, stop = 3.0, num = 5}``); each
  value is a list or a range table ``{start, stop, step}`` / ``{start, stop, num}``;
* ``[[sweep.case]]`` tables (``mode = "list"``): the explicit cases, dotted-key overrides;
* the base case config: ``sweep.base`` (a case config file, relative to the sweep file)
  and/or case sections inline ([busbar], [load], ...), inline keys winning.

The axes and case tables are read by :mod:`pcsim.sweep.spec`; this module declares the
scalar keys, which are validated like every other configuration section.
"""

from __future__ import annotations

from collections.abc import Iterator

from .schema import Param, Schema, Section, Values
from .study import _KEY, _KEY_TEXT, _TEXT

__all__ = ["SWEEP_SCHEMA"]

Errors = Iterator[tuple[str, str]]


def _check_seeds(v: Values) -> Errors:
    """`sweep.seeds` lists each seed once, and needs `sweep.seed_key`."""
    seeds = list(v["sweep.seeds"])
    dup = sorted({s for s in seeds if seeds.count(s) > 1})
    if dup:
        yield ("sweep.seeds", f"values must be distinct, repeated: {', '.join(map(str, dup))}")
    if seeds and not v["sweep.seed_key"]:
        yield ("sweep.seeds", "needs sweep.seed_key (the case-config key that receives the seed)")


SWEEP = Section(
    "sweep",
    "A parameter sweep (`pcsim sweep SWEEP --out DIR`): the base case config with every "
    "combination of the axes (`[sweep.axes]`: dotted case-config keys, each a list or a range "
    "`{start, stop, step}` / `{start, stop, num}`; stop included when on the grid), or the "
    "axes zipped, or explicit `[[sweep.case]]` tables, each crossed with `sweep.seeds`. Each "
    "case runs like `pcsim run` into DIR/cases/ID/ (ID: a hash of its parameter values), is "
    "evaluated as its config's [evaluation] section says (like a study case), and "
    "DIR/catalog.csv lists every case's parameters, status and metrics. The base case "
    "config is `sweep.base` and/or case sections inline in the "
    "sweep file (inline keys win).",
    (
        Param("description", str, "-", default="", pattern=_TEXT, pattern_text="be text",
              doc="What the sweep is (recorded in DIR/sweep.json). Default: empty."),
        Param("base", str, "-", default="", pattern=_TEXT, pattern_text="be a path", doc=(
            "Case configuration file the cases start from, relative to the sweep file; "
            "empty (default) = only the case sections written inline in the sweep file.")),
        Param("mode", str, "-", default="product", choices=("product", "zip", "list"), doc=(
            "How the cases are formed: 'product' (default): every combination of the axes "
            "(full factorial, the first axis varying slowest); 'zip': the i-th value of each "
            "axis together (all axes of one length); 'list': the `[[sweep.case]]` tables. "
            "Each is crossed with the seeds.")),
        Param("seeds", list, "-", default=[], item=int, doc=(
            "Seeds (a list, or a range table {start, stop[, step]} of integers), crossed with "
            "the cases; plots show the spread over them as a band. Default: none (one case "
            "per parameter combination, with the base config's seed).")),
        Param("seed_key", str, "-", default="track.seed", pattern=r"|" + _KEY,
              pattern_text="be empty or " + _KEY_TEXT, doc=(
                  "Case-config key that receives each seed. Default: track.seed (the "
                  "track-beam irregularity; models without [track] ignore it).")),
        Param("workers", int, "-", default=2, ge=1, doc=(
            "Local processes running cases at the same time (`--workers` overrides; not used "
            "with `--scheduler`). Default 2: the project's 2-core machines.")),
        Param("max_cases", int, "-", default=100000, ge=1, doc=(
            "Refuse a sweep with more cases than this (a guard against a mistyped step). "
            "Default 100000.")),
    ),
    checks=(_check_seeds,),
)

SWEEP_SCHEMA = Schema((SWEEP,))
