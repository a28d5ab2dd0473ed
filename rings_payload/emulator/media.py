"""The truth's propagation media: the electron column (slant TEC) on each station's ray, from
the solar wind and from the Earth's ionosphere and plasmasphere, and the dispersive delays it
gives each tone.

A cold plasma delays the group and advances the phase by the same amount, to first order in
``1/f^2`` (IERS Conventions (2010) eq. 9.16)::

    tau_group(f) = + K TEC / (c f^2),    tau_phase(f) = - K TEC / (c f^2),

``K`` = :data:`~rings_payload.constants.K_PLASMA_M3_PER_S2` (40.308 m^3/s^2; 1 TECU gives
19.0 ps at 8.42 GHz and 1.31 ps at 32 GHz).  The emulator's tones are pure sinusoids, so each
tone carries its phase delay (:meth:`Media.phase_delay_s`); the tone-to-tone group delay the
correlator measures then follows from their phases.

Models (each switched and scaled by ``[propagation]``):

* **Solar wind**: ``n(r) = 3.3e5 r^-2 + 4.1e6 r^-4 + 8.0e7 r^-6 cm^-3``, ``r`` in solar
  radii (Leblanc, Dulk & Bougeret 1998, Solar Physics 183, 165, eq. 5: 7.2 cm^-3 at 1 AU),
  integrated in closed form along the straight ray from the target to the station.
* **Ionosphere**: a Chapman layer ``n(h) = N_m exp((1 - z - e^-z) / 2)``,
  ``z = (h - h_m) / H``, with ``N_m = VTEC / (H sqrt(2 pi e))`` so that its vertical column
  is ``ionosphere_vtec_tecu`` (spherically symmetric: no day/night, no gradients).
* **Plasmasphere and trough**: equatorial density ``1390 (3/L)^4.83 cm^-3`` inside the
  plasmapause and ``124 (3/L)^4.0 cm^-3`` outside (Sheeley, Moldwin, Rassoul & Anderson
  2001, JGR 106, 25631; their local-time term left out), constant along dipole field lines
  ``L = r / (R_E cos^2 lat)`` of a dipole on the spin axis, from ``L = 2`` (below which the
  Chapman layer is the model) out to 10 ``R_E``.

The Earth's media are integrated numerically (``scipy.integrate.quad``, breaking at the
ray's closest approach to the geocentre) along the ray from the station towards the target
up to 12 ``R_E``.  A ray that passes within :data:`LIMB_ALTITUDE_M` of the surface is refused:
the target is behind the Earth (or in its atmosphere) for that station.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import quad
from scipy.interpolate import CubicSpline
from scipy.optimize import brentq

from rings_payload.constants import (
    C_M_PER_S,
    K_PLASMA_M3_PER_S2,
    R_EARTH_EQ_M,
    R_SUN_M,
    TECU_PER_M2,
)
from rings_payload.errors import ScenarioError

LIMB_ALTITUDE_M = 100e3  # a ray below this height above the equatorial radius is refused
#: spacing of the slant-TEC tables (at least; a multiple of it), the interval of the truth's
#: delay series (``model.WORLD_FIT_H_S``): the spline's knots fall on the series' interval
#: ends, where a degree-6 series need not follow a jump of the spline's third derivative
GRID_S = 8.0
#: at most about this many table points: a day-long session is tabulated every 720 s, where
#: the columns (which follow the GEO orbit's 86 164 s period) spline to ~1e-6 of their change
MAX_GRID_POINTS = 121
CM3 = 1e6  # per cubic centimetre, in per cubic metre
#: Leblanc, Dulk & Bougeret (1998) eq. 5: (coefficient in cm^-3, power of r in solar radii)
LEBLANC_TERMS = ((3.3e5, 2), (4.1e6, 4), (8.0e7, 6))


def _line_integral(p: float, s0: float, s1: float, n: int) -> float:
    """``int_{s0}^{s1} ds / (p^2 + s^2)^(n/2)`` for ``n`` in 2, 4, 6 (closed forms)."""
    def prim(s):
        """The primitive at ``s`` (along-ray metres from the closest approach)."""
        q = p * p + s * s
        at = math.atan2(s, p)
        if n == 2:
            return at / p
        if n == 4:
            return s / (2 * p * p * q) + at / (2 * p**3)
        return s / (4 * p * p * q * q) + 3 * s / (8 * p**4 * q) + 3 * at / (8 * p**5)
    return prim(s1) - prim(s0)


def solar_wind_tec_m2(sun_m: np.ndarray, a_m: np.ndarray, b_m: np.ndarray) -> float:
    """Electron column (m^-2) of the Leblanc et al. model on the segment ``a`` -> ``b``.

    Parameters
    ----------
    sun_m, a_m, b_m : numpy.ndarray
        The Sun and the segment's ends, in one frame (m), shape (3,).

    Returns
    -------
    float
        ``sum_i c_i R_sun^n_i int ds / |r(s) - sun|^n_i`` with ``c_i`` in m^-3.
    """
    d = b_m - a_m
    length = float(np.linalg.norm(d))
    u = d / length
    s_a = float((a_m - sun_m) @ u)  # along-ray coordinate of a from the closest approach
    p = float(np.linalg.norm((a_m - sun_m) - s_a * u))
    return sum(c * CM3 * R_SUN_M**n * _line_integral(p, s_a, s_a + length, n)
               for c, n in LEBLANC_TERMS)


def chapman_density_m3(h_m: float, vtec_m2: float, hmax_m: float, scale_m: float) -> float:
    """The Chapman layer's electron density (m^-3) at height ``h_m`` (module notes; scalar
    arithmetic: the ray integral calls it some 10^3 times per ray)."""
    z = (h_m - hmax_m) / scale_m
    nmax = vtec_m2 / (scale_m * math.sqrt(2 * math.pi * math.e))
    return nmax * math.exp(0.5 * (1.0 - z - math.exp(-z)))


def plasmasphere_density_m3(r_m: float, z_m: float, plasmapause_l: float) -> float:
    """Sheeley et al. (2001) density (m^-3) at geocentric distance ``r_m``, height above the
    equator ``z_m`` (module notes; zero below ``L = 2`` and beyond 10 R_E; scalar)."""
    cos2 = 1.0 - (z_m / r_m) ** 2
    big_l = r_m / (R_EARTH_EQ_M * max(cos2, 1e-12))
    if big_l < 2.0 or r_m > 10 * R_EARTH_EQ_M:
        return 0.0
    if big_l < plasmapause_l:
        return 1390.0 * (3.0 / big_l) ** 4.83 * CM3
    return 124.0 * (3.0 / big_l) ** 4.0 * CM3


def earth_tec_m2(prop, x_m: np.ndarray, u: np.ndarray, length_m: float) -> float:
    """Electron column (m^-2) of the ionosphere and plasmasphere from ``x_m`` along the unit
    vector ``u`` (geocentric, m), up to ``length_m`` or 12 R_E.

    Parameters
    ----------
    prop : Propagation
        The scenario's ``[propagation]`` section.
    x_m, u : numpy.ndarray
        The station (geocentric, m) and the unit vector towards the target.
    length_m : float
        The ray's length to the target.
    """
    s_ca = max(0.0, -float(x_m @ u))
    far = float(np.sqrt(max((12 * R_EARTH_EQ_M) ** 2 - float(x_m @ x_m - (x_m @ u) ** 2),
                            0.0)))
    s_end = min(length_m, s_ca + far)
    if s_end <= 0.0:
        return 0.0
    vtec = prop.ionosphere_vtec_tecu * TECU_PER_M2
    (x0, y0, z0), (ux, uy, uz) = (float(v) for v in x_m), (float(v) for v in u)
    hmax, scale = prop.ionosphere_hmax_m, prop.ionosphere_scale_height_m
    ps, pp = prop.plasmasphere_scale, prop.plasmapause_l

    def density(s):
        """Electron density (m^-3) at ``s`` metres along the ray."""
        rz = z0 + s * uz
        rn = math.sqrt((x0 + s * ux) ** 2 + (y0 + s * uy) ** 2 + rz * rz)
        n = chapman_density_m3(rn - R_EARTH_EQ_M, vtec, hmax, scale) if vtec > 0 else 0.0
        if ps > 0:
            n += ps * plasmasphere_density_m3(rn, rz, pp)
        return n

    edges = _density_edges(x_m, u, s_end, pp if ps > 0 else None)
    pts = sorted(p for p in {s_ca, *edges} if 0.0 < p < s_end) or None
    val, _ = quad(density, 0.0, s_end, points=pts, limit=400, epsrel=1e-9, epsabs=1e3)
    return val


def _density_edges(x_m: np.ndarray, u: np.ndarray, s_end: float,
                   plasmapause_l: float | None) -> list[float]:
    """Where the ray crosses the plasmasphere model's edges (``L = 2``, the plasmapause,
    ``r = 10 R_E``: the density jumps there), found on 4001 points and refined by Brent's
    method: quad's breakpoints, without which it may not converge.  None: no plasmasphere."""
    if plasmapause_l is None:
        return []

    def edge_functions(s):
        """``(L - 2, L - L_pp, r - 10 R_E)`` at ``s`` metres along the ray."""
        r = x_m[None, :] + np.atleast_1d(s)[:, None] * u[None, :]
        rn = np.linalg.norm(r, axis=1)
        big_l = rn / (R_EARTH_EQ_M * np.maximum(1.0 - (r[:, 2] / rn) ** 2, 1e-12))
        return np.stack([big_l - 2.0, big_l - plasmapause_l, rn - 10 * R_EARTH_EQ_M])

    s = np.linspace(0.0, s_end, 4001)
    g = edge_functions(s)
    out = []
    for k, i in zip(*np.nonzero(np.sign(g[:, :-1]) * np.sign(g[:, 1:]) < 0), strict=True):
        out.append(brentq(lambda q, k=k: float(edge_functions(q)[k][0]), s[i], s[i + 1]))
    return out


