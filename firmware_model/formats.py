"""Fixed-point formats, rounding and saturation: the arithmetic every stage shares.

Formats are named in Q notation: ``Qm.n`` is a two's-complement word of ``m + n`` bits with
``n`` fractional bits (``m`` counts the sign bit), so ``Q1.15`` spans [-1, 1 - 2^-15].  An
integer word of ``b`` bits is ``Qb.0``.  All kernels here work on int64 carriers, which is
exact for every word of at most 63 bits (the stage configurations check their widths).

Rounding when a word is shifted right by ``s`` bits (dropping ``s`` fractional bits) is
**round half away from zero** (RHAZ)::

    rhaz(v, s) = sign(v) * ((|v| + 2^(s-1)) >> s)        (s >= 1; rhaz(v, 0) = v)

It is unbiased for symmetric signals (no DC offset is created, which matters for a tone at
DC); an HDL implements it with one adder and a sign-dependent carry-in.  Saturation is
**symmetric**: a ``b``-bit result is clipped to ``[-(2^(b-1) - 1), 2^(b-1) - 1]`` (the most
negative code is never produced) and each clipped component is counted.  Integrators of the
CIC instead **wrap** modulo ``2^B`` (two's-complement overflow), which Hogenauer (1981) shows
is harmless when ``B`` holds the filter's full bit growth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from firmware_model.jit import cached_njit


@dataclass(frozen=True)
class QFormat:
    """A two's-complement fixed-point format ``Q<int_bits>.<frac_bits>``.

    Parameters
    ----------
    int_bits : int
        Integer bits ``m``, the sign bit included.
    frac_bits : int, default 0
        Fractional bits ``n``; a word ``w`` stands for ``w / 2^n``.

    Notes
    -----
    A descriptor only: the model carries every word as an int64 integer (the code, not the
    scaled value), so the format names how to read it.  ``Q1.15`` spans
    ``[-1, 1 - 2^-15]``; an integer word of ``b`` bits is ``Qb.0``.
    """

    int_bits: int
    frac_bits: int = 0

    @property
    def bits(self) -> int:
        """Word width ``m + n`` in bits."""
        return self.int_bits + self.frac_bits

    @property
    def name(self) -> str:
        """The format in Q notation, e.g. ``"Q11.13"``."""
        return f"Q{self.int_bits}.{self.frac_bits}"

    @property
    def max_code(self) -> int:
        """Largest code under symmetric saturation, ``2^(bits-1) - 1`` (its negative is the
        smallest)."""
        return (1 << (self.bits - 1)) - 1

    def to_meta(self) -> dict:
        """``{"q": name, "bits": bits, "frac_bits": n}`` for the recordings' metadata."""
        return {"q": self.name, "bits": self.bits, "frac_bits": self.frac_bits}


def ceil_log2(x: int) -> int:
    """Smallest ``k`` with ``2^k >= x`` (x >= 1)."""
    return max(0, (int(x) - 1).bit_length())


@cached_njit(inline="always")
def rhaz(v, s):
    """Round-half-away-from-zero right shift of an int64 by ``s >= 0`` bits (RHAZ).

    Parameters
    ----------
    v : int64
        The word to shorten (any format ``Qm.n``).
    s : int
        Fractional bits to drop, ``s >= 0``.

    Returns
    -------
    int64
        ``v / 2^s`` rounded to the nearest integer, ties away from zero: the word in
        ``Qm.(n-s)``.

    Notes
    -----
    ``v >= 0``: ``(v + 2^(s-1)) >> s``; ``v < 0``: ``-((-v + 2^(s-1)) >> s)``; ``s = 0``:
    ``v`` unchanged.  Exact for ``|v| + 2^(s-1) < 2^63`` (int64 wraps beyond).  The result
    is not saturated (see :func:`saturate`).  A numba kernel (``inline="always"``), callable
    from Python and from other kernels.
    """
    if s == 0:
        return v
    half = 1 << (s - 1)
    if v >= 0:
        return (v + half) >> s
    return -((-v + half) >> s)


def rhaz_float(v: np.ndarray) -> np.ndarray:
    """Round half away from zero of floats to integers (still floats): ``sign(v)
    floor(|v| + 1/2)``, the float counterpart of :func:`rhaz` (the NCO table's, the FIR
    coefficients', the stimulus' integer formats).

    Examples
    --------
    >>> rhaz_float(np.array([-2.5, -0.5, 0.4, 0.5, 1.5]))
    array([-3., -1.,  0.,  1.,  2.])
    """
    return np.sign(v) * np.floor(np.abs(v) + 0.5)


@cached_njit(inline="always")
def saturate(v, full):
    """Symmetric saturation: clip to ``[-full, full]``, reporting whether it clipped.

    Parameters
    ----------
    v : int64
        The value.
    full : int64
        Largest magnitude kept, ``2^(b-1) - 1`` for a ``b``-bit result
        (:attr:`QFormat.max_code`).

    Returns
    -------
    value : int64
        ``v`` clipped to ``[-full, full]`` (the most negative ``b``-bit code ``-2^(b-1)`` is
        never produced).
    clipped : int
        1 if ``v`` lay outside the range, else 0 (the callers add it to their counters).
    """
    if v > full:
        return full, 1
    if v < -full:
        return -full, 1
    return v, 0


@cached_njit(inline="always")
def wrap(v, bits):
    """Two's-complement wrap of an int64 to ``bits`` bits (ordinary register overflow).

    Parameters
    ----------
    v : int64
        Any integer.
    bits : int
        Register width ``B``, ``1 <= B <= 64``.

    Returns
    -------
    int64
        The ``B``-bit two's-complement word congruent to ``v`` modulo ``2^B``, in
        ``[-2^(B-1), 2^(B-1) - 1]``: the low ``B`` bits of ``v``, sign-extended.  ``B >= 64``
        returns ``v`` (int64 already wraps modulo 2^64).
    """
    if bits >= 64:
        return v
    m = (1 << bits) - 1
    u = v & m
    if u >> (bits - 1):
        return u - (1 << bits)
    return u
