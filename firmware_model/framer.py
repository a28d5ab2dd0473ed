"""Framer: channel samples packed into frames with a header, as the payload downlinks them.

The header follows VDIF's choice of fields (VDIF specification v1.1.1, 2014, vlbi.org:
invalid flag, seconds, frame number within the second, station, thread/channel), plus a
per-channel sequence number and a CRC so that lost and corrupted frames are detected.  Six
little-endian 32-bit words (24 bytes), then the payload (the channel's samples exactly as
they will be recorded: interleaved I/Q, ``ci16_le`` or ``ci8``).  The layout is the table
:data:`HEADER_FIELDS` (bit 0 = least significant bit of a word, as in VDIF), packed and
unpacked by :data:`FRAME_HEADER` (:mod:`firmware_model.bitfields`).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np

from firmware_model.bitfields import BitField, BitLayout, FieldInfo

HEADER_WORDS = 6
HEADER_BYTES = 4 * HEADER_WORDS
VERSION = 1

_RINGS = "RINGS frame, firmware_model/README.md"
#: The frame header as (word, first bit, bit count, name, (meaning, source, default)).
HEADER_FIELDS: tuple[BitField, ...] = (
    BitField(0, 31, 1, "invalid", FieldInfo("1: the payload must not be used", _RINGS)),
    BitField(0, 0, 31, "seconds",
             FieldInfo("whole seconds of station time of the first sample", _RINGS)),
    BitField(1, 8, 24, "frame_number", FieldInfo("frame index within that second", _RINGS)),
    BitField(1, 0, 8, "channel", FieldInfo("tone channel index", _RINGS)),
    BitField(2, 24, 8, "station", FieldInfo("station index", _RINGS)),
    BitField(2, 0, 24, "payload_bytes", FieldInfo("payload length in bytes", _RINGS)),
    BitField(3, 0, 32, "sequence",
             FieldInfo("per-channel frame counter, every frame produced (mod 2^32)", _RINGS)),
    BitField(4, 24, 8, "version", FieldInfo("frame format version", _RINGS, VERSION)),
    BitField(4, 16, 8, "bits",
             FieldInfo("bits per sample component of the payload (8 or 16)", _RINGS)),
    BitField(4, 0, 16, "reserved", FieldInfo("reserved, 0", _RINGS)),
    BitField(5, 0, 32, "crc32",
             FieldInfo("CRC-32 (zlib, ISO-HDLC) of words 0-4 and the payload", _RINGS)),
)
#: packer and unpacker of :data:`HEADER_FIELDS`
FRAME_HEADER = BitLayout("RINGS frame", HEADER_WORDS, HEADER_FIELDS)


class FrameError(ValueError):
    """A frame that cannot be parsed (the ground's deframer raises it)."""


def pack_header(fields: dict) -> bytes:
    """The header bytes of a frame.

    Parameters
    ----------
    fields : dict
        Field name (of :data:`HEADER_FIELDS`) -> int; fields not given take their default.

    Returns
    -------
    bytes
        :data:`HEADER_BYTES` bytes: the six words, little-endian.

    Raises
    ------
    firmware_model.bitfields.BitFieldError
        (a ``ValueError``) naming the field, the value and its range, for a value that does
        not fit or an unknown field.

    Notes
    -----
    Bit 0 is the least significant bit of a little-endian 32-bit word (as in VDIF).
    """
    return FRAME_HEADER.pack_one(fields)


def unpack_header(buf: bytes) -> dict:
    """The inverse of :func:`pack_header`.

    Parameters
    ----------
    buf : bytes
        A frame, or at least its first :data:`HEADER_BYTES` bytes.

    Returns
    -------
    dict
        Every field of :data:`HEADER_FIELDS`, name -> int.

    Raises
    ------
    FrameError
        When ``buf`` is shorter than a header.
    """
    if len(buf) < HEADER_BYTES:
        raise FrameError(f"{len(buf)} bytes: shorter than a {HEADER_BYTES}-byte frame header")
    return FRAME_HEADER.unpack_one(buf)


@dataclass
class Frame:
    """One frame: its header fields and its payload.

    Parameters
    ----------
    header : dict
        Field name (of :data:`HEADER_FIELDS`) -> int; ``payload_bytes`` and ``crc32`` are
        (re)computed by :meth:`to_bytes`.
    payload : bytes
        The ``2 F`` interleaved samples, little-endian (``<i2`` or ``i1``).
    """

    header: dict
    payload: bytes

    def to_bytes(self) -> bytes:
        """The frame as transmitted: header words 0-4, the CRC word, the payload.

        Returns
        -------
        bytes
            ``HEADER_BYTES + len(payload)`` bytes, with ``payload_bytes = len(payload)`` and
            ``crc32`` = CRC-32 (zlib, ISO-HDLC) of header bytes 0-19 followed by the
            payload.

        Raises
        ------
        firmware_model.bitfields.BitFieldError
            A header value that does not fit its field (e.g. ``seconds >= 2^31``).
        """
        h = dict(self.header, crc32=0, payload_bytes=len(self.payload))
        head = pack_header(h)[: HEADER_BYTES - 4]
        crc = zlib.crc32(self.payload, zlib.crc32(head))
        return head + np.array([crc], dtype="<u4").tobytes() + self.payload

    @classmethod
    def parse(cls, buf: bytes) -> Frame:
        """Parse and check one frame (the ground's deframer).

        Parameters
        ----------
        buf : bytes
            Exactly one frame.

        Returns
        -------
        Frame
            Its header (every field) and payload.

        Raises
        ------
        FrameError
            Shorter than a header, a ``version`` other than :data:`VERSION`, a length other
            than ``HEADER_BYTES + payload_bytes``, or a CRC-32 mismatch (corruption).
        """
        h = unpack_header(buf)
        n = h["payload_bytes"]
        if h["version"] != VERSION:
            raise FrameError(f"frame version {h['version']}; accepted: {VERSION}")
        if len(buf) != HEADER_BYTES + n:
            raise FrameError(f"frame of {len(buf)} bytes; its header says "
                             f"{HEADER_BYTES + n}")
        crc = zlib.crc32(buf[HEADER_BYTES:], zlib.crc32(buf[: HEADER_BYTES - 4]))
        if crc != h["crc32"]:
            raise FrameError(f"frame {h['sequence']} of channel {h['channel']}: CRC-32 "
                             f"{crc:#010x} != header {h['crc32']:#010x} (corrupted)")
        return cls(h, buf[HEADER_BYTES:])


class Framer:
    """Cuts one channel's sample stream into frames of ``frame_samples`` samples.

    Parameters
    ----------
    station, channel : int
        Station and tone channel indices written in every header (8 bits each).
    frame_samples : int
        Samples per frame ``F``.
    channel_rate_hz : float
        Channel sample rate ``f_ch``; ``F`` must divide it.
    bits : int
        Bits per component of the payload, 8 or 16 (int8 when ``bits <= 8``, else int16).

    Attributes
    ----------
    sequence : int
        Frames produced so far (reset 0; the header carries it modulo 2^32).
    first_index : int
        Recorded-sample index of the next frame's first sample (reset 0).

    Raises
    ------
    ValueError
        ``frame_samples`` does not divide the channel rate.
    """

    def __init__(self, station: int, channel: int, frame_samples: int, channel_rate_hz: float,
                 bits: int):
        fps = channel_rate_hz / frame_samples
        if fps != int(fps):
            raise ValueError(f"frame_samples = {frame_samples} does not divide the channel rate "
                             f"{channel_rate_hz:g} Hz; accepted: a divisor (whole frames per "
                             "second)")
        self.station, self.channel, self.f = station, channel, int(frame_samples)
        self.fps, self.bits = int(fps), bits
        self._pending = np.zeros(0, dtype=np.int16 if bits > 8 else np.int8)
        self.sequence = 0  # frames produced so far
        self.first_index = 0  # global sample index of the next frame's first sample

    def push(self, interleaved: np.ndarray) -> list[tuple[int, Frame]]:
        """Append samples; return the frames they complete.

        Parameters
        ----------
        interleaved : numpy.ndarray
            The channel's next recorded samples, interleaved ``I, Q`` integers (cast to the
            payload's int8 / int16).

        Returns
        -------
        list of (int, Frame)
            For each completed frame, the recorded-sample index ``g`` of its first sample and
            the frame: ``seconds = g // f_ch``, ``frame_number = (g // F) mod (f_ch / F)``,
            ``sequence`` modulo 2^32, ``invalid = 0`` (the caller may set it).  Samples of an
            incomplete frame wait for the next call.
        """
        dt = "<i2" if self.bits > 8 else "i1"
        buf = np.concatenate([self._pending, interleaved.astype(dt)])
        out = []
        n = 2 * self.f
        k = 0
        while buf.size - k >= n:
            g = self.first_index
            hdr = {"invalid": 0, "seconds": g // (self.fps * self.f),
                   "frame_number": (g // self.f) % self.fps, "channel": self.channel,
                   "station": self.station, "sequence": self.sequence % (1 << 32),
                   "version": VERSION, "bits": self.bits}
            out.append((g, Frame(hdr, buf[k: k + n].astype(dt).tobytes())))
            self.sequence += 1
            self.first_index += self.f
            k += n
        self._pending = buf[k:]
        return out
