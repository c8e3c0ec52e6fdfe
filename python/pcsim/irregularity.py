"""Track-beam irregularity: spectra, random profiles, beam faces and per-tire inputs.

Model notes §2.6 and the paper's §2.4 (Eq. 27, Table 2).  Everything is SI inside: x in m,
spatial frequency n in cycles/m, profiles in m, one-sided displacement PSD G_d(n) in
m^3 (= m^2 per cycle/m), so that the variance over a band is the integral of G_d over n.

Pieces
------
* Spectra (:class:`RationalSpectrum` of Eq. 27, :class:`ISO8608Spectrum`,
  :class:`TabulatedSpectrum`, :class:`CallableSpectrum`), each callable on n with
  ``variance(n_min, n_max)``; presets :func:`table2_spectrum` and :func:`iso8608_spectrum`.
* Generators :func:`generate_harmonic` (harmonic superposition) and :func:`generate_ifft`
  (inverse FFT), both returning a :class:`SampledProfile` on a uniform grid, reproducible
  from an explicit seed.
* :func:`generate_faces`: left and right faces of one surface from a common alignment
  profile plus a width (difference) term.
* :func:`generate_track` with :class:`Tire` / :func:`monorail_tires`: one sampled profile per
  (surface, side), read by every tire on it at its own x; :class:`TrackInput` evaluates them.
* Deterministic parts: :func:`joint_irregularity`, :func:`span_deflection`.
* :func:`classify_iso8608`: ISO 8608 class of a measured or generated profile.

:meth:`SampledProfile.evaluate` is the reference for the C++ side: a cubic Hermite on the
uniform grid with central-difference slopes (Catmull-Rom), one-sided second-order slopes at
the two end samples; C¹, local (four samples per interval), exact at the samples.
"""

from __future__ import annotations

import functools
import math
import zlib
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, Mapping, Optional, Sequence, Tuple

import numpy as np
from scipy import fft as _fft
from scipy import integrate as _integrate
from scipy import interpolate as _interpolate

__all__ = [
    "Spectrum", "RationalSpectrum", "ISO8608Spectrum", "TabulatedSpectrum",
    "CallableSpectrum", "ScaledSpectrum", "TABLE2", "ALPHA_UNITS", "ISO8608_CLASSES",
    "ISO8608_N0", "table2_spectrum", "iso8608_spectrum", "user_spectrum",
    "SampledProfile", "generate_harmonic", "generate_ifft", "generate_faces",
    "face_correlation", "Tire", "monorail_tires", "TrackInput", "generate_track",
    "joint_irregularity", "span_deflection", "classify_iso8608", "ISO8608Classification",
    "DEFAULT_WIDTH_PSD_RATIO", "DEFAULT_SPAN_LENGTH",
]

UNITS = "m^3 (m^2 per cycle/m)"

# Eq. 27 parameters, paper Table 2: (alpha, beta, N) per surface.  The table prints no unit
# for alpha; see table2_spectrum for the reading.
TABLE2: Dict[str, Tuple[float, float, float]] = {
    "running": (0.0004, 0.31, 3.1),
    "guiding": (0.0007, 0.61, 2.9),
    "stabilizing": (0.0007, 0.5, 2.7),
}

# Factor from alpha's unit to m^2 per (cycle/m): alpha [unit/(cycle/m)] / (n^N + beta^N).
ALPHA_UNITS: Dict[str, float] = {"m2": 1.0, "cm2": 1e-4, "mm2": 1e-6}

# ISO 8608 road classes: reference spatial frequency n0 = 0.1 cycle/m and class values
# G_d(n0) in m^3, the geometric means of the class ranges (model notes §2.6), not the bounds.
ISO8608_N0 = 0.1
ISO8608_CLASSES: Dict[str, float] = {
    c: 16e-6 * 4.0 ** i for i, c in enumerate("ABCDEFGH")
}

# Assumed: ratio of the width-term PSD to the alignment PSD.  A precast beam is cast in a
# mould, so its width varies much less than its line; 0.1 in PSD (about 0.32 in rms) keeps the
# two faces clearly correlated (coefficient 0.95) without making them identical.
DEFAULT_WIDTH_PSD_RATIO = 0.1

# Assumed: typical span length of the Chongqing line, model notes §1 (20-22 m spans).
DEFAULT_SPAN_LENGTH = 22.0


# --------------------------------------------------------------------------- input checks

def _number(name: str, value: Any, *, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name}: expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name}: must be finite, got {value!r}")
    if positive and v <= 0:
        raise ValueError(f"{name}: must be positive, got {value!r}")
    if nonneg and v < 0:
        raise ValueError(f"{name}: must not be negative, got {value!r}")
    return v


def _freq_array(n: Any) -> np.ndarray:
    try:
        arr = np.asarray(n, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError("n: expected spatial frequencies in cycles/m") from None
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError("n: spatial frequencies must be finite and positive")
    return arr


def _as_rng(seed: Any) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, np.random.SeedSequence):
        return np.random.default_rng(seed)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed: expected a non-negative int, a numpy SeedSequence or a "
                         f"numpy.random.Generator, got {seed!r}")
    return np.random.default_rng(int(seed))


def _seed_root(seed: Any) -> int:
    """An int root for keyed child seeds; a Generator gives one draw from itself."""
    if isinstance(seed, np.random.Generator):
        return int(seed.integers(2**63))
    if isinstance(seed, np.random.SeedSequence):
        return int(seed.generate_state(2, np.uint64)[0])
    _as_rng(seed)  # validates
    return int(seed)


