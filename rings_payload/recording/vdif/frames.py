"""VDIF frame geometry and time stamps: samples per frame, the reference epoch, the sample
grid of each UTC second.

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
"""

from __future__ import annotations

import numpy as np

from rings_payload.errors import RecordingError
from rings_payload.recording.vdif.header import FRAME_LENGTH_UNIT_BYTES, VDIF_HEADER

#: bits per sample component accepted by ``--bits``
BITS_ACCEPTED = (8, 4, 2)
#: upper limit on the frame payload (our choice, see the module docstring)
MAX_PAYLOAD_BYTES = 8192
#: frames per second preferred at least: baseband (4.3, ``VDIFFileReader.get_thread_ids``)
#: tells frame sets apart by a change of ``frame_nr``, which never happens at one frame per
#: second; it is also the granularity at which lost samples invalidate data
PREFERRED_MIN_FRAMES_PER_SECOND = 2


def samples_per_frame(fs: int, bits: int, where: str) -> int:
    """Samples per VDIF frame for a sample rate and a component width.

    Parameters
    ----------
    fs : int
        Sample rate, complex samples per second (an integer: VDIF counts frames per second).
    bits : int
        Bits per component (8, 4 or 2).
    where : str
        What an error names as the place (the metadata file).

    Returns
    -------
    int
        The largest frame with a whole number of 8-byte payload units, at most
        :data:`MAX_PAYLOAD_BYTES` of payload and an integer number of frames per second,
        at least :data:`PREFERRED_MIN_FRAMES_PER_SECOND` of them when the rate allows it.

    Raises
    ------
    RecordingError
        No such frame: ``fs`` is not a multiple of the samples in 8 payload bytes.

    Examples
    --------
    >>> samples_per_frame(1000, 8, "x"), samples_per_frame(1000, 4, "x")
    (500, 200)
    """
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


def reference_epoch(start: np.datetime64, where: str) -> tuple[int, int]:
    """The VDIF reference epoch of a start time: the half-year (1 January or 1 July,
    00:00 UTC) that contains it.

    Parameters
    ----------
    start : numpy.datetime64
        The recordings' start (UTC).
    where : str
        What an error names as the place (the metadata file).

    Returns
    -------
    tuple of int
        ``(index, epoch_ns)``: the header's 6-bit ``ref_epoch`` (half-years since 2000-01-01)
        and the epoch in ns since 1970-01-01 (numpy's POSIX-style UTC, no leap seconds).

    Raises
    ------
    RecordingError
        ``start`` before 2000 or after the last epoch the 6-bit field holds (2031-07-01).

    Examples
    --------
    >>> reference_epoch(np.datetime64("2030-06-01T00:00:00"), "x")[0]
    60
    """
    month = int(start.astype("datetime64[M]").astype(np.int64))  # months since 1970-01
    year, m0 = 1970 + month // 12, month % 12
    index = 2 * (year - 2000) + (1 if m0 >= 6 else 0)
    if not 0 <= index <= VDIF_HEADER["ref_epoch"].max_value:
        raise RecordingError(f"{where}: captures[0].core:datetime = {start}: outside the VDIF "
                             "reference epochs; accepted: 2000-01-01 to 2031-12-31 UTC")
    epoch = np.datetime64(f"{year:04d}-{'07' if m0 >= 6 else '01'}-01", "ns")
    return index, int(epoch.astype(np.int64))
