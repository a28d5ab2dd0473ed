"""VDIF export of RINGS SigMF recordings, so that a VLBI correlator (DiFX, SFXC) can read them.

What is written
---------------
One VDIF file per station: every recording given (``.sigmf-meta`` files or a
``.sigmf-collection``) becomes one VDIF *thread*, with thread ID = the recording's
``rings:tone_index``.  The format is the VLBI Data Interchange Format, VDIF v1.0 (2009) and
its revision v1.1.1 (2014), published by the VLBI standards committee at
https://www.vlbi.org/vdif (v1.1.1:
https://vlbi.org/wp-content/uploads/2019/03/VDIF_specification_Release_1.1.1.pdf):

- non-legacy 32-byte header (``legacy_mode = 0``), extended data version ``EDV = 0`` (header
  words 4-7 all zero), VDIF version number 1 (what baseband writes by default, and what
  the VLBA RDBE sample file shipped with baseband carries);
- one channel per thread, complex samples (``complex_data = 1``; in each sample the I
  component precedes Q), 8, 4 or 2 bits per component, offset binary, packed from the least
  significant bit of each little-endian 32-bit word;
- frames of ``samples_per_frame`` samples whose payload is a multiple of 8 bytes, with an
  integer number of frames per second: the largest such frame with at most
  :data:`MAX_PAYLOAD_BYTES` of payload (our choice: such a frame fits a 9000-byte jumbo
  Ethernet packet, the usual e-VLBI transport) and, where the sample rate allows it, at
  least 2 frames per second (:data:`PREFERRED_MIN_FRAMES_PER_SECOND`); at 1 kHz that is
  500 samples (8 bits) or 200 (4 bits), and 2 bits are impossible (no multiple of 16 divides
  1000);
- threads interleaved in time order: frame ``k`` of every thread (ascending thread ID), then
  frame ``k + 1``, as DiFX expects.

The header layout is the data table :data:`HEADER_FIELDS` (word, first bit, bit count, name,
description); :func:`pack_headers` is the one packer and uses only that table.

Time stamps
-----------
The sample with global index ``g`` (``core:global_index``) is at
``start + (g - g_first) / core:sample_rate``, with ``start`` = ``captures[0].core:datetime``
and ``g_first`` the first capture's global index.  These are *station clock* readings, as a
VLBI station's recorder stamps its data; the correlator's clock model (from the recordings'
1PPS comparisons) handles the clock.  The VDIF reference epoch is the half-year epoch
(1 January or 1 July, 00:00 UTC) that contains the start; every frame of the file refers to
it.  Seconds are counted as numpy ``datetime64`` differences (POSIX-style UTC, without leap
seconds); within a half-year this equals the elapsed seconds, because leap seconds are only
inserted at the end of June or December.  A recording running across an inserted leap second
would be stamped one second late after it (none has been inserted since 2016-12-31).

VDIF places sample ``n`` of a second at ``second + n / sample_rate``, so the start must lie on
that grid: an integer number of sample periods after a UTC second (otherwise one-line
:class:`~rings_payload.errors.RecordingError`).  Frames are laid on the same grid from each
UTC second.  When the start is not on a frame boundary, the first frame begins at the
preceding boundary.

Validity: a frame is written as valid only when the recording holds *every* sample of it.
Frames that contain samples before the start, samples the payload lost (a jump of
``core:global_index`` between captures, see
:meth:`~rings_payload.recording.reader.Recording.segments`) or samples after the end of the
recording are written with ``invalid_data = 1`` and an all-zero payload; lost data are never
presented as valid, and partly covered frames are not half-filled with zeros.  Every thread
gets a frame for every frame time from the earliest to the latest covered by any thread.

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

The summary returned by :func:`export_vdif` lists, per thread, ``rms``, ``shift`` (8 and
4 bits, integer recordings), ``threshold`` (2 bits) and ``scale`` (``g``, float recordings).

Station ID
----------
Two ASCII characters: the first and the last ASCII letter or digit of ``rings:station_id``,
upper-cased (``GEO-W`` -> ``GW``, ``GEO-E`` -> ``GE``; a single such character is used twice).
The field is a label only (correlators map it to the station through their own setup);
different station names may give the same two characters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rings_payload.errors import RecordingError, RingsError
from rings_payload.recording.collection import read_collection
from rings_payload.recording.reader import Recording, open_recording
from rings_payload.util.atomic import atomic_path, refuse_existing

# ----------------------------------------------------------------------------- header table
#: The VDIF data-frame header, non-legacy (8 words of 32 bits, little-endian), as
#: (word, first bit, bit count, name, description), from the VDIF specification v1.0 (2009) /
#: v1.1.1 (2014), vlbi.org; words 4-7 are EDV 0 (no extended user data), all zero.
HEADER_FIELDS: tuple[tuple[int, int, int, str, str], ...] = (
    (0, 31, 1, "invalid_data", "1: the frame's data are not valid"),
    (0, 30, 1, "legacy_mode", "0: the 32-byte (8-word) header"),
    (0, 0, 30, "seconds", "seconds from the reference epoch"),
    (1, 30, 2, "unassigned", "unassigned, 0"),
    (1, 24, 6, "ref_epoch", "reference epoch: half-years since 2000-01-01 00:00 UTC"),
    (1, 0, 24, "frame_nr", "frame number within the second, from 0"),
    (2, 29, 3, "vdif_version", "VDIF version number"),
    (2, 24, 5, "log2_nchan", "log2 of the number of channels in the frame"),
    (2, 0, 24, "frame_length", "frame length including the header, in units of 8 bytes"),
    (3, 31, 1, "complex_data", "1: complex samples"),
    (3, 26, 5, "bits_per_sample_minus_1", "bits per sample component, minus 1"),
    (3, 16, 10, "thread_id", "thread ID"),
    (3, 0, 16, "station_id", "station ID: two ASCII characters or a 16-bit number"),
    (4, 24, 8, "edv", "extended data version; 0: no extended user data"),
    (4, 0, 24, "eud_4", "extended user data (0 for EDV 0)"),
    (5, 0, 32, "eud_5", "extended user data (0 for EDV 0)"),
    (6, 0, 32, "eud_6", "extended user data (0 for EDV 0)"),
    (7, 0, 32, "eud_7", "extended user data (0 for EDV 0)"),
)
HEADER_WORDS = 8
HEADER_BYTES = 4 * HEADER_WORDS
_FIELD_INDEX = {f[3]: f for f in HEADER_FIELDS}

VDIF_VERSION = 1
#: bits per sample component accepted by ``--bits``
BITS_ACCEPTED = (8, 4, 2)
#: upper limit on the frame payload (our choice, see the module docstring)
MAX_PAYLOAD_BYTES = 8192
#: frames per second preferred at least: baseband (4.3, ``VDIFFileReader.get_thread_ids``)
#: tells frame sets apart by a change of ``frame_nr``, which never happens at one frame per
#: second; it is also the granularity at which lost samples invalidate data
PREFERRED_MIN_FRAMES_PER_SECOND = 2
#: VDIF frame lengths are counted in units of 8 bytes (the header's word 2, VDIF v1.0)
FRAME_LENGTH_UNIT_BYTES = 8
#: samples read to measure the RMS that sets the requantiser
RMS_SAMPLES = 65536
#: samples per thread converted per write (bounds the memory used)
CHUNK_SAMPLES = 1 << 20
#: decoder scalings of baseband (``baseband.base.encoding``, after mark5access): a decoded
#: value of 1 is 35.5 steps (8 bits) or 2.95 steps (4 bits); the 2-bit levels are +-1, +-3.316505
EIGHT_BIT_1_SIGMA = 35.5
FOUR_BIT_1_SIGMA = 2.95
OPTIMAL_2BIT_HIGH = 3.316505
TARGET_RMS_STEPS = {8: EIGHT_BIT_1_SIGMA, 4: FOUR_BIT_1_SIGMA, 2: 1.0}
#: bits of one component of the integer datatypes
_SRC_BITS = {"ci16_le": 16, "ci8": 8}
_NS_PER_S = 10**9
_MAX_REF_EPOCH = (1 << 6) - 1  # 6-bit field: 2000-01-01 .. 2031-07-01


def pack_headers(values: dict) -> np.ndarray:
    """Pack VDIF header fields into 32-bit words, using :data:`HEADER_FIELDS` only.

    Parameters
    ----------
    values : dict
        Field name -> integer or integer array (arrays broadcast together); fields not given
        are 0.

    Returns
    -------
    numpy.ndarray
        ``uint32`` little-endian words, shape ``broadcast shape + (8,)``.

    Raises
    ------
    ValueError
        For an unknown field name or a value that does not fit its bit count.
    """
    unknown = set(values) - set(_FIELD_INDEX)
    if unknown:
        raise ValueError(f"unknown VDIF header fields: {sorted(unknown)}")
    arrays = {k: np.asarray(v, dtype=np.int64) for k, v in values.items()}
    shape = np.broadcast_shapes(*(a.shape for a in arrays.values())) if arrays else ()
    words = np.zeros(shape + (HEADER_WORDS,), dtype=np.uint64)
    for name, a in arrays.items():
        word, first_bit, n_bits, _, _ = _FIELD_INDEX[name]
        if np.any((a < 0) | (a >= (1 << n_bits))):
            bad = a[(a < 0) | (a >= (1 << n_bits))].flat[0]
            raise ValueError(f"VDIF header field {name} = {bad} does not fit {n_bits} bits")
        words[..., word] |= np.broadcast_to(a, shape).astype(np.uint64) << np.uint64(first_bit)
    return words.astype("<u4")


def unpack_headers(words: np.ndarray) -> dict:
    """The inverse of :func:`pack_headers`: field name -> ``int64`` array."""
    w = np.asarray(words, dtype=np.uint64)
    return {name: ((w[..., word] >> np.uint64(first)) & np.uint64((1 << n) - 1)).astype(np.int64)
            for word, first, n, name, _ in HEADER_FIELDS}


# ----------------------------------------------------------------------------- conversion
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
        """The conversion for ``rec`` at ``bits``, from the RMS of its first samples."""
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
        return {"datatype": self.datatype, "rms": self.rms, "shift": self.shift,
                "threshold": self.threshold, "scale": self.scale}


def pack_payload(codes: np.ndarray, bits: int) -> np.ndarray:
    """Pack codes (components in time order, I before Q) into bytes, first code in the least
    significant bits (VDIF: LSB first in little-endian words, so byte by byte too)."""
    per_byte = 8 // bits
    c = codes.reshape(-1, per_byte).astype(np.uint8)
    shifts = (np.arange(per_byte, dtype=np.uint8) * bits).astype(np.uint8)
    return np.bitwise_or.reduce(c << shifts, axis=1).astype(np.uint8)


# ----------------------------------------------------------------------------- inputs
def station_code(station_id: str, where: str) -> str:
    """The two-character VDIF station ID of ``rings:station_id`` (module docstring)."""
    chars = [c for c in station_id if c.isascii() and c.isalnum()]
    if not chars:
        raise RecordingError(f"{where}: rings:station_id = {station_id!r}: no ASCII letter or "
                             "digit for the VDIF station ID; accepted: a name with at least one")
    return (chars[0] + chars[-1]).upper()


def _expand(inputs) -> list[Path]:
    paths = []
    for p in inputs:
        p = Path(p)
        paths.extend(read_collection(p) if p.name.endswith(".sigmf-collection") else [p])
    return paths


@dataclass
class _Thread:
    rec: Recording
    thread_id: int
    runs: list  # (file sample, stream sample n, count), sorted, merged, non-overlapping
    quantiser: Quantiser | None = None


def _runs(rec: Recording, n0: int) -> list[tuple[int, int, int]]:
    """The recording's contiguous runs on the VDIF sample grid ``n`` (samples since the UTC
    second containing the start)."""
    caps = rec.meta.get("captures") or [{}]
    g_first = int(caps[0].get("core:global_index", caps[0].get("core:sample_start", 0)))
    cap_of = {int(c.get("core:sample_start", 0)): i for i, c in enumerate(caps)}
    out: list[list[int]] = []
    end = None
    for s0, g0, cnt in rec.segments():
        n = n0 + g0 - g_first
        if end is not None and n < end or n < n0:
            accepted = f">= {end - n0 + g_first}" if end is not None else f">= {g_first}"
            raise RecordingError(
                f"{rec.meta_path}: captures[{cap_of.get(s0, '?')}].core:global_index = {g0}: "
                f"overlaps earlier samples; accepted: {accepted}")
        if out and n == end and out[-1][0] + out[-1][2] == s0:
            out[-1][2] += cnt
        else:
            out.append([s0, n, cnt])
        end = n + cnt
    if not out:
        raise RecordingError(f"{rec.data_path}: no samples; accepted: a non-empty recording")
    return [tuple(r) for r in out]


def _samples_per_frame(fs: int, bits: int, where: str) -> int:
    """The largest frame (samples) with a whole number of 8-byte payload units, at most
    :data:`MAX_PAYLOAD_BYTES` of payload and an integer number of frames per second, at
    least :data:`PREFERRED_MIN_FRAMES_PER_SECOND` of them when the rate allows it."""
    step = FRAME_LENGTH_UNIT_BYTES * 8 // (2 * bits)  # samples per 8 payload bytes
    max_spf = MAX_PAYLOAD_BYTES * 8 // (2 * bits)
    for min_fps in (PREFERRED_MIN_FRAMES_PER_SECOND, 1):
        for spf in range(max_spf - max_spf % step, 0, -step):
            if fs % spf == 0 and min_fps <= fs // spf < (1 << _FIELD_INDEX["frame_nr"][2]):
                return spf
    raise RecordingError(
        f"{where}: core:sample_rate = {fs} Hz: no VDIF frame for {bits}-bit complex samples; "
        f"accepted: a rate with an integer number of frames per second of a multiple of {step} "
        f"samples (payload a multiple of 8 bytes, at most {MAX_PAYLOAD_BYTES} B), i.e. a "
        f"multiple of {step} Hz")


def _ref_epoch(start: np.datetime64, where: str) -> tuple[int, int]:
    """(``ref_epoch`` index, epoch in ns since 1970) of the half-year containing ``start``."""
    month = int(start.astype("datetime64[M]").astype(np.int64))  # months since 1970-01
    year, m0 = 1970 + month // 12, month % 12
    index = 2 * (year - 2000) + (1 if m0 >= 6 else 0)
    if not 0 <= index <= _MAX_REF_EPOCH:
        raise RecordingError(f"{where}: captures[0].core:datetime = {start}: outside the VDIF "
                             "reference epochs; accepted: 2000-01-01 to 2031-12-31 UTC")
    epoch = np.datetime64(f"{year:04d}-{'07' if m0 >= 6 else '01'}-01", "ns")
    return index, int(epoch.astype(np.int64))


# ----------------------------------------------------------------------------- export
def export_vdif(inputs: list[str | Path], out: str | Path, bits: int = 8,
                force: bool = False) -> dict:
    """Write SigMF recordings of one station as one multi-thread VDIF file.

    Parameters
    ----------
    inputs : list of str or Path
        ``.sigmf-meta`` recordings and/or ``.sigmf-collection`` files; all recordings must
        share ``rings:station_id``, ``core:sample_rate`` and the start
        (``captures[0].core:datetime``), and have distinct ``rings:tone_index`` (0..1023).
    out : str or Path
        The VDIF file to write (atomically: a temporary file renamed when complete).
    bits : int
        Bits per sample component: 8, 4 or 2.
    force : bool
        Overwrite an existing ``out``.

    Returns
    -------
    dict
        ``path``, ``station``, ``threads`` (IDs), ``bits``, ``samples_per_frame``,
        ``frames_per_second``, ``frame_bytes``, ``ref_epoch``, ``first_frame_utc``,
        ``frames`` and ``invalid_frames`` (all threads), ``shift`` (per thread, or None) and
        ``conversion`` (per thread: recording, datatype, rms, shift, threshold, scale).

    Raises
    ------
    RecordingError
        One line naming the file, field, value and what is accepted.
    OutputExistsError
        ``out`` exists and ``force`` is false.
    """
    if isinstance(bits, bool) or bits not in BITS_ACCEPTED:
        raise RingsError(f"--bits = {bits}: accepted: " + ", ".join(map(str, BITS_ACCEPTED)))
    out = Path(out)
    refuse_existing([out], force)  # before reading (and hashing) the inputs
    paths = _expand(inputs)
    if not paths:
        raise RecordingError("no input recordings; accepted: .sigmf-meta or .sigmf-collection")
    recs = [open_recording(p) for p in paths]
    first = recs[0]
    for r in recs:
        if out.resolve() in (r.meta_path.resolve(), r.data_path.resolve()):
            raise RingsError(f"--out {out}: is one of the inputs; accepted: a new path")
    if out.is_dir():
        raise RingsError(f"--out {out}: is a directory; accepted: a file path")

    fs_first = first.glob["core:sample_rate"]
    if not float(fs_first).is_integer() or fs_first <= 0:
        raise RecordingError(f"{first.meta_path}: core:sample_rate = {fs_first}: VDIF frame "
                             "rates need whole samples per second; accepted: an integer in Hz")
    fs = int(fs_first)
    station = first.station_id
    threads: dict[int, _Thread] = {}
    for r in recs:
        g = r.glob
        if g["rings:station_id"] != station:
            raise RecordingError(
                f"{r.meta_path}: rings:station_id = {g['rings:station_id']!r}; accepted: "
                f"{station!r} (the station of {first.meta_path.name}; one station per VDIF file)")
        if g["core:sample_rate"] != fs_first:
            raise RecordingError(
                f"{r.meta_path}: core:sample_rate = {g['core:sample_rate']}; accepted: "
                f"{fs_first} (the rate of {first.meta_path.name})")
        if r.start != first.start:
            raise RecordingError(
                f"{r.meta_path}: captures[0].core:datetime = "
                f"{r.meta['captures'][0]['core:datetime']}; accepted: "
                f"{first.meta['captures'][0]['core:datetime']} (the start of "
                f"{first.meta_path.name}; one common start per VDIF file)")
        tid = g["rings:tone_index"]
        if not 0 <= tid < (1 << _FIELD_INDEX["thread_id"][2]):
            raise RecordingError(f"{r.meta_path}: rings:tone_index = {tid}: not a VDIF thread "
                                 "ID; accepted: 0 to 1023")
        if tid in threads:
            raise RecordingError(
                f"{r.meta_path}: rings:tone_index = {tid}: already the thread of "
                f"{threads[tid].rec.meta_path.name}; accepted: one recording per tone")
        threads[tid] = _Thread(r, tid, [])
    where = str(first.meta_path)
    code = station_code(station, where)
    spf = _samples_per_frame(fs, bits, where)
    fps = fs // spf
    payload_bytes = spf * 2 * bits // 8
    frame_bytes = HEADER_BYTES + payload_bytes

    ref_epoch, epoch_ns = _ref_epoch(first.start, where)
    start_ns = int(first.start.astype("datetime64[ns]").astype(np.int64))
    sec0_ns = start_ns - start_ns % _NS_PER_S
    if (start_ns - sec0_ns) * fs % _NS_PER_S:
        raise RecordingError(
            f"{where}: captures[0].core:datetime = {first.meta['captures'][0]['core:datetime']}: "
            f"not on the VDIF sample grid of its UTC second at {fs} Hz; accepted: a start an "
            f"integer number of sample periods (1/{fs} s) after a UTC second")
    n0 = (start_ns - sec0_ns) * fs // _NS_PER_S
    sec0 = (sec0_ns - epoch_ns) // _NS_PER_S

    order = sorted(threads)
    for tid in order:
        t = threads[tid]
        t.runs = _runs(t.rec, n0)
        t.quantiser = Quantiser.choose(t.rec, bits)
    f_first = n0 // spf
    f_end = max(-(-(t.runs[-1][1] + t.runs[-1][2]) // spf) for t in threads.values())
    if sec0 + (f_end - 1) // fps >= 1 << _FIELD_INDEX["seconds"][2]:
        raise RecordingError(f"{where}: the recording ends beyond the 30-bit seconds counter "
                             "of its VDIF reference epoch; accepted: shorter recordings")

    static = {"legacy_mode": 0, "ref_epoch": ref_epoch, "vdif_version": VDIF_VERSION,
              "log2_nchan": 0, "frame_length": frame_bytes // FRAME_LENGTH_UNIT_BYTES,
              "complex_data": 1, "bits_per_sample_minus_1": bits - 1,
              "station_id": (ord(code[0]) << 8) | ord(code[1]), "edv": 0}
    tids = np.array(order, dtype=np.int64)
    chunk_frames = max(1, CHUNK_SAMPLES // spf)
    n_invalid = 0
    with atomic_path(out, force) as tmp, open(tmp, "wb") as fh:
        for fa in range(f_first, f_end, chunk_frames):
            fb = min(fa + chunk_frames, f_end)
            buf = np.zeros((fb - fa, len(order), frame_bytes), dtype=np.uint8)
            valid = np.zeros((fb - fa, len(order)), dtype=bool)
            for j, tid in enumerate(order):
                t = threads[tid]
                for s0, n_start, cnt in t.runs:
                    lo = max(fa, -(-n_start // spf))
                    hi = min(fb, (n_start + cnt) // spf)
                    if lo >= hi:
                        continue
                    a = s0 + lo * spf - n_start
                    x = t.rec.read(a, (hi - lo) * spf)
                    if t.quantiser.scale is not None and not np.all(np.isfinite(x)):
                        raise RecordingError(f"{t.rec.data_path}: non-finite samples in "
                                             f"{a}..{a + (hi - lo) * spf}; accepted: finite")
                    pl = pack_payload(t.quantiser.codes(x), bits)
                    buf[lo - fa: hi - fa, j, HEADER_BYTES:] = pl.reshape(hi - lo, payload_bytes)
                    valid[lo - fa: hi - fa, j] = True
            f = np.arange(fa, fb, dtype=np.int64)[:, None]
            words = pack_headers({**static, "invalid_data": ~valid, "seconds": sec0 + f // fps,
                                  "frame_nr": f % fps, "thread_id": tids[None, :]})
            buf[:, :, :HEADER_BYTES] = words.view(np.uint8).reshape(fb - fa, len(order), -1)
            n_invalid += int(np.count_nonzero(~valid))
            fh.write(buf.tobytes())

    first_ns = sec0_ns + f_first * spf * _NS_PER_S // fs
    return {
        "path": str(out), "station": code, "threads": order, "bits": bits,
        "samples_per_frame": spf, "frames_per_second": fps, "frame_bytes": frame_bytes,
        "ref_epoch": ref_epoch,
        "first_frame_utc": np.datetime_as_string(np.datetime64(first_ns, "ns"), unit="ns") + "Z",
        "frames": (f_end - f_first) * len(order), "invalid_frames": n_invalid,
        "shift": [threads[t].quantiser.shift for t in order],
        "conversion": [{"thread_id": t, "recording": threads[t].rec.meta_path.name,
                        **threads[t].quantiser.summary()} for t in order],
    }
