"""Geometry against independent computations: the exact J2 circular orbit, a second
integrator, conservation laws, and light times computed in 50-digit arithmetic (mpmath)."""

from __future__ import annotations

import math
from fractions import Fraction

import mpmath as mp
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from rings_payload.constants import (
    C_M_PER_S,
    GM_EARTH_M3_PER_S2,
    J2_EARTH,
    OMEGA_EARTH_RAD_PER_S,
    R_EARTH_EQ_M,
)
from rings_payload.geometry.angle import solve_theta, theta_of, theta_plane_wave
from rings_payload.geometry.delaypoly import DelayPolynomial
from rings_payload.geometry.lighttime import (
    DelayReference,
    relative_delay_s,
    wavefront_at_station1,
)
from rings_payload.geometry.orbits import (
    IntegratedOrbit,
    acceleration_m_per_s2,
    circular_mean_motion_rad_per_s,
    geo_initial_state,
    geostationary_radius_m,
)
from rings_payload.geometry.target import FixedTarget, SEL1Target, Target, l1_fraction
from rings_payload.geometry.timebase import parse_utc
from rings_payload.numerics.splitphase import frac_product_array, two_prod

mp.mp.dps = 50
EPOCH = parse_utc("2030-06-01T00:00:00Z")


def test_geostationary_radius():
    # two-body: (GM / omega^2)^(1/3) = 42 164.17 km; J2 pushes it out by ~0.52 km
    assert geostationary_radius_m(j2=0.0) == pytest.approx(
        (GM_EARTH_M3_PER_S2 / OMEGA_EARTH_RAD_PER_S**2) ** (1 / 3), abs=1e-6)
    r = geostationary_radius_m()
    assert circular_mean_motion_rad_per_s(r) == pytest.approx(OMEGA_EARTH_RAD_PER_S, rel=1e-15)
    assert 42_164_500 < r < 42_164_800


def test_equatorial_orbit_matches_exact_j2_circle():
    """For z = 0 the J2 force is radial: the orbit is an exact circle at the J2 mean motion."""
    lam0 = 0.3
    r = geostationary_radius_m()
    orb = IntegratedOrbit(geo_initial_state(lam0), -200.0, 3600.0)
    t = np.linspace(-200, 3600, 39)
    n = circular_mean_motion_rad_per_s(r)
    exact = r * np.stack([np.cos(lam0 + n * t), np.sin(lam0 + n * t), 0 * t], axis=1)
    err_m = np.linalg.norm(orb.position_m(t) - exact, axis=1)
    assert err_m[np.abs(t) <= 130].max() < 1e-7  # over a session: 0.1 micrometre
    assert err_m.max() < 1e-5  # over an hour: 10 micrometres


def test_inclined_orbit_against_second_integrator_and_invariants():
    s0 = geo_initial_state(1.0, math.radians(5.0))
    orb = IntegratedOrbit(s0, 0.0, 600.0)

    def rhs(_t, s):
        return np.concatenate([s[3:], acceleration_m_per_s2(s[:3])])

    t = np.linspace(0, 600, 13)
    ref = solve_ivp(rhs, (0, 600), s0, method="Radau", rtol=1e-13, atol=1e-9, t_eval=t).y.T
    assert np.abs(orb.position_m(t) - ref[:, :3]).max() < 1e-4  # 0.1 mm
    # J2 is axisymmetric: h_z is conserved; so is the energy with the J2 potential
    pos, vel = orb.position_m(t), orb.velocity_m_per_s(t)
    hz = pos[:, 0] * vel[:, 1] - pos[:, 1] * vel[:, 0]
    assert np.ptp(hz) / abs(hz[0]) < 1e-12
    rr = np.linalg.norm(pos, axis=1)
    sin2 = (pos[:, 2] / rr) ** 2
    pot = -GM_EARTH_M3_PER_S2 / rr * (
        1 - J2_EARTH * (R_EARTH_EQ_M / rr) ** 2 * (1.5 * sin2 - 0.5))
    energy = 0.5 * np.sum(vel**2, axis=1) + pot
    assert np.ptp(energy) / abs(energy[0]) < 1e-12


class LinearTarget(Target):
    """X(e) = X0 + V e: a moving target whose light time mpmath can solve exactly."""

    def __init__(self, x0, v):
        self.x0, self.v = np.asarray(x0, float), np.asarray(v, float)

    def position_m(self, e_s):
        e = np.atleast_1d(np.asarray(e_s, float))
        return self.x0 + e[:, None] * self.v

    def displacement_m(self, e1_s, e2_s):
        d = np.atleast_1d(e1_s) - np.atleast_1d(e2_s)
        return d[:, None] * self.v


