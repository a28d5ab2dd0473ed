"""The truth's solar system about one session: the Earth's barycentric motion, the bodies
whose gravity delays a ray, and TDB, all as the emulator's light-time solution
(:mod:`.lighttime_truth`) needs them.

Frame.  Vectors are in the project's one inertial frame, the true equator and equinox of
date at the session epoch (:mod:`rings_payload.geometry.target`: the GEO satellites are
placed with GMST in it): DE421's ICRF vectors are rotated by Skyfield's precession-nutation
matrix ``M`` of the epoch, held fixed over the session (the frame's own precession, 2.4e-12
rad/s, is left out by every part of the project alike).

Origin.  Barycentric positions are kept *relative to the Earth's barycentric position at
the epoch*, ``E0 = E(t = 0)``: ``dE(s) = E(s) - E0`` is at most ``30 km/s x`` the span, so
float64 resolves it to 1e-8 m, and ``E0`` (1.5e11 m) never enters a difference.

Time.  The project's time ``t`` is seconds of TT from the epoch (the GNSS time scale the
payloads latch, up to a constant).  ``TDB - TT`` at the geocentre is ERFA's ``dtdb``
(Fairhead & Bretagnon 1990 series, as in SOFA; IAU 2006 Resolution B3 defines TDB), called
with the observer at the geocentre (``u = v = 0``); the position-dependent part for a
receiver at ``x`` is the transformation's ``v_E . x / c^2`` (:mod:`.lighttime_truth`).  TDB
is counted from the epoch's TT label: ``s = t + (TDB - TT)(t)``.

Size: one class whose tables (the Earth, four bodies, TDB) are built from one DE421 read.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

from rings_payload.constants import (
    GM_EARTH_TDB_M3_PER_S2,
    GM_JUPITER_SYSTEM_M3_PER_S2,
    GM_MOON_M3_PER_S2,
    GM_SUN_M3_PER_S2,
)

#: the bodies whose Shapiro delay the truth includes: DE421 segment name -> GM (m^3/s^2)
SHAPIRO_BODIES = {
    "sun": GM_SUN_M3_PER_S2,
    "earth": GM_EARTH_TDB_M3_PER_S2,
    "moon": GM_MOON_M3_PER_S2,
    "jupiter barycenter": GM_JUPITER_SYSTEM_M3_PER_S2,
}

STEP_S = 60.0  # table spacing: the Earth's position spline errs by < 1e-10 m at 60 s


class SolarSystem:
    """The Earth's barycentric motion, the Shapiro bodies and TDB over ``[t_lo_s, t_hi_s]``.

    Parameters
    ----------
    epoch : numpy.datetime64
        The session epoch (UTC).
    t_lo_s, t_hi_s : float
        The span of TT (s from the epoch) to cover, light time included.

    Notes
    -----
    Everything is tabulated every :data:`STEP_S` (one DE421 read) and interpolated by cubic
    splines over TDB seconds ``s``: ``dE(s)`` and its derivative ``v_E(s)``, each body's
    geocentric position ``g_b(s) = X_b(s) - E(s)`` (:meth:`body_m`, ``"earth"``: zero), the
    external potential at the geocentre ``U(s) = sum GM_b / |g_b|`` over the bodies other
    than the Earth, and ``TDB - TT`` as a function of TT.
    """

    def __init__(self, epoch: np.datetime64, t_lo_s: float, t_hi_s: float):
        import erfa

        from rings_payload.geometry.ephemeris import de421, skyfield_time

        n = int(np.ceil((t_hi_s - t_lo_s) / STEP_S)) + 5
        grid = t_lo_s - 2 * STEP_S + STEP_S * np.arange(n)
        with de421() as (ts, eph):
            t = skyfield_time(ts, epoch, grid)
            t0 = skyfield_time(ts, epoch, 0.0)
            rot = t0.M
            e0 = rot @ eph["earth"].at(t0).position.m
            earth = np.einsum("ij,jn->ni", rot, eph["earth"].at(t).position.m)
            geo = {b: np.einsum("ij,jn->ni", rot, (eph[b] - eph["earth"]).at(t).position.m)
                   for b in SHAPIRO_BODIES if b != "earth"}
            tt0 = (t0.whole, t0.tt_fraction)
            tt = (t.whole, t.tt_fraction)
        # the TT label of each table time: its TT minus the epoch's, split to keep precision
        label = (tt[0] - tt0[0]) * 86400.0 + (tt[1] - tt0[1]) * 86400.0
        dtdb = erfa.dtdb(tt[0], tt[1], 0.0, 0.0, 0.0, 0.0)
        self.tdb_minus_tt0_s = float(erfa.dtdb(tt0[0], tt0[1], 0.0, 0.0, 0.0, 0.0))
        self._dtdb = CubicSpline(label, dtdb)
        s = label + dtdb  # TDB seconds from the epoch's TT label
        self._earth = CubicSpline(s, earth - e0, axis=0)
        self._vel = self._earth.derivative()
        self._bodies = {b: CubicSpline(s, g, axis=0) for b, g in geo.items()}
        u = sum(SHAPIRO_BODIES[b] / np.linalg.norm(g, axis=1) for b, g in geo.items())
        self._u = CubicSpline(s, u)

    def tdb_minus_tt_s(self, t_s) -> np.ndarray:
        """Geocentric ``TDB - TT`` (s) at TT ``t_s`` (s from the epoch), ERFA's ``dtdb``."""
        return self._dtdb(np.asarray(t_s, dtype=float))

    def earth_m(self, s) -> np.ndarray:
        """``dE(s) = E(s) - E0`` (m), shape (n, 3), at TDB seconds ``s``."""
        return self._earth(np.atleast_1d(np.asarray(s, dtype=float)))

    def earth_velocity_m_per_s(self, s) -> np.ndarray:
        """The Earth's barycentric velocity (m/s), shape (n, 3), at TDB seconds ``s``."""
        return self._vel(np.atleast_1d(np.asarray(s, dtype=float)))

    def body_m(self, name: str, s) -> np.ndarray:
        """Body ``name``'s geocentric position ``X_b - E`` (m), shape (n, 3); zero for the
        Earth."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        if name == "earth":
            return np.zeros((s.size, 3))
        return self._bodies[name](s)

    def external_potential(self, s) -> np.ndarray:
        """``U = sum GM_b / |X_b - E|`` at the geocentre (m^2/s^2), the bodies other than the
        Earth, at TDB seconds ``s``."""
        return self._u(np.atleast_1d(np.asarray(s, dtype=float)))
