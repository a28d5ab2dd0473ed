"""The ground's deframer for one channel: frames in, a SigMF recording out.

Each frame is checked (:meth:`firmware_model.framer.Frame.parse`: CRC, header); a corrupt
frame is discarded and a frame the payload flagged invalid is masked, both seen as gaps.
Wherever the frame sequence jumps, a new SigMF capture starts (``core:global_index`` jumps
with it) and a ``data loss`` annotation says how many frames were lost and why.
"""

from __future__ import annotations

import numpy as np

from firmware_model.framer import Frame, FrameError
from rings_payload.geometry.timebase import format_utc
from rings_payload.recording.writer import RecordingWriter


class ChannelSink:
    """The ground's deframer for one channel: checks frames, writes samples, opens a new
    capture wherever frames are missing.

    Parameters
    ----------
    writer : RecordingWriter
        Where the samples go.
    frame_samples : int
        Samples per frame ``F``; frame ``seq`` holds stream samples ``seq F .. seq F + F -
        1`` (global indices).
    fs_hz : float
        Channel sample rate, for the captures' ``core:datetime``.
    epoch : numpy.datetime64
        The session epoch.
    freq_hz : float
        The channel's ``core:frequency``.

    Attributes
    ----------
    captures, annotations : list of dict
        The SigMF captures (one per run of consecutive frames: ``core:sample_start``,
        ``core:global_index``, ``core:datetime`` = epoch + ``g / fs_hz``,
        ``core:frequency``) and the ``data loss`` annotations.
    frames_lost : int
        Frames of the sequence that never reached the file, whatever the cause (corrupt
        and invalid frames included).
    frames_corrupt, frames_invalid : int
        Frames discarded for a failed CRC or header check, and frames the payload flagged
        invalid.
    """

    def __init__(self, writer: RecordingWriter, frame_samples: int, fs_hz: float, epoch,
                 freq_hz: float):
        self.w, self.f, self.fs, self.epoch, self.freq = writer, frame_samples, fs_hz, epoch, \
            freq_hz
        self.expected = 0
        self.captures: list[dict] = []
        self.annotations: list[dict] = []
        self.frames_lost = 0
        self.frames_corrupt = 0
        self.frames_invalid = 0
        self._corrupt_since = 0  # CRC failures since the last good frame
        self._invalid_since = 0  # frames flagged invalid since the last good frame

    def _capture(self, g: int) -> None:
        """Start a capture at the next file sample, global index ``g``."""
        self.captures.append({"core:sample_start": self.w.samples_written,
                              "core:global_index": g,
                              "core:datetime": format_utc(self.epoch, g / self.fs),
                              "core:frequency": self.freq})

    def finish(self, frames_produced: int) -> None:
        """Close the channel: frames lost after the last one received.

        Parameters
        ----------
        frames_produced : int
            The payload's housekeeping count of the channel's frames (the framer's next
            sequence number), which tells the ground how many there were.

        Notes
        -----
        Missing frames at the end get a ``data loss`` annotation at the end of the file
        (``core:sample_count`` 0).  A channel that received no frame at all still gets one
        capture at global index 0.
        """
        lost = frames_produced - self.expected
        if lost > 0:
            self.frames_lost += lost
            self.annotations.append({
                "core:sample_start": self.w.samples_written, "core:sample_count": 0,
                "core:label": "data loss",
                "core:comment": f"{lost} frame(s) ({lost * self.f} samples) lost after the last "
                                f"sample ({self._corrupt_since} of them arrived corrupted, "
                                f"{self._invalid_since} flagged invalid)"})
        if not self.captures:
            self._capture(0)

    def take(self, raw: bytes) -> None:
        """Check one received frame and write its samples.

        Parameters
        ----------
        raw : bytes
            The frame as the downlink delivered it.

        Notes
        -----
        A frame that fails :meth:`firmware_model.framer.Frame.parse` (CRC, header) is
        counted as corrupt and discarded; one flagged invalid by the payload is counted and
        discarded.  A good frame whose sequence number is not the expected one (the last
        good one's plus 1) starts a new capture at global index ``seq F`` with a ``data
        loss`` annotation saying how many frames are missing and how many of them arrived
        corrupted or flagged invalid; the first good frame starts the first capture (with
        an annotation at sample 0 if ``seq > 0``).  Payloads are read as ``int16``
        (``bits > 8``) or ``int8``, interleaved I, Q.
        """
        try:
            fr = Frame.parse(raw)
        except FrameError:  # detected by its CRC: discarded, seen as a gap
            self.frames_corrupt += 1
            self._corrupt_since += 1
            return
        if fr.header["invalid"]:  # flagged by the payload: masked like a lost frame
            self.frames_invalid += 1
            self._invalid_since += 1
            return
        seq = fr.header["sequence"]
        if not self.captures:
            self._capture(seq * self.f)
            if seq > 0:  # frames lost before the first one received
                self.frames_lost += seq
                self.annotations.append({
                    "core:sample_start": 0, "core:sample_count": 0, "core:label": "data loss",
                    "core:comment": f"{seq} frame(s) ({seq * self.f} samples) lost before "
                                    f"the first sample ({self._corrupt_since} of them arrived "
                                    f"corrupted, {self._invalid_since} flagged invalid)"})
        elif seq != self.expected:
            lost = seq - self.expected
            self.frames_lost += lost
            self._capture(seq * self.f)
            self.annotations.append({
                "core:sample_start": self.w.samples_written, "core:sample_count": 0,
                "core:label": "data loss",
                "core:comment": f"{lost} frame(s) ({lost * self.f} samples) lost before this "
                                f"sample ({self._corrupt_since} of them arrived corrupted, "
                                f"{self._invalid_since} flagged invalid)"})
        self._corrupt_since = self._invalid_since = 0
        self.expected = seq + 1
        dt = "<i2" if fr.header["bits"] > 8 else "i1"
        self.w.write(np.frombuffer(fr.payload, dtype=dt))
