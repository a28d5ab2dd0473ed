"""GEO satellite orbits: two-body motion plus the Earth's J2 zonal term.

Equations of motion (Vallado, *Fundamentals of Astrodynamics*, 4th ed., eq. 8-30)::

    a = -GM r / |r|^3 - (3/2) J2 GM a_E^2 / |r|^5 * [x (1 - 5 z^2/r^2),
                                                      y (1 - 5 z^2/r^2),
                                                      z (3 - 5 z^2/r^2)]

integrated with scipy's DOP853 (rtol 1e-13) and its dense output.  For an equatorial circular
orbit the J2 acceleration is purely radial, so the orbit stays exactly circular with
``n^2 = GM/r^3 (1 + 3/2 J2 (a_E/r)^2)``; the geostationary radius solves this for
``n = omega_E`` (about 42 164.7 km).  The tests use this exact solution as the independent
reference of the integrator.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicHermiteSpline
from scipy.optimize import brentq

from rings_payload.constants import (
    GM_EARTH_M3_PER_S2,
    J2_EARTH,
    OMEGA_EARTH_RAD_PER_S,
    R_EARTH_EQ_M,
)


def circular_mean_motion_rad_per_s(radius_m: float, j2: float = J2_EARTH) -> float:
    """Mean motion of an equatorial circular orbit of ``radius_m`` under two-body + J2.

    Parameters
    ----------
    radius_m : float
        Orbit radius (metres).
    j2 : float, optional
        The zonal coefficient J2 (default: the IERS 2010 value; 0 gives the Keplerian rate).

    Returns
    -------
    float
        Mean motion ``n`` in rad/s.

    Notes
    -----
    ``n^2 = GM / r^3 (1 + (3/2) J2 (a_E / r)^2)``: in the equatorial plane the J2 term of
    the module's equation of motion is radial, ``-(3/2) J2 GM a_E^2 / r^4``, and adds to the
    central attraction.

    Examples
    --------
    >>> round(circular_mean_motion_rad_per_s(geostationary_radius_m()), 12)
    7.292115e-05
    """
    j2_term = 1.0 + 1.5 * j2 * (R_EARTH_EQ_M / radius_m) ** 2
    return float(np.sqrt(GM_EARTH_M3_PER_S2 / radius_m**3 * j2_term))


def geostationary_radius_m(j2: float = J2_EARTH) -> float:
    """Radius at which the equatorial circular mean motion equals the Earth's rotation rate.

    Parameters
    ----------
    j2 : float, optional
        The zonal coefficient J2 (default: the IERS 2010 value).

    Returns
    -------
    float
        The geostationary radius in metres (42 164 695 m with the default J2, 42 164 173 m
        with ``j2 = 0``).

    Notes
    -----
    Solves ``circular_mean_motion_rad_per_s(r, j2) = OMEGA_EARTH_RAD_PER_S`` (IERS nominal
    7.292115e-5 rad/s) by Brent's method on [4.0e7, 4.4e7] m, ``xtol`` 1e-9 m.
    """
    return float(
        brentq(lambda r: circular_mean_motion_rad_per_s(r, j2) - OMEGA_EARTH_RAD_PER_S,
               4.0e7, 4.4e7, xtol=1e-9, rtol=1e-15)
    )


def acceleration_m_per_s2(pos_m: np.ndarray, j2: float = J2_EARTH) -> np.ndarray:
    """Two-body + J2 acceleration at positions ``pos_m`` (shape (3,) or (3, n)).

    Parameters
    ----------
    pos_m : numpy.ndarray
        ECI positions in metres, components along the first axis: shape (3,) or (3, n).
    j2 : float, optional
        The zonal coefficient J2 (0: two-body only).

    Returns
    -------
    numpy.ndarray
        Acceleration in m/s^2, the shape of ``pos_m``.

    Notes
    -----
    The module's equation of motion (Vallado, 4th ed., eq. 8-30), with ``GM`` and ``a_E``
    of IERS (2010) and the z axis the Earth's rotation axis::

        a = -GM / r^3 [x (1 + f (1 - 5 z^2/r^2)),
                       y (1 + f (1 - 5 z^2/r^2)),
                       z (1 + f (3 - 5 z^2/r^2))],   f = (3/2) J2 a_E^2 / r^2
    """
    x, y, z = pos_m
    r2 = x * x + y * y + z * z
    r = np.sqrt(r2)
    k = -GM_EARTH_M3_PER_S2 / (r2 * r)
    f = 1.5 * j2 * R_EARTH_EQ_M**2 / r2
    zz = 5.0 * z * z / r2
    return np.array([k * x * (1.0 + f * (1.0 - zz)),
                     k * y * (1.0 + f * (1.0 - zz)),
                     k * z * (1.0 + f * (3.0 - zz))])


def geo_initial_state(longitude_rad_inertial: float, inclination_rad: float = 0.0,
                      radius_m: float = 0.0, j2: float = J2_EARTH) -> np.ndarray:
    """State (x, y, z, vx, vy, vz) of a circular orbit at its ascending node.

    Parameters
    ----------
    longitude_rad_inertial : float
        The inertial right ascension of the satellite (GMST plus its east longitude), rad.
    inclination_rad : float, optional
        Orbit inclination (rad); the satellite is placed at the ascending node, so it is in
        the equatorial plane and moving north for ``inclination_rad > 0``.
    radius_m : float, optional
        Orbit radius in metres; ``0`` (or any value <= 0) selects
        :func:`geostationary_radius_m`.
    j2 : float, optional
        J2 used for the radius and the speed.

    Returns
    -------
    numpy.ndarray
        ``[x, y, z, vx, vy, vz]`` in metres and m/s (ECI), shape (6,).

    Notes
    -----
    ``r = R (cos L, sin L, 0)`` and ``v = n R (-sin L cos i, cos L cos i, sin i)`` with
    ``n`` from :func:`circular_mean_motion_rad_per_s`.  That speed is the exact circular
    speed of the equatorial J2 problem; for ``i != 0`` it is only close to circular (J2 is
    then not purely radial along the orbit).
    """
    r = radius_m if radius_m > 0 else geostationary_radius_m(j2)
    v = circular_mean_motion_rad_per_s(r, j2) * r
    c, s = np.cos(longitude_rad_inertial), np.sin(longitude_rad_inertial)
    ci, si = np.cos(inclination_rad), np.sin(inclination_rad)
    return np.array([r * c, r * s, 0.0, -v * s * ci, v * c * ci, v * si])


class Ephemeris:
    """Interface: positions and velocities (ECI, metres, m/s) at times ``t_s`` from the epoch."""

    def position_m(self, t_s) -> np.ndarray:  # (n, 3)
        """ECI positions (metres) at ``t_s`` seconds from the epoch, shape (n, 3).

        Parameters
        ----------
        t_s : float or array_like
            Times in seconds from the scenario epoch (a scalar gives n = 1).

        Returns
        -------
        numpy.ndarray
            Positions, shape (n, 3).
        """
        raise NotImplementedError

    def velocity_m_per_s(self, t_s) -> np.ndarray:  # (n, 3)
        """ECI velocities (m/s) at ``t_s`` seconds from the epoch, shape (n, 3).

        Parameters
        ----------
        t_s : float or array_like
            Times in seconds from the scenario epoch (a scalar gives n = 1).

        Returns
        -------
        numpy.ndarray
            Velocities, shape (n, 3).
        """
        raise NotImplementedError

    def table(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions and velocities at ``t_s`` (what the metadata's ephemeris table holds).

        Parameters
        ----------
        t_s : array_like
            Times in seconds from the scenario epoch.

        Returns
        -------
        pos_m : numpy.ndarray
            Positions in metres, shape (n, 3).
        vel_m_per_s : numpy.ndarray
            Velocities in m/s, shape (n, 3).
        """
        t = np.asarray(t_s, dtype=float)
        return self.position_m(t), self.velocity_m_per_s(t)