def _child_seed(root: int, *keys: str) -> np.random.SeedSequence:
    # Keyed by name (not by position) so that adding a surface leaves the others unchanged.
    return np.random.SeedSequence(root, spawn_key=tuple(zlib.crc32(k.encode()) for k in keys))


def _check_band(spectrum: "Spectrum", n_min: Any, n_max: Any) -> Tuple[float, float]:
    lo = _number("n_min", n_min, positive=True)
    hi = _number("n_max", n_max, positive=True)
    if lo >= hi:
        raise ValueError(f"n_min: must be below n_max, got n_min = {lo:g}, n_max = {hi:g}")
    spectrum._check_domain(lo, hi)
    return lo, hi


def _check_grid(length: Any, dx: Any, n_min: float, n_max: float) -> Tuple[float, float, int]:
    L = _number("length", length, positive=True)
    d = _number("dx", dx, positive=True)
    if d >= 0.5 / n_max:  # Nyquist
        raise ValueError(f"dx: must be below 1/(2 n_max) = {0.5 / n_max:g} m for "
                         f"n_max = {n_max:g} cycles/m, got {d:g}")
    if L < 1.0 / n_min:
        raise ValueError(f"length: must hold at least one wavelength of n_min, i.e. "
                         f">= {1.0 / n_min:g} m, got {L:g}")
    n_samples = int(math.ceil(L / d - 1e-9)) + 1  # covers [x0, x0 + length]
    return L, d, n_samples


# --------------------------------------------------------------------------- spectra

