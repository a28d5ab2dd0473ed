"""The truth's light time: emission and reception solved in the barycentric frame (BCRS) with
TDB, the Shapiro delay of the Sun, Earth, Moon and Jupiter on each ray.

This is the emulator's own model of the world; the ground's a-priori model
(:mod:`rings_payload.correlator.consensus`) is written separately and shares no code with it,
so what one leaves out shows as an error of the other.

A reception at station ``j`` at TT ``t`` (s from the epoch), where the station's geocentric
(GCRS) position and velocity are ``x``, ``v``, is the barycentric event (IAU 2000 Resolution
B1.3; IERS Conventions (2010) eqs. 10.3 and 11.19, to ``1/c^2``)::

    s   = t + (TDB - TT)(t) + v_E . x / c^2                       (TDB of the event)
    X   = dE(s) + x (1 - U / c^2) - (v_E . x) v_E / (2 c^2)        (relative to E0)

with ``dE``, ``v_E`` and ``U`` (the external potential at the geocentre) from
:class:`~.spacetime.SolarSystem`.  The target's barycentric position at TDB ``e`` is
``dE(e) + x_T(e - (TDB - TT))``: the scenario's geocentric trajectory carried with the Earth
(a fixed target keeps its geocentric place; SEL1 is the L1 point of DE421's Earth and Sun).
The emission ``e`` solves, by fixed-point iteration (contracting by ``|v|/c`` per step)::

    c (s - e) = |X - X_T(e)| + c sum_b S_b,
    S_b = (1 + gamma) GM_b / c^3 ln((r_j + r_T + rho) / (r_j + r_T - rho))

(``gamma = 1``; ``r_j``, ``r_T`` the distances of the receiver and the target from body ``b``
taken at the ray's closest approach to it, ``rho = |X - X_T|``: Moyer 2000, JPL DESCANSO
Monograph 2, eq. 8-55 form).  The light time is ``tau_j(t) = t - (e - (TDB - TT)(0))``: TT
reception minus the emission on the spacecraft's TDB clock counted from the epoch.

Precision.  The iteration runs in ``numpy.longdouble`` (64-bit mantissa on x86-64: 5e-9 m
at 1e11 m), so the absolute ranges need no split-precision form; :func:`relative_delay_s`
returns ``tau_j(t) - tau_ref`` as float64 (0.1 s, to 3e-17 s).
"""

from __future__ import annotations

import numpy as np

from rings_payload.constants import C_M_PER_S
from rings_payload.emulator.spacetime import SHAPIRO_BODIES, SolarSystem
from rings_payload.geometry.orbits import Ephemeris
from rings_payload.geometry.target import Target

LD = np.longdouble
_ITER = 6
C = LD(C_M_PER_S)


def _check_longdouble() -> None:
    """Refuse a platform whose long double is plain float64 (the solution needs ~1e-19)."""
    if np.finfo(LD).eps > 1e-18:  # pragma: no cover - not on x86-64 or aarch64 Linux
        raise RuntimeError("numpy.longdouble is float64 here: the truth's barycentric light "
                           "time needs an 80- or 128-bit long double (x86-64 or aarch64 Linux)")


def _norm(a):
    """Row norms of a (n, 3) long-double array."""
    return np.sqrt(np.sum(a * a, axis=1))


def station_event(sky: SolarSystem, eph: Ephemeris, t_s):
    """The barycentric event of receptions at TT ``t_s``: TDB ``s`` and position ``X``.

    Parameters
    ----------
    sky : SolarSystem
        The session's solar system.
    eph : Ephemeris
        The station's geocentric orbit (positions and velocities at TT).
    t_s : array_like
        Reception times, TT seconds from the epoch.

    Returns
    -------
    s : numpy.ndarray
        TDB of each event (long double, s from the epoch's TT label).
    X : numpy.ndarray
        Barycentric position relative to ``E0`` (long double, m), shape (n, 3).
    """
    t = np.atleast_1d(np.asarray(t_s, dtype=float))
    x = eph.position_m(t)
    d = sky.tdb_minus_tt_s(t)
    s0 = t + d
    v_e = sky.earth_velocity_m_per_s(s0)
    vx = np.einsum("ij,ij->i", v_e, x)
    s = LD(1) * t + LD(1) * d + LD(1) * vx / C_M_PER_S**2
    u = sky.external_potential(s0) / C_M_PER_S**2
    xs = x * (1.0 - u)[:, None] - 0.5 * (vx / C_M_PER_S**2)[:, None] * v_e
    X = LD(1) * sky.earth_m(s.astype(float)) + LD(1) * xs
    return s, X


