"""The CIC decimator (firmware_model/cic.py): closed-form response, Hogenauer growth.

How its expectations are made (theory or an independent computation, never a number
copied from the model; seeded inputs, tolerances from the statistics): fw_reference.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from fw_reference import chunk_sizes, rhaz_ref, sat_ref, split

from firmware_model.cic import Cic, CicConfig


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
