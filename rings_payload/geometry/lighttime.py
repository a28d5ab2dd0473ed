"""Light time from the target to a receiver, solved per sample (no plane-wave approximation).

For a reception at station time ``t`` (station ECI position ``X_j(t)``) the emission time
``e`` solves ``c (t - e) = |X_j(t) - X_T(e)|`` (fixed-point iteration; it contracts by
``|v_T|/c`` per step, so four steps reach float64 precision for any solar-system target).

Precision.  Ranges are ~1e11 m, where a float64 resolves 1.5e-5 m; a 32 GHz phase needs far
better.  Delays are therefore returned *relative to a common reference* ``(X_ref, e_ref)``::

    r - r_ref = (a - a_ref) . (a + a_ref) / (|a| + |a_ref|),   a = X_j(t) - X_T(e)

where ``a - a_ref = (X_j(t) - X_ref) - (X_T(e) - X_T(e_ref))`` is formed from small
differences; the result is good to ~1e-8 m (3e-17 s).  The differential delay between two
stations for one wavefront, ``t_1 - t_2``, is formed the same way (``a_1 - a_2 = X_1 - X_2``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rings_payload.constants import C_M_PER_S
from rings_payload.geometry.orbits import Ephemeris
from rings_payload.geometry.target import Target

_ITER = 4


def solve_emission(station_pos_m: np.ndarray, t_rx_s: np.ndarray, target: Target):
    """Emission times ``e`` and vectors ``a = X_station - X_T(e)`` for receptions at ``t_rx_s``.

    Parameters
    ----------
    station_pos_m : numpy.ndarray
        The receiver's ECI position at each reception (m), shape (n, 3) (or (3,), the same
        for every reception).
    t_rx_s : float or array_like
        Reception times, seconds from the epoch, shape (n,).
    target : Target
        The emitter.

    Returns
    -------
    e_s : numpy.ndarray
        Emission times (s from the epoch), shape (n,).
    a_m : numpy.ndarray
        ``X_station - X_T(e)`` (m), shape (n, 3), with ``X_T`` at the last-but-one
        iterate of ``e`` (the one the returned ``e`` was computed from).

    Notes
    -----
    Fixed-point iteration of ``e = t - |X_station - X_T(e)| / c``, started from
    ``X_T(t)`` and run :data:`_ITER` (4) more times.  The station position is held at
    the reception; only the target moves between iterates.
    """
    t = np.atleast_1d(np.asarray(t_rx_s, dtype=float))
    a = station_pos_m - target.position_m(t)
    e = t - np.linalg.norm(a, axis=1) / C_M_PER_S
    for _ in range(_ITER):
        a = station_pos_m - target.position_m(e)
        e = t - np.linalg.norm(a, axis=1) / C_M_PER_S
    return e, a


@dataclass(frozen=True)
class DelayReference:
    """The common reference of relative delays: a reception at ``X_ref`` of the emission at
    ``e_ref``, with ``a_ref = X_ref - X_T(e_ref)`` and ``tau_ref = |a_ref| / c``.

    Attributes
    ----------
    pos_m : numpy.ndarray
        ``X_ref``, the reference receiver position (m), shape (3,).
    e_s : float
        ``e_ref``, the emission time (s from the epoch).
    a_m : numpy.ndarray
        ``a_ref = X_ref - X_T(e_ref)`` (m), shape (3,).
    """

    pos_m: np.ndarray
    e_s: float
    a_m: np.ndarray

    @property
    def tau_s(self) -> float:
        """``tau_ref = |a_ref| / c``, the reference light time (s)."""
        return float(np.linalg.norm(self.a_m)) / C_M_PER_S

    @classmethod
    def at(cls, station: Ephemeris, target: Target, t_s: float = 0.0) -> DelayReference:
        """The reference of a reception by ``station`` at ``t_s``.

        Parameters
        ----------
        station : Ephemeris
            The receiver's orbit.
        target : Target
            The emitter.
        t_s : float, optional
            Reception time, seconds from the epoch.

        Returns
        -------
        DelayReference
            ``X_ref = station.position_m(t_s)`` and the emission solved by
            :func:`solve_emission`.
        """
        x = station.position_m(t_s)
        e, a = solve_emission(x, t_s, target)
        return cls(pos_m=x[0], e_s=float(e[0]), a_m=a[0])


def relative_delay_s(station: Ephemeris, target: Target, ref: DelayReference, t_rx_s):
    """Light time ``tau(t) - tau_ref`` for receptions at ``t_rx_s`` (split-precision form).

    Parameters
    ----------
    station : Ephemeris
        The receiver's orbit.
    target : Target
        The emitter; its :meth:`Target.displacement_m` supplies ``X_T(e) - X_T(e_ref)``.
    ref : DelayReference
        The common reference (the same for both stations of a session).
    t_rx_s : float or array_like
        Reception times, seconds from the epoch.

    Returns
    -------
    numpy.ndarray
        ``tau(t) - tau_ref`` in seconds, shape (n,), where ``tau(t) = |X_j(t) - X_T(e)| / c``
        is the light time of the reception at ``t``.

    Notes
    -----
    The module's identity, with ``a = X_j(t) - X_T(e)``::

        |a| - |a_ref| = (a - a_ref) . (a + a_ref) / (|a| + |a_ref|)
        a - a_ref = (X_j(t) - X_ref) - (X_T(e) - X_T(e_ref))

    The result is only as good as the target's displacement: exact zero for a fixed target
    (or a static table), a plain difference of interpolated positions for SEL1 and a moving
    table.
    """
    t = np.atleast_1d(np.asarray(t_rx_s, dtype=float))
    x = station.position_m(t)
    e, a = solve_emission(x, t, target)
    da = (x - ref.pos_m) - target.displacement_m(e, np.full_like(e, ref.e_s))
    r = np.linalg.norm(a, axis=1)
    r_ref = np.linalg.norm(ref.a_m)
    dr = np.einsum("ij,ij->i", da, a + ref.a_m) / (r + r_ref)
    return dr / C_M_PER_S


@dataclass
class Wavefront:
    """One emitted wavefront seen by both stations: receptions at ``t1`` and ``t2``.

    Attributes
    ----------
    t1_s, t2_s : numpy.ndarray
        Reception times at station 1 and station 2 (s from the epoch), shape (n,).
    e_s : numpy.ndarray
        Emission times (s from the epoch), shape (n,).
    x1_m, x2_m : numpy.ndarray
        Station positions at ``t1_s`` and ``t2_s`` (m, ECI), shape (n, 3).
    xt_m : numpy.ndarray
        The target at ``e_s`` (m, ECI), shape (n, 3).
    delay_s : numpy.ndarray
        ``t1 - t2`` (s), shape (n,): positive when station 2 receives the wavefront first.
    """

    t1_s: np.ndarray
    t2_s: np.ndarray
    e_s: np.ndarray
    x1_m: np.ndarray
    x2_m: np.ndarray
    xt_m: np.ndarray
    delay_s: np.ndarray  # t1 - t2


def wavefront_at_station1(eph1: Ephemeris, eph2: Ephemeris, target: Target, t1_s) -> Wavefront:
    """Differential delay ``t1 - t2`` of the wavefront received by station 1 at ``t1_s``.

    Parameters
    ----------
    eph1, eph2 : Ephemeris
        The orbits of station 1 and station 2.
    target : Target
        The emitter.
    t1_s : float or array_like
        Reception times at station 1, seconds from the epoch.

    Returns
    -------
    Wavefront
        Both receptions of each wavefront, with ``delay_s = t1 - t2``.

    Notes
    -----
    The emission ``e`` is solved for station 1 (:func:`solve_emission`); then, with
    ``a_j = X_j(t_j) - X_T(e)`` and ``a_1 - a_2 = X_1(t1) - X_2(t2)``::

        t1 - t2 = (|a_1| - |a_2|) / c = (X_1 - X_2) . (a_1 + a_2) / (c (|a_1| + |a_2|))

    iterated :data:`_ITER` (4) times from ``X_2(t1)``, ``t2 = t1 - delay``.  The returned
    ``x2_m`` is station 2 at the final ``t2``; ``delay_s`` is from the iterate before it.
    """
    t1 = np.atleast_1d(np.asarray(t1_s, dtype=float))
    x1 = eph1.position_m(t1)
    e, a1 = solve_emission(x1, t1, target)
    xt = target.position_m(e)
    r1 = np.linalg.norm(a1, axis=1)
    dtau = (r1 - np.linalg.norm(eph2.position_m(t1) - xt, axis=1)) / C_M_PER_S
    for _ in range(_ITER):
        t2 = t1 - dtau
        x2 = eph2.position_m(t2)
        a2 = x2 - xt
        dr = np.einsum("ij,ij->i", x1 - x2, a1 + a2) / (r1 + np.linalg.norm(a2, axis=1))
        dtau = dr / C_M_PER_S
    t2 = t1 - dtau
    x2 = eph2.position_m(t2)
    return Wavefront(t1, t2, e, x1, x2, xt, dtau)
