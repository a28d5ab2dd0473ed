"""The timestamp unit (firmware_model/timestamp.py): 1PPS latches.

How its expectations are made (theory or an independent computation, never a number
copied from the model; seeded inputs, tolerances from the statistics): fw_reference.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_model.timestamp import TimestampConfig, comparisons_from_latches, latch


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