class Spectrum:
    """One-sided displacement PSD G_d(n) in m^3 of the spatial frequency n in cycles/m."""

    name: str = "spectrum"
    units: str = UNITS

    def __call__(self, n: Any) -> np.ndarray:
        return self._eval(_freq_array(n))

    def _eval(self, n: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _check_domain(self, n_min: float, n_max: float) -> None:
        """Raise ValueError if the spectrum is not defined on [n_min, n_max]."""

    def _breakpoints(self, n_min: float, n_max: float) -> Sequence[float]:
        return ()

    def variance(self, n_min: float, n_max: float) -> float:
        """Integral of G_d over [n_min, n_max] in m^2 (scipy quad in log n)."""
        lo, hi = _check_band(self, n_min, n_max)
        pts = [math.log(p) for p in self._breakpoints(lo, hi) if lo < p < hi]
        # In u = ln n the integrand G(e^u) e^u is smooth and O(1)-wide over decades.
        val, _ = _integrate.quad(lambda u: float(self._eval(np.exp(u))) * math.exp(u),
                                 math.log(lo), math.log(hi), points=pts or None,
                                 limit=200, epsabs=0.0, epsrel=1e-10)
        return float(val)

    def rms(self, n_min: float, n_max: float) -> float:
        """Root of :meth:`variance`, in m."""
        return math.sqrt(self.variance(n_min, n_max))


@dataclass(frozen=True)
class RationalSpectrum(Spectrum):
    """Eq. 27 of the paper: G_d(n) = alpha_SI / (n^N + beta^N).

    ``alpha`` is given in ``alpha_unit`` per (cycle/m): ``"m2"``, ``"cm2"`` or ``"mm2"``;
    there is no default: the unit is part of the data (model notes §2.6).  ``beta`` in
    cycles/m, exponent ``N`` dimensionless.
    """

    alpha: float
    beta: float
    N: float
    alpha_unit: str
    name: str = "rational"

    def __post_init__(self):
        _number("alpha", self.alpha, positive=True)
        _number("beta", self.beta, nonneg=True)
        _number("N", self.N, positive=True)
        if self.alpha_unit not in ALPHA_UNITS:
            raise ValueError(f"alpha_unit: expected one of {sorted(ALPHA_UNITS)}, "
                             f"got {self.alpha_unit!r}")

    @property
    def alpha_si(self) -> float:
        """alpha in m^2 per (cycle/m)."""
        return self.alpha * ALPHA_UNITS[self.alpha_unit]

    def _eval(self, n):
        return self.alpha_si / (n ** self.N + self.beta ** self.N)


@dataclass(frozen=True)
class ISO8608Spectrum(Spectrum):
    """ISO 8608: G_d(n) = gd_n0 (n / n0)^(-waviness), gd_n0 in m^3, n0 = 0.1 cycle/m."""

    gd_n0: float
    waviness: float = 2.0  # ISO 8608's standard waviness
    n0: float = ISO8608_N0
    name: str = "iso8608"

    def __post_init__(self):
        _number("gd_n0", self.gd_n0, positive=True)
        _number("waviness", self.waviness, nonneg=True)
        _number("n0", self.n0, positive=True)

    def _eval(self, n):
        return self.gd_n0 * (n / self.n0) ** (-self.waviness)

    def variance(self, n_min, n_max):
        lo, hi = _check_band(self, n_min, n_max)
        w, c = self.waviness, self.gd_n0 * self.n0 ** self.waviness
        if abs(w - 1.0) < 1e-12:
            return float(c * math.log(hi / lo))
        return float(c * (hi ** (1 - w) - lo ** (1 - w)) / (1 - w))


@dataclass(frozen=True)
class TabulatedSpectrum(Spectrum):
    """User table (n_i, G_i), interpolated linearly in (log n, log G).

    Defined on [n_1, n_last] only: no extrapolation (ValueError outside).
    """

    n: Tuple[float, ...]
    G: Tuple[float, ...]
    name: str = "table"

    def __post_init__(self):
        n = np.asarray(self.n, dtype=float)
        G = np.asarray(self.G, dtype=float)
        if n.ndim != 1 or n.size < 2:
            raise ValueError("n: a spectrum table needs at least 2 frequencies")
        if G.shape != n.shape:
            raise ValueError(f"G: expected {n.size} values like n, got shape {G.shape}")
        if not np.all(np.isfinite(n)) or np.any(n <= 0) or np.any(np.diff(n) <= 0):
            raise ValueError("n: table frequencies must be finite, positive and increasing")
        if not np.all(np.isfinite(G)) or np.any(G <= 0):
            raise ValueError("G: table PSD values must be finite and positive (log-log)")
        object.__setattr__(self, "n", tuple(n.tolist()))
        object.__setattr__(self, "G", tuple(G.tolist()))

    def _check_domain(self, n_min, n_max):
        if n_min < self.n[0] * (1 - 1e-12):
            raise ValueError(f"n_min: {n_min:g} is below the table's first frequency "
                             f"{self.n[0]:g}")
        if n_max > self.n[-1] * (1 + 1e-12):
            raise ValueError(f"n_max: {n_max:g} is above the table's last frequency "
                             f"{self.n[-1]:g}")

    def _breakpoints(self, n_min, n_max):
        return self.n

    def _eval(self, n):
        lo, hi = self.n[0] * (1 - 1e-12), self.n[-1] * (1 + 1e-12)
        if np.any(n < lo) or np.any(n > hi):
            raise ValueError(f"n: outside the table range [{self.n[0]:g}, {self.n[-1]:g}]")
        ln = np.log(np.clip(n, self.n[0], self.n[-1]))
        return np.exp(np.interp(ln, np.log(self.n), np.log(self.G)))


@dataclass(frozen=True)
class CallableSpectrum(Spectrum):
    """User function G(n) (vectorised or not), returning m^3 for n in cycles/m."""

    func: Callable[[Any], Any]
    name: str = "user"

    def __post_init__(self):
        if not callable(self.func):
            raise ValueError(f"func: expected a callable G(n), got {self.func!r}")

    def _eval(self, n):
        try:
            g = np.asarray(self.func(n), dtype=float)
            if g.shape != n.shape:
                raise ValueError
        except Exception:  # not vectorised: call per element
            g = np.array([float(self.func(float(v))) for v in n.ravel()]).reshape(n.shape)
        if not np.all(np.isfinite(g)) or np.any(g < 0):
            raise ValueError(f"func: the user spectrum returned negative or non-finite "
                             f"values for n in [{n.min():g}, {n.max():g}]")
        return g


@dataclass(frozen=True)
class ScaledSpectrum(Spectrum):
    """``factor`` times another spectrum (the width term's default spectrum)."""

    base: Spectrum
    factor: float
    name: str = "scaled"

    def __post_init__(self):
        if not isinstance(self.base, Spectrum):
            raise ValueError(f"base: expected a Spectrum, got {self.base!r}")
        _number("factor", self.factor, nonneg=True)

    def _check_domain(self, n_min, n_max):
        self.base._check_domain(n_min, n_max)

    def _breakpoints(self, n_min, n_max):
        return self.base._breakpoints(n_min, n_max)

    def _eval(self, n):
        return self.factor * self.base._eval(n)

    def variance(self, n_min, n_max):
        return self.factor * self.base.variance(n_min, n_max)


def table2_spectrum(surface: str, alpha_unit: str = "cm2") -> RationalSpectrum:
    """Eq. 27 with the paper's Table 2 parameters for ``surface``.

    ``surface``: ``"running"``, ``"guiding"`` or ``"stabilizing"``.  ``alpha_unit`` defaults
    to ``"cm2"``: the units decision of the model notes §2.6 (read in m^2, Table 2 gives
    45-75 mm rms, not credible for a precast concrete beam; read in cm^2 it gives 0.45-0.75 mm,
    consistent with the paper's small contact-force scatter).
    """
    if surface not in TABLE2:
        raise ValueError(f"surface: expected one of {sorted(TABLE2)}, got {surface!r}")
    a, b, N = TABLE2[surface]
    return RationalSpectrum(a, b, N, alpha_unit=alpha_unit, name=f"table2-{surface}")


def iso8608_spectrum(iso_class: str, waviness: float = 2.0) -> ISO8608Spectrum:
    """ISO 8608 class ``"A"`` ... ``"H"`` at its geometric-mean G_d(n0), any waviness."""
    if not isinstance(iso_class, str) or iso_class.upper() not in ISO8608_CLASSES:
        raise ValueError(f"iso_class: expected one of A-H, got {iso_class!r}")
    c = iso_class.upper()
    return ISO8608Spectrum(ISO8608_CLASSES[c], waviness=waviness, name=f"iso8608-{c}")


def user_spectrum(spec: Any, G: Any = None, name: str = "user") -> Spectrum:
    """A :class:`Spectrum` from a callable G(n), or from a table ``(n, G)``.

    ``user_spectrum(f)``, ``user_spectrum(n, G)`` or ``user_spectrum((n, G))``; a Spectrum is
    returned as is.
    """
    if isinstance(spec, Spectrum):
        return spec
    if G is None and callable(spec):
        return CallableSpectrum(spec, name=name)
    if G is None:
        try:
            spec, G = spec
        except (TypeError, ValueError):
            raise ValueError("spec: expected a callable G(n) or a table (n, G)") from None
    return TabulatedSpectrum(tuple(np.asarray(spec, float).ravel()),
                             tuple(np.asarray(G, float).ravel()), name=name)


# --------------------------------------------------------------------------- profiles

@dataclass(frozen=True, eq=False)
class SampledProfile:
    """Profile values (m) at x = x0 + i dx, i = 0 .. len(values) - 1.

    What the C++ side receives per surface: (x0, dx, values).  :meth:`evaluate` is the
    reference interpolation it must reproduce.
    """

    x0: float
    dx: float
    values: np.ndarray = field(repr=False)
    name: str = "profile"
    units: str = "m"

    def __post_init__(self):
        _number("x0", self.x0)
        _number("dx", self.dx, positive=True)
        v = np.array(self.values, dtype=np.float64)
        if v.ndim != 1 or v.size < 3:
            raise ValueError("values: expected a 1-D array of at least 3 samples")
        if not np.all(np.isfinite(v)):
            raise ValueError("values: must be finite")
        v.flags.writeable = False
        object.__setattr__(self, "values", v)

    @property
    def x(self) -> np.ndarray:
        return self.x0 + self.dx * np.arange(self.values.size)

    @property
    def x_end(self) -> float:
        return self.x0 + self.dx * (self.values.size - 1)

    @functools.cached_property
    def _spline(self):
        # Catmull-Rom slopes: central differences inside, one-sided 2nd order at the ends.
        slopes = np.gradient(self.values, self.dx, edge_order=2)
        return _interpolate.CubicHermiteSpline(self.x, self.values, slopes, extrapolate=False)

    def evaluate(self, x: Any, derivative: int = 0) -> np.ndarray:
        """Profile (or its ``derivative``-th x-derivative, 0-2) at ``x`` inside the grid.

        Cubic Hermite interpolation on the uniform grid with slopes
        ``numpy.gradient(values, dx, edge_order=2)``: C¹, exact at the samples.
        """
        if derivative not in (0, 1, 2):
            raise ValueError(f"derivative: expected 0, 1 or 2, got {derivative!r}")
        xa = np.asarray(x, dtype=np.float64)
        tol = 1e-9 * self.dx
        if not np.all(np.isfinite(xa)) or np.any(xa < self.x0 - tol) \
                or np.any(xa > self.x_end + tol):
            raise ValueError(f"x: must lie in the sampled range [{self.x0:g}, "
                             f"{self.x_end:g}] m")
        return self._spline(np.clip(xa, self.x0, self.x_end), derivative)

    def __add__(self, other: Any) -> "SampledProfile":
        if isinstance(other, SampledProfile):
            if other.x0 != self.x0 or other.dx != self.dx or other.values.size != self.values.size:
                raise ValueError("other: profiles to add must share the grid")
            other = other.values
        return SampledProfile(self.x0, self.dx, self.values + np.asarray(other), self.name)


def _bin_integrals(spectrum: Spectrum, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """∫_a^b G dn per bin, Simpson's rule (bins are narrow against G's variation)."""
    return (b - a) / 6.0 * (spectrum._eval(a) + 4.0 * spectrum._eval(0.5 * (a + b))
                            + spectrum._eval(b))


# Component chunk of the harmonic sum (bounds the memory to some 100 MB).
_HARMONIC_CHUNK = 4096


def _cis(cycles: np.ndarray) -> np.ndarray:
    # Reduced mod 1 before the multiplication by 2π: accurate phases far down the line.
    return np.exp(2j * np.pi * np.mod(cycles, 1.0))


def _harmonic_sum(amp: np.ndarray, freq: np.ndarray, phase: np.ndarray, x0: float,
                  dx: float, n_samples: int) -> np.ndarray:
    """Σ_k amp_k cos(2π freq_k x_j + phase_k) on x_j = x0 + j dx, j < n_samples.

    Exact factorisation, no recurrence: with j = i + m (b1 + q b2),
    exp(i 2π f x_j) = exp(i 2π f (x0 + i dx)) exp(i 2π f m dx b1) exp(i 2π f m q dx b2),
    three small phase tables, so the work is one pair of real matrix products per component
    chunk (BLAS) plus elementwise products; the trigonometric calls are few.
    """
    # Block length m ~ sqrt(n_samples) balances the m trigonometric calls per component
    # against the n_samples / m products; 64-512 measured fastest (BLAS block sizes).
    m = int(min(n_samples, min(512, max(64, round(math.sqrt(n_samples))))))
    n_blocks = -(-n_samples // m)
    q = int(math.ceil(math.sqrt(n_blocks)))
    b1, b2 = np.arange(q), np.arange(-(-n_blocks // q))
    i = np.arange(m)
    z = np.zeros((m, n_blocks))
    for c in range(0, freq.size, _HARMONIC_CHUNK):
        f = freq[c:c + _HARMONIC_CHUNK]
        inner = _cis(np.outer(x0 + i * dx, f))                                    # (m, K)
        start = amp[c:c + _HARMONIC_CHUNK] * np.exp(1j * phase[c:c + _HARMONIC_CHUNK])
        outer = np.empty((f.size, b2.size, q), dtype=complex)                     # (K, B2, q)
        np.multiply((start[:, None] * _cis(np.outer(f, m * q * dx * b2)))[:, :, None],
                    _cis(np.outer(f, m * dx * b1))[:, None, :], out=outer)
        outer = outer.reshape(f.size, -1)[:, :n_blocks]
        # Re(inner @ outer) as two real products (half the flops of a complex gemm), on
        # contiguous copies so that BLAS is not handed strided views.
        z += np.ascontiguousarray(inner.real) @ np.ascontiguousarray(outer.real)
        z -= np.ascontiguousarray(inner.imag) @ np.ascontiguousarray(outer.imag)
    return z.T.ravel()[:n_samples]


def generate_harmonic(spectrum: Spectrum, *, length: float, dx: float, n_min: float,
                      n_max: float, seed: Any, n_components: Optional[int] = None,
                      spacing: str = "linear", random_frequencies: bool = True,
                      x0: float = 0.0, name: Optional[str] = None) -> SampledProfile:
    """Harmonic superposition z(x) = Σ_k sqrt(2 G(n_k) Δn_k) cos(2π n_k x + φ_k).

    [n_min, n_max] is cut into ``n_components`` bins (``spacing`` ``"linear"`` or ``"log"``).
    φ_k are uniform on [0, 2π).  With ``random_frequencies`` (default) n_k is uniform inside
    its bin: the profile is not periodic and its expected PSD equals G across each bin and its
    expected variance the band integral of G exactly.  Without it n_k is the bin centre
    (periodic with period 1/Δn for linear bins).  Phases refer to absolute x, so x0 only
    moves the window.

    Default ``n_components``: ceil((n_max - n_min) * length), i.e. linear bins no wider than
    1/length, the spectral resolution of the profile itself (assumed: coarser bins leave
    resolvable gaps in the spectrum).  Cost ~ 4 n_samples x n_components flops in BLAS
    (about 4 s for 10 km at dx = 4 cm with 1e5 components on 2 cores; the default grows as
    length², use :func:`generate_ifft` or fewer components for very long lines); the random numbers are drawn in a fixed order (phases, then
    frequencies), so a seed gives the same profile bit for bit on the same platform.
    """
    spectrum = user_spectrum(spectrum)
    lo, hi = _check_band(spectrum, n_min, n_max)
    L, d, ns = _check_grid(length, dx, lo, hi)
    x0 = _number("x0", x0)
    if spacing not in ("linear", "log"):
        raise ValueError(f"spacing: expected 'linear' or 'log', got {spacing!r}")
    if n_components is None:
        n_components = int(math.ceil((hi - lo) * L))
    if isinstance(n_components, bool) or not isinstance(n_components, (int, np.integer)) \
            or n_components < 1:
        raise ValueError(f"n_components: expected a positive int, got {n_components!r}")
    rng = _as_rng(seed)
    edges = (np.linspace(lo, hi, n_components + 1) if spacing == "linear"
             else np.geomspace(lo, hi, n_components + 1))
    dn = np.diff(edges)
    phase = rng.uniform(0.0, 2.0 * np.pi, n_components)
    if random_frequencies:
        freq = edges[:-1] + dn * rng.random(n_components)
    else:
        freq = 0.5 * (edges[:-1] + edges[1:])
    amp = np.sqrt(2.0 * spectrum._eval(freq) * dn)
    z = _harmonic_sum(amp, freq, phase, x0, d, ns)
    return SampledProfile(x0, d, z, name or f"{spectrum.name}-harmonic")


def generate_ifft(spectrum: Spectrum, *, length: float, dx: float, n_min: float,
                  n_max: float, seed: Any, amplitudes: str = "deterministic",
                  x0: float = 0.0, name: Optional[str] = None) -> SampledProfile:
    """Inverse-FFT profile on the FFT grid n_k = k / P, P = n_fft dx.

    n_fft = ``scipy.fft.next_fast_len`` of the sample count, so the profile is periodic with
    period P >= length (the first ceil(length/dx) + 1 samples are returned).  Component k gets
    the power 2 ∫ G dn over its bin [n_k - 1/(2P), n_k + 1/(2P)] clipped to [n_min, n_max]
    (Simpson's rule), so the variance equals the band integral of G.

    ``amplitudes``: ``"deterministic"`` (default; fixed amplitudes, uniform random phases: the
    variance of every realisation over a period is exactly the band integral) or
    ``"gaussian"`` (complex Gaussian coefficients: a Gaussian process, amplitudes Rayleigh).
    """
    spectrum = user_spectrum(spectrum)
    lo, hi = _check_band(spectrum, n_min, n_max)
    L, d, ns = _check_grid(length, dx, lo, hi)
    x0 = _number("x0", x0)
    if amplitudes not in ("deterministic", "gaussian"):
        raise ValueError(f"amplitudes: expected 'deterministic' or 'gaussian', "
                         f"got {amplitudes!r}")
    rng = _as_rng(seed)
    n_fft = _fft.next_fast_len(ns, real=True)
    P = n_fft * d
    k = np.arange(int(math.floor(lo * P + 0.5)), int(math.ceil(hi * P - 0.5)) + 1)
    k = k[(k >= 1) & (k < (n_fft + 1) // 2)]  # no mean, no Nyquist bin
    a = np.clip((k - 0.5) / P, lo, hi)
    b = np.clip((k + 0.5) / P, lo, hi)
    keep = b > a
    k, a, b = k[keep], a[keep], b[keep]
    power = 2.0 * _bin_integrals(spectrum, a, b)   # amplitude^2 of each cosine
    if amplitudes == "deterministic":
        coef = 0.5 * np.sqrt(power) * np.exp(1j * rng.uniform(0.0, 2.0 * np.pi, k.size))
    else:
        g = rng.standard_normal((2, k.size))
        coef = 0.5 * np.sqrt(power / 2.0) * (g[0] + 1j * g[1])
    # irfft with norm="forward": z_j = Σ_k 2 Re(c_k exp(i 2π k j / n_fft)) over 0 < k < n_fft/2,
    # so c_k = (amplitude/2) exp(i φ_k);
    # the factor exp(i 2π n_k x0) makes the phases refer to absolute x (like the harmonic sum).
    spec = np.zeros(n_fft // 2 + 1, dtype=complex)
    spec[k] = coef * np.exp(2j * np.pi * np.mod(k / P * x0, 1.0))
    z = _fft.irfft(spec, n=n_fft, norm="forward")[:ns]
    return SampledProfile(x0, d, z, name or f"{spectrum.name}-ifft")


_GENERATORS = {"harmonic": generate_harmonic, "ifft": generate_ifft}


def _generate(method: str, spectrum, seed, **kw) -> SampledProfile:
    if method not in _GENERATORS:
        raise ValueError(f"method: expected one of {sorted(_GENERATORS)}, got {method!r}")
    return _GENERATORS[method](spectrum, seed=seed, **kw)


# --------------------------------------------------------------------------- beam faces

def generate_faces(alignment: Spectrum, *, length: float, dx: float, n_min: float,
                   n_max: float, seed: Any, width: Optional[Spectrum] = None,
                   width_psd_ratio: float = DEFAULT_WIDTH_PSD_RATIO, method: str = "ifft",
                   x0: float = 0.0, name: str = "surface",
                   **generator_options: Any) -> Tuple[SampledProfile, SampledProfile]:
    """Left and right faces of one surface: ``(left, right)``.

    Model: left = a(x) + w(x)/2, right = a(x) - w(x)/2, both in the same axis (y for the
    guiding and stabilizing faces, z for the two running-tire tracks).  a is the common
    alignment profile with spectrum ``alignment``; w is the width (gauge, for the running
    surface cross-level) variation, independent of a, with spectrum ``width`` or, by default,
    ``width_psd_ratio`` x ``alignment`` (see :data:`DEFAULT_WIDTH_PSD_RATIO`).
    Each face then has the PSD G_a + G_w/4 and the two faces the correlation coefficient
    :func:`face_correlation`.  a and w come from independent keyed child seeds of ``seed``.
    """
    alignment = user_spectrum(alignment)
    if width is None:
        r = _number("width_psd_ratio", width_psd_ratio, nonneg=True)
        width = ScaledSpectrum(alignment, r, name=f"{alignment.name}-width")
    width = user_spectrum(width)
    root = _seed_root(seed)
    grid = dict(length=length, dx=dx, n_min=n_min, n_max=n_max, x0=x0, **generator_options)
    a = _generate(method, alignment, _child_seed(root, name, "alignment"), **grid)
    if isinstance(width, ScaledSpectrum) and width.factor == 0.0:
        w = np.zeros_like(a.values)
    else:
        w = _generate(method, width, _child_seed(root, name, "width"), **grid).values
    return (SampledProfile(a.x0, a.dx, a.values + 0.5 * w, f"{name}-left"),
            SampledProfile(a.x0, a.dx, a.values - 0.5 * w, f"{name}-right"))


def face_correlation(alignment: Spectrum, n_min: float, n_max: float,
                     width: Optional[Spectrum] = None,
                     width_psd_ratio: float = DEFAULT_WIDTH_PSD_RATIO) -> float:
    """Correlation coefficient of the two faces of :func:`generate_faces` over the band:
    (V_a - V_w/4) / (V_a + V_w/4), V the band integrals of the alignment and width PSDs."""
    alignment = user_spectrum(alignment)
    va = alignment.variance(n_min, n_max)
    if width is None:
        vw = _number("width_psd_ratio", width_psd_ratio, nonneg=True) * va
    else:
        vw = user_spectrum(width).variance(n_min, n_max)
    return (va - vw / 4.0) / (va + vw / 4.0)


# --------------------------------------------------------------------------- tires, track

@dataclass(frozen=True)
class Tire:
    """One tire: its x offset (m) from the car reference (positive ahead, in the direction of
    travel), the surface it runs on and the side (``"left"``/``"right"``)."""

    name: str
    x: float
    surface: str
    side: str

    def __post_init__(self):
        _number("x", self.x)
        if self.side not in ("left", "right"):
            raise ValueError(f"side: expected 'left' or 'right', got {self.side!r}")
        if not isinstance(self.surface, str) or not self.surface:
            raise ValueError(f"surface: expected a surface name, got {self.surface!r}")


def monorail_tires(bogie_distance: float = 9.6, running_axle_distance: float = 1.5,
                   guide_axle_distance: float = 2.5) -> Tuple[Tire, ...]:
    """The 20 tires of one car, x from the car centre.

    Defaults: model notes §2.5 / paper Table 3 (bogie distance 9600 mm, running-axle distance
    1500 mm, guide-wheel axle distance 2500 mm).  Per bogie: 2 running axles with a left and a
    right tire, 2 guide-wheel axles with a tire on each beam side, and 2 stabilizing tires at
    the bogie centre (assumed: one stabilizing wheel per side at mid-bogie, the usual
    straddle-bogie arrangement).
    """
    b = _number("bogie_distance", bogie_distance, nonneg=True)
    ra = _number("running_axle_distance", running_axle_distance, nonneg=True)
    ga = _number("guide_axle_distance", guide_axle_distance, nonneg=True)
    tires = []
    for bogie, xb in (("front", 0.5 * b), ("rear", -0.5 * b)):
        for surface, dist, axles in (("running", ra, ("front", "rear")),
                                     ("guiding", ga, ("front", "rear"))):
            for axle, sgn in zip(axles, (1.0, -1.0)):
                for side in ("left", "right"):
                    tires.append(Tire(f"{bogie}-{surface}-{axle}-{side}",
                                      xb + sgn * 0.5 * dist, surface, side))
        for side in ("left", "right"):
            tires.append(Tire(f"{bogie}-stabilizing-{side}", xb, "stabilizing", side))
    return tuple(tires)


@dataclass(frozen=True, eq=False)
class TrackInput:
    """Sampled profiles per (surface, side) and the tires reading them.

    A tire at offset ξ sees profile(s + ξ) when the car reference is at s: the time delay
    between tires follows from the geometry alone.
    """

    profiles: Mapping[Tuple[str, str], SampledProfile]
    tires: Tuple[Tire, ...]

    def profile(self, surface: str, side: str) -> SampledProfile:
        try:
            return self.profiles[(surface, side)]
        except KeyError:
            raise ValueError(f"surface: no profile for ({surface!r}, {side!r})") from None

    def tire_input(self, tire: Any, s: Any, derivative: int = 0) -> np.ndarray:
        """Input of one tire (a :class:`Tire` or its name) at car positions ``s``."""
        if not isinstance(tire, Tire):
            found = [t for t in self.tires if t.name == tire]
            if not found:
                raise ValueError(f"tire: unknown tire {tire!r}")
            tire = found[0]
        s = np.asarray(s, dtype=float)
        return self.profile(tire.surface, tire.side).evaluate(s + tire.x, derivative)

    def evaluate(self, s: Any, derivative: int = 0) -> np.ndarray:
        """Inputs of all tires at car positions ``s``: shape (n_tires,) + shape(s)."""
        return np.stack([self.tire_input(t, s, derivative) for t in self.tires])


def generate_track(spectra: Mapping[str, Any], tires: Sequence[Tire], *, travel: float,
                   dx: float, n_min: float, n_max: float, seed: Any, s0: float = 0.0,
                   method: str = "ifft", width_psd_ratio: float = DEFAULT_WIDTH_PSD_RATIO,
                   width_spectra: Optional[Mapping[str, Any]] = None,
                   extra: Optional[Mapping[str, Callable[[np.ndarray], Any]]] = None,
                   **generator_options: Any) -> TrackInput:
    """One sampled profile per (surface, side) used by ``tires``, for car positions
    s in [s0, s0 + travel].

    ``spectra``: surface name -> spectrum (alignment of that surface; e.g.
    ``{s: table2_spectrum(s) for s in TABLE2}``).  Faces from :func:`generate_faces`; the
    surfaces are independent of each other (assumed: the paper fits a separate spectrum per
    surface and gives no cross-spectra).  ``width_spectra`` overrides the width term per
    surface.  ``extra``: surface -> f(x) in m added to both faces (e.g. a
    :func:`joint_irregularity` partial).  Each grid covers every tire of the surface over the
    whole travel.
    """
    if not isinstance(spectra, Mapping) or not spectra:
        raise ValueError("spectra: expected a mapping surface -> spectrum")
    tires = tuple(tires)
    if not tires or not all(isinstance(t, Tire) for t in tires):
        raise ValueError("tires: expected a non-empty sequence of Tire")
    travel = _number("travel", travel, positive=True)
    s0 = _number("s0", s0)
    width_spectra = dict(width_spectra or {})
    extra = dict(extra or {})
    for key in list(width_spectra) + list(extra):
        if key not in spectra:
            raise ValueError(f"width_spectra/extra: unknown surface {key!r}")
    root = _seed_root(seed)
    profiles: Dict[Tuple[str, str], SampledProfile] = {}
    for surface in sorted({t.surface for t in tires}):
        if surface not in spectra:
            raise ValueError(f"spectra: no spectrum for surface {surface!r} used by the tires")
        xs = [t.x for t in tires if t.surface == surface]
        x_lo, length = s0 + min(xs), travel + max(xs) - min(xs)
        left, right = generate_faces(
            spectra[surface], length=length, dx=dx, n_min=n_min, n_max=n_max,
            seed=_seed_root(_child_seed(root, surface)), width=width_spectra.get(surface),
            width_psd_ratio=width_psd_ratio, method=method, x0=x_lo, name=surface,
            **generator_options)
        if surface in extra:
            det = np.asarray(extra[surface](left.x), dtype=float)
            left, right = left + det, right + det
        profiles[(surface, "left")], profiles[(surface, "right")] = left, right
    return TrackInput(profiles, tires)


# --------------------------------------------------------------------------- deterministic

def _span_coordinate(x: Any, spacing: Any, first_joint: Any):
    p = _number("spacing", spacing, positive=True)
    x1 = _number("first_joint", first_joint)
    xa = np.asarray(x, dtype=float)
    if not np.all(np.isfinite(xa)):
        raise ValueError("x: must be finite")
    u = (xa - x1) / p
    k = np.floor(u)
    return xa, p, u - k, k  # position within the span in [0, 1), span index


def joint_irregularity(x: Any, *, step: float = 0.0, sag: float = 0.0, width: float = 0.5,
                       spacing: float = DEFAULT_SPAN_LENGTH,
                       first_joint: float = 0.0) -> np.ndarray:
    """Deterministic irregularity at the span joints x_j = first_joint + j spacing, in m.

    * ``step``: height difference between neighbouring spans at a joint; spans are alternately
      +step/2 and -step/2 (span 0, starting at ``first_joint``, is +step/2; bounded, no
      staircase), joined by a half-cosine ramp of length
      ``width`` centred on the joint (C¹).
    * ``sag``: a dip of depth ``sag`` at every joint, 0.5 sag (1 + cos(2π (x - x_j)/width))
      over |x - x_j| < width/2 (C¹).
    ``spacing`` default: assumed typical span length of the Chongqing line, model notes §1;
    ``width`` default 0.5 m: assumed (a joint gap plus the beam-end rounding, a tire's contact
    length order).  Signs: positive = profile up (toward the tire for the running surface).
    """
    step = _number("step", step)
    sag = _number("sag", sag, nonneg=True)
    w = _number("width", width, positive=True)
    xa, p, frac, k = _span_coordinate(x, spacing, first_joint)
    if w >= p:
        raise ValueError(f"width: must be below spacing {p:g} m, got {w:g}")
    # Signed distance to the nearest joint, and the index of the span on the joint's right.
    d = np.where(frac < 0.5, frac, frac - 1.0) * p
    k_right = np.where(frac < 0.5, k, k + 1.0)
    level_right = 0.5 * step * (1.0 - 2.0 * np.mod(k_right, 2.0))   # +step/2, -step/2, ...
    t = np.clip(d / w + 0.5, 0.0, 1.0)                              # 0 -> 1 across the ramp
    ramp = 0.5 * (1.0 - np.cos(np.pi * t))
    z = -level_right + 2.0 * level_right * ramp
    inside = np.abs(d) < 0.5 * w
    z = z - np.where(inside, 0.5 * sag * (1.0 + np.cos(2.0 * np.pi * d / w)), 0.0)
    return z


def span_deflection(x: Any, amplitude: float, *, spacing: float = DEFAULT_SPAN_LENGTH,
                    first_joint: float = 0.0) -> np.ndarray:
    """Span-periodic deflection: -amplitude sin(π ξ / spacing) in each span (ξ from the span
    start), i.e. a half-sine sag of ``amplitude`` m at mid-span (negative amplitude: camber),
    zero at the joints.  Continuous, slope kink at the joints like a chain of simply
    supported spans.  ``spacing`` default: see :func:`joint_irregularity`."""
    a = _number("amplitude", amplitude)
    _, _, frac, _ = _span_coordinate(x, spacing, first_joint)
    return -a * np.sin(np.pi * frac)


# --------------------------------------------------------------------------- ISO 8608 class

@dataclass(frozen=True)
class ISO8608Classification:
    iso_class: str
    gd_n0: float          # fitted G_d(n0), m^3
    waviness: float
    band: Tuple[float, float]
    n_bins: int


# Class bounds: geometric means between neighbouring class values (factor 2 either side);
# A starts at 0, H is open above.
_ISO_BOUNDS = np.array([ISO8608_CLASSES[c] * 2.0 for c in "ABCDEFG"])


def classify_iso8608(x: Any, z: Any, waviness: float = 2.0,
                     band: Tuple[float, float] = (0.011, 2.83),
                     nperseg: Optional[int] = None) -> ISO8608Classification:
    """ISO 8608 class of the uniformly sampled profile z(x) (m).

    Welch PSD (Hann window, 50 % overlap, ``nperseg`` samples per segment, default the largest
    power of two <= n/8, i.e. at least 15 segments), then G_d(n0) as the mean of
    G_welch(n_i) (n_i/n0)^waviness over the Welch bins in ``band``: unbiased wherever the Welch
    estimate is (a fit in log G would be biased by E[ln chi²]).  Bins closer than 4 Welch
    resolutions to 0 are skipped (Hann leakage from the segment mean).  Default band: ISO
    8608's evaluation range 0.011-2.83 cycles/m, cut to what the record resolves.
    """
    x = np.asarray(x, dtype=float)
    z = np.asarray(z, dtype=float)
    if x.ndim != 1 or x.size < 16:
        raise ValueError("x: expected a 1-D array of at least 16 positions")
    if z.shape != x.shape or not np.all(np.isfinite(z)):
        raise ValueError(f"z: expected {x.size} finite values like x")
    dxs = np.diff(x)
    if not np.all(np.isfinite(x)) or np.any(dxs <= 0) or np.ptp(dxs) > 1e-6 * dxs.mean():
        raise ValueError("x: must be uniformly spaced and increasing")
    w = _number("waviness", waviness, nonneg=True)
    try:
        lo, hi = (float(b) for b in band)
    except (TypeError, ValueError):
        raise ValueError(f"band: expected (n_low, n_high), got {band!r}") from None
    if not (0 < lo < hi):
        raise ValueError(f"band: need 0 < n_low < n_high, got {band!r}")
    if nperseg is None:
        nperseg = 2 ** int(math.floor(math.log2(max(x.size // 8, 8))))
    if isinstance(nperseg, bool) or not isinstance(nperseg, (int, np.integer)) \
            or not 8 <= nperseg <= x.size:
        raise ValueError(f"nperseg: expected an int in [8, {x.size}], got {nperseg!r}")
    d = float(dxs.mean())
    from scipy import signal as _signal  # here: its import costs 0.6 s that a run never needs

    f, P = _signal.welch(z, fs=1.0 / d, window="hann", nperseg=nperseg,
                         noverlap=nperseg // 2, detrend="constant", scaling="density")
    sel = (f >= lo) & (f <= hi) & (f >= 4.0 / (nperseg * d))
    if np.count_nonzero(sel) < 3:
        raise ValueError(f"band: the record (length {x.size * d:g} m, dx {d:g} m) resolves "
                         f"fewer than 3 Welch bins in {band!r} cycles/m")
    gd = float(np.mean(P[sel] * (f[sel] / ISO8608_N0) ** w))
    cls = "ABCDEFGH"[int(np.searchsorted(_ISO_BOUNDS, gd, side="right"))]
    return ISO8608Classification(cls, gd, w, (float(f[sel][0]), float(f[sel][-1])),
                                 int(np.count_nonzero(sel)))