def target_position(sky: SolarSystem, target: Target, e):
    """The target's barycentric position (relative to ``E0``) at TDB ``e`` (long double)."""
    ef = np.asarray(e, dtype=float)
    label = ef - sky.tdb_minus_tt_s(ef)  # the geocentric trajectory's TT argument
    return LD(1) * sky.earth_m(ef) + LD(1) * target.position_m(label)


def shapiro_s(sky: SolarSystem, X, s, XT, bodies=tuple(SHAPIRO_BODIES)):
    """The Shapiro delay of each ray (s, long double): target at ``XT`` to ``(s, X)``.

    Each body is taken at the time the ray passes closest to it (its position at the
    reception, then at the closest-approach time along the straight ray, clamped to the
    ray's ends).
    """
    a = X - XT
    rho = _norm(a)
    u = a / rho[:, None]  # from the target to the receiver
    out = np.zeros(len(rho), dtype=LD)
    for b in bodies:
        gm = LD(SHAPIRO_BODIES[b])
        xb = sky.earth_m(s.astype(float)) + sky.body_m(b, s.astype(float))
        back = np.clip(np.einsum("ij,ij->i", (X - xb).astype(float), u.astype(float)),
                       0.0, rho.astype(float))
        t_ca = s.astype(float) - back / C_M_PER_S
        xb = LD(1) * (sky.earth_m(t_ca) + sky.body_m(b, t_ca))
        rj, rt = _norm(X - xb), _norm(XT - xb)
        out += 2 * gm / C**3 * np.log((rj + rt + rho) / (rj + rt - rho))
    return out


def emission(sky: SolarSystem, eph: Ephemeris, target: Target, t_s):
    """TDB emission times of the receptions at TT ``t_s`` (long double), and the events.

    Parameters
    ----------
    sky, eph, target
        The solar system, the station's orbit and the target.
    t_s : array_like
        Reception times, TT seconds from the epoch.

    Returns
    -------
    e : numpy.ndarray
        Emission TDB (long double, s).
    s, X, XT : numpy.ndarray
        The reception events (:func:`station_event`) and the target at ``e``.
    """
    _check_longdouble()
    s, X = station_event(sky, eph, t_s)
    e = s - _norm(X - target_position(sky, target, s)) / C
    for _ in range(_ITER):
        XT = target_position(sky, target, e)
        e = s - _norm(X - XT) / C - shapiro_s(sky, X, s, XT)
    return e, s, X, target_position(sky, target, e)


def light_time_s(sky: SolarSystem, eph: Ephemeris, target: Target, t_s) -> np.ndarray:
    """``tau(t) = t - (e - (TDB - TT)(0))`` (long double, s) for receptions at TT ``t_s``."""
    t = np.atleast_1d(np.asarray(t_s, dtype=float))
    e = emission(sky, eph, target, t)[0]
    return LD(1) * t - (e - LD(sky.tdb_minus_tt0_s))


def relative_delay_s(sky: SolarSystem, eph: Ephemeris, target: Target, tau_ref_s,
                     t_s) -> np.ndarray:
    """``tau_j(t) - tau_ref`` as float64 (s), ``tau_ref`` a long double (:func:`light_time_s`
    of the reference reception)."""
    return (light_time_s(sky, eph, target, t_s) - tau_ref_s).astype(float)
