"""Injected faults: the scenario's ``[faults]`` table as one object both receiver paths apply.

A fault hits one station (``[faults].station``; the second station when empty).  What it does
there, and which path applies it:

===========================  ====================================================  ==========
fault                        effect                                                path
===========================  ====================================================  ==========
``clock_step_s`` / ``_at_s``  the station clock's time error jumps                  both
``clock_freq_step``           its fractional frequency jumps                        both
``gnss_outage_*``             no 1PPS comparisons while GNSS is lost                both
``rfi_*``                     a fixed-frequency carrier near a tone (station frame) both
``missing_channel``           that tone's recording is not delivered                both
``agc_misgain_db``            the ADC's input AGC settled off by this much          firmware
``frame_drop_probability``    each downlinked frame lost                            firmware
``frame_corrupt_probability`` each downlinked frame gets one flipped bit            firmware
===========================  ====================================================  ==========

Randomness: each station's fault stream is
``default_rng(SeedSequence([faults].seed, spawn_key=(j,)))``; the interferer's phase is its
first draw, then the downlink's loss and corruption draws, frame by frame in the order the
buffer sends them (so the files do not depend on the block size).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rings_payload.scenario import FaultTable


@dataclass(frozen=True)
class Faults:
    """What the ``[faults]`` table does, station by station (see the module docstring)."""

    table: FaultTable
    station_index: int

    @classmethod
    def of(cls, scn) -> Faults:
        """The faults of scenario ``scn`` (its ``[faults]`` section, validated)."""
        st = scn.faults.station
        j = [s.id for s in scn.stations].index(st) if st else 1
        return cls(scn.faults, j)

    def hits(self, j: int) -> bool:
        """True where station ``j`` is the faulty one."""
        return j == self.station_index

    def rng(self, j: int) -> np.random.Generator:
        """Station ``j``'s fault stream (a new generator at its first draw)."""
        return np.random.default_rng(np.random.SeedSequence(self.table.seed, spawn_key=(j,)))

    def clock_jumps(self, j: int) -> tuple[float, float, float, float] | None:
        """``(step_s, step_at_s, freq_step, freq_step_at_s)`` of station ``j``'s clock, or None
        where its clock does not jump."""
        fl = self.table
        jumps = (fl.clock_step_s, fl.clock_step_at_s, fl.clock_freq_step,
                 fl.clock_freq_step_at_s)
        return jumps if self.hits(j) and (jumps[0] or jumps[2]) else None

    def gnss_visible(self, j: int, k_s: np.ndarray) -> np.ndarray:
        """Mask of the 1PPS comparisons station ``j`` makes.

        Parameters
        ----------
        j : int
            Station index.
        k_s : ndarray
            GNSS seconds of the comparisons.

        Returns
        -------
        ndarray of bool
            True except, at the faulty station, inside the outage ``gnss_outage_start_s
            <= k < gnss_outage_start_s + gnss_outage_s``.
        """
        fl = self.table
        if not (self.hits(j) and fl.gnss_outage_s > 0):
            return np.ones(np.shape(k_s), dtype=bool)
        a = fl.gnss_outage_start_s
        return (k_s < a) | (k_s >= a + fl.gnss_outage_s)

    def adc_gain_factor(self, j: int) -> float:
        """Factor on station ``j``'s ADC input gain (the AGC settled at the wrong level)."""
        db = self.table.agc_misgain_db
        return 10.0 ** (db / 20.0) if self.hits(j) and db else 1.0

    def delivers(self, j: int, tone_name: str) -> bool:
        """Whether station ``j`` delivers the recording of tone ``tone_name``.

        Parameters
        ----------
        j : int
            Station index.
        tone_name : str
            The tone's name.

        Returns
        -------
        bool
            False only for ``[faults].missing_channel`` at the faulty station.
        """
        return not (self.hits(j) and tone_name == self.table.missing_channel)

    def rfi_tone(self, j: int) -> str | None:
        """Name of the tone the interferer sits near at station ``j`` (None: no interferer)."""
        return self.table.rfi_tone if self.hits(j) and self.table.rfi_tone else None

    def rfi_carrier(self, model, j: int, snr_tone: float,
                    rng: np.random.Generator) -> tuple[float, float, float]:
        """The interferer near tone ``rfi_tone`` at station ``j``.

        Parameters
        ----------
        model : SessionModel
            The session model (the station's predicts give the tone's Doppler).
        j : int
            Station index.
        snr_tone : float
            The tone's SNR per channel sample, linear.
        rng : numpy.random.Generator
            The station's fault stream (:meth:`rng`); one uniform draw is taken.

        Returns
        -------
        offset_hz, amplitude, phase_cycles : float
            The interferer's frequency relative to the tone's nominal frequency ``f`` in
            the station frame, ``rfi_offset_hz - f dtau_pred'(T/2)``: ``rfi_offset_hz``
            from the tone as received at mid-session, by the predicts (the interferer
            itself has no Doppler); its amplitude ``sqrt(snr_tone 10^(rfi_power_db/10))``
            in the units where the tone's is ``sqrt(snr_tone)``; its phase, uniform in
            [0, 1) cycles.
        """
        scn = model.scenario
        k = [t.name for t in scn.tones].index(self.table.rfi_tone)
        rate = float(model.predicts[j](np.array([0.5 * scn.duration_s]), deriv=1)[0])
        offset = self.table.rfi_offset_hz - scn.tones[k].freq_hz * rate
        amp = math.sqrt(snr_tone * 10.0 ** (self.table.rfi_power_db / 10.0))
        return offset, amp, float(rng.uniform(0.0, 1.0))

    def downlink(self, j: int, channels: int, rng: np.random.Generator) -> Downlink:
        """Station ``j``'s downlink, losing and corrupting frames as the table says.

        Parameters
        ----------
        j : int
            Station index.
        channels : int
            Number of tone channels (one counter set each).
        rng : numpy.random.Generator
            The station's fault stream, drawn from frame by frame.

        Returns
        -------
        Downlink
            With ``frame_drop_probability`` and ``frame_corrupt_probability`` at the
            faulty station, 0 and 0 (a perfect link) elsewhere.
        """
        hit = self.hits(j)
        return Downlink(self.table.frame_drop_probability if hit else 0.0,
                        self.table.frame_corrupt_probability if hit else 0.0, rng, channels)


