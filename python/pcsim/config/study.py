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

__all__ = ["EVALUATION_PARAMS", "STUDY_SCHEMA", "bands_check", "window_check"]

Errors = Iterator[tuple[str, str]]

_TEXT = r"(?s).*"
_NAME = r"[A-Za-z0-9][A-Za-z0-9_+-]*"
_NAME_TEXT = "be a name of letters, digits, _ + - (starting with a letter or digit)"
_KEY = r"[A-Za-z_][A-Za-z0-9_]*\.[A-Za-z_][A-Za-z0-9_]*"
_KEY_TEXT = "be a dotted case-config key such as load.speed_kmh"


def _check_unique(v: Values) -> Errors:
    """`study.speeds_kmh`, `study.models` and `study.seeds` list each value once."""
    for key in ("study.speeds_kmh", "study.models", "study.seeds"):
        values = list(v[key])
        dup = sorted({x for x in values if values.count(x) > 1}, key=str)
        if dup:
            yield (key, f"values must be distinct, repeated: {', '.join(map(str, dup))}")


def bands_check(section: str):
    """The peak-band check of the evaluation keys of ``section`` (study or sweep)."""

    def _check_bands(v: Values) -> Errors:
        """Each peak band `[f_low, f_high]` needs f_low < f_high <= spectrum_fmax_hz."""
        fmax = v[f"{section}.spectrum_fmax_hz"]
        for key in (f"{section}.low_peak_band_hz", f"{section}.mid_peak_band_hz"):
            lo, hi = v[key]
            if not lo < hi <= fmax:
                yield (key, f"need f_low < f_high <= {section}.spectrum_fmax_hz ({fmax:g} Hz), "
                            f"got [{lo:g}, {hi:g}]")

    return _check_bands


def window_check(section: str):
    """The evaluation-window check of the evaluation keys of ``section``."""

    def _check_window(v: Values) -> Errors:
        t0, t1 = v[f"{section}.window_start_s"], v[f"{section}.window_end_s"]
        if t1 > 0 and t1 <= t0:
            yield (f"{section}.window_end_s", f"must be 0 (the end of the run) or > "
                                              f"{section}.window_start_s ({t0:g} s), got {t1!r}")

    _check_window.__doc__ = (f"`{section}.window_end_s`, when > 0, must exceed "
                             f"`{section}.window_start_s`.")
    return _check_window


# How each case is evaluated (contact-force statistics, spectrum, peaks): shared by
# [study] and [sweep] (pcsim.config.sweep), so both evaluate a case alike.
EVALUATION_PARAMS = (
    Param("window_start_s", float, "s", default=1.0, ge=0.0, doc=(
        "Start of the evaluation window: statistics and spectra skip the start-up "
        "transient before it. Default: assumed, 1 s (the lumped pantograph's "
        "settling after entry; check the contact-force plots).")),
    Param("window_end_s", float, "s", default=0.0, ge=0.0, doc=(
        "End of the evaluation window; 0 (default) = the end of each run.")),
    Param("lowpass_hz", float, "Hz", default=20.0, ge=0.0, doc=(
        "Cut-off of the zero-phase low-pass (4th-order Butterworth, forward-backward) "
        "applied to the contact force before its statistics; 0 = unfiltered. "
        "Default 20 Hz: EN 50317 / EN 50367 practice.")),
    Param("loss_threshold_N", float, "N", default=0.0, doc=(
        "Contact force at or below which contact counts as lost. Default 0 N.")),
    Param("force_signal", str, "-", default="contact_force", pattern=_NAME,
          pattern_text=_NAME_TEXT, doc="Output signal holding the contact force."),
    Param("spectrum_signal", str, "-", default="pantograph_a1", pattern=_NAME,
          pattern_text=_NAME_TEXT, doc=(
              "Output signal whose spectrum is taken: the pantograph-head lateral "
              "acceleration (paper Figs. 18-21). Default pantograph_a1: the acceleration "
              "of the top mass (contact strip) of the two-mass oscillator, an output of "
              "the core (not differentiated in post-processing).")),
    Param("spectrum_fmax_hz", float, "Hz", default=50.0, gt=0.0, doc=(
        "Upper end of the plotted and searched spectrum. Default: 50 Hz as in the "
        "paper's Figs. 18-21.")),
    Param("spectrum_taper", str, "-", default="hann",
          choices=("hann", "boxcar", "hamming", "blackman", "flattop"), doc=(
              "Data window of the amplitude spectrum and of each Welch segment. "
              "Default: Hann (the usual choice for peak frequencies).")),
    Param("spectrum_detrend", str, "-", default="linear",
          choices=("none", "constant", "linear"), doc=(
              "Detrending before the amplitude spectrum (whole window) and the Welch "
              "PSD (per segment). Default: linear, so a slow drift does not leak into "
              "the lowest bins.")),
    Param("welch_segment_s", float, "s", default=0.0, ge=0.0, doc=(
        "Segment length of the Welch PSD (50 % overlap); 0 (default) = a quarter of "
        "the evaluation window.")),
    Param("peak_prominence", float, "-", default=0.05, gt=0.0, le=1.0, doc=(
        "Least prominence of a reported spectral peak, as a fraction of the largest "
        "amplitude in the searched band. Default: assumed, 5 %.")),
    Param("n_peaks", int, "-", default=3, ge=1, doc=(
        "Main peaks reported per case in 0 .. spectrum_fmax_hz. Default 3 (the paper "
        "names two or three per speed).")),
    Param("low_peak_band_hz", list, "Hz", default=[0.1, 3.0], ge=0.0, min_len=2,
          max_len=2, doc=(
              "Band searched for the low-frequency peak that moves with the speed. "
              "Default: around the paper's 0.27 to 1.19 Hz (20 to 80 km/h).")),
    Param("mid_peak_band_hz", list, "Hz", default=[7.0, 12.0], ge=0.0, min_len=2,
          max_len=2, doc=(
              "Band searched for the peak near 9.2 Hz. Default: around the paper's "
              "9.05 to 9.47 Hz.")),
)

STUDY = Section(
    "study",
    "A parameter study (`pcsim study CONFIG --out DIR`): every combination of speed, model "
    "and seed is a case run like `pcsim run` (its own results.nc and summary.json under "
    "DIR/cases/), then the contact-force statistics, spectra and peaks of each case are "
    "evaluated, aggregated over the seeds and written to DIR/summary.csv, DIR/cases.csv, "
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
        *EVALUATION_PARAMS,
        Param("reference", str, "-", default="paper", choices=("paper", "none"), doc=(
            "'paper': compare with the paper's Tables 4-7 and spectral peaks "
            "(pcsim.study.paper); 'none': no comparison.")),
        Param("discrepancy_note", str, "-", default="", pattern=_TEXT,
              pattern_text="be text", doc=(
                  "The reason found for differences between pcsim and the paper beyond the "
                  "seed spread; the report prints it under 'Reason for the differences'. "
                  "Default empty: the report says that no reason has been recorded.")),
    ),
    checks=(_check_unique, bands_check("study"), window_check("study")),
)

STUDY_SCHEMA = Schema((STUDY,))
