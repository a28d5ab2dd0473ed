"""Mixer: complex multiply of the ADC levels by the NCO's local oscillator, full precision.

Formats: input levels ``x = xi + j xq`` (ADC level format, ``Qa.0``), LO ``cos - j sin``
(``Q1.(A-1)``).  Output, exact (no rounding)::

    yi = xi cos + xq sin,      yq = xq cos - xi sin       (y = x * (cos - j sin))

in ``Q(a+2).(A-1)``: a product of an ``a``-bit and an ``A``-bit word needs ``a + A - 1``
bits, the sum of two such products one more.  The configuration checks that this fits the
32-bit words the golden vectors store.
"""

from __future__ import annotations

import numpy as np

from firmware_model.formats import QFormat
from firmware_model.jit import cached_njit


def output_format(level_bits: int, lut_amp_bits: int) -> QFormat:
    return QFormat(level_bits + 2, lut_amp_bits - 1)


@cached_njit(inline="always")
def mix_one(xi, xq, c, s):
    """One complex product ``(xi + j xq) (c - j s)``."""
    return xi * c + xq * s, xq * c - xi * s


@cached_njit
def _mix(x, lo, out):
    for n in range(x.size // 2):
        out[2 * n], out[2 * n + 1] = mix_one(x[2 * n], x[2 * n + 1], lo[2 * n], lo[2 * n + 1])


def mix(levels: np.ndarray, lo: np.ndarray) -> np.ndarray:
    """Interleaved int64 products (see module docstring)."""
    out = np.empty(levels.size, dtype=np.int64)
    _mix(levels, lo, out)
    return out
