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
    """Kernel of :func:`requantise`: RHAZ of ``x scale`` in float64, clipped to
    ``+/-full``; returns the clip count."""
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
    """Float requantiser of the fast statistical model (not the firmware's path).

    Parameters
    ----------
    x : numpy.ndarray
        Complex channel samples (float).
    scale : float
        Output counts per unit of ``x``.
    bits : int
        Output width ``b``, at most 16 (not checked).

    Returns
    -------
    q : numpy.ndarray
        Interleaved ``I, Q`` integers, int8 when ``bits <= 8``, else int16: ``Qb.0`` words
        in ``[-(2^(b-1) - 1), 2^(b-1) - 1]``.
    saturated : int
        Components clipped.

    Notes
    -----
    ``q = clip(RHAZ(x scale), +/-(2^(b-1) - 1))`` per component, the rounding
    ``floor(v + 1/2)`` for ``v >= 0`` and ``-floor(-v + 1/2)`` below, in float64.
    """
    dtype = np.int8 if bits <= 8 else np.int16
    full = float(2 ** (bits - 1) - 1)
    out = np.empty(2 * x.size, dtype=np.float64)
    sat = _requant(np.ascontiguousarray(x, dtype=np.complex128), float(scale), full, out)
    return out.astype(dtype), int(sat)


GAIN_FRAC_BITS = 16  # the requantiser's gain word is unsigned Q(g).16
OUTPUT_WIDTHS = (8, 16)  # the recorded widths the requantiser produces (ci8, ci16_le)


@cached_njit
def _requant_int(x, gain, shift, full, out):
    """Kernel of :func:`requantise_int`: ``SAT(RHAZ(x gain, shift))`` per word; returns the
    clip count."""
    sat = 0
    for n in range(x.size):
        v, s = saturate(rhaz(x[n] * gain, shift), full)
        sat += s
        out[n] = v
    return sat


def gain_word(scale: float) -> int:
    """The integer gain word (Q.16) nearest to ``scale``.

    Parameters
    ----------
    scale : float
        Desired gain, output counts per input count (> 0).

    Returns
    -------
    int
        ``max(1, round(scale 2^16))`` (Python ``round``: nearest, ties to even): an
        unsigned ``Q.16`` word, ``2^16`` being unity; never 0.
    """
    return max(1, int(round(scale * (1 << GAIN_FRAC_BITS))))


def requantise_int(x: np.ndarray, gain: int, bits: int) -> tuple[np.ndarray, int]:
    """Integer requantiser (the bit-exact path, specification).

    Parameters
    ----------
    x : numpy.ndarray
        Interleaved integer words (the FIR output, ``B_in + 1`` bits).
    gain : int
        Gain word ``G``, unsigned ``Q.16`` (:func:`gain_word`).
    bits : int
        Output width ``b`` (8 or 16 in the receiver).

    Returns
    -------
    q : numpy.ndarray
        ``SAT(RHAZ(x G, 16), b)`` per component, int8 when ``bits <= 8``, else int16
        (``Qb.0``, the most negative code never produced).
    saturated : int
        Components clipped.

    Notes
    -----
    The product ``x G`` is formed in int64 and must fit it: nothing checks that (the
    receiver bounds ``x`` to ``B_in + 1 <= 33`` bits, not ``G``), so an implementation needs
    ``B_in + 1 + bits(G)`` bits, at most 63.  Rounding half away from zero, symmetric
    saturation, each clipped component counted.
    """
    dtype = np.int8 if bits <= 8 else np.int16
    out = np.empty(x.size, dtype=np.int64)
    sat = _requant_int(np.ascontiguousarray(x, dtype=np.int64), int(gain), GAIN_FRAC_BITS,
                       (1 << (bits - 1)) - 1, out)
    return out.astype(dtype), int(sat)
