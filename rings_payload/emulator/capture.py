"""An external capture as the receiver's input stream (``rings receive --config``): its SigMF
captures as runs on one stream index (``core:global_index``), the gaps between them
zero-filled, and which recorded samples a gap spoils (the filters' window touches it), so
that they are left out with a new capture and a ``data loss`` annotation.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rings_payload.errors import RecordingError
from rings_payload.geometry.timebase import parse_utc


class InputBlocks:
    """Blocks of the input stream as analog values: interleaved components times the
    datatype's :data:`INPUT_SCALE`, zeros where the captures leave a gap, refused where a
    sample is not finite."""

    def __init__(self, raw: np.ndarray, scale: float, data_path: Path, runs):
        self.raw, self.scale, self.data_path, self.runs = raw, scale, data_path, runs

    def __call__(self, i0: int, count: int) -> np.ndarray:
        """Stream samples ``i0 .. i0+count-1`` (stream index = global index minus the first
        capture's), complex128."""
        x = np.zeros(count, dtype=np.complex128)
        for f0, g0, n in self.runs:
            a, b = max(i0, g0), min(i0 + count, g0 + n)
            if a >= b:
                continue
            r = np.asarray(self.raw[2 * (f0 + a - g0): 2 * (f0 + b - g0)],
                           dtype=np.float64) * self.scale
            x[a - i0: b - i0] = r[0::2] + 1j * r[1::2]
        if not np.all(np.isfinite(x)):
            bad = int(np.argmax(~np.isfinite(x)))
            raise RecordingError(f"{self.data_path}: non-finite sample at index {i0 + bad}; "
                                 "accepted: finite values")
        return x


def capture_runs(meta: dict, meta_path: Path, n_file: int, fs: float) -> list[tuple[int, int, int]]:
    """The input's captures as runs ``(file sample, stream index, count)`` (stream index =
    ``core:global_index`` minus the first capture's); refused: a frequency step, a
    ``core:datetime`` off the first capture's time grid, overlapping or unordered captures."""
    caps = meta.get("captures") or [{}]
    g_first = int(caps[0].get("core:global_index", caps[0].get("core:sample_start", 0)))
    f_first = caps[0].get("core:frequency")
    t_first = caps[0].get("core:datetime")
    runs, end = [], 0
    for i, c in enumerate(caps):
        s0 = int(c.get("core:sample_start", 0))
        s1 = int(caps[i + 1].get("core:sample_start", n_file)) if i + 1 < len(caps) else n_file
        g = int(c.get("core:global_index", s0)) - g_first
        where = f"{meta_path}: captures[{i}]"
        if i and c.get("core:frequency", f_first) != f_first:
            raise RecordingError(f"{where}.core:frequency = {c['core:frequency']!r}: a frequency "
                                 f"step from {f_first!r}; accepted: one frequency per input "
                                 "(split the capture at the step)")
        if i and "core:datetime" in c and t_first is not None:
            t0 = parse_utc(t_first, f"{meta_path}: captures[0].core:datetime")
            ti = parse_utc(c["core:datetime"], f"{where}.core:datetime")
            dt_s = float((ti - t0) / np.timedelta64(1, "ns")) * 1e-9
            if abs(dt_s * fs - g) > 0.5:
                raise RecordingError(
                    f"{where}.core:datetime = {c['core:datetime']}: {dt_s:.9f} s after the "
                    f"first capture, but core:global_index says {g / fs:.9f} s; accepted: "
                    "datetimes on the first capture's sample grid")
        if g < end or s1 < s0:
            raise RecordingError(f"{where}.core:global_index = {g + g_first}: overlaps or "
                                 f"precedes earlier samples; accepted: >= {end + g_first}")
        if s1 > s0:
            runs.append((s0, g, s1 - s0))
            end = g + s1 - s0
    if not runs:
        raise RecordingError(f"{meta_path}: no samples; accepted: a non-empty capture")
    return runs


def lost_outputs(cfg, taps, runs, n_in: int) -> list[tuple[int, int]]:
    """Recorded samples ``[m_a, m_b)`` whose input window touches a gap between the runs:
    recorded sample ``m`` is chain output ``k = k0 + m``, which sums stream samples
    ``n_k - len(h) + 1 .. n_k`` with ``n_k = k D + (D_f - 1) R + R - 1``
    (:meth:`firmware_model.receiver.FirmwareConfig.impulse_response`)."""
    D, R, Df = cfg.decimation, cfg.cic.ratio, cfg.fir.decimation
    span = cfg.impulse_response(taps).size
    c = (Df - 1) * R + R - 1
    gaps, end = [], 0
    for _, g, n in runs:
        if g > end:
            gaps.append((end, g))
        end = g + n
    out = []
    for a, b in gaps:  # stream samples [a, b) missing
        m_a = max(0, -(-(a - c) // D) - cfg.first_output)
        m_b = (b - 1 + span - 1 - c) // D - cfg.first_output + 1
        if m_b > m_a:
            out.append((m_a, m_b))
    return out


class Masker:
    """Which recorded samples to keep, block by block, and the output's runs
    ``(file sample, recorded index, samples lost before it)``: each gap starts a capture."""

    def __init__(self, lost: list[tuple[int, int]]):
        self.lost, self.m, self.written = lost, 0, 0
        self.runs: list[tuple[int, int, int]] = []
        self._last: int | None = None  # recorded index of the last sample kept

    def keep(self, count: int) -> np.ndarray | None:
        """The mask of the next ``count`` recorded samples (None: keep all)."""
        m = np.arange(self.m, self.m + count)
        bad = np.zeros(count, dtype=bool)
        for a, b in self.lost:
            bad |= (m >= a) & (m < b)
        kept = m[~bad]
        if kept.size:
            if self._last is None:  # the first sample kept opens the first capture
                self.runs.append((self.written, int(kept[0]), int(kept[0])))
                self._last = int(kept[0]) - 1
            prev = np.concatenate([[self._last], kept[:-1]])
            for i in np.flatnonzero(kept != prev + 1):
                self.runs.append((self.written + int(i), int(kept[i]),
                                  int(kept[i] - prev[i] - 1)))
            self._last = int(kept[-1])
        self.m += count
        self.written += int(kept.size)
        return None if not bad.any() else ~bad
