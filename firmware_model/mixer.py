"""Mixer: complex multiply of the ADC levels by the NCO's local oscillator, full precision.

Formats: input levels ``x = xi + j xq`` (ADC level format, ``Qa.0``), LO ``cos - j sin``
(``Q1.(A-1)``).  Output, exact (no rounding)::

    yi = xi cos + xq sin,      yq = xq cos - xi sin       (y = x * (cos - j sin))

in ``Q(a+2).(A-1)``: a product of an ``a``-bit and an ``A``-bit word needs ``a + A - 1``
bits, the sum of two such products one more, and the format keeps a further guard bit
(``B_in = a + A + 1``).  The configuration checks that this fits the 32-bit words the golden
vectors store.  No registers, no rounding.
"""

from __future__ import annotations

import numpy as np

from firmware_model.formats import QFormat
from firmware_model.jit import cached_njit


def output_format(level_bits: int, lut_amp_bits: int) -> QFormat:
    """The mixer's output format.

    Parameters
    ----------
    level_bits : int
        ADC level width ``a`` (levels ``Qa.0``).
    lut_amp_bits : int
        NCO table amplitude bits ``A`` (words ``Q1.(A-1)``).

    Returns
    -------
    QFormat
        ``Q(a+2).(A-1)``, ``a + A + 1`` bits.
    """
    return QFormat(level_bits + 2, lut_amp_bits - 1)


@cached_njit(inline="always")
def mix_one(xi, xq, c, s):
    """One complex product ``(xi + j xq) (c - j s)`` (specification).

    Parameters
    ----------
    xi, xq : int64
        ADC levels, ``Qa.0``.
    c, s : int64
        NCO table words ``cos``, ``sin``, ``Q1.(A-1)``.

    Returns
    -------
    yi, yq : int64
        ``xi c + xq s`` and ``xq c - xi s``, exact, ``Q(a+2).(A-1)``.
    """
    return xi * c + xq * s, xq * c - xi * s


@cached_njit
def _mix(x, lo, out):
    """Kernel of :func:`mix`: :func:`mix_one` per interleaved sample."""
    for n in range(x.size // 2):
        out[2 * n], out[2 * n + 1] = mix_one(x[2 * n], x[2 * n + 1], lo[2 * n], lo[2 * n + 1])


def mix(levels: np.ndarray, lo: np.ndarray) -> np.ndarray:
    """Mix a block of ADC levels with the LO (see the module docstring).

    Parameters
    ----------
    levels : numpy.ndarray
        int64 interleaved levels ``I, Q, ...`` (``Qa.0``).
    lo : numpy.ndarray
        int64 interleaved NCO words ``cos, sin, ...`` for the same samples
        (:meth:`firmware_model.nco.Nco.block`), same size.

    Returns
    -------
    numpy.ndarray
        int64 interleaved products ``yi, yq, ...``, ``Q(a+2).(A-1)``, exact.
    """
    out = np.empty(levels.size, dtype=np.int64)
    _mix(levels, lo, out)
    return out
