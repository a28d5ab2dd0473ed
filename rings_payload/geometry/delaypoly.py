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
        return self.t_lo_s + self.h_s * len(self.tau0_s)

    def breaks_s(self, t0_s: float, t1_s: float) -> np.ndarray:
        """The interval boundaries ``t_lo_s + i h_s`` inside ``(t0_s, t1_s)``: where the
        model's derivatives may jump (each interval is its own series)."""
        i = np.arange(math.floor((t0_s - self.t_lo_s) / self.h_s) + 1,
                      math.ceil((t1_s - self.t_lo_s) / self.h_s))
        i = i[(i > 0) & (i < len(self.tau0_s))]
        return self.t_lo_s + i * self.h_s

    @classmethod
    def fit(cls, func: Callable[[np.ndarray], np.ndarray], t_lo_s: float, t_hi_s: float,
            h_s: float = 1.0, degree: int = 6) -> DelayPolynomial:
        """Interpolate ``func`` (vectorised ``t -> dtau``) on ``[t_lo_s, t_hi_s]``."""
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
        i = np.floor((t - self.t_lo_s) / self.h_s).astype(np.int64)
        return np.clip(i, 0, len(self.tau0_s) - 1)

    def __call__(self, t_s, deriv: int = 0) -> np.ndarray:
        """``dtau(t)`` (``deriv = 0``) or its derivative of order ``deriv`` (float64)."""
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
        """``frac(freq_hz * dtau(t))`` in [0, 1), in split precision."""
        t = np.ascontiguousarray(np.atleast_1d(t_s), dtype=float)
        out = np.empty(t.size)
        delay_cycles(float(freq_hz), t, self.t_lo_s, self.h_s, self.tau0_s, self.coef, out)
        return out


@cached_njit
def _clenshaw(c, x):
    b1 = 0.0
    b2 = 0.0
    for k in range(c.size - 1, 0, -1):
        b1, b2 = 2.0 * x * b1 - b2 + c[k], b1
    return x * b1 - b2 + c[0]


@cached_njit
def _eval_series(coef, idx, x, out):
    for n in range(x.size):
        out[n] = _clenshaw(coef[idx[n]], x[n])


@cached_njit(inline="always")
def series_at(t, t_lo, h, tau0, coef):
    """Interval index ``i`` and series value ``q`` at ``t``: ``dtau(t) = tau0[i] + q``."""
    i = int(math.floor((t - t_lo) / h))
    i = min(max(i, 0), tau0.size - 1)
    return i, _clenshaw(coef[i], 2.0 * (t - (t_lo + i * h)) / h - 1.0)


@cached_njit
def reception_times(t1, a_lo, a_h, a_tau0, a_coef, b_lo, b_h, b_tau0, b_coef, iters, out):
    """``out[n] = t1[n] + u``, ``u`` the fixed point of ``u = dtau_b(t1 + u) - dtau_a(t1)``
    by ``iters`` iterations from 0 (the station-2 reception time of the wavefront station 1
    received at ``t1``, for the two stations' delay models ``a`` and ``b``); the arithmetic
    of :meth:`DelayPolynomial.__call__`, one pass."""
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
    """``freq_hz * dtau(t)`` modulo whole cycles (not reduced to [0, 1)), and ``dtau(t)``."""
    i, q = series_at(t, t_lo, h, tau0, coef)
    return frac_product(freq_hz, tau0[i]) + freq_hz * q, tau0[i] + q


@cached_njit
def delay_cycles(freq_hz, t, t_lo, h, tau0, coef, out):
    """``out[n] = frac(freq_hz * dtau(t[n]))`` for a :class:`DelayPolynomial`'s arrays."""
    for n in range(t.size):
        c, _ = cycles_at(freq_hz, t[n], t_lo, h, tau0, coef)
        out[n] = c - math.floor(c)
