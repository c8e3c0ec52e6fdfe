"""Spectra of a sampled signal and their main peaks.

Plain numpy arrays ``(t, x)`` in (or a simulation result / results file and
the signal's name, see :mod:`pcsim.metrics.series`), so simulated and measured
signals go through the same code.  Built on ``scipy.fft.rfft``,
``scipy.signal.welch`` and ``scipy.signal.find_peaks``.

Conventions, stated once:

* **Detrending** (``detrend``): ``"constant"`` removes the mean, ``"linear"``
  a least-squares straight line, ``"none"`` nothing; applied to the whole
  record (amplitude spectrum) or to each segment (Welch).
* **Windowing** (``window``): any name ``scipy.signal.get_window`` knows
  (``"hann"``, ``"boxcar"``, ``"flattop"``, ...), DFT-even (periodic).
* **Amplitude spectrum**: single-sided and corrected for the window's coherent
  gain, so a sine ``A sin(2 pi f t)`` whose frequency falls on a frequency bin
  shows the value ``A`` at that bin (in the signal's unit).  Off-bin sines read
  lower by the window's scalloping loss (Hann: up to 15 %, flat-top: < 0.1 %).
* **PSD** (Welch): single-sided, in unit^2/Hz, so integrating it over
  frequency gives the mean square of the (detrended, windowed) signal; white
  noise of variance s^2 sampled at fs reads s^2 / (fs / 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import fft as _fft
from scipy import signal as _signal

from .contact import _check_series
from .series import cut_window, resolve_series

__all__ = ["Peak", "Spectrum", "amplitude_spectrum", "find_spectral_peaks", "interpolate_peak",
           "welch_psd"]

# One resonance, one peak: a local maximum counts as a resonance of its own only where
# the spectrum between it and any higher peak falls below its half-power level
# (1/sqrt(2) of its amplitude, the -3 dB points that bound a resonance), i.e. where its
# prominence is at least (1 - 1/sqrt(2)) of its amplitude.  Smaller bumps are ripple
# (leakage, the finite record) on the flank of one resonance.
HALF_POWER_PROMINENCE = 1.0 - 1.0 / math.sqrt(2.0)

DETRENDS = ("none", "constant", "linear")
# Relative spread of the sampling intervals still treated as uniform (as for the low-pass).
_UNIFORM_RTOL = 1e-6


@dataclass(frozen=True)
class Spectrum:
    """A single-sided spectrum: ``frequency`` in Hz and ``value`` per frequency.

    ``kind`` is ``"amplitude"`` (value in the signal's unit) or ``"psd"``
    (unit^2/Hz); ``resolution_hz`` the bin spacing; ``n_samples`` and
    ``duration_s`` describe the record analysed; ``window``, ``detrend`` and
    (Welch) ``segment_samples``, ``overlap`` and ``n_segments`` how.
    """

    frequency: np.ndarray
    value: np.ndarray
    kind: str
    resolution_hz: float
    fs: float
    n_samples: int
    duration_s: float
    window: str
    detrend: str
    segment_samples: int = 0
    overlap: float = 0.0
    n_segments: int = 1

    def band(self, fmin: float | None = None, fmax: float | None = None) -> Spectrum:
        """The part with ``fmin <= f <= fmax`` (either bound may be None)."""
        keep = np.ones(self.frequency.size, dtype=bool)
        if fmin is not None:
            keep &= self.frequency >= fmin
        if fmax is not None:
            keep &= self.frequency <= fmax
        return Spectrum(**{**self.__dict__, "frequency": self.frequency[keep],
                           "value": self.value[keep]})

    def describe(self) -> str:
        """One line saying how the spectrum was computed (for reports)."""
        if self.kind == "psd":
            return (f"Welch PSD: {self.n_segments} segment(s) of {self.segment_samples} "
                    f"samples ({self.segment_samples / self.fs:g} s), {self.overlap:.0%} overlap, "
                    f"{self.window} window, detrend {self.detrend} per segment, "
                    f"resolution {self.resolution_hz:.3g} Hz")
        return (f"amplitude spectrum (rfft): {self.n_samples} samples ({self.duration_s:g} s), "
                f"{self.window} window (coherent-gain corrected), detrend {self.detrend}, "
                f"resolution {self.resolution_hz:.3g} Hz")


@dataclass(frozen=True)
class Peak:
    """One spectral peak: ``frequency`` in Hz, ``value`` (amplitude or PSD) and the
    ``prominence`` scipy.signal.find_peaks measured, in the same unit as ``value``.

    ``frequency`` and ``value`` are interpolated between the bins (see
    :func:`interpolate_peak`); ``bin_frequency`` / ``bin_value`` are those of the
    highest bin itself."""

    frequency: float
    value: float
    prominence: float
    bin_frequency: float = math.nan
    bin_value: float = math.nan


def _uniform(t: np.ndarray, x: np.ndarray, window: tuple[float, float] | None
             ) -> tuple[np.ndarray, float]:
    t, x = cut_window(t, x, window)
    dt = np.diff(t)
    if np.ptp(dt) > _UNIFORM_RTOL * np.mean(dt):
        raise ValueError("t: spectra need uniformly sampled data")
    return x, 1.0 / float(np.mean(dt))


def _check_options(detrend: str, window: str) -> None:
    if detrend not in DETRENDS:
        raise ValueError(f"detrend: must be one of {', '.join(DETRENDS)}, got {detrend!r}")
    try:
        _signal.get_window(window, 8)
    except (ValueError, TypeError):
        raise ValueError(f"window: scipy.signal.get_window does not know {window!r}") from None


def amplitude_spectrum(t: Any, x: Any, *, window: tuple[float, float] | None = None,
                       detrend: str = "linear", taper: str = "hann") -> Spectrum:
    """Single-sided amplitude spectrum of a uniformly sampled signal.

    Parameters
    ----------
    t, x : sample times in s (uniform) and the signal; or a result and a signal name.
    window : ``(t_start, t_end)`` in s to analyse; ``None`` = the whole record.
    detrend : ``"linear"`` (default), ``"constant"`` or ``"none"``.
    taper : the data window (``scipy.signal.get_window`` name), default Hann.

    The value at bin k is ``c_k |X_k| / sum(w)`` with ``X = rfft(w * x_detrended)``
    and ``c_k = 2`` except at 0 Hz and at the Nyquist bin (``c_k = 1``): the
    amplitude of a sine on a bin, the mean at 0 Hz.  Resolution ``fs / n``.
    """
    t, x = _check_series(*resolve_series(t, x))
    _check_options(detrend, taper)
    x, fs = _uniform(t, x, window)
    n = x.size
    if detrend != "none":
        x = _signal.detrend(x, type=detrend)
    w = _signal.get_window(taper, n, fftbins=True)
    spec = np.abs(_fft.rfft(w * x)) / np.sum(w)
    spec[1:] *= 2.0
    if n % 2 == 0:
        spec[-1] /= 2.0  # the Nyquist bin has no mirror image
    freq = _fft.rfftfreq(n, d=1.0 / fs)
    return Spectrum(frequency=freq, value=spec, kind="amplitude", resolution_hz=fs / n,
                    fs=fs, n_samples=n, duration_s=n / fs, window=taper, detrend=detrend)


def welch_psd(t: Any, x: Any, *, window: tuple[float, float] | None = None,
              segment_s: float | None = None, overlap: float = 0.5,
              detrend: str = "constant", taper: str = "hann") -> Spectrum:
    """Single-sided power spectral density by Welch's method (``scipy.signal.welch``).

    Parameters
    ----------
    t, x : as for :func:`amplitude_spectrum`.
    window : ``(t_start, t_end)`` in s to analyse; ``None`` = the whole record.
    segment_s : segment length in s; ``None`` = a quarter of the record.  A
        segment longer than the record is cut to the record.
    overlap : fraction of a segment shared with the next, 0 <= overlap < 1.
    detrend : per segment, ``"constant"`` (default), ``"linear"`` or ``"none"``.
    taper : the data window of each segment, default Hann.

    Units: unit^2/Hz (``scaling="density"``); resolution ``fs / segment_samples``.
    """
    t, x = _check_series(*resolve_series(t, x))
    _check_options(detrend, taper)
    if isinstance(overlap, bool) or not isinstance(overlap, (int, float)) \
            or not 0.0 <= overlap < 1.0:
        raise ValueError(f"overlap: must be a number with 0 <= overlap < 1, got {overlap!r}")
    x, fs = _uniform(t, x, window)
    n = x.size
    if segment_s is None:
        nperseg = max(2, n // 4)
    else:
        if isinstance(segment_s, bool) or not isinstance(segment_s, (int, float)) \
                or not math.isfinite(segment_s) or segment_s <= 0:
            raise ValueError(f"segment_s: must be a positive number, got {segment_s!r}")
        nperseg = min(n, max(2, int(round(segment_s * fs))))
    noverlap = int(math.floor(overlap * nperseg))
    if noverlap >= nperseg:
        noverlap = nperseg - 1
    freq, psd = _signal.welch(x, fs=fs, window=taper, nperseg=nperseg, noverlap=noverlap,
                              detrend=False if detrend == "none" else detrend,
                              scaling="density", return_onesided=True)
    n_segments = 1 + (n - nperseg) // (nperseg - noverlap)
    return Spectrum(frequency=freq, value=psd, kind="psd", resolution_hz=fs / nperseg,
                    fs=fs, n_samples=n, duration_s=n / fs, window=taper, detrend=detrend,
                    segment_samples=nperseg, overlap=noverlap / nperseg,
                    n_segments=n_segments)


def interpolate_peak(spectrum: Spectrum, i: int) -> tuple[float, float]:
    """Frequency and value of the peak at bin ``i``, interpolated between the bins.

    Hann taper: Grandke's ratio formula, exact for one sinusoid: with ``a`` the ratio
    of the larger neighbour's amplitude to the peak bin's, the sine lies
    ``delta = (2 a - 1) / (a + 1)`` bins towards that neighbour (from the Hann kernel
    ``W(delta) = sinc(delta) / (1 - delta^2)``), and its amplitude is the bin's divided
    by ``W(delta)`` (the scalloping loss undone).  Other tapers: a parabola through the
    logarithms of the three bins (Gaussian interpolation).  PSD values are interpolated
    on their square root (an amplitude) and squared back.  Edge bins are returned as
    they are.
    """
    f, v = spectrum.frequency, spectrum.value
    if i <= 0 or i >= v.size - 1 or v[i] <= 0:
        return float(f[i]), float(v[i])
    mag = np.sqrt(v[i - 1:i + 2]) if spectrum.kind == "psd" else v[i - 1:i + 2]
    df = float(f[i + 1] - f[i])
    if spectrum.window == "hann":
        side = 1 if mag[2] >= mag[0] else -1
        a = float(mag[1 + side] / mag[1])
        delta = (2.0 * a - 1.0) / (a + 1.0)
        delta = min(max(delta, 0.0), 0.5)  # a sine sits nearer its highest bin
        amp = float(mag[1]) * (1.0 - delta ** 2) / float(np.sinc(delta))
        delta *= side
    else:
        if np.any(mag <= 0):
            return float(f[i]), float(v[i])
        l0, l1, l2 = np.log(mag)
        curv = l0 - 2.0 * l1 + l2
        if curv >= 0:
            return float(f[i]), float(v[i])
        delta = float(np.clip(0.5 * (l0 - l2) / curv, -0.5, 0.5))
        amp = float(np.exp(l1 - 0.25 * (l0 - l2) * delta))
    value = amp ** 2 if spectrum.kind == "psd" else amp
    return float(f[i] + delta * df), value


def find_spectral_peaks(spectrum: Spectrum, *, fmin: float | None = None,
                        fmax: float | None = None, prominence: float = 0.05,
                        n: int | None = None) -> list[Peak]:
    """The main peaks of a spectrum in ``fmin <= f <= fmax``, largest first.

    A peak is a local maximum (``scipy.signal.find_peaks``) whose prominence is
    at least ``prominence`` times the largest value in the band (a relative
    threshold, so the same setting suits any unit and level) and at least
    :data:`HALF_POWER_PROMINENCE` of its own value (one peak per resonance: bumps on
    the flank of a higher peak above its half-power level are not reported).  Its
    frequency and value are interpolated between the bins (:func:`interpolate_peak`).  Band edges
    count as peaks only where the spectrum actually falls off on both sides
    (find_peaks does not report edge samples).  At most ``n`` peaks
    (all for ``None``).  Returns an empty list for a band without any.
    """
    if not isinstance(spectrum, Spectrum):
        raise TypeError(f"spectrum: expected a Spectrum, got {type(spectrum).__name__}")
    if isinstance(prominence, bool) or not isinstance(prominence, (int, float)) \
            or not 0.0 < prominence <= 1.0:
        raise ValueError(f"prominence: must be a fraction 0 < p <= 1, got {prominence!r}")
    if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 1):
        raise ValueError(f"n: must be a positive integer or None, got {n!r}")
    if fmin is not None and fmax is not None and not fmin < fmax:
        raise ValueError(f"fmin, fmax: need fmin < fmax, got {fmin!r}, {fmax!r}")
    band = spectrum.band(fmin, fmax)
    if band.value.size < 3 or not np.any(band.value > 0):
        return []
    top = float(band.value.max())
    idx, props = _signal.find_peaks(band.value, prominence=prominence * top)
    # half power: 1/sqrt(2) of an amplitude, 1/2 of a PSD value
    own = HALF_POWER_PROMINENCE if band.kind == "amplitude" else 0.5
    peaks = []
    for i, p in zip(idx, props["prominences"]):
        if p < own * band.value[i]:
            continue
        fi, vi = interpolate_peak(band, int(i))
        peaks.append(Peak(fi, vi, float(p), float(band.frequency[i]), float(band.value[i])))
    peaks.sort(key=lambda p: p.value, reverse=True)
    return peaks if n is None else peaks[:n]
