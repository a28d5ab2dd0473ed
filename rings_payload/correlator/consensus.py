"""The ground's relativistic delay model: what a real correlator's a priori has (the IERS
Conventions (2010) chapter 11 terms, as CALC/DiFX apply them), for a near-field target.

Written apart from the emulator's truth (:mod:`rings_payload.emulator.lighttime_truth`): its
own time scale (Skyfield's TDB, not ERFA's), its own interpolation of the Earth's
barycentric motion (cubic Hermite on positions and velocities, as the ground's orbit tables),
Newton's method instead of a fixed point, and the consensus model's choice of bodies and
epochs: the gravitational delay of the Sun and the Earth only (IERS Conventions (2010)
eq. 11.17 keeps the planets for the microarcsecond level), each body at the reception time.
Whatever the two differ in -- the Moon's and Jupiter's delay, the bodies' epochs, the TDB
series -- is the ground model's error, reported per session (``model_residual``).

For a reception at TT ``t`` by a station at geocentric ``x`` (velocity of the Earth ``V``,
external potential ``U``)::

    T_B = t + (TDB - TT)(t) + V . x / c^2
    X   = E(T_B) - E0 + (1 - U / c^2) x - (V . x) V / (2 c^2)
    c (T_B - e) = |X - X_T(e)| + 2 sum_{Sun, Earth} GM / c^2 ln((r + r_T + rho) / (r + r_T - rho))

and ``tau = t - (e - (TDB - TT)(0))``; ``X_T(e) = E(e) - E0 + x_prior(e)`` (the a-priori
trajectory is geocentric and carried with the Earth, the convention the recordings state:
``rings:target_apriori``).  Computed in ``numpy.longdouble``.

Terms (``terms`` of :class:`ConsensusModel`): ``"geometry"`` (the barycentric solution) and
``"shapiro"``; dropping ``"shapiro"`` leaves the gravitational delay out, for the test that
its absence shows as a bias of the size predicted.
"""

from __future__ import annotations

import numpy as np

from rings_payload.constants import C_M_PER_S, GM_EARTH_TDB_M3_PER_S2, GM_SUN_M3_PER_S2
from rings_payload.geometry.orbits import Ephemeris, TableEphemeris
from rings_payload.geometry.target import Target

_L = np.longdouble
_CC = _L(C_M_PER_S)
#: the consensus model's gravitating bodies and their GM (m^3/s^2)
BODIES = {"sun": GM_SUN_M3_PER_S2, "earth": GM_EARTH_TDB_M3_PER_S2}
TERMS = ("geometry", "shapiro")
GRID_S = 30.0


