"""The truth's world (issue 27): the barycentric light time with Shapiro delays, the media on
each ray, and the ground's consensus model beside it -- each checked against an independent
computation (numerical quadrature of the defining integral, Skyfield's own positions, a
published density), not against itself."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from rings_payload.constants import (
    C_M_PER_S,
    GM_EARTH_TDB_M3_PER_S2,
    GM_SUN_M3_PER_S2,
    R_EARTH_EQ_M,
    R_SUN_M,
    TECU_PER_M2,
)
from rings_payload.correlator.consensus import ConsensusModel
from rings_payload.emulator import lighttime_truth as lt
from rings_payload.emulator import media
from rings_payload.emulator import model as session_model
from rings_payload.emulator.spacetime import SolarSystem
from rings_payload.errors import ScenarioError
from rings_payload.geometry.delaypoly import pair_delay_s
from rings_payload.geometry.ephemeris import de421, skyfield_time
from rings_payload.scenario import default


@pytest.fixture(scope="module")
def world():
    scn = default().replace(propagation=session_model.PROPAGATION_WORLD)
    m = session_model.build(scn)
    sky = SolarSystem(scn.epoch, -600.0, scn.duration_s + 100.0)
    return scn, m, sky


def test_shapiro_closed_form_is_the_ray_integral(world):
    """(2GM/c^3) ln((r1 + r2 + rho)/(r1 + r2 - rho)) is the integral of 2GM/(c^3 r) along the
    straight ray: quadrature of that integral for the Sun on the default session's ray."""
    scn, m, sky = world
    t = np.array([10.0])
    _, s, X, XT = lt.emission(sky, m.eph_true[0], m.target_true, t)
    got = float(lt.shapiro_s(sky, X, s, XT, bodies=("sun",))[0])
    # the Sun where shapiro_s takes it: at the ray's closest approach (it moves < 5 km)
    a, b = XT[0].astype(float), X[0].astype(float)
    sun = sky.earth_m(float(s[0]))[0] + sky.body_m("sun", float(s[0]))[0]
    rho = float(np.linalg.norm(b - a))

    def integrand(q):
        return 2 * GM_SUN_M3_PER_S2 / C_M_PER_S**3 / np.linalg.norm(a + q * (b - a) - sun)

    want = quad(integrand, 0.0, 1.0, epsrel=1e-13)[0] * rho
    # the Sun's position differs between reception and closest approach by < 30 km of 1.5e11
    assert got == pytest.approx(want, rel=3e-6)
    assert 8.0e-6 < got < 9.0e-6  # ~8.35 us of solar delay on a 0.7 AU ray at 39 deg SEP


def test_differential_shapiro_from_skyfield_positions(world):
    """The truth's relativistic differential delay minus the Newtonian one is the Sun's and
    Earth's differential Shapiro delay computed here from Skyfield's own Sun and the true
    positions (the issue's 4.37 ns), plus the second-order terms of the transformation
    (``U/c^2``, ``V^2/c^2``, TDB's rate: each ~1e-8 of the 0.14 s delay)."""
    scn, m, sky = world
    t1 = np.array([0.0, 60.0, 120.0])
    rel = m.true_pair_delay_s(t1)
    newt = np.array([pair_delay_s(m.newtonian, float(t)) for t in t1])
    with de421() as (ts, eph):
        tt = skyfield_time(ts, scn.epoch, t1)
        rot = skyfield_time(ts, scn.epoch, 0.0).M
        sun = np.einsum("ij,jn->ni", rot, (eph["sun"] - eph["earth"]).at(tt).position.m)
    r0 = np.linalg.norm(m.target_true.position_m(0.0)[0]) / C_M_PER_S
    xt = m.target_true.position_m(t1 - r0)
    delays = []
    for gm, body in ((GM_SUN_M3_PER_S2, sun), (GM_EARTH_TDB_M3_PER_S2, 0 * sun)):
        per = []
        for eph_j in m.eph_true:
            x = eph_j.position_m(t1)
            r1 = np.linalg.norm(x - body, axis=1)
            r2 = np.linalg.norm(xt - body, axis=1)
            rho = np.linalg.norm(x - xt, axis=1)
            per.append(2 * gm / C_M_PER_S**3 * np.log((r1 + r2 + rho) / (r1 + r2 - rho)))
        delays.append(per[0] - per[1])
    shapiro = delays[0] + delays[1]
    assert np.all(np.abs(shapiro[0] - 4.40e-9) < 0.05e-9)  # Sun 4.38 ns + Earth 32 ps
    second = (rel - newt) - shapiro
    assert np.all(np.abs(second) < 2e-8 * np.abs(rel))
    assert np.all(np.abs(second) > 1e-10)  # present: 0.57 ns here


