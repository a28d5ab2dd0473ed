"""The FIR (firmware_model/fir.py): integer design, combined CIC+FIR response, streaming.

How its expectations are made (theory or an independent computation, never a number
copied from the model; seeded inputs, tolerances from the statistics): fw_reference.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from fw_reference import chunk_sizes, rhaz_ref, sat_ref, split

from firmware_model.cic import CicConfig
from firmware_model.fir import Fir, FirConfig, design
from firmware_model.receiver import FirmwareConfig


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
