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
    c = _SPLIT * a
    hi = c - (c - a)
    return hi, a - hi


@cached_njit(inline="always")
def two_prod(a, b):
    """``(p, e)`` with ``p = fl(a*b)`` and ``a*b = p + e`` exactly."""
    p = a * b
    ah, al = _split(a)
    bh, bl = _split(b)
    e = ((ah * bh - p) + ah * bl + al * bh) + al * bl
    return p, e


@cached_njit(inline="always")
def frac_product(a, b):
    """``frac(a*b)`` in [0, 1), computed from the exact product (error ~ulp of the result)."""
    p, e = two_prod(a, b)
    fr = (p - math.floor(p)) + e
    return fr - math.floor(fr)


@cached_njit
def frac_product_array(a, b):
    out = np.empty(b.size)
    for i in range(b.size):
        out[i] = frac_product(a, b[i])
    return out


def wrap_cycles(x):
    """Wrap cycles to [-0.5, 0.5)."""
    return np.mod(np.asarray(x) + 0.5, 1.0) - 0.5
