"""Track-beam irregularity (model notes §2.6): spectra, generators, faces, tire inputs.

Statistical set-up shared by the PSD and variance checks
---------------------------------------------------------
Profiles of LENGTH = 1200 m at DX = 0.1 m over the band [N_MIN, N_MAX] = [0.05, 4] cycles/m,
SEEDS = 8 realisations per case.  Welch: Hann window, NPERSEG = 1600 samples (160 m, resolution
1/160 cycle/m = N_MIN/8), 50 % overlap, constant detrend, one-sided density with fs = 1/dx, i.e.
directly m^2 per (cycle/m): 14 segments per profile.

Band check: in each 1/3-octave band (edges N_MIN 2^(j/3), the last one cut at N_MAX) the
band-averaged Welch PSD, averaged over the seeds, divided by the band average of the target at
the same bins, must lie inside the two-sided 99.9 % chi-square interval
[chi2.ppf(0.0005, nu), chi2.ppf(0.9995, nu)] / nu.  nu is the equivalent number of degrees of
freedom of that average for a Gaussian process: 2 per (segment, bin, seed) reduced by the
correlation of overlapping segments and of neighbouring Hann bins, computed from the window
itself (welch_dof below; for long bands it is about 2 x segments x bins x seeds / 2.0).  The
deterministic-amplitude generators scatter less than a Gaussian process, so for them the band
is conservative.  Excluded: only the bins closer than 2 Welch resolutions (the Hann main-lobe
half width) to N_MIN and N_MAX, where the estimate averages the generated spectrum with the
zero outside the generated band and is biased low by construction.
"""

import functools
import math

import numpy as np
import pytest
from scipy import signal, stats

from pcsim import irregularity as irr

LENGTH, DX = 1200.0, 0.1
N_MIN, N_MAX = 0.05, 4.0
SEEDS = 8
NPERSEG = 1600
CONFIDENCE = 0.999


def user_table():
    # A spectrum with a bump at 0.5 cycle/m that no analytic preset has.
    n = np.geomspace(0.02, 5.0, 15)
    G = 2e-7 * (n / 0.1) ** -2.2 * (1.0 + 4.0 * np.exp(-np.log(n / 0.5) ** 2 / 0.08))
    return irr.user_spectrum(n, G, name="bump-table")


SPECTRA = {
    "running": irr.table2_spectrum("running"),
    "guiding": irr.table2_spectrum("guiding"),
    "stabilizing": irr.table2_spectrum("stabilizing"),
    "iso-C": irr.iso8608_spectrum("C"),
    "table": user_table(),
}
GENERATORS = {
    "harmonic": lambda sp, seed: irr.generate_harmonic(
        sp, length=LENGTH, dx=DX, n_min=N_MIN, n_max=N_MAX, seed=seed),
    "ifft": lambda sp, seed: irr.generate_ifft(
        sp, length=LENGTH, dx=DX, n_min=N_MIN, n_max=N_MAX, seed=seed),
    "ifft-gaussian": lambda sp, seed: irr.generate_ifft(
        sp, length=LENGTH, dx=DX, n_min=N_MIN, n_max=N_MAX, seed=seed, amplitudes="gaussian"),
}


@pytest.fixture(scope="module")
def realisations():
    cache = {}

    def get(spectrum_key, generator_key):
        key = (spectrum_key, generator_key)
        if key not in cache:
            cache[key] = [GENERATORS[generator_key](SPECTRA[spectrum_key], 1000 + s).values
                          for s in range(SEEDS)]
        return cache[key]

    return get


