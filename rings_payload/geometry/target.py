"""The target spacecraft: a fixed ECI point, Sun-Earth L1, or a tabulated a-priori trajectory.

Each target gives ``position_m(e)`` at emission times ``e`` (seconds from the epoch) and
``displacement_m(e1, e2) = X(e1) - X(e2)``, computed so that it does not lose the precision
a difference of two 1e11 m vectors would: the fixed target's (and a static table's)
displacement is exactly zero.  SEL1 and a moving table use the plain difference of two
positions, whose rounding at SEL1's ~1.5e9 m is ~2e-7 m.

SEL1: the geocentric Sun vector from DE421 (offline, :mod:`rings_payload.geometry.ephemeris`)
and the L1 distance from the exact collinear equilibrium of the circular restricted
three-body problem with the Sun-Earth mass ratio.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from rings_payload.constants import GM_EARTH_M3_PER_S2, GM_SUN_M3_PER_S2
from rings_payload.geometry.orbits import TableEphemeris


def radec_unit(ra_rad: float, dec_rad: float) -> np.ndarray:
    """Unit vector of right ascension ``ra_rad`` and declination ``dec_rad``.

    Parameters
    ----------
    ra_rad, dec_rad : float
        Right ascension and declination (rad) in the project's ECI frame.

    Returns
    -------
    numpy.ndarray
        ``(cos dec cos ra, cos dec sin ra, sin dec)``, shape (3,).

    Examples
    --------
    >>> radec_unit(0.0, np.pi / 2).round(12)
    array([0., 0., 1.])
    """
    cd = np.cos(dec_rad)
    return np.array([cd * np.cos(ra_rad), cd * np.sin(ra_rad), np.sin(dec_rad)])


class Target:
    """Interface of an emitter: its ECI position at emission times (seconds from the epoch)."""

    def position_m(self, e_s) -> np.ndarray:
        """ECI position (m) at emission times ``e_s``.

        Parameters
        ----------
        e_s : float or array_like
            Emission times, seconds from the epoch.

        Returns
        -------
        numpy.ndarray
            Positions, shape (n, 3) (n = 1 for a scalar).
        """
        raise NotImplementedError

    def displacement_m(self, e1_s, e2_s) -> np.ndarray:
        """``X(e1) - X(e2)`` (m), shape (n, 3); here the plain difference of two positions.

        Parameters
        ----------
        e1_s, e2_s : float or array_like
            Emission times, seconds from the epoch (broadcast against each other).

        Returns
        -------
        numpy.ndarray
            The displacement, shape (n, 3).
        """
        return self.position_m(e1_s) - self.position_m(e2_s)

    def velocity_m_per_s(self, e_s, h_s: float = 1.0) -> np.ndarray:
        """Velocity by central difference, ``(X(e + h) - X(e - h)) / (2 h)``.

        Parameters
        ----------
        e_s : float or array_like
            Emission times, seconds from the epoch.
        h_s : float, optional
            Half-step of the difference (s).

        Returns
        -------
        numpy.ndarray
            Velocities (m/s), shape (n, 3), from :meth:`displacement_m` (so exactly zero
            for a fixed target).
        """
        e = np.atleast_1d(np.asarray(e_s, dtype=float))
        return self.displacement_m(e + h_s, e - h_s) / (2 * h_s)


class FixedTarget(Target):
    """A target at rest in the ECI frame (the paper's "0.7 AU in a given direction").

    Parameters
    ----------
    pos_m : array_like
        Its ECI position (m), shape (3,).
    """

    def __init__(self, pos_m):
        self.pos_m = np.asarray(pos_m, dtype=float)

    @classmethod
    def from_radec(cls, ra_deg: float, dec_deg: float, range_m: float) -> FixedTarget:
        """The fixed target at ``range_m`` from the Earth's centre toward (RA, Dec).

        Parameters
        ----------
        ra_deg, dec_deg : float
            Right ascension and declination in degrees (ECI frame).
        range_m : float
            Geocentric distance (m).

        Returns
        -------
        FixedTarget
            At ``range_m * radec_unit(ra, dec)``.
        """
        return cls(range_m * radec_unit(np.radians(ra_deg), np.radians(dec_deg)))

    def position_m(self, e_s) -> np.ndarray:
        """``pos_m`` repeated for each of the ``n`` times, shape (n, 3)."""
        n = np.atleast_1d(np.asarray(e_s, dtype=float)).size
        return np.broadcast_to(self.pos_m, (n, 3)).copy()

    def displacement_m(self, e1_s, e2_s) -> np.ndarray:
        """Exactly zero, shape (n, 3) for the broadcast size n of ``e1_s`` and ``e2_s``.

        Parameters
        ----------
        e1_s, e2_s : float or array_like
            Emission times, seconds from the epoch (only their broadcast size is used).
        """
        n = np.broadcast(np.atleast_1d(e1_s), np.atleast_1d(e2_s)).size
        return np.zeros((n, 3))


def l1_fraction() -> float:
    """Distance of L1 from the Earth as a fraction of the Sun-Earth distance (CR3BP).

    Returns
    -------
    float
        ``g``: L1 lies between the Earth and the Sun at ``g`` times the geocentric Sun
        vector (0.009970 with the project's GM values).

    Notes
    -----
    In the rotating frame of unit Sun-Earth distance, Sun at ``-mu`` and Earth at ``1 - mu``
    (``mu = GM_E / (GM_S + GM_E)``), L1 at ``x = 1 - mu - g`` is the root of the
    collinear equilibrium ``x - (1 - mu) / (x + mu)^2 + mu / g^2 = 0``, found by Brent's
    method on ``g`` in [1e-4, 0.1].  The Moon's mass is not included (GM of the Earth alone).
    """
    mu = GM_EARTH_M3_PER_S2 / (GM_SUN_M3_PER_S2 + GM_EARTH_M3_PER_S2)

    # Rotating frame, unit distance, Sun at -mu, Earth at 1-mu; L1 at x = 1-mu-g.
    def f(g):
        """Centrifugal plus gravitational acceleration along x at ``x = 1 - mu - g`` (0 at L1)."""
        x = 1 - mu - g
        return x - (1 - mu) / (x + mu) ** 2 + mu / g**2

    return float(brentq(f, 1e-4, 0.1, xtol=1e-16))


class SEL1Target(Target):
    """The Sun-Earth L1 point, geocentric: the geometric Sun-Earth vector of DE421 (Skyfield,
    offline), rotated into the true equator and equinox of date (Skyfield's ``t.M``), times the
    L1 fraction; tabulated every ``step_s`` over ``[e_lo_s, e_hi_s]`` and interpolated with
    cubic splines (error < 1e-6 m: the vector's fastest term is the Earth's 27-day wobble about
    the Earth-Moon barycentre, 4700 km).  Our GEO satellites are placed with GMST in the same
    equator of date; the two agree to the equation of the equinoxes (< 1.2 arcsec), which only
    moves where a GEO satellite sits by < 250 m.

    Parameters
    ----------
    epoch : numpy.datetime64
        The scenario epoch (UTC).
    e_lo_s, e_hi_s : float
        The span of emission times to cover, seconds from the epoch.
    step_s : float, optional
        Table spacing (s); the table runs from ``e_lo_s - step_s`` to at least
        ``e_hi_s + step_s``.

    Notes
    -----
    ``X(e) = g R_sun(e)`` with ``g`` = :func:`l1_fraction` and ``R_sun`` the geometric
    (not light-time corrected) vector from the Earth's centre to the Sun's.  The cubic
    spline extrapolates outside its table without error.
    """

    def __init__(self, epoch: np.datetime64, e_lo_s: float, e_hi_s: float,
                 step_s: float = 60.0):
        from scipy.interpolate import CubicSpline

        from rings_payload.geometry.ephemeris import de421, skyfield_time

        n = int(np.ceil((e_hi_s - e_lo_s) / step_s)) + 3
        self.grid_s = e_lo_s - step_s + step_s * np.arange(n)
        with de421() as (ts, eph):
            t = skyfield_time(ts, epoch, self.grid_s)
            sun = (eph["sun"] - eph["earth"]).at(t).position.m
            sun = np.einsum("ijn,jn->in", t.M, sun)
        self.frac = l1_fraction()
        self._spline = CubicSpline(self.grid_s, (self.frac * sun).T, axis=0)

    def position_m(self, e_s) -> np.ndarray:
        """Interpolated geocentric L1 position (m), shape (n, 3)."""
        return self._spline(np.atleast_1d(np.asarray(e_s, dtype=float)))


class TabulatedTarget(Target):
    """A trajectory known as a table (the ground's a-priori target ephemeris).

    Parameters
    ----------
    t_s : array_like
        Table times, seconds from the epoch, shape (n,).
    pos_m, vel_m_per_s : array_like
        Positions (m) and velocities (m/s), shape (n, 3), interpolated by
        :class:`~rings_payload.geometry.orbits.TableEphemeris` (cubic Hermite).

    Notes
    -----
    A table whose positions are all equal (``static``: a fixed target, or the perturbed
    table of one) returns its first row at every time and a zero displacement, without
    interpolating; outside the table a moving one is extrapolated by the spline.
    """

    def __init__(self, t_s, pos_m, vel_m_per_s):
        pos = np.asarray(pos_m, dtype=float)
        self.static = bool(np.all(pos == pos[0]))
        self._eph = TableEphemeris(t_s, pos, vel_m_per_s)
        self.t_s = np.asarray(t_s, dtype=float)
        self.pos_m, self.vel_m_per_s = pos, np.asarray(vel_m_per_s, dtype=float)

    def position_m(self, e_s) -> np.ndarray:
        """Position (m), shape (n, 3): the first row if static, else interpolated."""
        if self.static:
            n = np.atleast_1d(np.asarray(e_s, dtype=float)).size
            return np.broadcast_to(self.pos_m[0], (n, 3)).copy()
        return self._eph.position_m(e_s)

    def displacement_m(self, e1_s, e2_s) -> np.ndarray:
        """Zero if static, else the difference of two interpolated positions, (n, 3).

        Parameters
        ----------
        e1_s, e2_s : float or array_like
            Emission times, seconds from the epoch.
        """
        if self.static:
            n = np.broadcast(np.atleast_1d(e1_s), np.atleast_1d(e2_s)).size
            return np.zeros((n, 3))
        return self._eph.position_m(e1_s) - self._eph.position_m(e2_s)


def perturbed_table(target: Target, e_grid_s: np.ndarray, direction_error_rad: float,
                    range_error_m: float, rng: np.random.Generator) -> TabulatedTarget:
    """The ground's a-priori trajectory: the truth rotated by ``direction_error_rad`` about a
    random axis perpendicular to the line of sight, and scaled by ``range_error_m``.

    Parameters
    ----------
    target : Target
        The true target.
    e_grid_s : numpy.ndarray
        Table times (s from the epoch).
    direction_error_rad : float
        Rotation angle (rad): the a-priori direction is off by exactly this much.
    range_error_m : float
        Range error (m): every row's geocentric distance changes by exactly
        ``+range_error_m`` or ``-range_error_m`` (one random sign for the whole table).
    rng : numpy.random.Generator
        Draws, in this order, three normals (the axis) and one uniform (the sign).

    Returns
    -------
    TabulatedTarget
        Rows ``X' = s_i R X_i`` and ``V' = s_i R V_i``, ``V_i`` from
        :meth:`Target.velocity_m_per_s` (central difference, 1 s).

    Notes
    -----
    The axis is a normal 3-vector with its component along the middle row's direction
    ``u0`` removed, normalised; ``R`` is the Rodrigues rotation about it
    (:func:`_rotation`) and ``s_i = 1 + sign range_error_m / |X_i|``.  The velocity is
    scaled by the same per-row ``s_i`` (not the derivative of the scaled positions; the
    difference is of relative order ``range_error_m / |X|``).
    """
    pos = target.position_m(e_grid_s)
    vel = target.velocity_m_per_s(e_grid_s)
    u0 = pos[len(pos) // 2] / np.linalg.norm(pos[len(pos) // 2])
    a = rng.standard_normal(3)
    axis = a - (a @ u0) * u0
    axis /= np.linalg.norm(axis)
    sign = 1.0 if rng.random() < 0.5 else -1.0
    rot = _rotation(axis, direction_error_rad)
    scale = 1.0 + sign * range_error_m / np.linalg.norm(pos, axis=1)
    return TabulatedTarget(e_grid_s, (pos @ rot.T) * scale[:, None], (vel @ rot.T) * scale[:, None])


def _rotation(axis: np.ndarray, angle_rad: float) -> np.ndarray:
    """Rodrigues' rotation matrix by ``angle_rad`` about the unit vector ``axis``."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle_rad) * k + (1 - np.cos(angle_rad)) * (k @ k)
