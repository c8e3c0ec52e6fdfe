"""The [study] section of a study configuration (``pcsim study``), declared once.

A study file is a TOML file with

* ``[study]``: the keys below;
* ``[study.model.NAME]`` for each name in ``study.models``: dotted-key overrides of
  the base case config (``"oscillator.stiffness" = [...]``, or nested tables such as
  ``[study.model.NAME.oscillator]``), plus an optional ``note`` (text for the report);
* the base case config: ``study.base`` (a case config file, relative to the study
  file) and/or case sections inline ([busbar], [load], ...), inline keys winning.

Each (speed, model, seed) is one case: the base config with the model's overrides,
``study.speed_key`` = the speed and, if ``study.seed_key`` is set, that key = the seed.
"""

from __future__ import annotations

from collections.abc import Iterator

from .schema import Param, Schema, Section, Values

__all__ = ["MOVED_EVALUATION_KEYS", "STUDY_SCHEMA", "moved_keys"]

Errors = Iterator[tuple[str, str]]

_TEXT = r"(?s).*"
_NAME = r"[A-Za-z0-9][A-Za-z0-9_+-]*"
_NAME_TEXT = "be a name of letters, digits, _ + - (starting with a letter or digit)"
_KEY = r"[A-Za-z_][A-Za-z0-9_]*\.[A-Za-z_][A-Za-z0-9_]*"
_KEY_TEXT = "be a dotted case-config key such as load.speed_kmh"


def _check_unique(v: Values) -> Errors:
    """`study.speeds_kmh`, `study.models` and `study.seeds` list each value once;
    `study.attribution_paths` and `study.attribution_full` name models of `study.models`."""
    for key in ("study.speeds_kmh", "study.models", "study.seeds"):
        values = list(v[key])
        dup = sorted({x for x in values if values.count(x) > 1}, key=str)
        if dup:
            yield (key, f"values must be distinct, repeated: {', '.join(map(str, dup))}")
    models = list(v["study.models"])
    for i, m in enumerate(v["study.attribution_paths"]):
        if m not in models:
            yield (f"study.attribution_paths[{i}]", f"{m!r} is not in study.models "
                                                     f"({', '.join(models)})")
    full = v["study.attribution_full"]
    if full and full not in models:
        yield ("study.attribution_full", f"{full!r} is not in study.models ({', '.join(models)})")
    if full and full in v["study.attribution_paths"]:
        yield ("study.attribution_full", "must not be one of study.attribution_paths")


# The evaluation keys [study] and [sweep] used to hold: the evaluation is now the case
# config's [evaluation] section (pcsim.config.parameters), one for run, study and sweep.
MOVED_EVALUATION_KEYS = {
    "window_start_s": "evaluation.exclude_start_spans (the section is by position, whole spans)",
    "window_end_s": "evaluation.exclude_end_spans (the section is by position, whole spans)",
    "lowpass_hz": "evaluation.lowpass_hz", "loss_threshold_N": "evaluation.loss_threshold_N",
    "force_signal": "evaluation.force_signal", "spectrum_signal": "evaluation.spectrum_signal",
    "spectrum_fmax_hz": "evaluation.spectrum_fmax_hz",
    "spectrum_taper": "evaluation.spectrum_taper",
    "spectrum_detrend": "evaluation.spectrum_detrend",
    "welch_segment_s": "evaluation (Welch PSDs are not part of the evaluation)",
    "peak_prominence": "evaluation.peak_prominence", "n_peaks": "evaluation.n_peaks",
    "low_peak_band_hz": "evaluation.low_peak_band_hz",
    "mid_peak_band_hz": "evaluation.mid_peak_band_hz",
}


def moved_keys(section: str, raw: dict) -> list[tuple[str, str]]:
    """Errors for the old evaluation keys in ``raw`` (popped from it), naming the new key."""
    errors = []
    for key in [k for k in raw if k in MOVED_EVALUATION_KEYS]:
        raw.pop(key)
        errors.append((f"{section}.{key}", "moved: the evaluation is the case config's "
                       f"[evaluation] section (inline in this file or in the base config), "
                       f"now {MOVED_EVALUATION_KEYS[key]}; see docs/config.md"))
    return errors


