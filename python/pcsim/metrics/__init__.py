"""Post-processing metrics (numpy/scipy only: usable on simulated and measured data).

Each function takes plain arrays ``(t, x)``, or a simulation result / results
file and the name of a signal (see :func:`series`).
"""

from .contact import contact_force_statistics, lowpass
from .series import cut_window, series, window_bounds
from .paired import paired_difference
from .quality import acceptance, collection_quality, evaluation_section, loss_intervals
from .spectra import (Peak, Spectrum, amplitude_spectrum, find_spectral_peaks, interpolate_peak,
                      welch_psd)

__all__ = [
    "Peak",
    "acceptance",
    "collection_quality",
    "evaluation_section",
    "interpolate_peak",
    "loss_intervals",
    "paired_difference",
    "Spectrum",
    "amplitude_spectrum",
    "contact_force_statistics",
    "cut_window",
    "find_spectral_peaks",
    "lowpass",
    "series",
    "welch_psd",
    "window_bounds",
]