def test_ground_model_within_one_percent_of_sigma_and_shapiro_bias(world):
    """The ground's consensus model (Skyfield TDB, Sun and Earth only, Newton's method) on the
    true geometry agrees with the truth's differential delay to < 1 % of the session's
    1.39 ns delay sigma; without its Shapiro term it is off by the Sun's and Earth's
    differential delay (4.41 ns), the bias the test of the angle shows."""
    scn, m, sky = world
    t1 = np.linspace(0.0, scn.duration_s, 5)
    truth = m.true_pair_delay_s(t1)
    from rings_payload.emulator.truth import ground_model_delay_s

    resid = truth - ground_model_delay_s(m, t1)
    assert np.all(np.abs(resid) < 0.01 * 1.39e-9)
    cm = ConsensusModel(scn.epoch, -600.0, scn.duration_s + 62.0, terms=("geometry",))
    ref = cm.light_time_s(m.eph_true[0], m.target_true, 0.0)[0]
    no = [cm.light_time_s(e, m.target_true, t1) - ref for e in m.eph_true]
    full = [lt.light_time_s(sky, e, m.target_true, t1) for e in m.eph_true]
    d_full = (full[0] - full[1]).astype(float)
    d_no = (no[0] - no[1]).astype(float)
    assert np.all(np.abs((d_full - d_no) - 4.41e-9) < 0.06e-9)


def test_solar_wind_closed_form_matches_quadrature():
    """The Leblanc et al. column in closed form equals quadrature of the density, and the
    density is the published 7.2 cm^-3 at 1 AU."""
    def density(r_m):
        r = r_m / R_SUN_M
        return sum(c * 1e6 * r ** -n for c, n in media.LEBLANC_TERMS)

    assert density(1.495978707e11) / 1e6 == pytest.approx(7.2, abs=0.1)
    sun = np.zeros(3)
    a = np.array([1.0e11, -4.0e10, 3.0e9])
    b = np.array([-2.0e10, 1.2e11, -1.0e9])
    got = media.solar_wind_tec_m2(sun, a, b)
    length = np.linalg.norm(b - a)
    want = quad(lambda q: density(np.linalg.norm(a + q * (b - a))), 0, 1, epsrel=1e-12)[0]
    assert got == pytest.approx(want * length, rel=1e-9)


def test_chapman_layer_column_is_its_vtec():
    """A vertical ray from the surface through the Chapman layer (plasmasphere off) collects
    the layer's declared vertical TEC (its integral is exactly VTEC over the whole line;
    below the ground and above 12 R_E it is < 1e-9 of it)."""
    prop = default().replace(propagation={"plasmasphere_scale": 0.0,
                                          "ionosphere_vtec_tecu": 25.0}).propagation
    x = np.array([R_EARTH_EQ_M, 0.0, 0.0])
    tec = media.earth_tec_m2(prop, x, np.array([1.0, 0.0, 0.0]), 1e11)
    assert tec / TECU_PER_M2 == pytest.approx(25.0, rel=1e-6)


def test_grazing_ray_and_occultation():
    """A ray that grazes the ionosphere collects far more than the vertical column (the
    slant path through a spherical shell); a ray through the Earth is refused in one line."""
    prop = default().replace(propagation=session_model.PROPAGATION_WORLD).propagation
    u = np.array([0.0, 1.0, 0.0])
    x = np.array([R_EARTH_EQ_M + 400e3, -4.2e7, 0.0])
    slant = media.earth_tec_m2(prop, x, u, 1e11)
    assert slant / TECU_PER_M2 > 5 * prop.ionosphere_vtec_tecu
    with pytest.raises(ScenarioError, match="behind the Earth"):
        media.check_above_limb(np.array([R_EARTH_EQ_M * 0.5, -4.2e7, 0.0]), u, 1e11, "here")


def test_tone_phase_delay_is_the_plasma_law(world):
    """Each tone carries ``-K TEC / (c f^2)`` on top of the non-dispersive delay."""
    scn, m, _ = world
    t = np.array([5.0, 50.0])
    for k, tone in enumerate(scn.tones):
        got = m.delay_of_tone(1, k)(t) - m.delay_true[1](t)
        want = -40.308193 * m.media.tec_m2(1, t) / (C_M_PER_S * tone.freq_hz**2)
        assert np.allclose(got, want, rtol=1e-6, atol=1e-18)
    assert math.isclose(m.media.tec_m2(0, 5.0) / TECU_PER_M2, 116.7, rel_tol=0.01)