class IntegratedOrbit(Ephemeris):
    """Numerically integrated two-body + J2 orbit, valid on ``[t_lo_s, t_hi_s]``.

    Integrates forward and backward from ``t0 = 0`` with DOP853 and keeps the dense output.

    Parameters
    ----------
    state0 : array_like
        ``[x, y, z, vx, vy, vz]`` at ``t = 0`` (metres, m/s; e.g.
        :func:`geo_initial_state`).
    t_lo_s, t_hi_s : float
        The span to integrate, seconds from the epoch (``t_lo_s <= 0 <= t_hi_s`` in use).
    j2 : float, optional
        J2 of the force model.
    rtol : float, optional
        DOP853's relative tolerance.
    atol_m : float, optional
        Absolute tolerance of the positions (m); the velocities get ``atol_m * 1e-3`` m/s.

    Notes
    -----
    :meth:`position_m` and :meth:`velocity_m_per_s` accept times within 1e-9 s of the span
    and raise ``ValueError`` outside it.  Times ``t >= 0`` use the forward solution, ``t < 0``
    the backward one; with ``t_hi_s <= 0`` a time ``t >= 0`` returns ``state0`` itself.  With
    ``t_lo_s = 0`` there is no backward solution, so a time inside the 1e-9 s tolerance
    below 0 fails (``TypeError``: the backward solution is ``None``) rather than returning
    ``state0``.
    """

    def __init__(self, state0: np.ndarray, t_lo_s: float, t_hi_s: float, j2: float = J2_EARTH,
                 rtol: float = 1e-13, atol_m: float = 1e-7):
        self.state0 = np.asarray(state0, dtype=float)
        self.t_lo_s, self.t_hi_s = float(t_lo_s), float(t_hi_s)

        def rhs(_t, s):
            """``d/dt [r, v] = [v, a(r)]`` for ``solve_ivp``.

            Parameters
            ----------
            _t : float
                Time (s; unused: the force model is autonomous).
            s : numpy.ndarray
                State ``[x, y, z, vx, vy, vz]`` (m, m/s).
            """
            return np.concatenate([s[3:], acceleration_m_per_s2(s[:3], j2)])

        atol = np.array([atol_m] * 3 + [atol_m * 1e-3] * 3)
        self._fwd = self._bwd = None
        if t_hi_s > 0:
            self._fwd = solve_ivp(rhs, (0.0, t_hi_s), self.state0, method="DOP853", rtol=rtol,
                                  atol=atol, dense_output=True).sol
        if t_lo_s < 0:
            self._bwd = solve_ivp(rhs, (0.0, t_lo_s), self.state0, method="DOP853", rtol=rtol,
                                  atol=atol, dense_output=True).sol

    def _state(self, t_s) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        if np.any(t < self.t_lo_s - 1e-9) or np.any(t > self.t_hi_s + 1e-9):
            raise ValueError(f"time outside the integrated span [{self.t_lo_s}, {self.t_hi_s}] s")
        out = np.empty((6, t.size))
        fwd = t >= 0
        if np.any(fwd):
            out[:, fwd] = self._fwd(t[fwd]) if self._fwd is not None else self.state0[:, None]
        if np.any(~fwd):
            out[:, ~fwd] = self._bwd(t[~fwd])
        return out

    def position_m(self, t_s) -> np.ndarray:
        """ECI positions (m), shape (n, 3); ``ValueError`` outside the integrated span."""
        return self._state(t_s)[:3].T

    def velocity_m_per_s(self, t_s) -> np.ndarray:
        """ECI velocities (m/s), shape (n, 3); ``ValueError`` outside the integrated span."""
        return self._state(t_s)[3:].T


