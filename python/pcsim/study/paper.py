"""Reference results of the paper the four-speed study reproduces.

Source (cited as "the paper" throughout pcsim):
    Pantograph-Catenary Coupling System Dynamics Analysis with Rigid-Flexible Pantograph
    for Straddle-Type Monorail. Mechanika (Kaunas University of Technology), received
    28 Aug 2023, accepted 19 Aug 2024. https://doi.org/10.5755/j02.mech.34947

* ``CONTACT_FORCE``: Tables 4-7, contact-force mean, SD, max, min in N per speed
  (km/h) and model, as printed (two decimals).  The paper's text once says 56.68 N for
  20 km/h where Table 4 says 58.68 N; the table is used.
* ``SPECTRAL_PEAKS``: peak frequencies in Hz of the pantograph-head lateral acceleration
  spectra, Figs. 18-21 and their discussion in §4 (the text; the figures' axes are not
  machine-readable).  ``low`` is the peak that moves with the speed, ``mid`` the one near
  9.2 Hz, ``extra`` any further named peak.  The amplitudes the text gives (unit not
  stated) are in ``LOW_AMPLITUDE`` / ``MID_AMPLITUDE``, None where the text is garbled.
"""

from __future__ import annotations

CITATION = ("Pantograph-Catenary Coupling System Dynamics Analysis with Rigid-Flexible "
            "Pantograph for Straddle-Type Monorail, Mechanika (accepted 19 Aug 2024), "
            "doi:10.5755/j02.mech.34947, §4, Tables 4-7, Figs. 13-21")

MODELS = ("rigid", "rigid-flexible")
SPEEDS_KMH = (20.0, 40.0, 60.0, 80.0)
# Values are printed with two decimals: a difference of up to half a unit is rounding.
ROUNDING = 0.005

# (speed km/h, model) -> mean, SD, max, min in N
CONTACT_FORCE: dict[tuple[float, str], dict[str, float]] = {
    (20.0, "rigid"): {"mean": 58.68, "std": 0.81, "max": 61.34, "min": 55.87},
    (20.0, "rigid-flexible"): {"mean": 58.68, "std": 0.72, "max": 61.21, "min": 56.13},
    (40.0, "rigid"): {"mean": 58.69, "std": 0.52, "max": 60.54, "min": 56.98},
    (40.0, "rigid-flexible"): {"mean": 58.69, "std": 0.45, "max": 60.31, "min": 57.20},
    (60.0, "rigid"): {"mean": 58.68, "std": 0.65, "max": 60.56, "min": 56.53},
    (60.0, "rigid-flexible"): {"mean": 58.68, "std": 0.55, "max": 60.38, "min": 56.71},
    (80.0, "rigid"): {"mean": 58.68, "std": 0.51, "max": 60.53, "min": 57.20},
    (80.0, "rigid-flexible"): {"mean": 58.69, "std": 0.45, "max": 60.22, "min": 57.41},
}

# (speed km/h, model) -> {"low": Hz, "mid": Hz, "extra": [Hz, ...]}
SPECTRAL_PEAKS: dict[tuple[float, str], dict] = {
    (20.0, "rigid"): {"low": 0.27, "mid": 9.47, "extra": []},
    (20.0, "rigid-flexible"): {"low": 0.27, "mid": 9.47, "extra": []},
    (40.0, "rigid"): {"low": 0.61, "mid": 9.19, "extra": [13.90]},
    (40.0, "rigid-flexible"): {"low": 0.61, "mid": 9.19, "extra": [13.92]},
    (60.0, "rigid"): {"low": 0.84, "mid": 9.19, "extra": []},
    (60.0, "rigid-flexible"): {"low": 0.84, "mid": 9.19, "extra": []},
    (80.0, "rigid"): {"low": 1.19, "mid": 9.05, "extra": []},
    (80.0, "rigid-flexible"): {"low": 1.14, "mid": 9.20, "extra": []},
}

LOW_AMPLITUDE = {
    (20.0, "rigid"): 0.21, (20.0, "rigid-flexible"): 0.19,
    (40.0, "rigid"): 0.16, (40.0, "rigid-flexible"): 0.14,
    (60.0, "rigid"): 0.15, (60.0, "rigid-flexible"): 0.11,
    (80.0, "rigid"): 0.12, (80.0, "rigid-flexible"): 0.11,
}
MID_AMPLITUDE = {
    (20.0, "rigid"): 0.11, (20.0, "rigid-flexible"): 0.11,
    (40.0, "rigid"): None, (40.0, "rigid-flexible"): None,
    (60.0, "rigid"): 0.11, (60.0, "rigid-flexible"): 0.17,
    (80.0, "rigid"): 0.06, (80.0, "rigid-flexible"): 0.05,
}


def contact_force(speed_kmh: float, model: str) -> dict[str, float] | None:
    """The paper's Tables 4-7 entry, or None where it has none."""
    return CONTACT_FORCE.get((float(speed_kmh), model))


def spectral_peaks(speed_kmh: float, model: str) -> dict | None:
    """The paper's peak frequencies (Figs. 18-21), or None where it has none."""
    return SPECTRAL_PEAKS.get((float(speed_kmh), model))
