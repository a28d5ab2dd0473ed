"""The GEO clocks' proper time (issue 27, item 1): the rate on a circular GEO against its
closed form, an eccentric orbit's periodic term against Ashby's, the term in the truth's
clocks and their 1PPS comparisons with ``[propagation].relativity``, and the ground's GNSS fit
taking it out of the correlated delay.  Relativity off, the clocks are those of old."""

import json
import math

import numpy as np
import pytest
from conftest import noise_off, short

from rings_payload.constants import C_M_PER_S, GM_EARTH_M3_PER_S2, J2_EARTH, L_G, R_EARTH_EQ_M
from rings_payload.correlator.pipeline import correlate
from rings_payload.emulator import model as session_model
from rings_payload.emulator import propertime
from rings_payload.emulator.propertime import proper_time_s
from rings_payload.emulator.session import generate
from rings_payload.emulator.truth import Truth
from rings_payload.geometry.orbits import (
    IntegratedOrbit,
    geo_initial_state,
    geostationary_radius_m,
)

GM, C2 = GM_EARTH_M3_PER_S2, C_M_PER_S**2
#: the orbits' DOP853 rtol (1e-13) on the rate's (U + v^2/2)/c^2 = 1.6e-10: the proper-time
#: rate is known to 1.6e-23 s/s; composite Simpson on 1 s is exact for a constant rate and
#: below 3e-29 s/s for the periodic part (propertime's notes)
RATE_TOL = 3e-23


def test_circular_geo_rate_is_lg_minus_three_gm_over_two_c2_a():
    """Equatorial circular GEO, two-body + J2: x_rel is a line of slope
    L_G - 3GM/(2c^2 a) (1 + 5/6 J2 (a_E/a)^2) = +5.39151e-10 (the J2 factor: -3.26e-15),
    64.70 ns after 120 s."""
    a = geostationary_radius_m()
    t = np.arange(0.0, 3601.0)
    x = proper_time_s(IntegratedOrbit(geo_initial_state(0.3), -10.0, 3610.0), t)
    slope = np.polyfit(t, x, 1)[0]
    kepler = L_G - 1.5 * GM / (C2 * a)
    want = kepler - 1.5 * GM / (C2 * a) * (5.0 / 6.0) * J2_EARTH * (R_EARTH_EQ_M / a) ** 2
    assert abs(slope - want) < RATE_TOL
    assert abs(slope - kepler) > 1e7 * RATE_TOL  # the J2 term is resolved
    assert want == pytest.approx(5.39151e-10, abs=1e-15)
    assert x[0] == 0.0 and x[120] == pytest.approx(64.70e-9, abs=0.005e-9)


def test_eccentric_orbit_has_ashbys_periodic_term():
    """A two-body orbit of e = 0.01 at the GEO radius, over a day: x_rel(t) = (L_G -
    3GM/(2c^2 a)) t - 2 sqrt(GM a) e (sin E(t) - sin E(0)) / c^2 (Ashby 2003, Sec. 5), E from
    Kepler's equation (not from the integrated orbit), 28.8 ns in amplitude."""
    a, e, nu = geostationary_radius_m(), 0.01, 1.0
    p = a * (1 - e * e)
    r, h = p / (1 + e * math.cos(nu)), math.sqrt(GM * p)
    s0 = [r * math.cos(nu), r * math.sin(nu), 0.0,
          -GM / h * math.sin(nu), GM / h * (e + math.cos(nu)), 0.0]
    t = np.arange(-9000.0, 79001.0)
    x = proper_time_s(IntegratedOrbit(s0, -9010.0, 79010.0, j2=0.0), t, j2=0.0)
    e0 = 2 * math.atan(math.sqrt((1 - e) / (1 + e)) * math.tan(nu / 2))
    m = e0 - e * math.sin(e0) + math.sqrt(GM / a**3) * t
    ecc = m.copy()
    for _ in range(8):  # Newton on Kepler's equation: quadratic, e = 0.01
        ecc -= (ecc - e * np.sin(ecc) - m) / (1 - e * np.cos(ecc))
    amp = 2 * math.sqrt(GM * a) * e / C2
    want = (L_G - 1.5 * GM / (C2 * a)) * t - amp * (np.sin(ecc) - math.sin(e0))
    assert amp == pytest.approx(28.85e-9, abs=0.01e-9)
    # the rate's tolerance over the 88 000 s span
    assert np.max(np.abs(x - want)) < RATE_TOL * 88_000.0


