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
and meaning, source and default), bit 0 being the least significant bit of a little-endian
32-bit word as in the VDIF specification; :data:`VDIF_HEADER`
(:class:`firmware_model.bitfields.BitLayout`) packs and unpacks it, for all frames of a
chunk at once.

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
Per thread, a :class:`~rings_payload.recording.vdif_quantiser.Quantiser` maps the recorded
components to VDIF codes, set from the RMS of the first samples; the mapping and the decoder
levels it inverts are documented in :mod:`rings_payload.recording.vdif_quantiser`.

Station ID
----------
Two ASCII characters: the first and the last ASCII letter or digit of ``rings:station_id``,
upper-cased (``GEO-W`` -> ``GW``, ``GEO-E`` -> ``GE``; a single such character is used twice).
The field is a label only (correlators map it to the station through their own setup);
different station names may give the same two characters.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from firmware_model.bitfields import BitField, BitLayout, FieldInfo
from rings_payload.errors import RecordingError, RingsError
from rings_payload.recording.collection import read_collection
from rings_payload.recording.reader import Recording, open_recording
from rings_payload.recording.vdif_quantiser import Quantiser, pack_payload
from rings_payload.util.atomic import atomic_path, refuse_existing

# ----------------------------------------------------------------------------- header table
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
#: samples per thread converted per write (bounds the memory used)
CHUNK_SAMPLES = 1 << 20
_NS_PER_S = 10**9


# ----------------------------------------------------------------------------- inputs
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


def _expand(inputs) -> list[Path]:
    """The ``.sigmf-meta`` paths of the inputs, collections replaced by their recordings."""
    paths = []
    for p in inputs:
        p = Path(p)
        paths.extend(read_collection(p) if p.name.endswith(".sigmf-collection") else [p])
    return paths


@dataclass
class _Thread:
    """One VDIF thread being written: its recording, thread ID, runs and quantiser."""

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
            if fs % spf == 0 and min_fps <= fs // spf <= VDIF_HEADER["frame_nr"].max_value:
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
    if not 0 <= index <= VDIF_HEADER["ref_epoch"].max_value:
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
        if not 0 <= tid <= VDIF_HEADER["thread_id"].max_value:
            raise RecordingError(f"{r.meta_path}: rings:tone_index = {tid}: not a VDIF thread "
                                 f"ID; accepted: 0 to {VDIF_HEADER['thread_id'].max_value}")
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
    if sec0 + (f_end - 1) // fps > VDIF_HEADER["seconds"].max_value:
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
