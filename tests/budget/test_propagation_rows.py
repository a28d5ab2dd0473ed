"""The budget's propagation rows: the dispersive delay of a plan is the plasma law, and the
Monte Carlo's noiseless plasma sessions measure the bias their own truth predicts, signed,
inside the interval of their mean (an S-band plan and a x10 solar wind make the bias ~0.2 ns,
far above the chain's floor)."""

import math

import pytest
from conftest import noise_off

from rings_payload.budget import montecarlo as mc
from rings_payload.budget import propagation as pr
from rings_payload.budget.report import rows_for
from rings_payload.constants import C_M_PER_S, K_PLASMA_M3_PER_S2
from rings_payload.emulator.model import PROPAGATION_OFF


def test_two_tone_dispersive_delay_is_the_plasma_law():
    """Two tones: K dTEC / (c f_a f_b); three tones, equal and unequal weights: the weighted
    least-squares slope of f p(f) = -K dTEC / (c f), computed here by numpy.polyfit."""
    import numpy as np

    dtec = 3.0e16
    got = pr.dispersive_delay_s([2.3e9, 2.31e9], [1.0, 1.0], dtec)
    assert got == pytest.approx(K_PLASMA_M3_PER_S2 * dtec / (C_M_PER_S * 2.3e9 * 2.31e9),
                                rel=1e-12)
    f = np.array([2.2e9, 2.3e9, 2.45e9])
    slope = np.polyfit(f, -K_PLASMA_M3_PER_S2 * dtec / (C_M_PER_S * f), 1)[0]
    assert pr.dispersive_delay_s(f, [1.0] * 3, dtec) == pytest.approx(slope, rel=1e-9)
    # unequal weights: the weighted slope, numpy.polyfit with weights 1/sigma
    w = np.array([1.0, 3.0, 0.5])
    slope_w = np.polyfit(f, -K_PLASMA_M3_PER_S2 * dtec / (C_M_PER_S * f), 1, w=1 / w)[0]
    assert pr.dispersive_delay_s(f, w, dtec) == pytest.approx(slope_w, rel=1e-9)


def test_plasma_row_measures_its_predicted_bias(tmp_path):
    """Noiseless sessions, S band, solar wind x10: the sessions' mean angle error as a delay
    equals minus the plan's dispersive delay of their differential TEC, within the mean's
    95 % interval, and that bias is > 20 such half-widths from zero; the vacuum floor row is
    consistent with zero; the other sources run in the vacuum world."""
    tones = [dict(name="c", freq_hz=2.3e9), dict(name="t", freq_hz=2.3001e9)]
    base = noise_off().replace(tones=tones,
                               propagation={**PROPAGATION_OFF, "solar_plasma_scale": 10.0})
    assert mc.source_scenario(base, "snr").propagation.solar_plasma_scale == 0.0
    res = [mc.run_one(t) for t in mc.tasks(base, 3, 1, ("noiseless", "plasma"))]
    summary = mc.summarise(res)
    by = {r["key"]: r for r in rows_for(base, summary)}
    row = by["table.plasma"]
    lo, hi = row["measured_ci95"]
    assert row["check"] == "consistent", row
    assert row["predicted"] < 0 and abs(row["predicted"]) > 0.1e-9
    assert abs(row["predicted"]) > 20 * 0.5 * (hi - lo)
    assert row["recomputed"] == pytest.approx(row["predicted"], rel=0.01)
    floor = by["budget.noiseless_floor"]
    assert floor["check"] == "consistent" and abs(floor["measured"]) < 1e-12
    assert by["table.relativity"]["recomputed"] == 0.0  # relativity off: nothing to miss
    assert math.isfinite(by["table.rss"]["recomputed"])
