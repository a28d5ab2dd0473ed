"""The GEO clocks' proper time: how far an onboard clock's reading runs from TT on its orbit
(issue 27, item 1; the truth's, with ``[propagation].relativity``).

A clock that keeps its own proper time ``tau`` on a geocentric orbit gains, against TT,

    x_rel(t) = int_0^t (dtau/dTT - 1) dt',
    dtau/dTT - 1 = L_G - (U_E(r) + v^2 / 2) / c^2,

``t`` being TT seconds from the session epoch (so ``x_rel(0) = 0``: the scenario's clock
offset stays ``x(0)``).  This is the GCRS metric's ``dtau/dTCG = 1 - (U + v^2/2)/c^2``
(IERS Conventions 2010, ch. 10; the external bodies' potential left out, below) divided by
``dTT/dTCG = 1 - L_G`` (IAU 2000 Resolution B1.9, quoted there; ``L_G`` =
:data:`~rings_payload.constants.L_G`, a defining constant), to first order in ``1/c^2``:
the form Ashby (2003, Living Rev. Relativity 6, 1, Sec. 5 "Relativistic effects on
satellite clocks", from his Eq. 28) works out for the GPS clocks.  ``U_E`` is the Earth's
potential with its J2 zonal term, the force model of the true orbits
(:mod:`rings_payload.geometry.orbits`), and ``v`` the true orbit's geocentric velocity::

    U_E(r) = GM / r [1 - J2 (a_E / r)^2 (3 z^2 / r^2 - 1) / 2]

For a circular equatorial orbit of radius ``a`` (``v^2 = GM/a (1 + 3/2 J2 (a_E/a)^2)``) the
rate is constant,

    dtau/dTT - 1 = L_G - 3 GM / (2 c^2 a) [1 + (5/6) J2 (a_E / a)^2],

+5.39151e-10 at the geostationary radius (42 164 695 m): 3GM/(2c^2 a) = 1.57775e-10 and
the J2 factor 3.26e-15 more; the clock gains 64.70 ns over a 120 s session.  A Keplerian
orbit of eccentricity ``e`` adds the periodic term ``-2 sqrt(GM a) e sin(E) / c^2``
``= -2 r.v / c^2`` (Ashby 2003, Sec. 5: the eccentricity correction; ``E`` the eccentric
anomaly), 28.8 ns in amplitude at GEO for ``e = 0.01``.  The ground's GNSS 1PPS fit of
offset and rate removes the constant rate exactly, and of the periodic term all but what
is not a line over its window.

Left out, with their sizes (fractional frequency, at GEO): the tidal potential of the Moon
(``GM_moon r^2 / (d^3 c^2)``, up to 2.1e-15 at perigee) and of the Sun (7.8e-16), together
below 3e-15 -- the size of the J2 term kept, but the true orbit (two-body + J2) has no
third bodies either, and over a 120 s session they are < 0.4 ps of a rate that changes
over hours, which the fit removes; ``L_G U / c^2`` (7e-20) and ``(U / c^2)^2`` (1e-20),
second order; the TT- versus TCG-compatible ``GM`` (1e-19).

The integral is taken on a grid of ``step_s`` (1 s) by composite Simpson's rule
(``scipy.integrate.cumulative_simpson``).  Its error is at most ``T h^4 max|f''''| / 180``;
the rate varies at the orbital frequency ``n`` (twice it for J2's term on an inclined orbit)
with an amplitude ``A`` below 1e-11 (``A = 2 GM e / (c^2 a)``: 2.1e-12 at ``e = 0.01``), so
the bound is ``T h^4 A (2n)^4 / 180 < 3e-29 T`` s, below the rounding of the running sum
(~1e-16 of ``x_rel`` a step: < 1e-20 s over a 2000 s clock span).  Between the nodes a
cubic spline interpolates, with an error ``h^4 max|x''''| / 384 < 1e-25`` s.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.integrate import cumulative_simpson
from scipy.interpolate import CubicSpline

from rings_payload.constants import C_M_PER_S, GM_EARTH_M3_PER_S2, J2_EARTH, L_G, R_EARTH_EQ_M
from rings_payload.geometry.orbits import IntegratedOrbit

STEP_S = 1.0  # the integration grid's spacing


def potential_m2_per_s2(pos_m, j2: float = J2_EARTH) -> np.ndarray:
    """The Earth's potential ``U_E`` (positive, m^2/s^2) with its J2 term (module notes).

    Parameters
    ----------
    pos_m : array_like
        Geocentric positions (m), shape (n, 3) or (3,).
    j2 : float, optional
        The zonal coefficient (0: a point mass, ``GM / r``).

    Returns
    -------
    numpy.ndarray
        ``GM / r [1 - J2 (a_E / r)^2 (3 z^2 / r^2 - 1) / 2]``, shape (n,).
    """
    p = np.atleast_2d(np.asarray(pos_m, dtype=float))
    r2 = np.einsum("ij,ij->i", p, p)
    r = np.sqrt(r2)
    p2 = 1.5 * p[:, 2] ** 2 / r2 - 0.5
    return GM_EARTH_M3_PER_S2 / r * (1.0 - j2 * R_EARTH_EQ_M**2 / r2 * p2)


def rate_minus_one(pos_m, vel_m_per_s, j2: float = J2_EARTH) -> np.ndarray:
    """``dtau/dTT - 1 = L_G - (U_E + v^2 / 2) / c^2`` of a clock at ``pos_m``, ``vel_m_per_s``.

    Parameters
    ----------
    pos_m, vel_m_per_s : array_like
        Geocentric positions (m) and velocities (m/s), shape (n, 3).
    j2 : float, optional
        J2 of the potential (that of the orbit's force model).

    Returns
    -------
    numpy.ndarray
        The fractional rate of proper time against TT (s/s), shape (n,); ~+5.39e-10 at GEO.
    """
    v = np.atleast_2d(np.asarray(vel_m_per_s, dtype=float))
    v2 = np.einsum("ij,ij->i", v, v)
    return L_G - (potential_m2_per_s2(pos_m, j2) + 0.5 * v2) / C_M_PER_S**2


def proper_time_s(eph, t_s, step_s: float = STEP_S, j2: float = J2_EARTH) -> np.ndarray:
    """``x_rel(t) = int_0^t (dtau/dTT - 1) dt'`` (s) along an ephemeris (module notes).

    Parameters
    ----------
    eph : Ephemeris
        The orbit (``position_m`` and ``velocity_m_per_s``); it must cover ``0`` and every
        ``t_s``, rounded outwards to the grid.
    t_s : float or array_like
        TT seconds from the epoch.
    step_s : float, optional
        The Simpson grid's spacing (s); its nodes are the multiples of ``step_s``, so 0 is
        one.
    j2 : float, optional
        J2 of the potential.

    Returns
    -------
    numpy.ndarray
        ``x_rel`` at ``t_s`` (the shape of ``t_s``): the cumulative Simpson integral from
        the grid's first node, less its value at 0, exact at the nodes and a cubic spline
        between them.
    """
    t = np.asarray(t_s, dtype=float)
    k_lo = math.floor(min(float(t.min()), 0.0) / step_s)
    k_hi = math.ceil(max(float(t.max()), 0.0) / step_s)
    k_hi = max(k_hi, k_lo + 2)  # Simpson and the spline need three nodes
    grid = step_s * np.arange(k_lo, k_hi + 1, dtype=float)
    rate = rate_minus_one(eph.position_m(grid), eph.velocity_m_per_s(grid), j2)
    x = cumulative_simpson(rate, x=grid, initial=0.0)
    x -= x[-k_lo]  # node 0 is grid[-k_lo]
    return CubicSpline(grid, x)(t)


def clock_term(eph: IntegratedOrbit, t_lo_s: float, t_hi_s: float) -> Callable:
    """The proper-time term of a station clock spanning ``[t_lo_s, t_hi_s]``, as
    :class:`~rings_payload.clocks.model.StationClock` takes it (``extra_s``).

    Parameters
    ----------
    eph : IntegratedOrbit
        The true orbit (``model.eph_true[j]``, two-body + the default J2).  The clock's
        span (its 1PPS margin: 900 s by default) is longer than the session's orbit, so the
        orbit is integrated again from its ``state0`` over the clock's span when it does
        not cover it (the same DOP853 solution to its 1e-7 m tolerance where both exist).
    t_lo_s, t_hi_s : float
        The clock's span (s).

    Returns
    -------
    callable
        ``t_s -> x_rel(t_s)`` (s), :func:`proper_time_s` on that orbit.
    """
    lo, hi = math.floor(min(t_lo_s, 0.0)) - 1.0, math.ceil(max(t_hi_s, 0.0)) + 1.0
    if lo < eph.t_lo_s or hi > eph.t_hi_s:
        eph = IntegratedOrbit(eph.state0, lo, hi)

    def term(t_s) -> np.ndarray:
        """``x_rel`` (s) at true times ``t_s`` on the clock's orbit."""
        return proper_time_s(eph, t_s)

    return term
