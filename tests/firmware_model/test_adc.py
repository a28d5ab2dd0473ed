"""The ADC model (firmware_model/adc.py): quantisation, Bussgang/Price, Van Vleck, encodings.

How its expectations are made (theory or an independent computation, never a number
copied from the model; seeded inputs, tolerances from the statistics): fw_reference.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, special

from firmware_model.adc import Adc, AdcConfig, bussgang, efficiency, reference_levels


def interleave(x: np.ndarray) -> np.ndarray:
    return np.stack([x.real, x.imag], axis=-1).ravel()


def corr_and_sigma(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Zero-mean normalised correlation ``r = <ab> / sqrt(<a^2><b^2>)`` and its standard
    error from the delta method: the influence of sample i is
    ``r (a_i b_i / <ab> - a_i^2 / (2<a^2>) - b_i^2 / (2<b^2>))``, so
    ``sigma_r = std(influence) / sqrt(n)`` (asymptotically exact for i.i.d. samples, any
    distribution)."""
    sab, saa, sbb = np.mean(a * b), np.mean(a * a), np.mean(b * b)
    r = sab / math.sqrt(saa * sbb)
    infl = r * (a * b / sab - 0.5 * a * a / saa - 0.5 * b * b / sbb)
    return float(r), float(np.std(infl) / math.sqrt(a.size))


@pytest.mark.parametrize("bits", range(4, 17))
def test_adc_sqnr_full_scale_sine(bits):
    """SQNR of a full-scale complex sine: 6.02 N + 1.76 dB (signal a^2/2, uniform error of
    variance LSB^2/12, LSB = 2^-(N-1)), within 0.5 dB for N = 4..16.

    "Full scale" for this mid-rise quantiser: the amplitude ``a = 1 - 2^-N`` of its top
    reconstruction level (just below the analog limit 1).  An amplitude closer still to 1
    puts the peaks of the sine (where its arcsine density piles up) at the top of the top
    cell, with error ~ +LSB/2 instead of uniform: at N = 4 that alone costs 0.53 dB (by the
    same quadrature below), a property of the signal, not of the converter.

    The measurement is also held to the exact expectation for that amplitude: the mean square
    error over a uniformly distributed phase (midpoint rule, 2^20 phases, numpy, written from
    the documented quantiser).  Tolerance: the 2^17 components are, with the golden-ratio
    frequency, effectively independent uniform errors, so the sample mean square error has
    relative standard deviation sqrt(E[e^4] / E[e^2]^2 - 1) / sqrt(n) = sqrt(4/5) / sqrt(n)
    = 0.25 %, i.e. 0.011 dB; 0.05 dB is 4.5 sigma.
    """
    n = 1 << 16
    a = 1.0 - 2.0**-bits
    f = 0.3 * (math.sqrt(5.0) - 1.0) / 2.0  # incommensurate with the sample rate
    x = a * np.exp(2j * np.pi * (f * np.arange(n) + 0.1))
    adc = Adc(AdcConfig(bits=bits), 1.0)
    lev = adc(x)
    assert adc.clipped[0] == 0
    v = interleave(x)
    e = lev / 2.0**bits - v
    sqnr = 10 * np.log10(np.mean(v**2) / np.mean(e**2))
    assert sqnr == pytest.approx(6.02 * bits + 1.76, abs=0.5)

    k = 1 << 20
    th = (np.arange(k) + 0.5) * (2 * np.pi / k)
    u = a * np.cos(th)
    half = 1 << (bits - 1)
    c = np.clip(np.floor(u * half), -half, half - 1)
    exact = 10 * np.log10(0.5 * a * a / np.mean(((2 * c + 1) / 2.0**bits - u) ** 2))
    assert sqnr == pytest.approx(exact, abs=0.05)


