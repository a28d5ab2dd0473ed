"""The VDIF data-frame header as a table (VDIF specification 1.1.1, 2014, vlbi.org), and the
station ID RINGS writes into it.

The layout is the data table :data:`HEADER_FIELDS` (word, first bit, bit count, name, and
meaning, source and default), bit 0 being the least significant bit of a little-endian
32-bit word as in the VDIF specification; :data:`VDIF_HEADER`
(:class:`firmware_model.bitfields.BitLayout`) packs and unpacks it, for all frames of a
chunk at once.  Non-legacy 32-byte header (``legacy_mode = 0``), extended data version
``EDV = 0`` (words 4-7 all zero), VDIF version number 1.

Station ID
----------
Two ASCII characters: the first and the last ASCII letter or digit of ``rings:station_id``,
upper-cased (``GEO-W`` -> ``GW``, ``GEO-E`` -> ``GE``; a single such character is used twice).
The field is a label only (correlators map it to the station through their own setup);
different station names may give the same two characters.
"""

from __future__ import annotations

from firmware_model.bitfields import BitField, BitLayout, FieldInfo
from rings_payload.errors import RecordingError

#: the VDIF version number written (baseband's default; the VLBA RDBE sample file's too)
VDIF_VERSION = 1
_W03 = "VDIF specification 1.1.1 (2014), data frame header, word "
_EDV = ("VDIF specification 1.1.1 (2014), data frame header, words 4-7: extended data "
        "version and extended user data (EDV 0: all zero)")
#: The VDIF data-frame header, non-legacy (8 words of 32 bits, little-endian), as
#: (word, first bit, bit count, name, (meaning, source, default)); words 4-7 are EDV 0 (no
#: extended user data), all zero.
HEADER_FIELDS: tuple[BitField, ...] = (
    BitField(0, 31, 1, "invalid_data", FieldInfo("1: the frame's data are not valid", _W03 + "0")),
    BitField(0, 30, 1, "legacy_mode", FieldInfo("0: the 32-byte (8-word) header", _W03 + "0")),
    BitField(0, 0, 30, "seconds", FieldInfo("seconds from the reference epoch", _W03 + "0")),
    BitField(1, 30, 2, "unassigned", FieldInfo("unassigned, 0", _W03 + "1")),
    BitField(1, 24, 6, "ref_epoch",
             FieldInfo("reference epoch: half-years since 2000-01-01 00:00 UTC", _W03 + "1")),
    BitField(1, 0, 24, "frame_nr",
             FieldInfo("frame number within the second, from 0", _W03 + "1")),
    BitField(2, 29, 3, "vdif_version", FieldInfo("VDIF version number", _W03 + "2", VDIF_VERSION)),
    BitField(2, 24, 5, "log2_nchan",
             FieldInfo("log2 of the number of channels in the frame", _W03 + "2")),
    BitField(2, 0, 24, "frame_length",
             FieldInfo("frame length including the header, in units of 8 bytes", _W03 + "2")),
    BitField(3, 31, 1, "complex_data", FieldInfo("1: complex samples", _W03 + "3")),
    BitField(3, 26, 5, "bits_per_sample_minus_1",
             FieldInfo("bits per sample component, minus 1", _W03 + "3")),
    BitField(3, 16, 10, "thread_id", FieldInfo("thread ID", _W03 + "3")),
    BitField(3, 0, 16, "station_id",
             FieldInfo("station ID: two ASCII characters or a 16-bit number", _W03 + "3")),
    BitField(4, 24, 8, "edv", FieldInfo("extended data version; 0: no extended user data", _EDV)),
    BitField(4, 0, 24, "eud_4", FieldInfo("extended user data (0 for EDV 0)", _EDV)),
    BitField(5, 0, 32, "eud_5", FieldInfo("extended user data (0 for EDV 0)", _EDV)),
    BitField(6, 0, 32, "eud_6", FieldInfo("extended user data (0 for EDV 0)", _EDV)),
    BitField(7, 0, 32, "eud_7", FieldInfo("extended user data (0 for EDV 0)", _EDV)),
)
HEADER_WORDS = 8
HEADER_BYTES = 4 * HEADER_WORDS
#: packer and unpacker of :data:`HEADER_FIELDS` (vectorised over frames)
VDIF_HEADER = BitLayout("VDIF", HEADER_WORDS, HEADER_FIELDS)
#: field name -> int or int array; returns ``<u4`` words of shape ``(..., 8)``
pack_headers = VDIF_HEADER.pack
#: ``(..., 8)`` header words -> field name -> ``int64`` array
unpack_headers = VDIF_HEADER.unpack
#: VDIF frame lengths are counted in units of 8 bytes (the header's word 2, VDIF v1.0)
FRAME_LENGTH_UNIT_BYTES = 8


def station_code(station_id: str, where: str) -> str:
    """The two-character VDIF station ID of ``rings:station_id`` (module docstring).

    Parameters
    ----------
    station_id : str
        The recording's ``rings:station_id``.
    where : str
        What the error message names as the place (the metadata file).

    Returns
    -------
    str
        The first and the last ASCII letter or digit of ``station_id``, upper-cased (one
        such character: used twice).

    Raises
    ------
    RecordingError
        ``station_id`` has no ASCII letter or digit.

    Examples
    --------
    >>> station_code("GEO-W", "x.sigmf-meta")
    'GW'
    >>> station_code("s", "x.sigmf-meta")
    'SS'
    """
    chars = [c for c in station_id if c.isascii() and c.isalnum()]
    if not chars:
        raise RecordingError(f"{where}: rings:station_id = {station_id!r}: no ASCII letter or "
                             "digit for the VDIF station ID; accepted: a name with at least one")
    return (chars[0] + chars[-1]).upper()
