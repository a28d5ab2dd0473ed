"""The angle theta between the baseline and the target, in the near field.

Definition (used for truth and estimate alike).  For the wavefront received by station 1 at
``t1`` and by station 2 at ``t2`` (emitted at ``e``), with baseline ``b = X_2(t2) - X_1(t1)``
and midpoint ``M = (X_1(t1) + X_2(t2)) / 2``::

    theta = angle between b and X_T(e) - M

so that far away ``c (t1 - t2) ~ |b| cos(theta)`` (the paper's eq. 1, ``c dt = B cos theta``).
The paper's plane-wave inversion ``theta = arccos(c dt / B)`` is off by ~B^2 sin^2(theta)/(2R)
(~3.5e4 m at R = 1e11 m on an 84 000 km baseline); the estimate here instead rotates the
a-priori target about ``M`` in the plane of ``b`` and the line of sight until the modelled
differential delay equals the measured one (Newton iteration on the exact light-time model).
A rotation about the baseline itself changes neither range, which is why one baseline measures
exactly this one angle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rings_payload.constants import C_M_PER_S
from rings_payload.geometry.lighttime import Wavefront, wavefront_at_station1
from rings_payload.geometry.orbits import Ephemeris
from rings_payload.geometry.target import Target, _rotation


def theta_of(wf: Wavefront) -> np.ndarray:
    b = wf.x2_m - wf.x1_m
    s = wf.xt_m - 0.5 * (wf.x1_m + wf.x2_m)
    cosang = np.einsum("ij,ij->i", b, s) / (np.linalg.norm(b, axis=1) * np.linalg.norm(s, axis=1))
    sinang = np.linalg.norm(np.cross(b, s), axis=1) / (
        np.linalg.norm(b, axis=1) * np.linalg.norm(s, axis=1))
    return np.arctan2(sinang, cosang)


def theta_plane_wave(delay_s: float, baseline_m: float) -> float:
    """The paper's eq. (3): ``arccos(c dt / B)``."""
    return float(np.arccos(np.clip(C_M_PER_S * delay_s / baseline_m, -1.0, 1.0)))


class RotatedTarget(Target):
    """``X(e) = M + R(axis, alpha) (X_prior(e) - M)``."""

    def __init__(self, prior: Target, centre_m: np.ndarray, axis: np.ndarray, alpha_rad: float):
        self.prior, self.centre_m = prior, centre_m
        self.rot = _rotation(axis, alpha_rad)

    def position_m(self, e_s):
        return self.centre_m + (self.prior.position_m(e_s) - self.centre_m) @ self.rot.T

    def displacement_m(self, e1_s, e2_s):
        return self.prior.displacement_m(e1_s, e2_s) @ self.rot.T


@dataclass
class AngleSolution:
    theta_rad: float
    dtheta_ddelay_rad_per_s: float
    baseline_m: float
    alpha_rad: float
    iterations: int
    wavefront: Wavefront


def solve_theta(eph1: Ephemeris, eph2: Ephemeris, prior: Target, t1_s: float,
                delay_s: float, tol_s: float = 2e-17, max_iter: int = 30) -> AngleSolution:
    """Angle theta whose near-field light-time model reproduces ``delay_s`` at ``t1_s``."""
    wf0 = wavefront_at_station1(eph1, eph2, prior, t1_s)
    b = (wf0.x2_m - wf0.x1_m)[0]
    centre = 0.5 * (wf0.x1_m + wf0.x2_m)[0]
    axis = np.cross(b, wf0.xt_m[0] - centre)
    axis /= np.linalg.norm(axis)

    def delay(alpha):
        return wavefront_at_station1(eph1, eph2, RotatedTarget(prior, centre, axis, alpha), t1_s)

    alpha, h = 0.0, 1e-6
    it = 0
    while it < max_iter:
        it += 1
        wf = delay(alpha)
        resid = wf.delay_s[0] - delay_s
        slope = (delay(alpha + h).delay_s[0] - delay(alpha - h).delay_s[0]) / (2 * h)
        step = resid / slope
        alpha -= step
        if abs(resid) < tol_s or abs(step) < 1e-15:
            break
    wf = delay(alpha)
    th = theta_of(wf)[0]
    dth = (theta_of(delay(alpha + h))[0] - theta_of(delay(alpha - h))[0]) / (2 * h)
    return AngleSolution(
        theta_rad=float(th), dtheta_ddelay_rad_per_s=float(dth / slope),
        baseline_m=float(np.linalg.norm(wf.x2_m[0] - wf.x1_m[0])), alpha_rad=float(alpha),
        iterations=it, wavefront=wf,
    )