def _bussgang_quad(config: AdcConfig) -> tuple[float, float]:
    """``(alpha, var_q)`` by numerical integration of the decoded level against the unit
    Gaussian (independent of :func:`firmware_model.adc.bussgang`)."""
    half = 1 << (config.bits - 1)
    s = config.target_rms
    edges = [-np.inf] + [k / half / s for k in range(-half + 1, half)] + [np.inf]
    lev = config.level_table.astype(float)
    alpha = var_q = 0.0
    for lo, hi, q in zip(edges[:-1], edges[1:], lev, strict=True):
        alpha += q * integrate.quad(lambda t: t * np.exp(-t * t / 2) / math.sqrt(2 * np.pi),
                                    lo, hi)[0]
        var_q += q * q * integrate.quad(lambda t: np.exp(-t * t / 2) / math.sqrt(2 * np.pi),
                                        lo, hi)[0]
    return alpha, var_q


@pytest.mark.parametrize("config, eta_theory, analytic_tol", [
    (AdcConfig(1), 2 / np.pi, 1e-9),
    (AdcConfig(2, mode="vlbi2"), 0.8825, 1e-3),
])
def test_quantisation_efficiency(config, eta_theory, analytic_tol):
    """Correlation efficiency eta = corr(x, q)^2 = alpha^2 / var_q (Bussgang) of a Gaussian
    input at the AGC level: 2/pi for 1 bit, 0.8825 for the optimal 2-bit quantiser (TMS 2017
    Table 8.1).  Measured within 1 % (the issue's figure); the statistical standard error of
    r^2 (delta method, see corr_and_sigma) is ~1e-3 relative for 2e6 components, so the
    measurement is also held to the analytic value within 5 sigma."""
    rng = np.random.default_rng(11)
    sigma = 3.7  # any input power: the AGC gain takes it out
    n = 1_000_000
    x = sigma * (rng.standard_normal(n) + 1j * rng.standard_normal(n))
    adc = Adc(config, config.gain_for(sigma))
    q = adc(x).astype(float)
    r, sr = corr_and_sigma(interleave(x), q)
    eta = r * r
    assert eta == pytest.approx(eta_theory, rel=0.01)
    assert abs(eta - efficiency(config)) <= 5 * 2 * r * sr
    # the analytic statistics of the model against the theory and an independent quadrature
    assert efficiency(config) == pytest.approx(eta_theory, abs=analytic_tol)
    alpha, var_q, eta_a = bussgang(config)
    qa, qv = _bussgang_quad(config)
    assert alpha == pytest.approx(qa, rel=1e-9)
    assert var_q == pytest.approx(qv, rel=1e-9)
    assert eta_a == pytest.approx(qa * qa / qv, rel=1e-9)


def _quantised_correlation_exact(config: AdcConfig, rho: float) -> float:
    """``<q(x) q(y)> / var_q`` for unit Gaussians of correlation ``rho`` by quadrature:
    ``E[q(X) q(Y)] = int phi(x) q(x) E[q(Y) | x] dx`` with ``Y | x ~ N(rho x, 1 - rho^2)``."""
    half = 1 << (config.bits - 1)
    s = config.target_rms
    t = np.array([-np.inf] + [k / half / s for k in range(-half + 1, half)] + [np.inf])
    lev = config.level_table.astype(float)
    sd = math.sqrt(1 - rho * rho)

    def cond_mean(x):
        return float(np.dot(lev, np.diff(special.ndtr((t - rho * x) / sd))))

    exy = 0.0
    for lo, hi, q in zip(t[:-1], t[1:], lev, strict=True):
        exy += q * integrate.quad(lambda x: math.exp(-x * x / 2) / math.sqrt(2 * math.pi)
                                  * cond_mean(x), lo, hi, epsabs=1e-13)[0]
    return exy / bussgang(config)[1]


@pytest.mark.parametrize("config, rho", [
    (AdcConfig(1), 0.1), (AdcConfig(1), 0.6), (AdcConfig(2, mode="vlbi2"), 0.1)])
