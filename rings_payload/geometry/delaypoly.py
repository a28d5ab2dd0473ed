"""Delay models as piecewise Chebyshev polynomials (what VLBI correlators call delay models).

A :class:`DelayPolynomial` holds ``dtau(t) = tau(t) - tau_ref`` on intervals of ``h`` seconds:
on interval ``i`` (``t_i = t_lo + i h``) ::

    dtau(t) = tau0[i] + sum_m coef[i, m] T_m(x),    x = 2 (t - t_i)/h - 1

with ``T_m`` the Chebyshev polynomials, interpolating the exact light-time solution at the
``degree + 1`` Chebyshev-Lobatto nodes of the interval (so the series is 0 at ``t_i``).
For a GEO station the delay's k-th derivative is ~7e-10 s/s^2 * omega^(k-2); with h = 1 s and
degree 6 the truncation error is far below 1e-20 s.  The split into ``tau0`` (~0.3 s) and a
small series (<1e-4 s) lets a phase ``f * dtau`` be formed to a few 1e-9 cycle
(:func:`rings_payload.numerics.splitphase.frac_product` on ``tau0``, exact; ``f * q`` near the end
of an interval, up to ~3e6 cycles at 32 GHz, carries a float64 ulp of 5e-10 cycle; the
anchored sky synthesis and the per-sample evaluation differ by up to 3.6e-9 cycle there).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable

import numpy as np
from numpy.polynomial import chebyshev as C

from rings_payload.numerics.jit import cached_njit
from rings_payload.numerics.splitphase import frac_product


class DelayPolynomial:
    """A piecewise Chebyshev model of ``dtau(t) = tau(t) - tau_ref`` (module notes).

    Parameters
    ----------
    t_lo_s : float
        Start of the first interval, seconds from the epoch.
    h_s : float
        Interval length (s).
    tau0_s : array_like
        ``dtau`` at each interval's start ``t_i = t_lo_s + i h_s`` (s), shape (n,).
    coef : array_like
        Chebyshev coefficients of ``dtau - tau0[i]`` on each interval (s), shape
        (n, degree + 1), in the variable ``x = 2 (t - t_i) / h_s - 1``.

    Notes
    -----
    Every evaluation (:meth:`__call__`, :meth:`cycles`, :func:`series_at`) clips the interval
    index to ``[0, n - 1]``: a time before ``t_lo_s`` or after :attr:`t_hi_s` is
    extrapolated with the first or last interval's series, without error.
    """

    def __init__(self, t_lo_s: float, h_s: float, tau0_s: np.ndarray, coef: np.ndarray):
        self.t_lo_s = float(t_lo_s)
        self.h_s = float(h_s)
        self.tau0_s = np.ascontiguousarray(tau0_s, dtype=float)
        self.coef = np.ascontiguousarray(coef, dtype=float)

    @functools.cached_property
    def max_rate(self) -> float:
        """A bound on ``|d dtau / dt|`` over the model: ``(2/h) max_i sum_m m^2 |coef[i, m]|``
        (Markov: ``|T_m'(x)| <= m^2`` on ``[-1, 1]``)."""
        m2 = np.arange(self.coef.shape[1], dtype=float) ** 2
        return float(2.0 / self.h_s * np.max(np.abs(self.coef) @ m2)) if self.coef.size else 0.0

    @property
    def t_hi_s(self) -> float:
        """End of the last interval, ``t_lo_s + n h_s`` (s from the epoch)."""
        return self.t_lo_s + self.h_s * len(self.tau0_s)

    def breaks_s(self, t0_s: float, t1_s: float) -> np.ndarray:
        """The interval boundaries ``t_lo_s + i h_s`` inside ``(t0_s, t1_s)``: where the
        model's derivatives may jump (each interval is its own series).

        Parameters
        ----------
        t0_s, t1_s : float
            The open span to search, seconds from the epoch.

        Returns
        -------
        numpy.ndarray
            The boundaries, ascending (s); only inner boundaries ``0 < i < n`` count, not
            the model's own ends.  A boundary exactly at ``t0_s`` or ``t1_s`` is left out.
        """
        i = np.arange(math.floor((t0_s - self.t_lo_s) / self.h_s) + 1,
                      math.ceil((t1_s - self.t_lo_s) / self.h_s))
        i = i[(i > 0) & (i < len(self.tau0_s))]
        return self.t_lo_s + i * self.h_s

    @classmethod
    def fit(cls, func: Callable[[np.ndarray], np.ndarray], t_lo_s: float, t_hi_s: float,
            h_s: float = 1.0, degree: int = 6) -> DelayPolynomial:
        """Interpolate ``func`` (vectorised ``t -> dtau``) on ``[t_lo_s, t_hi_s]``.

        Parameters
        ----------
        func : callable
            ``t -> dtau(t)`` (s) for a flat float64 array of times, e.g. a partial of
            :func:`rings_payload.geometry.lighttime.relative_delay_s`.
        t_lo_s, t_hi_s : float
            The span to model, seconds from the epoch.
        h_s : float, optional
            Interval length (s).
        degree : int, optional
            Degree of each interval's series (``degree + 1`` nodes).

        Returns
        -------
        DelayPolynomial
            ``ceil((t_hi_s - t_lo_s) / h_s)`` intervals (at least one; the last may end
            after ``t_hi_s``).

        Notes
        -----
        On interval ``i`` the nodes are the Chebyshev-Lobatto points
        ``x_m = -cos(pi m / degree)``, ``m = 0..degree`` (from -1 to +1), with the first node
        set to ``t_i`` exactly.  ``tau0[i] = func(t_i)`` and the coefficients solve
        ``sum_k coef[i, k] T_k(x_m) = func(t_m) - tau0[i]`` (the inverse Chebyshev Vandermonde
        matrix), so the series interpolates ``func`` at every node and is 0 at ``x = -1``
        up to rounding.  ``func`` is called once, on all ``n (degree + 1)`` nodes.
        """
        n_int = max(1, math.ceil((t_hi_s - t_lo_s) / h_s - 1e-12))
        m = np.arange(degree + 1)
        x_nodes = -np.cos(np.pi * m / degree)  # Lobatto nodes from -1 to +1
        t_i = t_lo_s + np.arange(n_int) * h_s
        t_nodes = t_i[:, None] + (x_nodes[None, :] + 1.0) * (0.5 * h_s)
        t_nodes[:, 0] = t_i
        vals = np.asarray(func(t_nodes.ravel()), dtype=float).reshape(n_int, degree + 1)
        tau0 = vals[:, 0].copy()
        vinv = np.linalg.inv(C.chebvander(x_nodes, degree))
        coef = (vals - tau0[:, None]) @ vinv.T
        return cls(t_lo_s, h_s, tau0, coef)

    def _index(self, t):
        """Interval index of each time, clipped to ``[0, n - 1]``."""
        i = np.floor((t - self.t_lo_s) / self.h_s).astype(np.int64)
        return np.clip(i, 0, len(self.tau0_s) - 1)

    def __call__(self, t_s, deriv: int = 0) -> np.ndarray:
        """``dtau(t)`` (``deriv = 0``) or its derivative of order ``deriv`` (float64).

        Parameters
        ----------
        t_s : float or array_like
            Times, seconds from the epoch.
        deriv : int, optional
            Order of the time derivative (``deriv >= 1``: s/s, s/s^2, ...).

        Returns
        -------
        numpy.ndarray
            ``tau0[i] + sum_m coef[i, m] T_m(x)`` (s), or its ``deriv``-th derivative
            ``(2 / h)^deriv d^deriv/dx^deriv`` of the series, shape (n,).

        Notes
        -----
        ``deriv = 0`` runs the compiled Clenshaw recurrence; derivatives use
        ``numpy.polynomial.chebyshev`` point by point (meant for a few points).
        """
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        i = self._index(t)
        x = 2.0 * (t - (self.t_lo_s + i * self.h_s)) / self.h_s - 1.0
        if deriv == 0:
            out = np.empty(t.size)
            _eval_series(self.coef, i, x, out)
            return self.tau0_s[i] + out
        out = np.empty(t.size)
        for k in range(t.size):  # derivatives are needed at few points only
            out[k] = C.chebval(x[k], C.chebder(self.coef[i[k]], deriv)) * (2.0 / self.h_s) ** deriv
        return out

    def cycles(self, freq_hz: float, t_s: np.ndarray) -> np.ndarray:
        """``frac(freq_hz * dtau(t))`` in [0, 1), in split precision.

        Parameters
        ----------
        freq_hz : float
            Frequency (Hz).
        t_s : float or array_like
            Times, seconds from the epoch.

        Returns
        -------
        numpy.ndarray
            The fractional cycles, shape (n,) (see :func:`delay_cycles`).
        """
        t = np.ascontiguousarray(np.atleast_1d(t_s), dtype=float)
        out = np.empty(t.size)
        delay_cycles(float(freq_hz), t, self.t_lo_s, self.h_s, self.tau0_s, self.coef, out)
        return out


@cached_njit
def _clenshaw(c, x):
    """``sum_k c[k] T_k(x)`` by Clenshaw's recurrence."""
    b1 = 0.0
    b2 = 0.0
    for k in range(c.size - 1, 0, -1):
        b1, b2 = 2.0 * x * b1 - b2 + c[k], b1
    return x * b1 - b2 + c[0]


@cached_njit
def _eval_series(coef, idx, x, out):
    """``out[n] = sum_k coef[idx[n], k] T_k(x[n])``."""
    for n in range(x.size):
        out[n] = _clenshaw(coef[idx[n]], x[n])


@cached_njit(inline="always")
def series_at(t, t_lo, h, tau0, coef):
    """Interval index ``i`` and series value ``q`` at ``t``: ``dtau(t) = tau0[i] + q``.

    Parameters
    ----------
    t : float
        Time, seconds from the epoch.
    t_lo, h : float
        The model's ``t_lo_s`` and ``h_s``.
    tau0, coef : numpy.ndarray
        The model's ``tau0_s`` (n,) and ``coef`` (n, degree + 1).

    Returns
    -------
    i : int
        ``floor((t - t_lo) / h)`` clipped to ``[0, n - 1]``.
    q : float
        The interval's series at ``x = 2 (t - (t_lo + i h)) / h - 1`` (s).

    Notes
    -----
    Inlined into the compiled kernels (``inline="always"``); the same arithmetic as
    :meth:`DelayPolynomial.__call__`.
    """
    i = int(math.floor((t - t_lo) / h))
    i = min(max(i, 0), tau0.size - 1)
    return i, _clenshaw(coef[i], 2.0 * (t - (t_lo + i * h)) / h - 1.0)


@cached_njit
def reception_times(t1, a_lo, a_h, a_tau0, a_coef, b_lo, b_h, b_tau0, b_coef, iters, out):
    """``out[n] = t1[n] + u``, ``u`` the fixed point of ``u = dtau_b(t1 + u) - dtau_a(t1)``
    by ``iters`` iterations from 0 (the station-2 reception time of the wavefront station 1
    received at ``t1``, for the two stations' delay models ``a`` and ``b``); the arithmetic
    of :meth:`DelayPolynomial.__call__`, one pass.

    Parameters
    ----------
    t1 : numpy.ndarray
        Station-1 reception times (s from the epoch), float64.
    a_lo, a_h, a_tau0, a_coef : float, float, numpy.ndarray, numpy.ndarray
        Station 1's delay model (``t_lo_s``, ``h_s``, ``tau0_s``, ``coef``).
    b_lo, b_h, b_tau0, b_coef : float, float, numpy.ndarray, numpy.ndarray
        Station 2's delay model.
    iters : int
        Number of fixed-point iterations.
    out : numpy.ndarray
        Output, the size of ``t1``: station-2 reception times (s), written in place.

    Notes
    -----
    One emission ``e`` reaches station j at ``t_j = e + tau_j(t_j)``, so
    ``t2 = t1 + tau_2(t2) - tau_1(t1)``; with both models relative to the same ``tau_ref``
    that is ``u = dtau_b(t1 + u) - dtau_a(t1)`` (the models must share their reference).
    The map contracts by ``|d dtau_b / dt|`` (~1e-5 for GEO) per iteration.
    """
    for n in range(t1.size):
        t = t1[n]
        i, q = series_at(t, a_lo, a_h, a_tau0, a_coef)
        d1 = a_tau0[i] + q
        u = 0.0
        for _ in range(iters):
            j, r = series_at(t + u, b_lo, b_h, b_tau0, b_coef)
            u = (b_tau0[j] + r) - d1
        out[n] = t + u


@cached_njit(inline="always")
def cycles_at(freq_hz, t, t_lo, h, tau0, coef):
    """``freq_hz * dtau(t)`` modulo whole cycles (not reduced to [0, 1)), and ``dtau(t)``.

    Parameters
    ----------
    freq_hz : float
        Frequency (Hz).
    t : float
        Time, seconds from the epoch.
    t_lo, h, tau0, coef
        The delay model's arrays (as :func:`series_at`).

    Returns
    -------
    cycles : float
        ``frac(freq_hz tau0[i]) + freq_hz q`` (cycles): ``freq_hz dtau(t)`` less a whole
        number of cycles, in about ``[0, 1) + freq_hz q``.
    dtau : float
        ``tau0[i] + q`` (s).

    Notes
    -----
    ``frac(freq_hz tau0[i])`` is formed exactly
    (:func:`rings_payload.numerics.splitphase.frac_product`); ``freq_hz q`` is a plain
    float64 product (``|q| < 1e-4`` s, module notes).
    """
    i, q = series_at(t, t_lo, h, tau0, coef)
    return frac_product(freq_hz, tau0[i]) + freq_hz * q, tau0[i] + q


@cached_njit
def delay_cycles(freq_hz, t, t_lo, h, tau0, coef, out):
    """``out[n] = frac(freq_hz * dtau(t[n]))`` for a :class:`DelayPolynomial`'s arrays.

    Parameters
    ----------
    freq_hz : float
        Frequency (Hz).
    t : numpy.ndarray
        Times, seconds from the epoch (float64, contiguous).
    t_lo, h, tau0, coef
        The delay model's arrays (as :func:`series_at`).
    out : numpy.ndarray
        Output, the size of ``t``, written in place.

    Notes
    -----
    ``c - floor(c)`` of :func:`cycles_at`: in [0, 1), except that a tiny negative ``c``
    rounds to exactly 1.0.
    """
    for n in range(t.size):
        c, _ = cycles_at(freq_hz, t[n], t_lo, h, tau0, coef)
        out[n] = c - math.floor(c)


def pair_delay_s(delay: list[DelayPolynomial], t1_s: float) -> float:
    """``t1 - t2`` of the wavefront station 1 receives at ``t1_s`` under the two stations'
    relative delay models: ``u = dtau_1(t1) - dtau_2(t1 - u)``, 6 fixed-point steps from
    ``u = 0`` (contracting by ``|d dtau_2 / dt|``, ~1e-5)."""
    a = float(delay[0](t1_s)[0])
    u = 0.0
    for _ in range(6):
        u = a - float(delay[1](t1_s - u)[0])
    return u