def mp_light_time(x_station, t, target: LinearTarget):
    """Light time solved in 50 digits for the exact float station position ``x_station``."""
    xs = [mp.mpf(float(c)) for c in x_station]
    x0 = [mp.mpf(float(c)) for c in target.x0]
    v = [mp.mpf(float(c)) for c in target.v]
    t = mp.mpf(float(t))
    c = mp.mpf(C_M_PER_S)
    tau = mp.mpf(0)
    for _ in range(40):
        e = t - tau
        tau = mp.sqrt(sum((xs[i] - x0[i] - v[i] * e) ** 2 for i in range(3))) / c
    return tau


@pytest.fixture(scope="module")
def pair():
    from rings_payload.geometry.timebase import gmst_rad

    g0 = gmst_rad(EPOCH, 0.0)
    return [IntegratedOrbit(geo_initial_state(g0 + math.radians(lon)), -5, 130)
            for lon in (-100.0, 80.0)]


@pytest.mark.parametrize("moving", [False, True])
def test_relative_light_time_against_mpmath(pair, moving):
    u = np.array([0.8, 0.5, 0.3]) / np.linalg.norm([0.8, 0.5, 0.3])
    target = LinearTarget(1e11 * u, [2.5e4, -1.0e4, 3.0e3] if moving else [0, 0, 0])
    ref = DelayReference.at(pair[0], target, 0.0)
    tau_ref = mp_light_time(ref.pos_m, 0.0, target)
    t = np.array([0.0, 17.3, 60.0, 119.9])
    for eph in pair:
        got = relative_delay_s(eph, target, ref, t)
        for k, tk in enumerate(t):
            want = mp_light_time(eph.position_m(tk)[0], tk, target) - tau_ref
            # 1e-16 s is 3e-8 m: "well under a millimetre" by five orders of magnitude
            assert abs(got[k] - float(want)) < 1e-16


def test_differential_delay_against_mpmath(pair):
    target = LinearTarget([3e10, 9e10, 2e10], [1e4, 2e4, -5e3])
    t1 = 42.0
    wf = wavefront_at_station1(pair[0], pair[1], target, t1)
    # independent: emission from station 1's light time, then station 2's reception time
    c = mp.mpf(C_M_PER_S)
    e = mp.mpf(t1) - mp_light_time(pair[0].position_m(t1)[0], t1, target)
    xt = [mp.mpf(float(target.x0[i])) + mp.mpf(float(target.v[i])) * e for i in range(3)]
    t2 = mp.mpf(t1) - mp.mpf(0.2)
    for _ in range(6):  # Newton-free fixed point; the station position comes from the orbit
        x2 = pair[1].position_m(float(t2))[0]
        # first-order correction of the station position for the fractional time
        v2 = pair[1].velocity_m_per_s(float(t2))[0]
        dt = t2 - mp.mpf(float(t2))
        r = mp.sqrt(sum((mp.mpf(float(x2[i])) + mp.mpf(float(v2[i])) * dt - xt[i]) ** 2
                        for i in range(3)))
        t2 = e + r / c
    assert abs(wf.delay_s[0] - float(mp.mpf(t1) - t2)) < 2e-16


def test_sel1_geometry():
    # L1 lies ~1.5e6 km sunward: (mu/3)^(1/3) of 1 AU, 0.99 % to first order
    assert l1_fraction() == pytest.approx(0.01, rel=0.01)
    tg = SEL1Target(EPOCH, -100.0, 100.0)
    d = np.linalg.norm(tg.position_m(0.0)[0])
    assert 1.45e9 < d < 1.52e9
    # the L1 point sweeps 360 deg a year around the Earth: ~2e-7 rad/s, ~300 m/s
    v = np.linalg.norm(tg.velocity_m_per_s(0.0)[0])
    assert 250 < v < 350


def test_two_prod_is_exact():
    rng = np.random.default_rng(5)
    for a, b in zip(rng.uniform(1e9, 4e10, 50), rng.uniform(0, 400, 50), strict=True):
        p, e = two_prod(a, b)
        assert Fraction(p) + Fraction(e) == Fraction(a) * Fraction(b)


