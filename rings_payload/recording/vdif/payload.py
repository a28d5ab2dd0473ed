"""The per-thread conversion of RINGS recorded samples to VDIF codes, and payload packing.

Used by :mod:`rings_payload.recording.vdif.export` (the VDIF exporter); the codes follow the VDIF
specification v1.1.1 (2014, vlbi.org): offset binary, 8, 4 or 2 bits per component, packed
from the least significant bit of each little-endian 32-bit word.

Sample conversion
-----------------
``x`` is one recorded component (I or Q).  Per thread, from the first
:data:`RMS_SAMPLES` samples of the data file: ``rms = sqrt(mean(x**2))`` over both
components (the receiver's AGC makes this ``agc_rms_fraction * (2**(b-1) - 1)`` counts for
``ci*`` recordings, but measuring it also covers ``cf32_le`` and other receivers).  The
decoder levels are those of baseband's VDIF decoder (``baseband.base.encoding``, after
mark5access); the encoder below is their exact inverse for every code it emits.

Integer recordings (``ci16_le``, ``ci8``; ``src_bits`` = 16 or 8), VDIF code ``c`` and the
value baseband decodes:

8 bits
    ``c = clip(floor(x / 2**s), -128, 127) + 128`` (i.e. ``(x >> s) + 128``); baseband decodes
    ``(c - 127.5) / 35.5``, i.e. ``(c - 127.5) * 2**s`` recorded counts.
4 bits
    ``c = clip(sgn(x) * floor((|x| + 2**(s-1)) / 2**s), -7, 7) + 8`` (``s = 0``:
    ``clip(x, -7, 7) + 8``); baseband decodes ``(c - 8) / 2.95``, i.e. ``(c - 8) * 2**s``
    recorded counts.
2 bits
    ``c = 0`` if ``x <= -T``, ``1`` if ``-T < x < 0``, ``2`` if ``0 <= x < T``, ``3`` if
    ``x >= T``; baseband decodes ``-3.316505, -1, +1, +3.316505``.

- 8 bits: VDIF's 8-bit grid has no zero level (levels ``+-0.5, +-1.5, ... +-127.5``), so the
  arithmetic right shift ``x >> s`` (a floor) is rounding to the nearest level, ties (``x`` a
  multiple of ``2**s``) upward; saturation is symmetric (``+-127.5``).  ``ci8`` recordings map
  directly (``s = 0``: ``c = x + 128``, the sign bit flipped; lossless), which decodes to
  ``(x + 0.5) / 35.5``: the half-count offset of the offset-binary grid.  For ``ci16_le`` the
  offset is half a *recorded* count, ``2**-(s+1)`` of a VDIF step.
  ``s = round(log2(rms / 35.5))``, clamped to ``[0, src_bits - 8]``.
- 4 bits: round half away from zero, symmetric saturation at ``+-7`` (code 0, level -8, is never
  emitted).  ``s = round(log2(rms / 2.95))``, clamped to ``[0, src_bits - 4]``.
- 2 bits: the VLBI two-bit sampler: sign bit and magnitude bit, thresholds at ``0`` and
  ``+-T`` with ``T = max(1, round(rms))`` counts (1 sigma: the threshold for which
  baseband's high level 3.316505 is the optimal reconstruction, the mean magnitude beyond
  1 sigma over the mean below it; mark5access uses 3.3359); ``x = 0`` counts as positive,
  ``|x| = T`` as high.

The targets 35.5 and 2.95 are the decoder's own "1 sigma" scalings (``EIGHT_BIT_1_SIGMA``,
``FOUR_BIT_1_SIGMA`` in ``baseband.base.encoding``), so baseband decodes to an RMS of about 1
(within a factor 2**0.5, the shift being a power of two); 2.95 is also close to the optimum
step of a 16-level uniform quantiser for Gaussian noise, 0.3352 sigma (J. Max, "Quantizing
for minimum distortion", IRE Trans. Inf. Theory IT-6, 7 (1960)), i.e. sigma = 2.98 steps.

Float recordings (``cf32_le``): ``y = x * g`` with ``g = 35.5 / rms`` (8 bits), ``2.95 / rms``
(4 bits) or ``1 / rms`` (2 bits, ``T = 1``), then the rows above with ``s = 0`` (``floor(y)``
for 8 bits, round half away from zero for 4 bits).  Non-finite samples are refused.

The summary returned by :func:`~rings_payload.recording.vdif.export.export_vdif` lists, per thread,
``rms``, ``shift`` (8 and 4 bits, integer recordings), ``threshold`` (2 bits) and ``scale``
(``g``, float recordings).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rings_payload.errors import RecordingError
from rings_payload.recording.reader import Recording

#: samples read to measure the RMS that sets the requantiser
RMS_SAMPLES = 65536
#: decoder scalings of baseband (``baseband.base.encoding``, after mark5access): a decoded
#: value of 1 is 35.5 steps (8 bits) or 2.95 steps (4 bits); the 2-bit levels are +-1, +-3.316505
EIGHT_BIT_1_SIGMA = 35.5
FOUR_BIT_1_SIGMA = 2.95
OPTIMAL_2BIT_HIGH = 3.316505
TARGET_RMS_STEPS = {8: EIGHT_BIT_1_SIGMA, 4: FOUR_BIT_1_SIGMA, 2: 1.0}
#: bits of one component of the integer datatypes
_SRC_BITS = {"ci16_le": 16, "ci8": 8}


@dataclass(frozen=True)
class Quantiser:
    """The per-thread conversion from recorded components to VDIF codes (module docstring).

    Attributes
    ----------
    datatype : str
        The recording's ``core:datatype``.
    bits : int
        Bits per VDIF sample component.
    rms : float
        Measured RMS of one component, recorded units.
    shift : int or None
        Right shift ``s`` (8 and 4 bits, integer recordings).
    threshold : float or None
        Two-bit threshold ``T`` (counts for integer recordings, 1 for float recordings).
    scale : float or None
        Gain ``g`` applied to float recordings.
    """

    datatype: str
    bits: int
    rms: float
    shift: int | None = None
    threshold: float | None = None
    scale: float | None = None

    @classmethod
    def choose(cls, rec: Recording, bits: int) -> Quantiser:
        """The conversion for ``rec`` at ``bits``, from the RMS of its first samples.

        Parameters
        ----------
        rec : Recording
            The recording of the thread.
        bits : int
            Bits per VDIF sample component: 8, 4 or 2.

        Returns
        -------
        Quantiser

        Raises
        ------
        RecordingError
            A sample among the first :data:`RMS_SAMPLES` is not finite.

        Notes
        -----
        ``rms = sqrt(mean(x^2))`` over both components of the first
        ``min(RMS_SAMPLES, n_samples)`` samples (0 for an empty recording).  For ``ci16_le``
        and ``ci8`` (``src_bits`` 16 or 8): 2 bits take ``threshold = max(1, floor(rms +
        0.5))`` counts; 8 and 4 bits take ``shift = round(log2(rms / target))`` (Python's
        ``round``: ties to even; 0 where ``rms`` is 0), clamped to ``[0, src_bits -
        bits]``, with ``target`` 35.5 (8 bits) or 2.95 (4 bits).  Every other datatype
        takes the float path, ``scale = target / rms`` (1 where ``rms`` is 0; ``target`` 1
        for 2 bits, with ``threshold = 1``): besides ``cf32_le`` that includes the integer
        types ``ci32_le`` and ``cu16_le`` of
        :data:`~rings_payload.recording.format.DATATYPES`, which are then scaled as
        floats (``cu16_le``'s offset included).
        """
        n = min(RMS_SAMPLES, rec.n_samples)
        head = np.asarray(rec.read(0, n), dtype=np.float64)
        if not np.all(np.isfinite(head)):
            raise RecordingError(f"{rec.data_path}: non-finite samples among the first {n}; "
                                 "accepted: finite values")
        rms = float(np.sqrt(np.mean(head * head))) if head.size else 0.0
        target = TARGET_RMS_STEPS[bits]
        if rec.datatype in _SRC_BITS:
            if bits == 2:
                return cls(rec.datatype, bits, rms, threshold=float(max(1, math.floor(rms + 0.5))))
            s = round(math.log2(rms / target)) if rms > 0 else 0
            s = min(max(s, 0), _SRC_BITS[rec.datatype] - bits)
            return cls(rec.datatype, bits, rms, shift=int(s))
        g = target / rms if rms > 0 else 1.0
        return cls(rec.datatype, bits, rms, threshold=1.0 if bits == 2 else None, scale=g)

    def codes(self, x: np.ndarray) -> np.ndarray:
        """VDIF codes (``uint8``, ``0 .. 2**bits - 1``) of the recorded components ``x``."""
        if self.scale is None:
            v = np.asarray(x, dtype=np.int32)
            s = self.shift or 0
        else:
            v = np.asarray(x, dtype=np.float64) * self.scale
            s = 0
        if self.bits == 2:
            t = self.threshold
            c = np.where(v >= 0, np.where(v >= t, 3, 2), np.where(v <= -t, 0, 1))
        elif self.bits == 8:
            q = (v >> s) if self.scale is None else np.floor(v)
            c = np.clip(q, -128, 127) + 128
        else:  # 4 bits: round half away from zero, symmetric saturation
            if self.scale is None:
                a = np.abs(v)
                m = a if s == 0 else (a + (1 << (s - 1))) >> s
            else:
                m = np.floor(np.minimum(np.abs(v), 8.0) + 0.5)
            c = np.clip(np.sign(v) * m, -7, 7) + 8
        return c.astype(np.uint8)

    def summary(self) -> dict:
        """``datatype``, ``rms``, ``shift``, ``threshold`` and ``scale`` (None where unused),
        as the exporter's summary lists them per thread."""
        return {"datatype": self.datatype, "rms": self.rms, "shift": self.shift,
                "threshold": self.threshold, "scale": self.scale}


def pack_payload(codes: np.ndarray, bits: int) -> np.ndarray:
    """Pack codes into bytes, the first code in the least significant bits.

    VDIF packs from the least significant bit of each little-endian 32-bit word, which is
    the same as packing byte by byte from the least significant bit.

    Parameters
    ----------
    codes : ndarray
        VDIF codes (``0 .. 2**bits - 1``), components in time order, I before Q; their
        number must be a multiple of ``8 // bits``.
    bits : int
        Bits per code: 8, 4 or 2.

    Returns
    -------
    ndarray of uint8
        ``codes.size * bits // 8`` bytes; byte ``i`` holds codes ``i p .. i p + p - 1``
        (``p = 8 // bits``), code ``i p + l`` in bits ``l bits .. (l + 1) bits - 1``.

    Raises
    ------
    ValueError
        The number of codes is not a multiple of ``8 // bits``.

    Examples
    --------
    >>> import numpy as np
    >>> pack_payload(np.array([1, 2, 3, 0]), 2)
    array([57], dtype=uint8)
    >>> pack_payload(np.array([0xA, 0x5]), 4)
    array([90], dtype=uint8)
    """
    per_byte = 8 // bits
    c = codes.reshape(-1, per_byte).astype(np.uint8)
    shifts = (np.arange(per_byte, dtype=np.uint8) * bits).astype(np.uint8)
    return np.bitwise_or.reduce(c << shifts, axis=1).astype(np.uint8)
