"""Generate the Markdown configuration reference from the declarations.

Regenerate ``docs/config.md`` after changing :mod:`pcsim.config.parameters`::

    python -m pcsim.config docs/config.md

Without an argument the Markdown is printed to stdout.
"""

from __future__ import annotations

import inspect
import os

from .parameters import SCHEMA
from .schema import Param, Schema, Section
from .study import STUDY_SCHEMA
from .identify import IDENTIFY_SCHEMA
from .sweep import SWEEP_SCHEMA
from .toml_writer import format_toml_value

__all__ = ["config_reference_markdown", "write_config_reference"]

_INTRO = """\
pcsim reads its configuration from a TOML file with one table per section.
All quantities are in SI units (the *Unit* column; `-` = dimensionless).
Keys that are not **required** may be omitted and take their default.
Unknown sections and keys are errors, as are NaN and infinite numbers and
`true`/`false` where a number is expected; all errors of a file are reported
together, one line each, naming the offending key.

`pcsim run CONFIG --set section.key=value` overrides single keys from the
command line (the value is read as TOML; bare words are strings).
"""

_EXAMPLE = """\
A minimal configuration (a constant force crossing the default busbar):

```toml
[load]
speed_kmh = 80.0
```
"""


def _cell(text: str) -> str:
    # Table cells must stay on one line and must not contain bare pipes.
    return " ".join(text.split()).replace("|", "\\|")


def _default_text(section: Section, param: Param) -> str:
    if param.alternative_for is not None:
        return f"alternative to `{section.name}.{param.alternative_for}`"
    if param.required:
        return "**required**"
    return f"`{format_toml_value(param.default)}`"


def _allowed_text(param: Param) -> str:
    parts = []
    if param.choices:
        parts.append(", ".join(f"`{c!r}`" for c in param.choices))
    if param.pattern is not None:
        what = param.pattern_text or f"match `{param.pattern}`"
        parts.append(("each must " if param.type is list else "must ") + what)
    bounds = param.bounds_text()
    if bounds:
        unit = "" if param.unit == "-" else f" {param.unit}"
        parts.append(("each " if param.type is list else "") + bounds + unit)
    elif param.type is float or (param.type is list and param.item is float):
        parts.append("each finite" if param.type is list else "finite")
    if param.type is list and (param.min_len is not None or param.max_len is not None):
        parts.append(f"{param.length_text()} values")
    return "; ".join(parts)


def _section_markdown(section: Section) -> list[str]:
    lines = [f"## [{section.name}]", "", _cell(section.doc), ""]
    if section.active_when is not None:
        key, value = section.active_when
        values = value if isinstance(value, tuple) else (value,)
        cond = " or ".join(f"`{key} = {format_toml_value(v)}`" for v in values)
        lines += [f"This section is needed only when {cond}; "
                  "otherwise it may be omitted (if present, it is validated in full).", ""]
    lines += ["| Key | Type | Unit | Default | Allowed | Description |",
              "|---|---|---|---|---|---|"]
    for p in section.params:
        lines.append(
            f"| `{section.name}.{p.name}` | {p.type_name} | {_cell(p.unit)} | "
            f"{_default_text(section, p)} | {_cell(_allowed_text(p))} | {_cell(p.doc)} |")
    if section.checks:
        lines += ["", "Consistency checks:", ""]
        lines += [f"- {_cell(inspect.getdoc(check) or check.__name__)}"
                  for check in section.checks]
    lines.append("")
    return lines


_STUDY_INTRO = """\
# Study configuration (`pcsim study`)

A study file holds a `[study]` table (below), one `[study.model.NAME]` table per model
(dotted-key overrides of the base case config, e.g. `"oscillator.stiffness" = [100.0, 4000.0]`,
or nested tables such as `[study.model.NAME.oscillator]`; a `note` key is text for the
report) and the base case config: `study.base` (a case file) and/or case sections inline.
See `examples/four_speeds.toml`.
"""


_SWEEP_INTRO = """\
# Sweep configuration (`pcsim sweep`)

A sweep file holds a `[sweep]` table (below), the axes in `[sweep.axes]` (dotted case-config
keys, each a list of values or a range: `"load.speed_kmh" = {start = 40, stop = 80, step = 10}`,
`"pantograph.head_mass" = {start = 2.0, stop = 3.0, num = 5}`, `"busbar.span_length" =
[8.0, 10.0, 12.0]`, or nested tables such as `[sweep.axes.pantograph]`), or, with
`mode = "list"`, explicit `[[sweep.case]]` tables of dotted-key overrides, and the base case
config: `sweep.base` (a case file) and/or case sections inline. Every axis value is checked
against its parameter's type and bounds before anything runs; a combination that fails the
case-config checks is an `invalid` case in the catalog. The evaluation keys are those of
`[study]`. See `examples/sweep_speed_headmass.toml`.
"""


_IDENTIFY_INTRO = """\
# Identification (`pcsim identify`)

An identification file holds an `[identify]` table (below) naming a study file
(`identify.study`: its base config, models and speeds are what every parameter set runs),
the free parameters, one table each (`[identify.parameters."pantograph.head_mass"]` with
`lower`, `upper`, `basis` -- what the bounds rest on, required -- and optionally
`scale = "log"` and `models = ["rigid-flexible"]`, the models it applies to; default all),
and the targets: `[[identify.target]]` tables (`model`, `speed_kmh`, `metric` -- one of the
evaluation's indices: mean, std, max, min, stat_max, stat_min, loss_percent, ...,
low_peak_hz, mid_peak_hz, ... --, `value`, `sigma` > 0 in the metric's unit, `basis`), a CSV
table with the same columns (`identify.targets_file`), and/or `[[identify.measurement]]`
tables (`file`: a measured run, CSV with a `t` column and signal columns, or a pcsim
results.nc; `model`, `speed_kmh`, `metrics` and one `sigma` per metric), which the study's
evaluation turns into targets. A bound is checked against its parameter's validity, a target
against the metrics the evaluation produces; every problem is reported, naming its key,
before anything runs. See `examples/identify_paper.toml`.
"""


def config_reference_markdown(schema: Schema = SCHEMA,
                              study_schema: Schema | None = STUDY_SCHEMA,
                              sweep_schema: Schema | None = SWEEP_SCHEMA,
                              identify_schema: Schema | None = IDENTIFY_SCHEMA) -> str:
    """The complete configuration reference as Markdown text (case, study, sweep and
    identification files)."""
    lines = [
        "# Configuration reference",
        "",
        "<!-- Generated by `python -m pcsim.config docs/config.md` from "
        "python/pcsim/config/parameters.py; do not edit by hand. -->",
        "",
        _INTRO,
        _EXAMPLE,
    ]
    for section in schema.sections:
        lines += _section_markdown(section)
    if study_schema is not None:
        lines += [_STUDY_INTRO]
        for section in study_schema.sections:
            lines += _section_markdown(section)
    if sweep_schema is not None:
        lines += [_SWEEP_INTRO]
        for section in sweep_schema.sections:
            lines += _section_markdown(section)
    if identify_schema is not None:
        lines += [_IDENTIFY_INTRO]
        for section in identify_schema.sections:
            lines += _section_markdown(section)
    return "\n".join(lines).rstrip("\n") + "\n"


def write_config_reference(path: str | os.PathLike, schema: Schema = SCHEMA) -> None:
    """Write :func:`config_reference_markdown` to ``path``."""
    with open(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(config_reference_markdown(schema))
