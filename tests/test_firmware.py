"""The bit-exact onboard receiver model (firmware_model/) against theory.

Every expectation here comes from theory (quantisation, Bussgang/Price, Van Vleck, DDS phase
truncation, Hogenauer, filter closed forms) or from an independent computation written in
this file (Python-int accumulators, direct convolutions, exact rational rounding, quadrature);
none is a number copied from running the model.  Random inputs use fixed seeds and the
tolerances are derived from the statistics of the estimator they bound (stated where used).
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from scipy import integrate, special

from firmware_model import mixer
from firmware_model.adc import Adc, AdcConfig, bussgang, efficiency, reference_levels
from firmware_model.cic import Cic, CicConfig
from firmware_model.fir import Fir, FirConfig, design
from firmware_model.nco import Nco, NcoConfig, NcoSchedule, lut
from firmware_model.receiver import ChannelChain, FirmwareConfig, StationReceiver
from firmware_model.requant import GAIN_FRAC_BITS, gain_word, requantise_int
from firmware_model.timestamp import TimestampConfig, comparisons_from_latches, latch

# --------------------------------------------------------------------------------------------
# independent helpers


def interleave(x: np.ndarray) -> np.ndarray:
    return np.stack([x.real, x.imag], axis=-1).ravel()


def rhaz_ref(v, s: int) -> np.ndarray:
    """Round half away from zero of ``v / 2^s`` written with divmod (not the model's
    ``(|v| + 2^(s-1)) >> s``): ``q = floor(|v| / 2^s)``, plus one when the remainder is at
    least half."""
    v = np.asarray(v, dtype=np.int64)
    if s == 0:
        return v.copy()
    q, r = np.divmod(np.abs(v), np.int64(1) << s)
    q = q + (2 * r >= (1 << s))
    return np.sign(v) * q


def sat_ref(v: np.ndarray, full: int) -> tuple[np.ndarray, int]:
    return np.clip(v, -full, full), int(np.count_nonzero(np.abs(v) > full))


def chunk_sizes(rng: np.random.Generator, total: int, choices=(1, 7, 13, 100, 257, 1000, 2049)):
    """Random block sizes (including 1 and 7: not multiples of anything) summing to total."""
    out, n = [], 0
    while n < total:
        s = min(int(rng.choice(choices)), total - n)
        out.append(s)
        n += s
    return out


def split(x: np.ndarray, sizes: list[int], per_sample: int = 2) -> list[np.ndarray]:
    """``x`` cut into consecutive blocks of ``sizes`` samples (``per_sample`` words each)."""
    edges = np.cumsum([0] + sizes) * per_sample
    return [x[a:b] for a, b in zip(edges[:-1], edges[1:], strict=True)]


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


# --------------------------------------------------------------------------------------------
# ADC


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


# --------------------------------------------------------------------------------------------
# NCO


@pytest.mark.parametrize("P, A", [(2, 2), (4, 6), (8, 12), (12, 14), (14, 18)])
def test_nco_lut_quarter_wave_symmetry(P, A):
    """The tables are exactly quarter-wave symmetric (what an HDL storing a quarter wave
    reproduces) and each entry is rhaz(peak sin(2 pi k / 2^P)), peak 2^(A-1) - 1."""
    cfg = NcoConfig(acc_bits=32, lut_addr_bits=P, lut_amp_bits=A)
    cos, sin = lut(cfg)
    size, q = 1 << P, 1 << (P - 2)
    assert cos.dtype == sin.dtype == np.int64 and cos.size == sin.size == size
    k = np.arange(size)
    np.testing.assert_array_equal(sin[(size - k) % size], -sin)  # odd
    np.testing.assert_array_equal(sin[(size // 2 - k) % size], sin)  # sin(pi - x) = sin x
    np.testing.assert_array_equal(sin[(k + size // 2) % size], -sin)  # half-wave
    np.testing.assert_array_equal(cos, sin[(k + q) % size])  # cos x = sin(x + pi/2)
    np.testing.assert_array_equal(cos[(size - k) % size], cos)  # even
    assert sin[0] == 0 and sin[q] == cfg.peak == (1 << (A - 1)) - 1
    ref = [int(math.copysign(math.floor(abs(cfg.peak * math.sin(2 * math.pi * i / size)) + 0.5),
                             math.sin(2 * math.pi * i / size))) for i in range(q)]
    assert sin[:q].tolist() == ref
    assert np.abs(sin).max() == np.abs(cos).max() == cfg.peak


def _sfdr_db(cfg: NcoConfig, ftw: int, nfft: int) -> tuple[float, int]:
    """SFDR of the LO exp(-2 pi j phase) for a constant FTW; coherent: ``nfft * ftw`` is a
    multiple of 2^W, so the LO repeats exactly over the FFT and every spur is on a bin (no
    window, no leakage).  Returns (SFDR dB, carrier bin)."""
    assert (nfft * ftw) % (1 << cfg.acc_bits) == 0
    sch = NcoSchedule(cfg, nfft, np.array([ftw]), np.array([0]), 0)
    lo = Nco(sch).block(0, nfft)
    s = np.abs(np.fft.fft(lo[0::2] - 1j * lo[1::2])) ** 2
    i = int(np.argmax(s))
    return float(10 * np.log10(s[i] / np.delete(s, i).max())), i


@pytest.mark.parametrize("P", [8, 10, 12])
def test_nco_sfdr(P):
    """Spurious-free dynamic range of the phase-truncated LO (A = P + 4 amplitude bits):
    at least 6.02 P - 3.92 dB (Nicholas & Samueli 1987, worst case over FTWs) for an awkward
    FTW, and at the worst-case FTW (truncated phase bits toggling between 0 and half an
    address step, period 2) the spur is where theory puts it: the period-2 phase error
    exp(-j e_n), e_n in {0, pi 2^-P}, has carrier cos(pi 2^-(P+1)) and spur sin(pi 2^-(P+1)),
    SFDR = 20 log10 cot(pi / 2^(P+1)).  The amplitude-rounding error (<= 1/2 LSB of 2^(A-1),
    spread over the period's bins) moves that spur by ~0.01 dB; 0.1 dB is allowed."""
    W, nfft = 48, 1 << 16
    cfg = NcoConfig(acc_bits=W, lut_addr_bits=P, lut_amp_bits=P + 4, update_samples=1)
    k = 40503  # odd: phase period exactly nfft, truncated bits exercised
    sfdr, i = _sfdr_db(cfg, k << (W - 16), nfft)
    assert i == (-k) % nfft  # lo = exp(-2 pi j k n / nfft)
    assert sfdr >= cfg.sfdr_theory_db
    kw = (1 << (16 - P - 1)) * 12345  # ftw mod 2^(W-P) = 2^(W-P-1): the worst case
    sfdr_w, _ = _sfdr_db(cfg, kw << (W - 16), nfft)
    exact = 20 * math.log10(1 / math.tan(math.pi / 2 ** (P + 1)))
    assert exact == pytest.approx(cfg.sfdr_theory_db, abs=0.01)
    assert sfdr_w == pytest.approx(exact, abs=0.1)


def _schedule_fixture(W=32):
    cfg = NcoConfig(acc_bits=W, lut_addr_bits=10, lut_amp_bits=12, update_samples=16)
    m = 1 << W
    f0 = np.array([123456789, -98765432, m // 2 - 12345, -(m // 2) + 777, 5])
    f1 = np.array([1000003, -77777, 0, 123456, -(1 << 20)])
    return NcoSchedule(cfg, 96, f0, f1, acc0=m - 31337)  # 6 updates per interval


def _simulate_acc(s: NcoSchedule) -> tuple[list[int], list[int]]:
    """Accumulator and FTW per ADC sample, stepped in Python integers from the definition:
    ``acc[n+1] = acc[n] + F0[i] + u F1[i] (mod 2^W)``, ``u = floor((n - S[i]) / U)``."""
    m, U, T = 1 << s.config.acc_bits, s.config.update_samples, s.interval_samples
    acc, accs, ftws = int(s.acc0), [], []
    for n in range(T * s.f0.size):
        i = n // T
        ftw = int(s.f0[i]) + ((n - i * T) // U) * int(s.f1[i])
        accs.append(acc)
        ftws.append(ftw)
        acc = (acc + ftw) % m
    return accs, ftws


def test_nco_closed_form_and_streaming():
    """``acc_at`` (closed form) equals the stepped accumulator over five intervals with
    nonzero, signed F1 and F0 near +/- 2^(W-1); ``cycles_at`` at integer n is acc / 2^W and
    half way between samples adds half the (signed) FTW; ``Nco.block`` started at any n0,
    any count, gives the table words of the closed-form accumulator."""
    s = _schedule_fixture()
    W, P = s.config.acc_bits, s.config.lut_addr_bits
    accs, ftws = _simulate_acc(s)
    n = np.arange(len(accs))
    assert s.acc_at(n).tolist() == accs
    np.testing.assert_array_equal(s.cycles_at(n.astype(float)), np.array(accs) / 2.0**W)
    half = s.cycles_at(n + 0.5)
    want = np.array([(a + f / 2) / 2**W for a, f in zip(accs, ftws, strict=True)]) % 1.0
    d = (half - want + 0.5) % 1.0 - 0.5
    assert np.max(np.abs(d)) < 1e-12
    nco = Nco(s)
    addr = np.array(accs) >> (W - P)
    rng = np.random.default_rng(3)
    for n0, count in [(0, len(accs)), (1, 1), (95, 2), (191, 7)] + [
            (int(a), int(b)) for a, b in zip(rng.integers(0, 400, 20), rng.integers(1, 80, 20),
                                             strict=True)]:
        lo = nco.block(n0, count)
        np.testing.assert_array_equal(lo[0::2], nco.cos[addr[n0: n0 + count]])
        np.testing.assert_array_equal(lo[1::2], nco.sin[addr[n0: n0 + count]])


def test_nco_schedule_interval_not_multiple_of_update():
    """A schedule whose interval is not a whole number of update periods (possible through
    the constructor and ``from_meta``, which the ground uses; only ``from_frequency``
    refuses it) must either be refused or be applied by the streaming NCO as the documented
    closed form defines it (u = floor((n - S[i]) / U), restarting at each interval start).
    The payload's Nco.block and the ground's acc_at must never disagree silently."""
    cfg = NcoConfig(acc_bits=32, lut_addr_bits=10, lut_amp_bits=12, update_samples=16)
    meta = {**cfg.to_meta(), "interval_samples": 100, "acc0": 0,
            "f0_ftw": [10**7, 3 * 10**7, 5 * 10**6], "f1_ftw": [1000, -5000, 7]}
    try:
        s = NcoSchedule.from_meta(meta)
    except ValueError:
        return
    accs, _ = _simulate_acc(s)
    assert s.acc_at(np.arange(len(accs))).tolist() == accs  # the closed form is the definition
    nco = Nco(s)
    lo = nco.block(0, len(accs))
    np.testing.assert_array_equal(lo[0::2], nco.cos[np.array(accs) >> (32 - 10)])


def test_nco_schedule_from_frequency():
    """The quantised schedule follows a linear frequency law: at the centre of every update
    period the FTW is within F0's rounding (1/2) plus u times F1's rounding (1/2) of the law,
    and the schedule's start phase is the requested one to 2^-W."""
    cfg = NcoConfig(acc_bits=40, lut_addr_bits=10, lut_amp_bits=12, update_samples=64)
    fs, T, ni = 32e6, 64 * 10, 6

    def law(n):  # Hz at ADC sample n
        return 3.1e6 + 0.731 * n

    s = NcoSchedule.from_frequency(cfg, law, fs, T, ni, 0.3)
    assert s.acc0 == round(0.3 * 2**40)
    accs, ftws = _simulate_acc(s)
    scale = 2.0**40 / fs
    for i in range(ni):
        for u in range(10):
            n = i * T + u * 64
            assert abs(ftws[n] - law(n + 32) * scale) <= 0.5 + 0.5 * u + 1e-6


# --------------------------------------------------------------------------------------------
# CIC


def cic_h_closed_form(N: int, K: int) -> np.ndarray:
    """Coefficients of ((1 - z^-K) / (1 - z^-1))^N by inclusion-exclusion:
    h[n] = sum_j (-1)^j C(N, j) C(n - j K + N - 1, N - 1)."""
    L = N * (K - 1) + 1
    return np.array([sum((-1) ** j * math.comb(N, j) * math.comb(n - j * K + N - 1, N - 1)
                         for j in range(N + 1) if n - j * K >= 0) for n in range(L)],
                    dtype=np.int64)


@pytest.mark.parametrize("N, R, M", [(1, 4, 1), (4, 8, 1), (3, 5, 2), (5, 3, 1), (2, 7, 2)])
def test_cic_impulse_and_magnitude_response(N, R, M):
    """The integer impulse response is the closed form above; the streaming decimator, fed
    an impulse scaled by 2^G at each of the R input phases p, outputs exactly
    h[j R + R - 1 - p] (output j after input j R + R - 1), which reassembles the whole
    response; its FFT matches the closed-form |sin(pi R M f) / (R M sin(pi f))|^N."""
    cfg = CicConfig(N, R, M)
    K, G = R * M, cfg.growth_bits
    h = cic_h_closed_form(N, K)
    assert 2 ** (G - 1) < K**N <= 2**G  # Hogenauer's growth, ceil(N log2(RM))
    np.testing.assert_array_equal(cfg.impulse_response(), h)
    assert h.sum() == K**N and cfg.span_samples == h.size
    in_bits = G + 2
    got = np.full(h.size + R, -1, dtype=np.int64)
    for p in range(R):
        x = np.zeros(2 * (h.size + 2 * R), dtype=np.int64)
        x[2 * p] = 1 << G  # I
        x[2 * p + 1] = -(1 << G)  # Q
        cic = Cic(cfg, in_bits)
        y = cic(x)
        np.testing.assert_array_equal(y[1::2], -y[0::2])
        idx = np.arange(y.size // 2) * R + R - 1 - p
        ok = (idx >= 0) & (idx < got.size)
        got[idx[ok]] = y[0::2][ok]
        assert cic.saturated[0] == 0
    np.testing.assert_array_equal(got[: h.size], h)
    assert np.all(got[h.size:] == 0)
    nfft = 4096
    f = np.arange(nfft // 2) / nfft
    hf = np.abs(np.fft.fft(h.astype(float), nfft))[: nfft // 2] / K**N
    with np.errstate(divide="ignore", invalid="ignore"):
        closed = np.abs(np.sin(np.pi * K * f) / (K * np.sin(np.pi * f))) ** N
    closed[0] = 1.0
    np.testing.assert_allclose(hf, closed, rtol=0, atol=1e-12)
    np.testing.assert_allclose(cfg.response(f), closed, rtol=0, atol=1e-12)
    assert cfg.gain == K**N / 2**G


@pytest.mark.parametrize("N, R, M, in_bits", [(4, 64, 1, 24), (3, 5, 2, 16), (5, 7, 1, 20),
                                              (6, 32, 2, 26), (2, 16, 1, 8)])
def test_cic_full_scale_hogenauer(N, R, M, in_bits):
    """Hogenauer: with B = B_in + G wrap-around registers the output is exact although the
    integrators overflow.  Full-scale inputs (runs of +max and of the most negative word,
    sample-by-sample alternation, random +/-max) are processed in random chunks; the output
    equals the direct convolution with the integer impulse response (int64, exact: |sum| <=
    2^(B_in - 1) (RM)^N <= 2^61), sampled after input j R + R - 1, rounded half away from zero
    by G bits and saturated to +/-(2^(B_in-1) - 1); ``saturated`` counts exactly the rounded
    values beyond that (only the most negative input word can reach them, and only when
    (RM)^N = 2^G)."""
    cfg = CicConfig(N, R, M)
    h = cic_h_closed_form(N, R * M)
    G, span = cfg.growth_bits, h.size
    top, bottom = (1 << (in_bits - 1)) - 1, -(1 << (in_bits - 1))
    rng = np.random.default_rng(N * 100 + R)
    run = 3 * span
    i_part = np.concatenate([np.full(run, top), np.full(run, bottom), np.full(run, top),
                             np.tile([top, bottom], span), np.full(run, -top),
                             rng.choice([top, bottom], 2 * span)])
    q_part = np.concatenate([np.full(run, bottom), np.full(run, top),
                             rng.choice([top, -top], run), np.tile([bottom, top], span),
                             np.full(run, top), np.full(2 * span, -top)])
    x = np.stack([i_part, q_part], axis=1).ravel().astype(np.int64)
    cic = Cic(cfg, in_bits)
    assert cic.B == in_bits + G
    # the integrators do overflow their B bits (otherwise this would prove nothing)
    integ = i_part.astype(float)
    for _ in range(N):
        integ = np.cumsum(integ)
    assert np.max(np.abs(integ)) > 2.0 ** (cic.B - 1)
    y = np.concatenate([cic(b) for b in split(x, chunk_sizes(rng, x.size // 2))])
    want, nsat = [], 0
    for comp in (i_part, q_part):
        full_conv = np.convolve(comp.astype(np.int64), h)[: comp.size]
        v = rhaz_ref(full_conv[R - 1:: R], G)
        v, k = sat_ref(v, top)
        want.append(v)
        nsat += k
    np.testing.assert_array_equal(y[0::2], want[0])
    np.testing.assert_array_equal(y[1::2], want[1])
    assert cic.saturated[0] == nsat
    assert (nsat > 0) == ((R * M) ** N == 1 << G)


# --------------------------------------------------------------------------------------------
# FIR


@pytest.mark.parametrize("cic, fir", [(CicConfig(), FirConfig()),
                                      (CicConfig(3, 8, 1), FirConfig(31, 2, 16)),
                                      (CicConfig(2, 16, 2), FirConfig(45, 3, 14, 0.6))])
def test_fir_design_integer_taps(cic, fir):
    """Integer taps: sum exactly 2^(C-1) (unit DC gain), symmetric (linear phase), each
    non-centre tap the RHAZ rounding of the normalised least-squares tap."""
    h, hq = design(fir, cic)
    one = 1 << (fir.coef_bits - 1)
    assert hq.dtype == np.int64 and hq.size == fir.taps
    assert int(hq.sum()) == one
    np.testing.assert_array_equal(hq, hq[::-1])
    assert h.sum() == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(h, h[::-1], atol=1e-12)
    r = [int(math.copysign(math.floor(abs(t) * one + 0.5), t)) for t in h]
    c = fir.taps // 2
    assert hq[:c].tolist() == r[:c]
    assert abs(int(hq[c]) - r[c]) <= fir.taps // 2  # the DC fix-up: at most one per tap


def _dtft(h: np.ndarray, f: np.ndarray) -> np.ndarray:
    return np.exp(-2j * np.pi * np.outer(f, np.arange(h.size))) @ h


def test_fir_cic_combined_response():
    """The production CIC (4, 64, 1) + 63-tap compensation FIR, at the ADC rate:

    * the combined impulse response is the CIC closed form times the FIR's response at R f
      (the FIR runs at the CIC output rate);
    * passband [0, fp], fp = 0.8 f_out / 2: flat within 0.05 dB (the uncompensated CIC droops
      2.3 dB at fp);
    * alias bands (frequencies k / D +/- fp that fold onto the passband after decimation by
      D = 128): in the bands around multiples of 1/R the FIR repeats its passband, so the
      attenuation is the CIC's alone, H_cic(f) / H_cic(f - m/R) (max at m = 1: -48.2 dB by the
      closed form); it must reach that value within the passband flatness.  In the bands
      around odd multiples of 1/D it is the FIR stopband (<= -70 dB, where the CIC alone
      gives only -5 dB).  All alias bands at least 45 dB down.
    """
    cfg = FirmwareConfig()
    cic, fir = cfg.cic, cfg.fir
    _, hq = design(fir, cic)
    h = cfg.impulse_response(hq)
    R, D = cic.ratio, cfg.decimation
    fp = fir.pass_fraction * 0.5 / D
    f_pass = np.linspace(0.0, fp, 201)
    # product form (independent of impulse_response's upsampling and convolution)
    fir_part = np.abs(_dtft(hq.astype(float), f_pass * R)) / hq.sum()
    np.testing.assert_allclose(np.abs(_dtft(h, f_pass)), cic.response(f_pass) * fir_part,
                               rtol=1e-9)
    assert 20 * math.log10(cic.response(np.array([fp]))[0]) < -2.0  # what the FIR corrects
    nfft = 1 << 20  # a dense grid: 2^20 / D = 8192 bins per output-rate cycle
    spec = np.abs(np.fft.rfft(h, nfft))
    f = np.arange(spec.size) / nfft
    gain_db = 20 * np.log10(spec[f <= fp])
    assert np.max(np.abs(gain_db)) < 0.05
    worst = -np.inf
    for k in range(1, D // 2 + 1):
        sel = (f >= k / D - fp) & (f <= k / D + fp)
        fa, ha = f[sel], spec[sel]
        band_db = 20 * np.log10(ha.max())
        worst = max(worst, band_db)
        if k % (D // R) == 0:
            m = k // (D // R)
            pred = cic.response(fa) / cic.response(np.abs(fa - m / R))
            assert band_db == pytest.approx(20 * np.log10(pred.max()), abs=0.05)
        else:
            assert band_db < -70.0
    assert worst < -45.0
    h_cic_edge = cic.response(np.array([1 / R - fp]))[0] / cic.response(np.array([fp]))[0]
    assert worst == pytest.approx(20 * math.log10(h_cic_edge), abs=0.05)


@pytest.mark.parametrize("kind", ["design", "saturating"])
def test_fir_streaming_matches_convolution(kind):
    """Streaming FIR (random chunks) = np.convolve of the input with the taps at
    j_k = k D + D - 1, RHAZ by C - 1 bits, saturated to +/-(2^B_in - 1) with a count.  The
    "saturating" taps have sum |h| = 2.5 x 2^(C-1), so sign-matched full-scale input exceeds
    the one extra output bit."""
    in_bits = 18
    top = (1 << (in_bits - 1)) - 1
    rng = np.random.default_rng(7 if kind == "design" else 8)
    if kind == "design":
        fir = FirConfig(31, 2, 16)
        _, hq = design(fir, CicConfig(3, 8, 1))
    else:
        fir = FirConfig(5, 3, 12)
        one = 1 << 11
        hq = np.array([-one // 4, one // 2, one * 3 // 2, one // 2, -one // 4], dtype=np.int64)
    n = 6000
    xi = rng.integers(-top, top + 1, n)
    xq = rng.integers(-top, top + 1, n)
    if kind == "saturating":  # stretches of the worst-case sign pattern
        pat = np.tile(np.sign(hq[::-1]) * top, 200)
        xi[1000: 1000 + pat.size] = pat
        xq[3000: 3000 + pat.size] = -pat
    x = np.stack([xi, xq], axis=1).ravel().astype(np.int64)
    f = Fir(fir, hq, in_bits)
    y = np.concatenate([f(b) for b in split(x, chunk_sizes(rng, n))])
    D, full = fir.decimation, (1 << in_bits) - 1
    want, nsat = [], 0
    for comp in (xi, xq):
        acc = np.convolve(comp.astype(np.int64), hq)[D - 1: n: D]
        v, k = sat_ref(rhaz_ref(acc, fir.coef_bits - 1), full)
        want.append(v)
        nsat += k
    assert y.size == 2 * want[0].size
    np.testing.assert_array_equal(y[0::2], want[0])
    np.testing.assert_array_equal(y[1::2], want[1])
    assert f.saturated[0] == nsat
    assert (nsat > 0) == (kind == "saturating")


# --------------------------------------------------------------------------------------------
# requantiser


def _requant_ref(x: np.ndarray, gain: int, bits: int) -> tuple[list[int], int]:
    """Exact rational reference: round half away from zero of x gain / 2^16, then clip."""
    full = (1 << (bits - 1)) - 1
    out, nsat = [], 0
    for v in x.tolist():
        t = Fraction(v * gain, 1 << GAIN_FRAC_BITS)
        r = math.floor(abs(t) + Fraction(1, 2))
        r = r if t >= 0 else -r
        if abs(r) > full:
            nsat += 1
            r = full if r > 0 else -full
        out.append(r)
    return out, nsat


def test_requantise_int_rounding_and_saturation():
    """Integer requantiser: y = sat(rhaz(x G, 16)).  Constructed ties round away from zero
    (G = 1/2), symmetric saturation (the most negative code never appears), counted per
    component; random words and gains against an exact rational reference."""
    x = np.array([1, -1, 3, -3, 2, -2, 0, 5, -5], dtype=np.int64)
    q, sat = requantise_int(x, 1 << 15, 16)
    assert q.dtype == np.int16 and sat == 0
    assert q.tolist() == [1, -1, 2, -2, 1, -1, 0, 3, -3]
    x = np.array([126, 127, 128, -127, -128, -129, 10**6, -(10**6)], dtype=np.int64)
    q, sat = requantise_int(x, 1 << 16, 8)
    assert q.dtype == np.int8
    assert q.tolist() == [126, 127, 127, -127, -127, -127, 127, -127] and sat == 5
    rng = np.random.default_rng(5)
    for bits in (8, 16):
        x = rng.integers(-(1 << 24), 1 << 24, 4000)
        gain = gain_word(1.7 * 2.0 ** (bits - 25))  # a few per cent saturate
        q, sat = requantise_int(x, gain, bits)
        want, nsat = _requant_ref(x, gain, bits)
        assert q.tolist() == want and sat == nsat
        assert 0 < nsat < x.size
    assert gain_word(0.25) == 1 << 14 and gain_word(1e-9) == 1


# --------------------------------------------------------------------------------------------
# timestamp unit


@pytest.mark.parametrize("frac_bits", [0, 8, 16])
def test_timestamp_latch_round_trip(frac_bits):
    """latch -> comparisons_from_latches recovers each edge's station time minus k with the
    quantisation q in [-2^-F / f_adc, 0] (floor of the count), uniform: its mean over 2000
    edges is -step/2 within 5 standard errors step / sqrt(12 n).  The only other error is
    float64 rounding of times ~100 s (a few ulps, 1.4e-14 s each; the step is 2.4e-13 s at
    F = 16, 64 MHz), allowed as 8 ulp."""
    fs = 64e6
    cfg = TimestampConfig(frac_bits, counter_at_t0=(1 << 40) + 12345)
    rng = np.random.default_rng(frac_bits)
    k = np.sort(rng.uniform(0, 100, 2000)).round()  # integer GNSS seconds, repeated allowed
    x = rng.uniform(-3e-6, 3e-6, k.size)  # clock offset + timing noise of each edge
    t0 = 0.3712
    edges = k + x
    words = latch(cfg, edges, t0, fs)
    assert all(isinstance(w, int) for w in words)
    comp = comparisons_from_latches(words, k, frac_bits, cfg.counter_at_t0, t0, fs)
    err = comp - x
    step = 2.0**-frac_bits / fs
    slack = 8 * np.spacing(100.0)
    assert np.all(err <= slack) and np.all(err >= -step - slack)
    assert np.mean(err) == pytest.approx(-step / 2, abs=5 * step / math.sqrt(12 * k.size))
    assert cfg.quantisation_rms_s(fs) == pytest.approx(step / math.sqrt(12), rel=1e-12)
    if frac_bits == 0:  # a bare counter: the word is the count itself
        assert words[0] == cfg.counter_at_t0 + math.floor((edges[0] - t0) * fs)


# --------------------------------------------------------------------------------------------
# the whole chain


def _small_config() -> FirmwareConfig:
    return FirmwareConfig(adc=AdcConfig(4), nco=NcoConfig(40, 10, 12, 16),
                          cic=CicConfig(3, 8, 2), fir=FirConfig(31, 2, 16), output_bits=8)


def _chirp_schedules(cfg: FirmwareConfig, fs: float) -> list[NcoSchedule]:
    """Two channels following linear frequency laws (F1 != 0) over 12 intervals."""
    laws = [lambda n: 0.21 * fs + 3e-6 * fs * n, lambda n: -0.13 * fs - 5e-6 * fs * n]
    s = [NcoSchedule.from_frequency(cfg.nco, law, fs, 160, 12, ph)
         for law, ph in zip(laws, (0.1, 0.65), strict=True)]
    assert all(np.any(x.f1 != 0) for x in s)
    return s


def _noisy_input(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.arange(n)
    return (0.35 * (rng.standard_normal(n) + 1j * rng.standard_normal(n))
            + 0.2 * np.exp(2j * np.pi * 0.2101 * t))


def _run(cfg, schedules, gains, x, sizes, stagewise=False):
    rx = StationReceiver(cfg, 1.0, schedules, gains)
    outs = [[] for _ in schedules]
    for block in split(x, sizes, per_sample=1):
        taps = [{} for _ in schedules] if stagewise else None
        for o, y in zip(outs, rx.process(block, taps), strict=True):
            o.append(y)
    return [np.concatenate(o) for o in outs], rx.counters()


def test_receiver_chunking_and_fused_path_bit_exact():
    """Processing one long block, blocks of random sizes (1, 7, 13, ...: crossing NCO update
    and interval boundaries, CIC and FIR phases anywhere), and the stage-by-stage path
    (taps dicts) in other random blocks all give the same bits and the same counters; the
    counters are nonzero (the ADC clips, channel 1's requantiser saturates), so comparing
    them means something."""
    cfg = _small_config()
    fs = 16e6
    sch = _chirp_schedules(cfg, fs)
    n = 6000
    x = _noisy_input(n, 21)
    gains = [1 << 12, 1 << 15]
    ref, cref = _run(cfg, sch, gains, x, [n])
    assert cref["adc_clipped"] > 0 and cref["channels"][1]["requant_saturated"] > 0
    D = cfg.decimation
    assert all(r.size == 2 * (n // D - cfg.first_output) for r in ref)
    rng = np.random.default_rng(22)
    for stagewise in (False, True):
        got, cnt = _run(cfg, sch, gains, x, chunk_sizes(rng, n), stagewise)
        for g, r in zip(got, ref, strict=True):
            assert g.dtype == np.int8
            np.testing.assert_array_equal(g, r)
        assert cnt == cref
    got, cnt = _run(cfg, sch, gains, x, [n], stagewise=True)
    for g, r in zip(got, ref, strict=True):
        np.testing.assert_array_equal(g, r)
    assert cnt == cref


@pytest.mark.parametrize("order", range(1, 9))
def test_fused_cic_every_order_over_int64_overflow(order):
    """The fused kernel keeps the integrators in scalars and adds modulo 2^64 (one code path
    per order 1..8): for every order, over enough samples that its last integrator passes
    2^63 many times (a near-full-scale input of 2^(B_in-1) grows as n^N / N!), its output
    and its wrapped integrator state equal the stage-by-stage CIC's after every block; from
    order 4 on the exact (unbounded) integrator sums pass 2^63, so int64 wrapped."""
    cfg = FirmwareConfig(adc=AdcConfig(8), nco=NcoConfig(40, 10, 14, 16),
                         cic=CicConfig(order, 4, 1), fir=FirConfig(15, 1, 16))
    sch = NcoSchedule.from_frequency(cfg.nco, lambda n: np.full(np.shape(n), 80.0),
                                     8e6, 4096, 4, 0.3)
    fused = ChannelChain(cfg, sch, design(cfg.fir, cfg.cic)[1], gain=1 << 10)
    staged = ChannelChain(cfg, sch, design(cfg.fir, cfg.cic)[1], gain=1 << 10)
    rng = np.random.default_rng(order)
    lev = 2 * rng.integers(-128, 128, size=2 * 12000) + 1
    lev[: 2 * 4000] = 255  # a constant near full scale first: the fastest growth
    mixed = []
    for a, b in ((0, 2 * 3001), (2 * 3001, 2 * 7777), (2 * 7777, lev.size)):
        y_f = fused._fused(lev[a:b])
        y_s = staged.cic(mixer.mix(lev[a:b], staged.nco.block(staged.n, (b - a) // 2)))
        fused.n += (b - a) // 2
        staged.n += (b - a) // 2
        np.testing.assert_array_equal(y_f, y_s)
        np.testing.assert_array_equal(fused.cic.integ, staged.cic.integ)
        assert fused.cic.phase[0] == staged.cic.phase[0]
        mixed.append(mixer.mix(lev[a:b], Nco(sch).block(a // 2, (b - a) // 2))[0::2])
    assert fused.cic.saturated[0] == staged.cic.saturated[0]
    v = np.concatenate(mixed).astype(object)  # exact Python integers
    for _ in range(order):
        v = np.cumsum(v)
    assert (max(abs(int(w)) for w in v) > 1 << 63) == (order >= 4)


def test_receiver_first_output_and_dc_bit_exact():
    """A constant input with the NCO at zero frequency and phase (LO = peak + 0j) gives, once
    the whole impulse response lies on n >= 0, the constant predicted in integers from the
    documented formats: mixer L peak, CIC rhaz(L peak (RM)^N, G), FIR unity DC gain (taps sum
    2^(C-1): rhaz(c 2^(C-1), C-1) = c), requantiser rhaz(c Gw, 16).  The first recorded
    sample is chain output ``first_output`` = k0 and is already that constant; chain output
    k0 - 1 (in the taps, not recorded) is not (its support reaches n < 0)."""
    cfg = FirmwareConfig(adc=AdcConfig(8), cic=CicConfig(3, 24, 1), fir=FirConfig(31, 2, 16))
    sch = NcoSchedule(cfg.nco, 4096, np.array([0]), np.array([0]), 0)
    gw = 1229  # ~ 0.3 of the 16-bit full scale at the output
    rx = StationReceiver(cfg, 1.0, [sch], [gw])
    k0, D = cfg.first_output, cfg.decimation
    n = (k0 + 20) * D
    v = np.array([0.3 - 0.2j])
    x = np.full(n, v[0])
    taps = [{}]
    out = rx.process(x, taps)[0]
    lev = reference_levels(v, cfg.adc, 1.0)  # (I, Q) levels
    half = 1 << (cfg.adc.bits - 1)
    assert lev.tolist() == [2 * math.floor(0.3 * half) + 1, 2 * math.floor(-0.2 * half) + 1]
    mixed = lev * cfg.nco.peak
    c = rhaz_ref(mixed * (cfg.cic.ratio * cfg.cic.delay) ** cfg.cic.order, cfg.cic.growth_bits)
    want, nsat = sat_ref(rhaz_ref(c * gw, GAIN_FRAC_BITS), 32767)
    assert nsat == 0 and np.all(np.abs(want) > 3000)
    fir = taps[0]["fir"]
    np.testing.assert_array_equal(fir[2 * k0:].reshape(-1, 2), np.tile(c, (20, 1)))
    assert not np.array_equal(fir[2 * (k0 - 1): 2 * k0], c)
    np.testing.assert_array_equal(out.reshape(-1, 2), np.tile(want, (20, 1)))
    # the support of output k0 starts at n >= 0, that of k0 - 1 at n < 0
    half_span = ((cfg.fir.taps - 1) * cfg.cic.ratio + cfg.cic.span_samples - 1) / 2
    start = [k * D + cfg.centre_offset_samples - half_span for k in (k0 - 1, k0)]
    assert start[1] >= 0 > start[0]


def _sine_describing_function(a: float, bits: int) -> float:
    """Fundamental gain of the mid-rise N-bit quantiser for a complex sine of amplitude a
    (full-scale units) with uniformly distributed phase: 2 <Q(a cos t) cos t> / a, midpoint
    rule over 2^20 phases.  It differs from 1 by O((LSB/a)^(3/2)) ~ 1e-3 at 8 bits: the
    signal-correlated part of the quantisation error of a pure tone."""
    k = 1 << 20
    t = (np.arange(k) + 0.5) * (2 * np.pi / k)
    half = 1 << (bits - 1)
    u = a * np.cos(t)
    q = (2 * np.clip(np.floor(u * half), -half, half - 1) + 1) / 2.0**bits
    return float(2 * np.mean(q * np.cos(t)) / a)


@pytest.mark.parametrize("cfg", [
    FirmwareConfig(),  # production: 8-bit ADC, P = 12, CIC (4, 64, 1), 63 taps; c0 integer
    FirmwareConfig(adc=AdcConfig(6), nco=NcoConfig(48, 8, 12, 256), cic=CicConfig(3, 24, 1),
                   fir=FirConfig(31, 2, 16)),  # gain (RM)^N / 2^G = 0.84375, c0 = k + 1/2
], ids=["default", "small"])
def test_receiver_tone_amplitude_and_phase(cfg):
    """A noiseless tone a exp(j(2 pi f n / fs + phi)) at IF f.  Channel 0 has its NCO at f
    (the tone comes out at DC), channel 1 at f - df (it comes out rotating at df, 0.8 of the
    passband edge, so a timing error of one ADC sample moves its phase by 2 pi df / fs =
    0.016 rad).  Recorded sample m is predicted from the documented formats and timing:

        z_m = a DF 2^N peak cic.gain (Gw / 2^16) H(df) sinc(pi 2^-P) exp(j psi_m),
        psi_m = 2 pi f n_c / fs + phi - 2 pi nco_cycles(n_c) + pi 2^-P,
        n_c = (first_output + m) D + centre_offset_samples,

    DF the ADC's describing function for this sine (quadrature), H(df) = the CIC closed form
    times the symmetric FIR's zero-phase response from its integer taps, and the phase
    truncation (addr = floor(acc / 2^(W-P))) leaving a phase error uniform in [0, 2^-P)
    cycles: mean +pi 2^-P rad, mean exp magnitude sinc.

    Tolerances.  Random-like errors per output, modelled as white: ADC rounding (variance 1/3
    level^2 per component, LSB = 2 level units) and the truncation phase error (variance
    (2 pi 2^-P)^2 / 12), each through the unit-DC response h (times sum h^2); deterministic
    bounds: requantiser, FIR and CIC rounding (1/2 LSB each, through the gains after them)
    and LUT amplitude rounding (1/2 LSB per component of a word of peak 2^(A-1) - 1).  Per
    sample |z - z_pred| <= 6 sigma + bounds; the mean phase over M samples within
    5 sigma_phase / sqrt(M) + bounds (the test checks that it rejects the prediction without the
    truncation bias, and channel 1's with the centre time off by half a sample)."""
    _, hq = design(cfg.fir, cfg.cic)
    hn = cfg.impulse_response(hq)
    P, N = cfg.nco.lut_addr_bits, cfg.adc.bits
    D, k0, c0, R = cfg.decimation, cfg.first_output, cfg.centre_offset_samples, cfg.cic.ratio
    fs, M = 64e6, 160
    n = (k0 + M + 2) * D
    a, phi = 0.5, 0.7
    f_if = 0.3 * (math.sqrt(5) - 1) / 2 * fs
    fp = cfg.fir.pass_fraction * 0.5 / D
    df = 0.8 * fp * fs
    a_fir = a * cfg.adc.level_per_unit * cfg.nco.peak * cfg.cic.gain
    gw = gain_word(0.4 * 32767 / a_fir)
    U = cfg.nco.update_samples
    T = 16 * U
    sch = [NcoSchedule.from_frequency(cfg.nco, lambda m, f=f: np.full(np.shape(m), f), fs, T,
                                      n // T + 1, ph)
           for f, ph in ((f_if, 0.123), (f_if - df, 0.877))]
    rx = StationReceiver(cfg, 1.0, sch, [gw, gw])
    t = np.arange(n)
    out = rx.process(a * np.exp(1j * (2 * np.pi * f_if / fs * t + phi)))
    assert rx.counters() == {"adc_clipped": 0, "channels": [
        {"cic_saturated": 0, "fir_saturated": 0, "requant_saturated": 0}] * 2}
    g_out = gw / 2**GAIN_FRAC_BITS
    dfun = _sine_describing_function(a, N)
    lsb_p = 2.0**-P
    sig_adc = math.sqrt(np.sum(hn**2) / 3) * cfg.nco.peak * cfg.cic.gain * g_out
    sig_ph = 2 * math.pi * lsb_p / math.sqrt(12) * math.sqrt(np.sum(hn**2))
    fir_abs = np.abs(hq).sum() / hq.sum()
    det = math.sqrt(2) * 0.5 * (1 + g_out + fir_abs * g_out
                                + (a * 2**N + 1) * cfg.cic.gain * np.abs(hn).sum() * g_out)
    m = np.arange(M)
    nc = (k0 + m) * D + c0
    assert (c0 % 1 == 0.5) == (cfg.cic.order * (R - 1) % 2 == 1)
    L = hq.size
    for s, o, dfc in zip(sch, out, (0.0, df), strict=True):
        z = o[0::2][:M] + 1j * o[1::2][:M]
        h_f = np.sum(hq * np.cos(2 * np.pi * dfc / fs * R * (np.arange(L) - (L - 1) / 2)))
        H = cfg.cic.response(np.array([dfc / fs]))[0] * h_f / hq.sum()
        amp = a_fir * dfun * g_out * H * math.sin(math.pi * lsb_p) / (math.pi * lsb_p)
        psi = 2 * np.pi * f_if / fs * nc + phi - 2 * np.pi * s.cycles_at(nc) + math.pi * lsb_p
        zp = amp * np.exp(1j * psi)
        sig = math.sqrt(2 * sig_adc**2 + (amp * sig_ph) ** 2)
        assert np.max(np.abs(z - zp)) <= 6 * sig + det
        tol = (5 * sig / math.sqrt(M) + det) / amp
        dphi = np.angle(z / zp)
        assert abs(np.mean(dphi)) <= tol
        # the test resolves the truncation bias and, off DC, half an ADC sample of timing
        assert abs(np.mean(dphi) + math.pi * lsb_p) > tol
        if dfc:
            for shift in (-0.5, 0.5):
                wrong = (2 * np.pi * f_if / fs * (nc + shift) - 2 * np.pi * s.cycles_at(nc + shift))
                assert abs(np.mean(np.angle(z * np.exp(-1j * (wrong + phi + math.pi * lsb_p)))
                           )) > 3 * tol