def test_delay_polynomial_and_split_phase(pair):
    target = FixedTarget.from_radec(29.5, 10.0, 1e11)
    ref = DelayReference.at(pair[0], target, 0.0)
    dp = DelayPolynomial.fit(lambda t: relative_delay_s(pair[1], target, ref, t), -2.0, 122.0)
    t = np.random.default_rng(3).uniform(-1, 121, 200)
    assert np.abs(dp(t) - relative_delay_s(pair[1], target, ref, t)).max() < 2e-16
    # frac(f * dtau) against exact rational arithmetic on the same float coefficients:
    # dtau = tau0[i] + q, with q the (small) Chebyshev series
    from numpy.polynomial import chebyshev as C

    f = 32.0001e9
    tt = t[:20]
    got = dp.cycles(f, tt)
    naive = np.mod(f * dp(tt), 1.0)
    worst_split, worst_naive = 0.0, 0.0
    for k, tk in enumerate(tt):
        i = int(np.floor((tk - dp.t_lo_s) / dp.h_s))
        x = 2.0 * (tk - (dp.t_lo_s + i * dp.h_s)) / dp.h_s - 1.0
        q = C.chebval(x, dp.coef[i])
        want = Fraction(f) * (Fraction(float(dp.tau0_s[i])) + Fraction(float(q)))
        want_frac = float(want - math.floor(want))
        worst_split = max(worst_split, abs((got[k] - want_frac + 0.5) % 1.0 - 0.5))
        worst_naive = max(worst_naive, abs((naive[k] - want_frac + 0.5) % 1.0 - 0.5))
    assert worst_split < 1e-9  # cycles, i.e. 6e-9 rad
    assert worst_naive > 1e-8  # a plain float64 product would not do
    assert frac_product_array(f, np.array([0.5]))[0] == 0.0


def test_doppler_emerges_from_light_time(pair):
    """d(tau)/dt equals -(v_station . s_hat)/c to first order: the paper's eq. (fdop)."""
    target = FixedTarget.from_radec(29.5, 10.0, 1e11)
    ref = DelayReference.at(pair[0], target, 0.0)
    dp = DelayPolynomial.fit(lambda t: relative_delay_s(pair[0], target, ref, t), -2.0, 122.0)
    t = 50.0
    x, v = pair[0].position_m(t)[0], pair[0].velocity_m_per_s(t)[0]
    s_hat = (target.pos_m - x) / np.linalg.norm(target.pos_m - x)
    rate = dp(t, deriv=1)[0]
    assert rate == pytest.approx(-(v @ s_hat) / C_M_PER_S, rel=1e-6)


def test_theta_far_field_limit_and_inversion(pair):
    # far away the near-field angle tends to the paper's plane-wave arccos(c dt / B)
    far = FixedTarget.from_radec(29.5, 10.0, 1e16)
    wf = wavefront_at_station1(pair[0], pair[1], far, 60.0)
    b = np.linalg.norm(wf.x2_m[0] - wf.x1_m[0])
    assert theta_of(wf)[0] == pytest.approx(theta_plane_wave(wf.delay_s[0], b), abs=1e-9)
    # at 1e11 m the plane-wave formula is off by ~B^2 sin^2(theta) / (2 R B)
    near = FixedTarget.from_radec(29.5, 10.0, 1e11)
    wf = wavefront_at_station1(pair[0], pair[1], near, 60.0)
    th = theta_of(wf)[0]
    pw = theta_plane_wave(wf.delay_s[0], b)
    assert abs(pw - th) > 1e-8
    sol = solve_theta(pair[0], pair[1], near, 60.0, wf.delay_s[0] + 1e-9)
    assert sol.theta_rad - th == pytest.approx(
        -C_M_PER_S * 1e-9 / (b * np.sin(th)), rel=1e-4)


def test_delay_rate_bound_and_the_check_tolerance_it_sets():
    """DelayPolynomial.max_rate bounds |d dtau/dt| (Markov's inequality on each interval's
    series) without being loose by more than the m^2 weights allow; the anchored-phase
    check tolerance is the base value early in a session and follows the time's float64
    spacing times the rate late in a long one (the exact evaluation's own precision)."""
    from conftest import short

    from rings_payload.emulator.model import build
    from rings_payload.numerics.phasor import check_tolerance

    m = build(short())
    d = m.delay_true[0]
    t = np.linspace(d.t_lo_s, d.t_hi_s - 1e-6, 20001)
    rate = np.abs(d(t, deriv=1)).max()
    assert rate <= d.max_rate <= 50 * rate
    f = 32e9
    assert check_tolerance(1e-8, f * d.max_rate, 10.0) == 1e-8
    late = check_tolerance(1e-8, f * d.max_rate, 3600.0)
    assert late == pytest.approx(4 * f * d.max_rate * np.spacing(3601.0))
    assert late > 1e-8
