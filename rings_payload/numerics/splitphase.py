"""Phase arithmetic in split precision.

A carrier phase ``f * tau`` at 32 GHz and tau ~ 333 s is ~1e13 cycles, where a float64 keeps
only ~2e-3 cycles.  Every phase in the project is therefore carried as a fraction of a cycle
relative to a model, and a product ``f * tau`` is formed exactly with Dekker's two-product
(Dekker 1971, *Numer. Math.* 18, 224; Ogita, Rump & Oishi 2005, *SIAM J. Sci. Comput.* 26,
1955, Alg. 3.3): ``f * tau = hi + lo`` exactly, and ``frac(hi)`` is exact in float64.
These kernels are compiled by numba without fastmath (which would reorder the error terms).
"""

from __future__ import annotations

import math

import numpy as np

from rings_payload.numerics.jit import cached_njit

_SPLIT = 134217729.0  # 2**27 + 1, Veltkamp splitting constant for float64


@cached_njit(inline="always")
def _split(a):
    """Veltkamp's split of ``a`` into ``hi + lo`` with 26-bit halves (exact)."""
    c = _SPLIT * a
    hi = c - (c - a)
    return hi, a - hi


@cached_njit(inline="always")
def two_prod(a, b):
    """``(p, e)`` with ``p = fl(a*b)`` and ``a*b = p + e`` exactly.

    Parameters
    ----------
    a, b : float
        The factors (float64).

    Returns
    -------
    p : float
        The rounded product ``fl(a * b)``.
    e : float
        Its rounding error, ``a * b - p`` exactly.

    Notes
    -----
    Dekker's algorithm (Ogita, Rump & Oishi 2005, Alg. 3.3) with Veltkamp's splitting
    constant ``2^27 + 1``: ``e = ((a_h b_h - p) + a_h b_l + a_l b_h) + a_l b_l``.  Exact
    unless ``(2^27 + 1) a`` or ``(2^27 + 1) b`` overflows or the partial products
    underflow; it needs strict IEEE evaluation (no FMA contraction or reassociation),
    which is why these kernels are compiled without fastmath.
    """
    p = a * b
    ah, al = _split(a)
    bh, bl = _split(b)
    e = ((ah * bh - p) + ah * bl + al * bh) + al * bl
    return p, e


@cached_njit(inline="always")
def frac_product(a, b):
    """``frac(a*b)`` in [0, 1), computed from the exact product (error ~ulp of the result).

    Parameters
    ----------
    a, b : float
        The factors, e.g. a frequency (Hz) and a delay (s).

    Returns
    -------
    float
        ``a b - floor(a b)`` (cycles).

    Notes
    -----
    With ``a b = p + e`` (:func:`two_prod`), ``p - floor(p)`` is exact and the only
    rounding is that of adding ``e``: ``fr = (p - floor(p)) + e``, returned as
    ``fr - floor(fr)``.  A result within 2^-53 below 1 (a tiny negative ``fr``) rounds to
    exactly 1.0, so the interval is [0, 1] in the last ulp.

    Examples
    --------
    >>> frac_product(32e9, 333.123456789012)  # the plain product keeps ~2e-3 cycle here
    0.38342342991381884
    """
    p, e = two_prod(a, b)
    fr = (p - math.floor(p)) + e
    return fr - math.floor(fr)


@cached_njit
def frac_product_array(a, b):
    """:func:`frac_product` of the scalar ``a`` with every element of ``b``.

    Parameters
    ----------
    a : float
        The common factor.
    b : numpy.ndarray
        float64 array (1-D).

    Returns
    -------
    numpy.ndarray
        ``frac(a * b[i])``, a new array of ``b.size`` elements.
    """
    out = np.empty(b.size)
    for i in range(b.size):
        out[i] = frac_product(a, b[i])
    return out


def wrap_cycles(x):
    """Wrap cycles to [-0.5, 0.5).

    Parameters
    ----------
    x : float or array_like
        Phases in cycles.

    Returns
    -------
    numpy.ndarray or numpy.float64
        ``mod(x + 0.5, 1) - 0.5``.

    Examples
    --------
    >>> float(wrap_cycles(0.75))
    -0.25
    """
    return np.mod(np.asarray(x) + 0.5, 1.0) - 0.5
