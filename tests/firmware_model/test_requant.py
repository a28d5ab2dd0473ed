"""The requantiser against quantisation theory."""

from __future__ import annotations

import numpy as np
import pytest

from firmware_model.requant import requantise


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
