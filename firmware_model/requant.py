"""Requantiser: the channel output to the recorded integer width, with counters.

Bit-exact path (:func:`requantise_int`): the FIR output word times an unsigned gain word
``G`` in ``Q.16`` (set once by the output AGC, see ``gain_word``), shifted right by 16 with
round half away from zero, saturated symmetrically.  Fast path (:func:`requantise`): the
channel output in float64 with a fixed gain ``scale`` (counts per unit).  Both produce
two's-complement ``bits``-bit I and Q (``ci16_le``: Q15.0 integers, i.e. the
integer range [-32767, 32767]; ``ci8``: [-127, 127]).  The most negative code (-2^(bits-1))
is never produced, so the range is symmetric.  Rounding: round half away from zero.
Saturation: values beyond full scale clip to +/-(2^(bits-1) - 1) and are counted per
component.  Quantisation theory (uniform step 1, no clipping): added noise variance 1/12 per
component, independent of the signal (Widrow & Kollar, *Quantization Noise*, 2008, ch. 4).
"""

from __future__ import annotations

import numpy as np

from firmware_model.formats import rhaz, saturate
from firmware_model.jit import cached_njit


@cached_njit
def _requant(x, scale, full, out):
    sat = 0
    for n in range(x.size):
        for c in range(2):
            v = (x[n].real if c == 0 else x[n].imag) * scale
            r = np.floor(v + 0.5) if v >= 0 else -np.floor(-v + 0.5)
            if r > full:
                r = full
                sat += 1
            elif r < -full:
                r = -full
                sat += 1
            out[2 * n + c] = r
    return sat


def requantise(x: np.ndarray, scale: float, bits: int) -> tuple[np.ndarray, int]:
    """Interleaved I/Q integers (int16 for bits <= 16, int8 for bits <= 8) and the number of
    saturated components."""
    dtype = np.int8 if bits <= 8 else np.int16
    full = float(2 ** (bits - 1) - 1)
    out = np.empty(2 * x.size, dtype=np.float64)
    sat = _requant(np.ascontiguousarray(x, dtype=np.complex128), float(scale), full, out)
    return out.astype(dtype), int(sat)


GAIN_FRAC_BITS = 16  # the requantiser's gain word is unsigned Q(g).16
OUTPUT_WIDTHS = (8, 16)  # the recorded widths the requantiser produces (ci8, ci16_le)


@cached_njit
def _requant_int(x, gain, shift, full, out):
    sat = 0
    for n in range(x.size):
        v, s = saturate(rhaz(x[n] * gain, shift), full)
        sat += s
        out[n] = v
    return sat


def gain_word(scale: float) -> int:
    """The integer gain word (Q.16) nearest to ``scale`` (counts out per count in)."""
    return max(1, int(round(scale * (1 << GAIN_FRAC_BITS))))


def requantise_int(x: np.ndarray, gain: int, bits: int) -> tuple[np.ndarray, int]:
    """Integer requantiser (bit-exact path): interleaved int64 in, ``y = sat(rhaz(x * gain,
    16))`` out as int8/int16, with the number of saturated components.  ``x * gain`` must
    fit int64 (the receiver checks the widths)."""
    dtype = np.int8 if bits <= 8 else np.int16
    out = np.empty(x.size, dtype=np.int64)
    sat = _requant_int(np.ascontiguousarray(x, dtype=np.int64), int(gain), GAIN_FRAC_BITS,
                       (1 << (bits - 1)) - 1, out)
    return out.astype(dtype), int(sat)