def welch(z):
    return signal.welch(z, fs=1.0 / DX, window="hann", nperseg=NPERSEG,
                        noverlap=NPERSEG // 2, detrend="constant", scaling="density")


@functools.lru_cache(maxsize=None)
def _overlap_spectral_correlation(n_samples):
    """|rho(d, m)|^2 for the segment offsets d of one record and all bin distances m.

    rho(d, m) = sum_j w_j w_{j+d} exp(-2 pi i m j / N) / sum w^2, the correlation of the Hann
    DFT coefficients of two segments d samples apart, m bins apart (white input): the DFT of
    the lagged window product.
    """
    w = signal.get_window("hann", NPERSEG)
    step = NPERSEG - NPERSEG // 2
    K = (n_samples - NPERSEG) // step + 1
    rows = []
    for s in range(K):
        d = s * step
        prod = np.zeros(NPERSEG)
        if d < NPERSEG:
            prod[: NPERSEG - d] = w[: NPERSEG - d] * w[d:]
        rows.append(np.abs(np.fft.fft(prod)) ** 2 / np.sum(w * w) ** 2)
    return K, np.array(rows)


def welch_dof(n_samples, n_bins, n_seeds):
    """Equivalent chi-square dof of a Welch estimate averaged over n_bins adjacent bins and
    n_seeds independent records, for a locally white Gaussian process.

    Cov(|Y_a(k)|^2, |Y_b(l)|^2) / Var = |rho(d_ab, k - l)|^2, so the relative variance of the
    average is sum over segment and bin pairs of |rho|^2 / (K B)^2 / seeds, and nu = 2 / it.
    """
    K, rho2 = _overlap_spectral_correlation(n_samples)
    m = np.arange(n_bins)
    pairs_m = np.where(m == 0, n_bins, 2 * (n_bins - m))        # bin pairs at distance m
    pairs_s = np.where(np.arange(K) == 0, K, 2 * (K - np.arange(K)))  # segment pairs
    total = pairs_s @ rho2[:, :n_bins] @ pairs_m
    rel_var = total / (K * n_bins) ** 2 / n_seeds
    return 2.0 / rel_var, K


def third_octave_bands():
    edges = N_MIN * 2.0 ** (np.arange(0, 40) / 3.0)
    edges = edges[edges < N_MAX * (1 - 1e-9)]
    return list(zip(edges, np.append(edges[1:], N_MAX)))


def test_welch_dof_against_white_noise_monte_carlo():
    """The dof formula predicts the scatter of band averages of Welch estimates: 400 white
    Gaussian records, bands of 1, 4 and 40 bins; the sample variance of 400 values is known
    to about +-7 % (chi-square with 399 dof), 25 % is the tolerance."""
    rng = np.random.default_rng(0)
    n = int(round(LENGTH / DX)) + 1
    P = np.array([welch(rng.standard_normal(n))[1] for _ in range(400)])
    for nb in (1, 4, 40):
        band = P[:, 100:100 + nb].mean(axis=1)
        rel_var = band.var(ddof=1) / band.mean() ** 2
        nu, _ = welch_dof(n, nb, 1)
        assert rel_var == pytest.approx(2.0 / nu, rel=0.25), (nb, rel_var, 2.0 / nu)
    # The naive count 2 x segments x bins would claim twice the dof for wide bands.
    assert welch_dof(n, 40, 1)[0] < 0.6 * 2 * 14 * 40


@pytest.mark.parametrize("generator", list(GENERATORS))
@pytest.mark.parametrize("spectrum", list(SPECTRA))
@pytest.mark.independent
def test_welch_psd_inside_chi_square_band(realisations, spectrum, generator):
    zs = realisations(spectrum, generator)
    f, _ = welch(zs[0])
    P = np.mean([welch(z)[1] for z in zs], axis=0)
    target = SPECTRA[spectrum](np.clip(f, N_MIN, N_MAX))
    guard = 2.0 / (NPERSEG * DX)  # Hann main-lobe half width
    valid = (f >= N_MIN + guard) & (f <= N_MAX - guard)
    failures, checked = [], 0
    for lo, hi in third_octave_bands():
        sel = valid & (f >= lo) & (f < hi)
        nb = int(np.count_nonzero(sel))
        if nb == 0:
            continue  # band entirely inside the excluded edge guard
        nu, _ = welch_dof(zs[0].size, nb, len(zs))
        ratio = P[sel].mean() / target[sel].mean()
        a, b = stats.chi2.ppf([(1 - CONFIDENCE) / 2, (1 + CONFIDENCE) / 2], nu) / nu
        checked += 1
        if not a <= ratio <= b:
            failures.append(f"[{lo:.3f}, {hi:.3f}) bins={nb} nu={nu:.0f} "
                            f"ratio={ratio:.3f} band=[{a:.3f}, {b:.3f}]")
    assert checked >= 18  # every 1/3-octave band of 0.05-4 cycles/m took part
    assert not failures, "\n".join(failures)


# A Gaussian-coefficient realisation's variance is itself random (up to 8 % rms per record here,
# ISO class C, whose power sits near N_MIN), so that generator gets more records: the standard
# error of the mean must stay below a third of the 5 % tolerance (checked, not assumed).
VARIANCE_SEEDS = {"harmonic": SEEDS, "ifft": SEEDS, "ifft-gaussian": 64}


@pytest.mark.parametrize("generator", list(GENERATORS))
@pytest.mark.parametrize("spectrum", list(SPECTRA))
@pytest.mark.independent
def test_variance_matches_band_integral(realisations, spectrum, generator):
    zs = realisations(spectrum, generator)
    zs = zs + [GENERATORS[generator](SPECTRA[spectrum], 2000 + s).values
               for s in range(VARIANCE_SEEDS[generator] - len(zs))]
    target = SPECTRA[spectrum].variance(N_MIN, N_MAX)
    # Mean square about 0 (the process mean), not about the sample mean.
    ratios = np.array([np.mean(z ** 2) for z in zs]) / target
    assert ratios.std(ddof=1) / math.sqrt(ratios.size) < 0.05 / 3
    assert abs(ratios.mean() - 1.0) < 0.05, ratios


@pytest.mark.independent
def test_table2_rms_in_the_cm2_reading():
    # Model notes §2.6: 0.45-0.75 mm rms in the cm^2 reading, 100x in the m^2 reading.
    for surface in irr.TABLE2:
        rms = irr.table2_spectrum(surface).rms(0.01, 10.0)
        assert 0.45e-3 <= rms <= 0.75e-3, (surface, rms)
        rms_m2 = irr.table2_spectrum(surface, alpha_unit="m2").rms(0.01, 10.0)
        assert rms_m2 == pytest.approx(100.0 * rms, rel=1e-9)
    assert irr.table2_spectrum("running").rms(0.01, 10.0) == pytest.approx(0.737e-3, rel=1e-3)


@pytest.mark.independent
def test_spectrum_values_and_variances_against_closed_forms():
    sp = irr.RationalSpectrum(0.0004, 0.31, 3.1, alpha_unit="cm2")
    assert sp(0.31) == pytest.approx(0.0004e-4 / (2 * 0.31 ** 3.1), rel=1e-14)
    iso = irr.iso8608_spectrum("D", waviness=2.5)
    assert iso(0.1) == pytest.approx(1024e-6, rel=1e-14)
    assert iso(0.2) == pytest.approx(1024e-6 * 2 ** -2.5, rel=1e-14)
    # Closed form for waviness 2 against the generic quad path of the base class.
    iso2 = irr.iso8608_spectrum("B")
    exact = 64e-6 * 0.1 ** 2 * (1 / 0.05 - 1 / 4.0)
    assert iso2.variance(0.05, 4.0) == pytest.approx(exact, rel=1e-12)
    assert irr.Spectrum.variance(iso2, 0.05, 4.0) == pytest.approx(exact, rel=1e-8)
    # Table: log-log interpolation is exact for a power law; callable = table = closed form.
    n = np.geomspace(0.01, 10, 5)
    tab = irr.user_spectrum((n, 3e-6 * n ** -2.0))
    fun = irr.user_spectrum(lambda v: 3e-6 * np.asarray(v) ** -2.0)
    assert tab(0.37) == pytest.approx(3e-6 * 0.37 ** -2, rel=1e-12)
    assert tab.variance(0.02, 5.0) == pytest.approx(3e-6 * (1 / 0.02 - 1 / 5.0), rel=1e-8)
    assert fun.variance(0.02, 5.0) == pytest.approx(3e-6 * (1 / 0.02 - 1 / 5.0), rel=1e-8)
    assert list(irr.ISO8608_CLASSES.values()) == pytest.approx(
        [16e-6, 64e-6, 256e-6, 1024e-6, 4096e-6, 16384e-6, 65536e-6, 262144e-6])


@pytest.mark.parametrize("iso_class", ["A", "C", "E", "G"])
@pytest.mark.parametrize("generator", ["harmonic", "ifft"])
def test_iso_profile_classifies_back(iso_class, generator):
    sp = irr.iso8608_spectrum(iso_class)
    gen = irr.generate_harmonic if generator == "harmonic" else irr.generate_ifft
    p = gen(sp, length=800.0, dx=0.1, n_min=0.011, n_max=2.83, seed=7)
    c = irr.classify_iso8608(p.x, p.values)
    assert c.iso_class == iso_class
    # The estimate itself is within a fraction of the factor-2 class margin.
    assert c.gd_n0 == pytest.approx(sp.gd_n0, rel=0.15)


def test_classification_bounds_are_the_geometric_means():
    # Just inside either side of the B/C bound (128e-6), 25 % from it.
    for gd, expected in ((128e-6 / 1.25, "B"), (128e-6 * 1.25, "C"), (1e-9, "A"), (1.0, "H")):
        p = irr.generate_ifft(irr.ISO8608Spectrum(gd), length=1600.0, dx=0.1, n_min=0.011,
                              n_max=2.83, seed=3)
        assert irr.classify_iso8608(p.x, p.values).iso_class == expected, gd
    # Waviness other than 2 is fitted with the waviness given.
    p = irr.generate_ifft(irr.iso8608_spectrum("D", waviness=3.0), length=800.0, dx=0.1,
                          n_min=0.011, n_max=2.83, seed=4)
    assert irr.classify_iso8608(p.x, p.values, waviness=3.0).iso_class == "D"


@pytest.mark.parametrize("generator", ["harmonic", "ifft", "ifft-gaussian"])
def test_same_seed_same_profile_bit_for_bit(generator):
    sp = SPECTRA["guiding"]
    a, b, c = (GENERATORS[generator](sp, s).values for s in (5, 5, 6))
    assert a.tobytes() == b.tobytes()
    assert not np.allclose(a, c)
    g1 = GENERATORS[generator](sp, np.random.default_rng(5)).values
    assert g1.tobytes() == a.tobytes()  # an int seed is default_rng(seed)


def test_x0_shifts_the_window_of_the_same_harmonic_profile():
    sp = SPECTRA["running"]
    kw = dict(length=200.0, dx=0.1, n_min=N_MIN, n_max=N_MAX, seed=9)
    a = irr.generate_harmonic(sp, **kw)
    b = irr.generate_harmonic(sp, x0=50.0, **kw)
    np.testing.assert_allclose(b.values[:1501], a.values[500:], rtol=0, atol=1e-12)


@pytest.mark.parametrize("ratio", [0.1, 1.0])
def test_face_correlation_matches_the_model(ratio):
    sp = SPECTRA["guiding"]
    predicted = irr.face_correlation(sp, N_MIN, N_MAX, width_psd_ratio=ratio)
    assert predicted == pytest.approx((1 - ratio / 4) / (1 + ratio / 4))
    rho, dvar = [], []
    for seed in range(12):
        left, right = irr.generate_faces(sp, length=600.0, dx=DX, n_min=N_MIN, n_max=N_MAX,
                                         seed=seed, width_psd_ratio=ratio)
        zl, zr = left.values, right.values
        rho.append(np.mean(zl * zr) / math.sqrt(np.mean(zl ** 2) * np.mean(zr ** 2)))
        dvar.append(np.mean((zl - zr) ** 2))
    rho = np.array(rho)
    se = rho.std(ddof=1) / math.sqrt(rho.size)
    assert se < 0.02  # enough realisations to tell 0.95 from 0.6
    assert abs(rho.mean() - predicted) < 4 * se + 1e-3, (rho.mean(), predicted, se)
    # The face difference is the width term: its variance is ratio x V_alignment.
    assert np.mean(dvar) == pytest.approx(ratio * sp.variance(N_MIN, N_MAX), rel=0.05)
    assert not np.allclose(zl, zr)


def test_interpolation_is_c1_and_exact_at_samples():
    p = irr.generate_ifft(SPECTRA["running"], length=100.0, dx=0.1, n_min=N_MIN,
                          n_max=N_MAX, seed=1)
    x, z = p.x, p.values
    np.testing.assert_allclose(p.evaluate(x), z, rtol=0, atol=1e-15 * np.abs(z).max())
    # Knot slopes are numpy.gradient(values, dx, edge_order=2): the C++ side copies this.
    np.testing.assert_allclose(p.evaluate(x, 1), np.gradient(z, p.dx, edge_order=2),
                               rtol=1e-12, atol=1e-15)
    # Slope continuity: one-sided limits at interior knots differ only by z'' h.
    h = 1e-7 * p.dx
    xi = x[1:-1]
    jump1 = np.abs(p.evaluate(xi + h, 1) - p.evaluate(xi - h, 1))
    z2max = np.abs(p.evaluate(np.linspace(x[0], x[-1], 20001), 2)).max()
    assert jump1.max() <= 2.5 * h * z2max
    # ... while the curvature does jump (C1, not C2): the test would see a C0 kink.
    jump2 = np.abs(p.evaluate(xi + h, 2) - p.evaluate(xi - h, 2))
    assert jump2.max() > 1e3 * h * z2max
    # Interpolation accuracy on a wave of 20 samples per wavelength.
    s = irr.SampledProfile(0.0, 0.1, np.sin(2 * np.pi * np.arange(201) / 20))
    xm = np.linspace(0.5, 19.5, 777)
    assert np.abs(s.evaluate(xm) - np.sin(2 * np.pi * xm / 2.0)).max() < 5e-3
    with pytest.raises(ValueError, match="^x:"):
        p.evaluate(x[-1] + 0.01)


def test_track_tires_read_their_surface_profile_delayed_by_geometry():
    tires = irr.monorail_tires()
    assert len(tires) == 20
    spectra = {s: irr.table2_spectrum(s) for s in irr.TABLE2}
    kw = dict(travel=300.0, dx=0.05, n_min=N_MIN, n_max=N_MAX, seed=11)
    track = irr.generate_track(spectra, tires, **kw)
    assert set(track.profiles) == {(s, side) for s in irr.TABLE2 for side in ("left", "right")}
    by = {t.name: t for t in tires}
    front = by["front-running-front-left"]
    rear = by["rear-running-front-left"]
    assert front.x == pytest.approx(4.8 + 0.75) and rear.x == pytest.approx(-4.8 + 0.75)
    assert by["front-guiding-rear-right"].x == pytest.approx(4.8 - 1.25)
    s = np.linspace(0.0, 290.0, 501)
    # The rear bogie's tire sees what the front one saw a bogie distance earlier.
    np.testing.assert_allclose(track.tire_input(rear, s + 9.6), track.tire_input(front, s),
                               rtol=0, atol=1e-12)
    prof = track.profile("running", "left")
    np.testing.assert_array_equal(track.tire_input(front, s), prof.evaluate(s + front.x))
    # Each grid covers its tires over the whole travel, and only that.
    assert prof.x0 == pytest.approx(-4.8 - 0.75)
    assert prof.x_end >= 300.0 + 4.8 + 0.75
    u = track.evaluate(np.array([0.0, 300.0]))
    assert u.shape == (20, 2) and np.all(np.isfinite(u))
    # Keyed seeds: dropping a surface leaves the others' profiles unchanged.
    fewer = irr.generate_track(spectra, [t for t in tires if t.surface != "guiding"], **kw)
    assert fewer.profile("running", "left").values.tobytes() == prof.values.tobytes()
    # Deterministic parts enter both faces.
    joints = lambda x: irr.joint_irregularity(x, step=1e-3)  # noqa: E731
    withj = irr.generate_track(spectra, tires, extra={"running": joints}, **kw)
    for side in ("left", "right"):
        d = withj.profile("running", side).values - track.profile("running", side).values
        np.testing.assert_allclose(d, joints(prof.x), atol=1e-15)


@pytest.mark.independent
def test_joint_steps_and_sags():
    p, w, h, sag = 22.0, 0.5, 2e-3, 1e-3
    mid = (np.arange(-3, 4) + 0.5) * p
    # Span k (from k p to (k + 1) p) sits at (-1)^k h/2.
    np.testing.assert_allclose(irr.joint_irregularity(mid, step=h),
                               [0.5 * h * (-1) ** k for k in range(-3, 4)], atol=1e-18)
    joints = np.arange(-3, 4) * p
    np.testing.assert_allclose(irr.joint_irregularity(joints, step=h), 0.0, atol=1e-18)
    np.testing.assert_allclose(irr.joint_irregularity(joints, sag=sag), -sag, rtol=1e-12)
    assert np.all(irr.joint_irregularity(joints + 0.26, sag=sag) == 0.0)
    # The step across a joint is the full step height.
    z = irr.joint_irregularity(np.array([p - 1.0, p + 1.0]), step=h)
    assert abs(z[1] - z[0]) == pytest.approx(h)
    # C1: the finite-difference slope changes per step by at most max|z''| dx (the analytic
    # bound of the two cosines); a slope kink would jump by order (h + sag) / w = 6e-3.
    x = np.linspace(-1.0, 1.0, 200001)
    dz = np.diff(irr.joint_irregularity(x, step=h, sag=sag, width=w)) / np.diff(x)
    z2_bound = math.pi ** 2 / 2 * h / w ** 2 + 2 * math.pi ** 2 * sag / w ** 2
    assert np.abs(np.diff(dz)).max() <= 1.01 * z2_bound * (x[1] - x[0])
    with pytest.raises(ValueError, match="^width:"):
        irr.joint_irregularity(x, step=h, width=30.0)


@pytest.mark.independent
def test_span_deflection_half_sines():
    a, p = 3e-3, 22.0
    x = np.array([0.0, 11.0, 22.0, 33.0, 5.5, 27.5, -11.0])
    np.testing.assert_allclose(irr.span_deflection(x, a),
                               [0, -a, 0, -a, -a * math.sin(math.pi / 4),
                                -a * math.sin(math.pi / 4), -a], atol=1e-18)
    x = np.linspace(0, 200, 1001)
    np.testing.assert_allclose(irr.span_deflection(x + p, a), irr.span_deflection(x, a),
                               atol=1e-15)
    assert irr.span_deflection(11.0, a, spacing=20.0, first_joint=1.0) == pytest.approx(-a)


GOOD = dict(length=100.0, dx=0.1, n_min=0.05, n_max=4.0, seed=1)


@pytest.mark.parametrize("call, arg", [
    (lambda: irr.RationalSpectrum(-1e-4, 0.3, 3.0, alpha_unit="cm2"), "alpha"),
    (lambda: irr.RationalSpectrum(1e-4, float("nan"), 3.0, alpha_unit="cm2"), "beta"),
    (lambda: irr.RationalSpectrum(1e-4, 0.3, 3.0, alpha_unit="inch2"), "alpha_unit"),
    (lambda: irr.table2_spectrum("running", alpha_unit="m"), "alpha_unit"),
    (lambda: irr.table2_spectrum("top"), "surface"),
    (lambda: irr.iso8608_spectrum("J"), "iso_class"),
    (lambda: irr.iso8608_spectrum("C", waviness=-1), "waviness"),
    (lambda: irr.ISO8608Spectrum(float("nan")), "gd_n0"),
    (lambda: irr.user_spectrum([0.1, 0.05], [1e-6, 1e-6]), "n"),
    (lambda: irr.user_spectrum([0.1, 1.0], [1e-6, -1e-6]), "G"),
    (lambda: irr.user_spectrum(lambda n: -n)(0.3), "func"),
    (lambda: SPECTRA["running"](-0.1), "n"),
    (lambda: SPECTRA["running"].variance(1.0, 0.5), "n_min"),
    (lambda: irr.generate_ifft(SPECTRA["running"], **{**GOOD, "n_min": 4.0}), "n_min"),
    (lambda: irr.generate_ifft(SPECTRA["running"], **{**GOOD, "n_min": -0.1}), "n_min"),
    (lambda: irr.generate_harmonic(SPECTRA["running"], **{**GOOD, "dx": 0.125}), "dx"),
    (lambda: irr.generate_ifft(SPECTRA["running"], **{**GOOD, "dx": 0.2}), "dx"),
    (lambda: irr.generate_ifft(SPECTRA["running"], **{**GOOD, "length": 10.0}), "length"),
    (lambda: irr.generate_harmonic(SPECTRA["running"], **{**GOOD, "length": -5.0}), "length"),
    (lambda: irr.generate_ifft(SPECTRA["running"], **{**GOOD, "seed": None}), "seed"),
    (lambda: irr.generate_ifft(SPECTRA["running"], **{**GOOD, "seed": -3}), "seed"),
    (lambda: irr.generate_ifft(SPECTRA["running"], **GOOD, amplitudes="rayleigh"), "amplitudes"),
    (lambda: irr.generate_harmonic(SPECTRA["running"], **GOOD, n_components=0), "n_components"),
    (lambda: irr.generate_harmonic(SPECTRA["running"], **GOOD, spacing="octave"), "spacing"),
    (lambda: irr.generate_ifft(SPECTRA["table"], **{**GOOD, "n_max": 6.0, "dx": 0.05}), "n_max"),
    (lambda: irr.generate_faces(SPECTRA["running"], **GOOD, width_psd_ratio=-0.1),
     "width_psd_ratio"),
    (lambda: irr.generate_faces(SPECTRA["running"], **GOOD, method="fft"), "method"),
    (lambda: irr.generate_track({"running": SPECTRA["running"]}, irr.monorail_tires(),
                                travel=50.0, dx=0.1, n_min=0.05, n_max=4.0, seed=1), "spectra"),
    (lambda: irr.Tire("t", 0.0, "running", "middle"), "side"),
    (lambda: irr.classify_iso8608(np.arange(100.0), np.zeros(100), waviness=float("nan")),
     "waviness"),
    (lambda: irr.classify_iso8608(np.arange(100.0), np.zeros(99)), "z"),
    (lambda: irr.joint_irregularity(np.zeros(3), sag=-1.0), "sag"),
    (lambda: irr.span_deflection(np.zeros(3), 1e-3, spacing=0.0), "spacing"),
])
def test_bad_input_raises_value_error_naming_the_argument(call, arg):
    with pytest.raises(ValueError, match=f"^{arg}:"):
        call()


@pytest.mark.independent
def test_default_sampling_follows_the_shortest_generated_wavelength():
    """The tires read a profile by SampledProfile's cubic Hermite interpolation. At the default
    track.dx it reproduces a sinusoid of the shortest generated wavelength (1 / track.n_max)
    within 0.1 % of its amplitude between the samples, against the sinusoid itself (measured
    0.05 %); the earlier default of 5 samples per wavelength (dx = 0.05 m) was 5 % off, and
    the error falls like dx^3 (the slopes are central differences, of second order), which
    this check also asserts (measured 8.4x from 2 dx to dx)."""
    from pcsim.config import SCHEMA

    track = {k: SCHEMA.param(f"track.{k}").default for k in ("dx", "n_max")}
    lam = 1.0 / track["n_max"]

    def worst(dx):
        x = np.arange(0.0, 20 * lam + 1e-12, dx)
        prof = irr.SampledProfile(0.0, dx, np.sin(2 * np.pi * x / lam))
        xf = np.linspace(2 * lam, 18 * lam, 20001)  # inside: the slopes' end formula aside
        return np.max(np.abs(prof.evaluate(xf) - np.sin(2 * np.pi * xf / lam)))

    assert worst(track["dx"]) < 1e-3
    assert worst(0.05) > 0.04  # what the check would have caught
    assert 6 < worst(2 * track["dx"]) / worst(track["dx"]) < 11  # third order