def any_medium(prop) -> bool:
    """Whether a ``[propagation]`` section puts any medium on the rays (solar wind,
    ionosphere or plasmasphere)."""
    return prop.solar_plasma_scale > 0 or prop.ionosphere_vtec_tecu > 0 \
        or prop.plasmasphere_scale > 0


def check_above_limb(x_m: np.ndarray, u: np.ndarray, length_m: float, where: str) -> None:
    """Refuse a ray that passes through the Earth or its lower atmosphere (one line)."""
    s_ca = min(max(0.0, -float(x_m @ u)), length_m)
    h = float(np.linalg.norm(x_m + s_ca * u)) - R_EARTH_EQ_M
    if h < LIMB_ALTITUDE_M:
        raise ScenarioError(
            f"{where}: the ray to the target passes {h / 1e3:.0f} km above the Earth's "
            f"surface: the target is behind the Earth (unobservable); accepted: a geometry "
            f"whose rays clear the surface by {LIMB_ALTITUDE_M / 1e3:.0f} km")


class Media:
    """Slant TEC of each station's ray over a session, and the tones' dispersive delays.

    Parameters
    ----------
    scn : Scenario
        Its ``[propagation]`` section and epoch.
    eph : list of Ephemeris
        The stations' true orbits.
    target : Target
        The true target (geocentric).
    sun_m : callable
        ``t -> the Sun's geocentric position (m), shape (n, 3)``.
    t_lo_s, t_hi_s : float
        Span of reception times.

    Attributes
    ----------
    t_s : numpy.ndarray
        The table's reception times from ``t_lo_s``, every :data:`GRID_S` or a multiple
        of it (about :data:`MAX_GRID_POINTS` at most), and ``t_hi_s``.
    plasma_m2, earth_m2 : list of numpy.ndarray
        Per station, the solar-wind and the ionosphere-plus-plasmasphere columns (m^-2).
    """

    def __init__(self, scn, eph, target, sun_m, t_lo_s: float, t_hi_s: float):
        prop = scn.propagation
        span = t_hi_s - t_lo_s
        step = GRID_S * math.ceil(span / ((MAX_GRID_POINTS - 1) * GRID_S))
        t = t_lo_s + step * np.arange(math.floor(span / step) + 1)
        if t[-1] < t_hi_s:  # the last interval shorter: never past the orbits' span
            t = np.append(t, t_hi_s)
        self.t_s = t if t.size >= 4 else np.linspace(t_lo_s, t_hi_s, 4)
        r0 = float(np.linalg.norm(target.position_m(0.0)[0])) / C_M_PER_S
        xt = target.position_m(self.t_s - r0)
        sun = sun_m(self.t_s)
        self.plasma_m2, self.earth_m2 = [], []
        for j, e in enumerate(eph):
            x = e.position_m(self.t_s)
            pl, ea = np.zeros(len(self.t_s)), np.zeros(len(self.t_s))
            for i in range(len(self.t_s)):
                d = xt[i] - x[i]
                length = float(np.linalg.norm(d))
                u = d / length
                check_above_limb(x[i], u, length, f"{scn.source}: [[stations]][{j}] "
                                 f"({scn.stations[j].id}) at t = {self.t_s[i]:g} s")
                if prop.solar_plasma_scale > 0:
                    pl[i] = prop.solar_plasma_scale * solar_wind_tec_m2(sun[i], xt[i], x[i])
                if prop.ionosphere_vtec_tecu > 0 or prop.plasmasphere_scale > 0:
                    ea[i] = earth_tec_m2(prop, x[i], u, length)
            self.plasma_m2.append(pl)
            self.earth_m2.append(ea)
        self._tec = [CubicSpline(self.t_s, p + q) for p, q in
                     zip(self.plasma_m2, self.earth_m2, strict=True)]
        self.active = bool(any(np.any(p + q) for p, q in
                               zip(self.plasma_m2, self.earth_m2, strict=True)))

    def tec_m2(self, j: int, t_s) -> np.ndarray:
        """Station ``j``'s slant TEC (m^-2) at reception times ``t_s``."""
        return self._tec[j](np.asarray(t_s, dtype=float))

    def phase_delay_s(self, j: int, freq_hz: float, t_s) -> np.ndarray:
        """``-K TEC / (c f^2)`` (s): the phase delay of a tone at ``freq_hz``."""
        return -K_PLASMA_M3_PER_S2 * self.tec_m2(j, t_s) / (C_M_PER_S * freq_hz**2)

    def group_delay_s(self, j: int, freq_hz: float, t_s) -> np.ndarray:
        """``+K TEC / (c f^2)`` (s): the group delay at ``freq_hz``."""
        return -self.phase_delay_s(j, freq_hz, t_s)
