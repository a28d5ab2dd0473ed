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
    """The angle theta of each wavefront (module definition), in [0, pi].

    Parameters
    ----------
    wf : Wavefront
        Receptions of the wavefronts
        (:func:`rings_payload.geometry.lighttime.wavefront_at_station1`).

    Returns
    -------
    numpy.ndarray
        ``theta`` (rad), shape (n,): the angle between ``b = X_2(t2) - X_1(t1)`` and
        ``s = X_T(e) - (X_1(t1) + X_2(t2)) / 2``.

    Notes
    -----
    ``theta = atan2(|b x s|, b . s)``, accurate at any angle (an ``arccos`` loses
    precision near 0 and pi).  ``theta < pi/2`` when the target is on station 2's side,
    where ``t1 - t2 > 0``.
    """
    b = wf.x2_m - wf.x1_m
    s = wf.xt_m - 0.5 * (wf.x1_m + wf.x2_m)
    cosang = np.einsum("ij,ij->i", b, s) / (np.linalg.norm(b, axis=1) * np.linalg.norm(s, axis=1))
    sinang = np.linalg.norm(np.cross(b, s), axis=1) / (
        np.linalg.norm(b, axis=1) * np.linalg.norm(s, axis=1))
    return np.arctan2(sinang, cosang)


def theta_plane_wave(delay_s: float, baseline_m: float) -> float:
    """The paper's eq. (3): ``arccos(c dt / B)``.

    Parameters
    ----------
    delay_s : float
        The differential delay ``dt = t1 - t2`` (s).
    baseline_m : float
        Baseline length ``B`` (m).

    Returns
    -------
    float
        ``theta`` in [0, pi] (rad); ``c dt / B`` is clipped to [-1, 1] first.

    Notes
    -----
    The plane-wave inversion of the paper's eq. (1), ``c dt = B cos theta``
    (``c`` = 299 792 458 m/s, not the paper's 3e8).  Off by ~``B^2 sin^2(theta) / (2 R)``
    in the near field (module notes); :func:`solve_theta` is the project's estimate.

    Examples
    --------
    >>> round(theta_plane_wave(0.0, 8.4e7), 12) == round(np.pi / 2, 12)
    True
    """
    return float(np.arccos(np.clip(C_M_PER_S * delay_s / baseline_m, -1.0, 1.0)))


class RotatedTarget(Target):
    """``X(e) = M + R(axis, alpha) (X_prior(e) - M)``.

    Parameters
    ----------
    prior : Target
        The a-priori target.
    centre_m : numpy.ndarray
        ``M``, the centre of rotation (m), shape (3,).
    axis : numpy.ndarray
        Unit rotation axis, shape (3,).
    alpha_rad : float
        Rotation angle (rad, right-handed about ``axis``).
    """

    def __init__(self, prior: Target, centre_m: np.ndarray, axis: np.ndarray, alpha_rad: float):
        self.prior, self.centre_m = prior, centre_m
        self.rot = _rotation(axis, alpha_rad)

    def position_m(self, e_s):
        """``M + R (X_prior(e) - M)`` (m), shape (n, 3)."""
        return self.centre_m + (self.prior.position_m(e_s) - self.centre_m) @ self.rot.T

    def displacement_m(self, e1_s, e2_s):
        """``R (X_prior(e1) - X_prior(e2))``: the prior's displacement, rotated.

        Parameters
        ----------
        e1_s, e2_s : float or array_like
            Emission times, seconds from the epoch.
        """
        return self.prior.displacement_m(e1_s, e2_s) @ self.rot.T


@dataclass
class AngleSolution:
    """The result of :func:`solve_theta`.

    Attributes
    ----------
    theta_rad : float
        The estimated angle theta (rad) at the solution.
    dtheta_ddelay_rad_per_s : float
        ``d theta / d delay`` (rad/s) along the rotation, for error propagation
        (``sigma_theta = |dtheta_ddelay| sigma_delay``).
    baseline_m : float
        ``|X_2(t2) - X_1(t1)|`` of the solution's wavefront (m).
    alpha_rad : float
        The rotation of the prior that reproduces the delay (rad).
    iterations : int
        Newton iterations made (``max_iter`` if it did not converge).
    wavefront : Wavefront
        The solution's wavefront (one element).
    """

    theta_rad: float
    dtheta_ddelay_rad_per_s: float
    baseline_m: float
    alpha_rad: float
    iterations: int
    wavefront: Wavefront


def solve_theta(eph1: Ephemeris, eph2: Ephemeris, prior: Target, t1_s: float,
                delay_s: float, tol_s: float = 2e-17, max_iter: int = 30) -> AngleSolution:
    """Angle theta whose near-field light-time model reproduces ``delay_s`` at ``t1_s``.

    Parameters
    ----------
    eph1, eph2 : Ephemeris
        The two stations' orbits (the ground's knowledge).
    prior : Target
        The a-priori target.
    t1_s : float
        Station-1 reception time (s from the epoch).
    delay_s : float
        The measured differential delay ``t1 - t2`` (s).
    tol_s : float, optional
        Stop when ``|model delay - delay_s| < tol_s`` (s).
    max_iter : int, optional
        Most Newton iterations.

    Returns
    -------
    AngleSolution
        ``theta`` of the rotated target's wavefront, and ``d theta / d delay``.

    Notes
    -----
    The prior is rotated by ``alpha`` about ``M = (X_1 + X_2) / 2`` around the axis
    ``b x (X_T - M)`` (normal to the plane of the baseline and the line of sight), all from
    the prior's wavefront at ``t1_s`` and held fixed; ``alpha`` solves
    ``delay(alpha) = delay_s`` by Newton's method from 0 with a central-difference slope
    (step 1e-6 rad, three light-time solutions per iteration).  It stops when the residual
    is below ``tol_s`` or the step below 1e-15 rad; it does not raise when ``max_iter`` is
    reached.  ``dtheta_ddelay = (d theta / d alpha) / (d delay / d alpha)``, both by
    central differences; the ``d delay / d alpha`` is the slope of the last iteration
    (at the ``alpha`` before the final update).
    """
    wf0 = wavefront_at_station1(eph1, eph2, prior, t1_s)
    b = (wf0.x2_m - wf0.x1_m)[0]
    centre = 0.5 * (wf0.x1_m + wf0.x2_m)[0]
    axis = np.cross(b, wf0.xt_m[0] - centre)
    axis /= np.linalg.norm(axis)

    def delay(alpha):
        """The wavefront at ``t1_s`` of the prior rotated by ``alpha``."""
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
