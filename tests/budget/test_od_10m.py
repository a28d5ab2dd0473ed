"""The orbit-determination term at 10 m (issue 18): the angle error of a session is the linear
prediction of its own drawn orbit errors, that prediction's rms is the budget's
``|cos theta| sqrt(2/3) od / c``, and the default run's 10 m excess (17.9 ns measured against
13.5 ns) is its 30 draws, which the report's OD rows now predict."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rings_payload import scenario
from rings_payload.budget import montecarlo as mc
from rings_payload.budget.recompute import geometry, od_equivalent_delay_s
from rings_payload.budget.report import rows_for
from rings_payload.constants import C_M_PER_S
from rings_payload.emulator import model as em
from rings_payload.geometry.angle import solve_theta, theta_of
from rings_payload.geometry.lighttime import wavefront_at_station1
from rings_payload.geometry.orbits import (
    IntegratedOrbit,
    TableEphemeris,
    circular_mean_motion_rad_per_s,
    geo_initial_state,
    geostationary_radius_m,
)
from rings_payload.geometry.timebase import gmst_rad
from rings_payload.util.parallel import map_tasks


def _short():
    return scenario.default().replace(session={"duration_s": 10.0}, receiver={"model": "fast"})


def _as_delay(x):
    return x["theta_error_rad"] * x["baseline_m"] * math.sin(x["theta_rad"]) / C_M_PER_S


def test_a_10m_session_measures_the_linear_prediction_of_its_drawn_orbit_errors():
    """Through the whole chain (emulator, recordings, correlator), noise and clocks off: the
    angle error as a delay equals cos(theta) b_hat . (dX_2 - dX_1) / c of the session's own
    ground orbits to 1e-3 of the term's rms (it is ~1e-4: the correlator's noiseless delay
    residual)."""
    sc = _short()
    _, th = geometry(sc)
    pop = od_equivalent_delay_s(10.0, th)
    res = map_tasks(mc.run_one, mc.tasks(sc, 3, 0, ("od_10m",)), workers=0)
    for x in res:
        assert abs(x["od_linear_delay_s"]) > 0.05 * pop  # the draws are not all tiny
        assert abs(_as_delay(x) - x["od_linear_delay_s"]) < 1e-3 * pop, x["k"]


def test_the_exact_linear_map_of_the_orbit_errors_gives_the_budget_prediction_at_10m():
    """Each of the 12 drawn components (position and velocity of both satellites) perturbed
    through the ground's integrated, tabulated orbit and the near-field angle solution:
    the rms of the resulting angle error at the 10 m draw sigmas is |cos theta| sqrt(2/3)
    od / c to 1e-3 (no missing velocity or near-field term), and the velocity errors
    contribute under 1 % of it."""
    sc = _short()
    m = em.build(sc)
    b_m, th = geometry(sc)
    lo, hi = -em.MARGIN_S, sc.duration_s + em.MARGIN_S
    grid = lo + em.EPHEMERIS_STEP_S * np.arange(math.ceil((hi - lo) / em.EPHEMERIS_STEP_S) + 1)
    g0 = gmst_rad(sc.epoch, 0.0)
    s0 = [geo_initial_state(g0 + math.radians(s.longitude_deg), math.radians(s.inclination_deg),
                            s.radius_m) for s in sc.stations]
    t1 = 0.5 * sc.duration_s
    wf = wavefront_at_station1(m.eph_true[0], m.eph_true[1], m.target_true, np.array([t1]))

    def err(d):
        eph = []
        for s, dj in zip(s0, (d[:6], d[6:]), strict=True):
            g = IntegratedOrbit(s + dj, lo - 1, grid[-1] + 1)
            eph.append(TableEphemeris(grid, *g.table(grid)))
        ang = solve_theta(eph[0], eph[1], m.target_true, t1, float(wf.delay_s[0]))
        return (ang.theta_rad - float(theta_of(wf)[0])) * b_m * math.sin(th) / C_M_PER_S

    sig = 10.0 / math.sqrt(3.0)
    sig_v = sig * circular_mean_motion_rad_per_s(geostationary_radius_m())
    w = np.array(([sig] * 3 + [sig_v] * 3) * 2)
    jw = np.zeros(12)
    for i in range(12):
        d = np.zeros(12)
        d[i] = w[i]
        jw[i] = 0.5 * (err(d) - err(-d))
    want = od_equivalent_delay_s(10.0, th)
    assert math.sqrt(np.sum(jw**2)) == pytest.approx(want, rel=1e-3)
    vel = np.r_[jw[3:6], jw[9:12]]
    assert math.sqrt(np.sum(vel**2)) < 0.01 * want


@pytest.mark.slow
def test_the_od_rows_check_their_sessions_draws_and_the_10m_excess_is_the_draws():
    """30 sessions per OD source with the default run's seed 0 (the same draws as a 120 s
    session: the orbit errors do not depend on the duration).  At 10 m the measured spread
    is ~1.32x the population value, which lies outside its 95 % interval (the issue's
    17.9 ns against 13.5 ns); the sessions' own drawn errors predict it, and with that
    prediction every OD row is consistent at 0.5, 10 and 100 m."""
    sc = _short()
    n = 30
    res = map_tasks(mc.run_one, mc.tasks(sc, n, 0, ("od", "od_10m", "od_100m")), workers=0)
    s = mc.summarise(res)
    _, th = geometry(sc)
    # the old comparison: the 10 m draws' spread excludes the population value
    meas, pop = s["od_10m"]["theta_as_delay"], od_equivalent_delay_s(10.0, th)
    assert not meas.lo <= pop <= meas.hi
    assert meas.std / pop == pytest.approx(1.32, abs=0.02)
    # which is the draws: the linear prediction of the same sessions has the same spread
    for src in ("od", "od_10m", "od_100m"):
        assert s[src]["od_linear"].std == pytest.approx(s[src]["theta_as_delay"].std, rel=3e-3)
    rows = {r["key"]: r for r in rows_for(sc, s)}
    for key in ("table.od", "od.angle_scenario", "od.ordinary_10m", "od.ordinary_100m"):
        assert rows[key]["check"] == "consistent", (key, rows[key])
        assert rows[key]["sessions"] == n
    assert rows["od.ordinary_10m"]["predicted"] == pytest.approx(meas.std, rel=1e-3)
    assert "population value" in rows["od.ordinary_10m"]["note"]