class Downlink:
    """Frames between the onboard buffer and the ground.

    Each frame is lost with probability ``drop_p``, else gets one flipped bit (uniform over
    the frame) with probability ``flip_p``; per-channel counters of both go into the
    recordings' counters.

    Parameters
    ----------
    drop_p, flip_p : float
        Loss and corruption probabilities per frame.
    rng : numpy.random.Generator
        The draws (none taken for a probability of 0).
    channels : int
        Number of channels, for the counters.

    Attributes
    ----------
    counters : list of dict
        Per channel: ``frames_dropped_on_link``, ``frames_corrupted_on_link``.
    """

    def __init__(self, drop_p: float, flip_p: float, rng: np.random.Generator, channels: int):
        self.drop_p, self.flip_p, self.rng = drop_p, flip_p, rng
        self.counters = [{"frames_dropped_on_link": 0, "frames_corrupted_on_link": 0}
                         for _ in range(channels)]

    def send(self, k: int, raw: bytes) -> bytes | None:
        """What the ground receives of channel ``k``'s frame ``raw``.

        Parameters
        ----------
        k : int
            Channel (tone) index.
        raw : bytes
            The frame as sent.

        Returns
        -------
        bytes or None
            None where the frame is lost; otherwise the frame, with one bit flipped where
            it is corrupted (bit ``b`` uniform over ``8 len(raw)``: byte ``b // 8``, bit
            ``b % 8``).

        Notes
        -----
        Draws, in order: one uniform for the loss (if ``drop_p``), then, for a frame not
        lost, one for the corruption (if ``flip_p``) and, if corrupted, one integer for
        the bit.
        """
        if self.drop_p and self.rng.random() < self.drop_p:
            self.counters[k]["frames_dropped_on_link"] += 1
            return None
        if self.flip_p and self.rng.random() < self.flip_p:
            self.counters[k]["frames_corrupted_on_link"] += 1
            b = bytearray(raw)
            bit = int(self.rng.integers(0, 8 * len(b)))
            b[bit // 8] ^= 1 << (bit % 8)
            raw = bytes(b)
        return raw
