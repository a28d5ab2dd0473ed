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

from firmware_model.jit import cached_njit


@dataclass(frozen=True)
class QFormat:
    """A two's-complement fixed-point format ``Q<int_bits>.<frac_bits>``."""

    int_bits: int
    frac_bits: int = 0

    @property
    def bits(self) -> int:
        return self.int_bits + self.frac_bits

    @property
    def name(self) -> str:
        return f"Q{self.int_bits}.{self.frac_bits}"

    @property
    def max_code(self) -> int:
        """Largest code under symmetric saturation."""
        return (1 << (self.bits - 1)) - 1

    def to_meta(self) -> dict:
        return {"q": self.name, "bits": self.bits, "frac_bits": self.frac_bits}


def ceil_log2(x: int) -> int:
    """Smallest ``k`` with ``2^k >= x`` (x >= 1)."""
    return max(0, (int(x) - 1).bit_length())


@cached_njit(inline="always")
def rhaz(v, s):
    """Round-half-away-from-zero right shift of an int64 by ``s >= 0`` bits."""
    if s == 0:
        return v
    half = 1 << (s - 1)
    if v >= 0:
        return (v + half) >> s
    return -((-v + half) >> s)


@cached_njit(inline="always")
def saturate(v, full):
    """Clip to ``[-full, full]``; returns ``(value, 1 if clipped else 0)``."""
    if v > full:
        return full, 1
    if v < -full:
        return -full, 1
    return v, 0


@cached_njit(inline="always")
def wrap(v, bits):
    """Two's-complement wrap of an int64 to ``bits`` bits (1 <= bits <= 64)."""
    if bits >= 64:
        return v
    m = (1 << bits) - 1
    u = v & m
    if u >> (bits - 1):
        return u - (1 << bits)
    return u