class TableEphemeris(Ephemeris):
    """An ephemeris given as a table of states, interpolated with cubic Hermite splines.

    This is what the ground has (read from the recording metadata).  With a 10 s table the
    interpolation error for a GEO orbit is ~h^4 omega^4 r / 384, about 3e-8 m.

    Parameters
    ----------
    t_s : array_like
        Table times, seconds from the epoch, strictly increasing, shape (n,).
    pos_m : array_like
        Positions (m), shape (n, 3).
    vel_m_per_s : array_like
        Velocities (m/s), shape (n, 3): the Hermite spline matches them at the nodes.

    Notes
    -----
    The spline (``scipy.interpolate.CubicHermiteSpline``) extrapolates outside the table
    without any error or warning.
    """

    def __init__(self, t_s, pos_m, vel_m_per_s):
        self.t_s = np.asarray(t_s, dtype=float)
        self.pos_m = np.asarray(pos_m, dtype=float)
        self.vel_m_per_s = np.asarray(vel_m_per_s, dtype=float)
        self._spline = CubicHermiteSpline(self.t_s, self.pos_m, self.vel_m_per_s, axis=0)

    def position_m(self, t_s) -> np.ndarray:
        """Interpolated ECI positions (m), shape (n, 3)."""
        return self._spline(np.atleast_1d(np.asarray(t_s, dtype=float)))

    def velocity_m_per_s(self, t_s) -> np.ndarray:
        """The spline's derivative at ``t_s`` (m/s), shape (n, 3)."""
        return self._spline(np.atleast_1d(np.asarray(t_s, dtype=float)), 1)