def test_cross_correlation_of_quantised_streams(config, rho):
    """Two Gaussian streams of correlation rho, each through its own converter: the measured
    normalised correlation of the quantised streams over rho is the efficiency (weak signal
    limit).  1 bit: exactly the Van Vleck relation (2/pi) arcsin(rho).  2 bits: the exact
    bivariate-normal expectation by quadrature, whose departure from eta rho at rho = 0.1 is
    O(rho^2) and is added to the tolerance of the eta comparison.  Tolerances: 5 standard
    errors (delta method) of the measured correlation, 2e6 components per stream."""
    rng = np.random.default_rng(int(rho * 1000) + config.bits)
    n = 1_000_000
    a = rng.standard_normal(n) + 1j * rng.standard_normal(n)
    b = rng.standard_normal(n) + 1j * rng.standard_normal(n)
    y = rho * a + math.sqrt(1 - rho * rho) * b
    gain = config.gain_for(1.0)
    qa = Adc(config, gain)(a).astype(float)
    qb = Adc(config, gain)(y).astype(float)
    r, sr = corr_and_sigma(qa, qb)
    eta = efficiency(config)
    if config.bits == 1:
        exact = 2 / np.pi * math.asin(rho)
    else:
        exact = _quantised_correlation_exact(config, rho)
    assert abs(r - exact) <= 5 * sr
    if rho <= 0.1:
        assert abs(r / rho - eta) <= (5 * sr + abs(exact - eta * rho)) / rho
        assert abs(exact - eta * rho) < 0.01 * eta * rho  # the weak-signal limit holds here
    else:  # strong correlation: the arcsine law is resolved, not the linear one
        assert abs(r - eta * rho) > 10 * sr


@pytest.mark.parametrize("bits, mode", [(1, "uniform"), (2, "vlbi2"), (3, "uniform"),
                                        (8, "uniform"), (16, "uniform")])
def test_adc_encodings_decoder_and_clipping(bits, mode):
    """Codes: two's complement c = clip(floor(v 2^(N-1))), offset binary c + 2^(N-1); the
    decoder applied to either encoding gives the fused levels (2c + 1, or the vlbi2 table);
    the clip counter counts exactly the components outside full scale [-1, 1)."""
    half = 1 << (bits - 1)
    rng = np.random.default_rng(bits)
    edge = [1.0, -1.0, np.nextafter(1.0, 0.0), np.nextafter(-1.0, -2.0), 1.5, -7.0, 0.0,
            -0.0, 0.5, -0.5, 1 / half, -1 / half]
    x = np.concatenate([np.array(edge) + 1j * np.array(edge[::-1]),
                        0.6 * (rng.standard_normal(5000) + 1j * rng.standard_normal(5000))])
    v = interleave(x)
    c_ref = np.clip(np.floor(v * half), -half, half - 1).astype(np.int64)
    n_out = int(np.count_nonzero((v >= 1.0) | (v < -1.0)))
    assert n_out > 10  # the constructed input does clip
    if mode == "vlbi2":
        lev_ref = np.array([-53, -16, 16, 53])[c_ref + half]
    else:
        lev_ref = 2 * c_ref + 1
    fused = Adc(AdcConfig(bits, "twos", mode), 1.0)
    lev = fused(x)
    np.testing.assert_array_equal(lev, lev_ref)
    assert fused.clipped[0] == n_out
    np.testing.assert_array_equal(reference_levels(x, AdcConfig(bits, mode=mode), 1.0), lev_ref)
    codes = {}
    for enc in ("twos", "offset"):
        adc = Adc(AdcConfig(bits, enc, mode), 1.0)
        codes[enc] = adc.codes(x)
        assert adc.clipped[0] == n_out
        np.testing.assert_array_equal(adc.decode(codes[enc]), lev_ref)
    np.testing.assert_array_equal(codes["twos"], c_ref)
    np.testing.assert_array_equal(codes["offset"], c_ref + half)
    assert codes["offset"].min() >= 0 and codes["offset"].max() <= 2 * half - 1
