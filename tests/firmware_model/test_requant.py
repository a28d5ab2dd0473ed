"""The requantiser against quantisation theory."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from firmware_model.requant import GAIN_FRAC_BITS, gain_word, requantise, requantise_int


def test_rounding_and_saturation():
    x = np.array([0.5 + 0j, -0.5 + 1.5j, -2.5 - 0.49j, 40000 - 40000j])
    q, sat = requantise(x, 1.0, 16)
    assert q.dtype == np.int16
    assert q.tolist() == [1, 0, -1, 2, -3, 0, 32767, -32767]  # half away from zero
    assert sat == 2


@pytest.mark.parametrize("bits", [8, 12, 16])
def test_sqnr_of_full_scale_sine(bits):
    """SQNR of a full-scale sine with a uniform N-bit quantiser: 6.02 N + 1.76 dB."""
    n = 200_000
    full = 2 ** (bits - 1) - 1
    ph = 2 * np.pi * 0.1234567 * np.arange(n) + 0.1
    x = full * np.exp(1j * ph)
    q, sat = requantise(x, 1.0, 16 if bits > 8 else 8)
    assert sat == 0
    err = q.astype(float) - np.stack([x.real, x.imag], 1).ravel()
    sqnr_db = 10 * np.log10((full**2 / 2) / np.mean(err**2))
    assert sqnr_db == pytest.approx(6.02 * bits + 1.76, abs=0.15)
    if bits >= 12:  # the uniform-error model needs many levels per period of the sine
        assert np.mean(err**2) == pytest.approx(1 / 12, rel=0.02)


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