def test_clocks_carry_the_term_with_relativity_and_are_those_of_old_without():
    """The default clocks (paper-rb, offsets and rates): relativity on minus off is x_rel on
    the clock's grid and in every 1PPS comparison (the same noise draws); off, no term, and a
    perfect clock is still None with no comparisons."""
    base = short()
    off, on = (session_model.build(base.replace(propagation={"relativity": rel}))
               for rel in (False, True))
    for j, (c_off, c_on) in enumerate(zip(off.clocks, on.clocks, strict=True)):
        assert c_off.extra_grid_s is None
        orbit = IntegratedOrbit(on.eph_true[j].state0, c_on.t_s[0] - 1, c_on.t_s[-1] + 1)
        x_rel = proper_time_s(orbit, c_on.t_s)
        assert np.allclose(c_on.extra_grid_s, x_rel, rtol=0, atol=1e-20)
        assert np.allclose(c_on.x_grid_s - c_off.x_grid_s, x_rel, rtol=0, atol=1e-20)
        (k_on, z_on), (k_off, z_off) = on.pps[j], off.pps[j]
        assert np.array_equal(k_on, k_off)
        assert np.allclose(z_on - z_off, proper_time_s(orbit, k_on), rtol=0, atol=1e-20)
        assert abs(c_on.x_s(120.0) - c_off.x_s(120.0) - 64.70e-9) < 0.005e-9
    perfect = session_model.build(noise_off())
    assert perfect.clocks == [None, None] and perfect.pps == [None, None]


def test_the_gnss_fit_takes_the_proper_time_out_of_the_delay(tmp_path, monkeypatch):
    """Noise off, perfect clocks, relativity on: each clock is its proper time (truth.h5's
    /clock/<id>/proper_time_s) and the 1PPS comparisons carry it; the correlated delay is
    that of the same session with the term set to zero (the same GNSS noise draws), to the
    1PPS latch quantisation the two sessions do not share: the clock fit's formal sigma
    scaled by quantisation rms over GNSS sigma, for two stations in two sessions, x 5."""
    scn = noise_off().replace(propagation={"relativity": True})
    err, fits = [], []
    for name in ("term", "zero"):
        if name == "zero":
            monkeypatch.setattr(propertime, "clock_term", lambda eph, lo, hi: np.zeros_like)
        out = tmp_path / name
        out.mkdir()
        generate(scn, out)
        res = correlate(sorted(str(p) for p in out.glob("*.sigmf-collection")))
        tr = Truth.load(out / "truth.h5")
        err.append(res.solution.delay_s - tr.delay_at(res.t1_s))
        fits.append(res.clocks)
        if name == "term":
            m = session_model.build(scn)
            for j, sid in enumerate(tr.station_ids):
                t_s, tau_s = tr.proper_time[sid]
                assert np.array_equal(tau_s, m.clocks[j].extra_grid_s)
                assert np.array_equal(tr.clock_x[sid][1], tau_s)  # the whole clock error
            meta = json.loads(next(out.glob("*.sigmf-meta")).read_text())
            pps = meta["global"]["rings:time"]["gnss_1pps"]
            q_over_sigma = pps["quantisation_rms_s"] / pps["sigma_s"]
    # the fits saw the term: rates of +5.39e-10 against ~0 without it
    for with_term, without in zip(*fits, strict=True):
        assert with_term.coef[1] - without.coef[1] == pytest.approx(5.3915e-10, rel=1e-3)
    tol = 5 * 2 * max(f.sigma_offset_s for f in fits[0]) * q_over_sigma
    assert abs(err[0] - err[1]) < tol
    # ... while the term itself moved each clock by ~2.7 ns at the fit's centre
    assert tol < 1e-2 * 5.39e-10 * fits[0][0].t_c_s