class ConsensusModel:
    """The ground's relativistic light time over ``[t_lo_s, t_hi_s]`` (TT s from the epoch).

    Parameters
    ----------
    epoch : numpy.datetime64
        The session epoch (UTC), from ``rings:time``.
    t_lo_s, t_hi_s : float
        Span to cover, light time included.
    terms : tuple of str
        Which of :data:`TERMS` to apply.
    """

    def __init__(self, epoch, t_lo_s: float, t_hi_s: float, terms=TERMS):
        from rings_payload.geometry.ephemeris import de421, skyfield_time

        unknown = set(terms) - set(TERMS)
        if unknown:
            raise ValueError(f"terms {sorted(unknown)}: accepted {TERMS}")
        self.terms = tuple(terms)
        grid = t_lo_s - 2 * GRID_S + GRID_S * np.arange(int((t_hi_s - t_lo_s) / GRID_S) + 5)
        with de421() as (ts, eph):
            tt = skyfield_time(ts, epoch, grid)
            t0 = skyfield_time(ts, epoch, 0.0)
            m = t0.M
            e0 = m @ eph["earth"].at(t0).position.m
            ea = eph["earth"].at(tt)
            sun = (eph["sun"] - eph["earth"]).at(tt)
            self._tdb0 = (t0.tdb_fraction - t0.tt_fraction) * 86400.0
            dtdb = (tt.tdb_fraction - tt.tt_fraction) * 86400.0
            pos = (m @ ea.position.m).T - e0
            vel = (m @ ea.velocity.m_per_s).T
            spos, svel = (m @ sun.position.m).T, (m @ sun.velocity.m_per_s).T
        tdb = grid + dtdb
        self._dtdb = (grid, dtdb)
        self.earth = TableEphemeris(tdb, pos, vel)
        self.sun = TableEphemeris(tdb, spos, svel)

    def _tdb_minus_tt(self, t):
        return np.interp(t, *self._dtdb)

    def _event(self, eph: Ephemeris, t):
        """TDB and barycentric position (relative to E0) of receptions at TT ``t``."""
        x = eph.position_m(t)
        d = self._tdb_minus_tt(t)
        v = self.earth.velocity_m_per_s(t + d)
        vx = np.sum(v * x, axis=1)
        u = GM_SUN_M3_PER_S2 / np.linalg.norm(self.sun.position_m(t + d), axis=1)
        tb = _L(1) * t + _L(1) * d + _L(1) * (vx / C_M_PER_S**2)
        xb = (x * (1.0 - u / C_M_PER_S**2)[:, None]
              - (0.5 * vx / C_M_PER_S**2)[:, None] * v)
        return tb, self.earth.position_m(tb.astype(float)) + _L(1) * xb

    def _target(self, prior: Target, e):
        """The a-priori target at TDB ``e``, relative to E0."""
        ef = np.asarray(e, dtype=float)
        return (_L(1) * self.earth.position_m(ef)
                + _L(1) * prior.position_m(ef - self._tdb_minus_tt(ef)))

    def _gravitational(self, X, XT, tb):
        """The Sun's and the Earth's delay (s), each body at the reception time."""
        rho = np.sqrt(np.sum((X - XT) ** 2, axis=1))
        out = np.zeros(len(rho), dtype=_L)
        for name, gm in BODIES.items():
            xb = self.earth.position_m(tb.astype(float))
            if name == "sun":
                xb = xb + self.sun.position_m(tb.astype(float))
            r1 = np.sqrt(np.sum((X - xb) ** 2, axis=1))
            r2 = np.sqrt(np.sum((XT - xb) ** 2, axis=1))
            out += _L(2 * gm) / _CC**3 * np.log((r1 + r2 + rho) / (r1 + r2 - rho))
        return out

    def light_time_s(self, eph: Ephemeris, prior: Target, t_s) -> np.ndarray:
        """``tau(t)`` (long double, s) for receptions at TT ``t_s`` (module formula).

        Newton's method on ``f(e) = c (T_B - e) - |X - X_T(e)| - c Delta_grav``, with
        ``f'(e) = -c + u . V_T`` (``u`` the unit vector from the target to the receiver,
        ``V_T`` the target's barycentric velocity by a central difference over 1 s); the
        gravitational delay is updated at each step.
        """
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        tb, X = self._event(eph, t)
        e = tb - np.sqrt(np.sum((X - self._target(prior, tb)) ** 2, axis=1)) / _CC
        for _ in range(4):
            XT = self._target(prior, e)
            a = X - XT
            rho = np.sqrt(np.sum(a * a, axis=1))
            grav = self._gravitational(X, XT, tb) if "shapiro" in self.terms else 0
            f = _CC * (tb - e) - rho - _CC * grav
            vt = (self._target(prior, e + 0.5) - self._target(prior, e - 0.5)).astype(float)
            fp = -C_M_PER_S + np.sum((a / rho[:, None]).astype(float) * vt, axis=1)
            e = e - f / _L(1) / fp
        return _L(1) * t - (e - _L(self._tdb0))

    def relative_delay_s(self, eph: Ephemeris, prior: Target, tau_ref_s, t_s) -> np.ndarray:
        """``tau(t) - tau_ref`` as float64 (s)."""
        return (self.light_time_s(eph, prior, t_s) - tau_ref_s).astype(float)