STUDY = Section(
    "study",
    "A parameter study (`pcsim study CONFIG --out DIR`): every combination of speed, model "
    "and seed is a case run like `pcsim run` (its own results.nc and summary.json under "
    "DIR/cases/), then each case is evaluated as its config's [evaluation] section says "
    "(as `pcsim run` does), aggregated over the seeds, compared model against model seed "
    "by seed and written to DIR/summary.csv, DIR/cases.csv, "
    "plots and DIR/report.md. Models are `[study.model.NAME]` tables of dotted-key "
    "overrides of the base case config (nested tables are flattened; a `note` key is text "
    "for the report). The base case config is `study.base` and/or case sections inline in "
    "the study file (inline keys win).",
    (
        Param("description", str, "-", default="", pattern=_TEXT, pattern_text="be text",
              doc="What the study is; written at the top of the report. Default: empty."),
        Param("base", str, "-", default="", pattern=_TEXT, pattern_text="be a path", doc=(
            "Case configuration file the cases start from, relative to the study file; "
            "empty (default) = only the case sections written inline in the study file.")),
        Param("speeds_kmh", list, "km/h", default=[20.0, 40.0, 60.0, 80.0], gt=0.0,
              min_len=1, doc=(
                  "Running speeds. Default: the paper's four speeds, 20 to 80 km/h "
                  "(its §4; 80 km/h is the line's maximum).")),
        Param("speed_key", str, "-", default="load.speed_kmh", pattern=_KEY,
              pattern_text=_KEY_TEXT, doc=(
                  "Case-config key that receives each speed (in km/h). Default: load.speed_kmh.")),
        Param("models", list, "-", default=["rigid", "rigid-flexible"], item=str, min_len=1,
              pattern=_NAME, pattern_text=_NAME_TEXT, doc=(
                  "Models to run, in this order; each needs a [study.model.NAME] table "
                  "(possibly empty). Default: the paper's two pantograph models. Models "
                  "named 'rigid' and 'rigid-flexible' are compared with the paper's "
                  "Tables 4-7 and Figs. 18-21.")),
        Param("seeds", list, "-", default=[1, 2, 3, 4, 5], item=int, ge=0, min_len=1, doc=(
            "Irregularity seeds; each (speed, model, seed) is a case and the summary gives "
            "the mean and the spread over the seeds. Default: five seeds, the fewest the "
            "study issue accepts for a spread.")),
        Param("seed_key", str, "-", default="", pattern=r"|" + _KEY,
              pattern_text="be empty or " + _KEY_TEXT, doc=(
                  "Case-config key that receives each seed (e.g. irregularity.seed once the "
                  "model has a random irregularity). Empty (default): the seed is recorded "
                  "with the case only, and the cases of one speed and model are identical "
                  "(zero spread) -- the model has no random input yet.")),
        Param("workers", int, "-", default=2, ge=1, doc=(
            "Cases run at the same time, each in its own process. Default 2: the project's "
            "2-core machines.")),
        Param("attribution_paths", list, "-", default=[], item=str, pattern=_NAME,
              pattern_text=_NAME_TEXT, doc=(
                  "Models of study.models that each run one excitation path alone (e.g. a "
                  "model with \"track.scale\" = 0: the busbar's spans on a smooth track); "
                  "the report then gives the SD of the contact force per path, their "
                  "quadrature sum against the full model's SD (attribution_full) and "
                  "whether they add up within 10 %. Default: none (no attribution).")),
        Param("attribution_full", str, "-", default="", pattern=r"|" + _NAME,
              pattern_text="be empty or " + _NAME_TEXT, doc=(
                  "The model with every excitation path that the paths are summed against. "
                  "Default empty: the first of study.models.")),
        Param("reference", str, "-", default="paper", choices=("paper", "none"), doc=(
            "'paper': compare with the paper's Tables 4-7 and spectral peaks "
            "(pcsim.study.paper); 'none': no comparison.")),
        Param("discrepancy_note", str, "-", default="", pattern=_TEXT,
              pattern_text="be text", doc=(
                  "The reason found for differences between pcsim and the paper beyond the "
                  "seed spread; the report prints it under 'Reason for the differences'. "
                  "Default empty: the report says that no reason has been recorded.")),
    ),
    checks=(_check_unique,),
)

STUDY_SCHEMA = Schema((STUDY,))
