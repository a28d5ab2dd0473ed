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
    capture wherever frames are missing."""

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
        self.captures.append({"core:sample_start": self.w.samples_written,
                              "core:global_index": g,
                              "core:datetime": format_utc(self.epoch, g / self.fs),
                              "core:frequency": self.freq})

    def finish(self, frames_produced: int) -> None:
        """Frames dropped after the last one received (the payload's housekeeping counter
        of frames produced tells the ground how many there were)."""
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
