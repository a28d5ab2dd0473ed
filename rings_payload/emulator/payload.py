"""The emulated payload of one GEO station: sky at the ADC rate -> the bit-exact receiver
(:mod:`firmware_model`) -> frames -> onboard buffer -> downlink -> SigMF recordings.

What happens, per station (all tone channels share one ADC, one timestamp unit and one
buffer, as on the real payload):

1. **Tuning.**  The first LO, each tone's IF and each channel's NCO schedule
   (:mod:`.plan`).
2. **Sky.**  ADC sample ``n`` is taken at station time ``T_n = T_0 + n / f_adc`` (the clock
   drives the ADC), i.e. true time ``T_n - x(T_n)``; it carries every tone (paper eqs. 6-9,
   :mod:`rings_payload.signal.sky`) at its IF, plus thermal noise of variance ``f_adc / f_ch``
   per sample in units where the tone amplitude is ``sqrt(SNR_k)`` (SNR per channel sample).
   ``T_0`` puts recorded sample ``m`` at ``m / f_ch`` (firmware_model.receiver: timing).
3. **AGC.**  The analog AGC sets the ADC input RMS from the known analog level; each
   channel's output AGC measures its FIR output over the scan's first ``settle_outputs``
   channel samples and holds its gain word from the first recorded sample on.
4. **Timestamps.**  The 64-bit counter is latched at every GNSS 1PPS edge (edge at station
   time ``k + x(k) + e_k``); the latches go into ``rings:time.gnss_1pps``.
5. **Frames.**  Each channel's output is cut into frames; the ADC clip monitor flags a frame
   invalid whose ADC window clipped too often; the station's buffer drops frames when the
   downlink cannot keep up; the downlink loses or corrupts frames as the faults say
   (:mod:`.faults`); the ground's deframer (:mod:`.deframer`) checks each frame and starts a
   new SigMF capture (``core:global_index`` jumps) with an annotation where frames are
   missing.
"""

from __future__ import annotations

import math

import numpy as np

from firmware_model.adc import efficiency
from firmware_model.buffer import OnboardBuffer
from firmware_model.framer import Framer
from firmware_model.receiver import StationReceiver, settle_gain
from firmware_model.requant import GAIN_FRAC_BITS
from rings_payload.emulator.analog import input_rms, station_input
from rings_payload.emulator.deframer import ChannelSink
from rings_payload.emulator.metadata import latches_for
from rings_payload.emulator.plan import StationPlan, plan_station
from rings_payload.numerics.jit import cached_njit
from rings_payload.recording.nco import IntegerNcoModel
from rings_payload.recording.writer import RecordingWriter
from rings_payload.signal.linkbudget import undb


@cached_njit
def _clipped_per_window(x, gain, n0, w0, width, counts):
    """Components of ``x`` (ADC samples ``n0 ..``) that the ADC clips (``x gain >= 1`` or
    ``< -1``: ``quantise_one``'s test, since ``x gain 2^(N-1)`` scales exactly), summed per
    window ``floor((n - w0) / width)`` into ``counts`` (index relative to the block's first
    window); one branch-free sum per window."""
    f_lo = math.floor((n0 - w0) / width)
    xf = x.view(np.float64)
    f = f_lo
    a = 0
    while a < x.size:
        b = min(x.size, int(math.ceil((f + 1) * width + w0)) - n0)  # window f ends before b
        c = 0
        for i in range(2 * a, 2 * b):
            v = xf[i] * gain
            c += (v >= 1.0) | (v < -1.0)
        counts[f - f_lo] += c
        a, f = b, f + 1
    return f_lo


class ClipMonitor:
    """ADC saturation monitor: components clipped per frame.  Frame ``f``'s ADC window is
    ``[(k0 + f F) D + c0 - D/2, +F D)`` (``k0`` the first output, ``c0`` the filter's centre
    offset); a frame above ``invalid_clip_fraction`` of its ``2 F D`` components goes out
    flagged invalid.

    Parameters
    ----------
    plan : StationPlan
        The station's timing (first output, filters' centre offset, decimation ``D``).
    adc_gain : float
        The input AGC's gain: a component clips where ``x adc_gain`` leaves [-1, 1).
    frame_samples : int
        ``F``, channel samples per frame.
    invalid_clip_fraction : float
        The fraction of a frame's ADC components above which it is flagged invalid.

    Attributes
    ----------
    clipped : dict
        Frame number -> clipped components counted so far (frames without any absent).
    """

    def __init__(self, plan: StationPlan, adc_gain: float, frame_samples: int,
                 invalid_clip_fraction: float):
        cfg, D = plan.config, plan.config.decimation
        self.F, self.D, self.gain = frame_samples, D, adc_gain
        self.w0 = cfg.first_output * D + cfg.centre_offset_samples - 0.5 * D
        self.clipped: dict[int, int] = {}
        self.limit = invalid_clip_fraction * 2 * frame_samples * D

    def count(self, n0: int, x: np.ndarray) -> None:
        """Count the clipped components of an ADC block per frame.

        Parameters
        ----------
        n0 : int
            ADC index of the block's first sample.
        x : ndarray of complex128
            The block's analog input (before the ADC gain).

        Notes
        -----
        A component clips where ``x adc_gain >= 1`` or ``< -1``; the counts are summed
        per frame window (class docstring) into :attr:`clipped`.
        """
        FD = self.F * self.D
        counts = np.zeros(x.size // FD + 2, dtype=np.int64)
        f_lo = _clipped_per_window(x, self.gain, n0, self.w0, float(FD), counts)
        for i in np.flatnonzero(counts):
            self.clipped[f_lo + int(i)] = self.clipped.get(f_lo + int(i), 0) + int(counts[i])

    def invalid(self, frame: int) -> bool:
        """True where frame ``frame`` clipped more than the limit."""
        return self.clipped.get(frame, 0) > self.limit


def settled_receiver(cfg, adc_gain: float, schedules, x_settle: np.ndarray):
    """The station receiver with its output AGC settled (step 3).

    A probe receiver digitises ``x_settle``, each channel's gain word is settled on its FIR
    output there (:func:`firmware_model.receiver.settle_gain`), and a fresh receiver holds
    those words from the first recorded sample on.

    Parameters
    ----------
    cfg : FirmwareConfig
        The firmware configuration.
    adc_gain : float
        The input AGC's gain (analog units to ADC full scale).
    schedules : list of NcoSchedule
        One NCO schedule per channel.
    x_settle : ndarray of complex128
        The scan's first ``(k0 + settle_outputs) D`` analog input samples (``k0`` the first
        output, ``D`` the decimation), or fewer for a short scan.

    Returns
    -------
    receiver : StationReceiver
        Fresh (nothing processed yet), with the gain words held.
    gain_words : list of int
        Per channel, the requantiser's gain word (Q.16).
    taps_int : ndarray
        The FIR's integer taps.
    """
    probe = StationReceiver(cfg, adc_gain, schedules)
    levels = probe.adc(x_settle)
    gains = [settle_gain(cfg, s, probe.taps_int, levels) for s in schedules]
    return StationReceiver(cfg, adc_gain, schedules, gains), gains, probe.taps_int


def scale_counts_per_unit(cfg, adc_gain: float, gain_word: int) -> float:
    """A channel's small-signal gain, recorded counts per unit of analog amplitude.

    The ``rings:receiver.scale_counts_per_unit`` the ground reads: ADC levels per unit
    times the ADC gain, the LUT peak, the CIC gain after its shift, the FIR (unit DC gain)
    and the requantiser's gain word (Q.16)::

        scale = level_per_unit * adc_gain * lut_peak * cic_gain * G / 2^16

    Parameters
    ----------
    cfg : FirmwareConfig
        The firmware configuration.
    adc_gain : float
        The input AGC's gain.
    gain_word : int
        The channel's requantiser gain word ``G``.

    Returns
    -------
    float
        Counts per analog unit, for a tone inside the passband (quantisation and
        saturation aside).
    """
    return (cfg.adc.level_per_unit * adc_gain * cfg.nco.peak * cfg.cic.gain
            * gain_word / 2.0 ** GAIN_FRAC_BITS)


def run_station(model, j: int, writers: list[RecordingWriter | None], progress=None,
                source=None) -> dict:
    """Emulate station ``j``'s payload into ``writers`` (module docstring, steps 1 to 5).

    Parameters
    ----------
    model : SessionModel
        The session model.
    j : int
        Station index.
    writers : list of RecordingWriter or None
        One per tone; None for a channel the payload does not deliver.
    progress : callable, optional
        Told of the channel samples (ADC samples / ``D``) each block produced.
    source : callable, optional
        ``source(plan)`` gives the ADC's input instead of the synthesis (an object with
        ``block(n0, count)`` as :class:`~.analog.AnalogInput` has): ``rings receive --scenario``
        plays a stimulus file through the same chain.  The fault stream is drawn as without
        it, so the downlink loses the same frames.

    Returns
    -------
    dict
        What the metadata needs: ``plan``; ``channels``, per tone the receiver and NCO
        descriptions (``rings:receiver``, ``rings:nco``), captures and annotations (None for
        an undelivered channel); ``latches``, the station's 1PPS latches.
    """
    scn = model.scenario
    rx = scn.receiver
    plan = plan_station(model, j)
    cfg, D = plan.config, plan.config.decimation
    fs_ch = rx.channel_rate_hz
    snr = [undb(model.budgets[j][k].snr_per_sample_db) for k in range(len(scn.tones))]
    sky, frng = station_input(model, j, plan, snr)
    if source is not None:
        sky = source(plan)
    sigma = input_rms(plan, bool(scn.noise.thermal), snr)
    faults = model.faults
    adc_gain = (cfg.adc.gain_for(sigma) if sigma > 0 else 1.0) * faults.adc_gain_factor(j)

    # AGC (step 3): the output gains settle on the scan's first samples
    block = rx.block_samples * D
    settle = min(plan.n_adc, (cfg.first_output + cfg.settle_outputs) * D)
    first = sky.block(0, min(plan.n_adc, max(block, settle)))
    rcv, gains, taps = settled_receiver(cfg, adc_gain, plan.schedules, first[:settle])

    # frames (step 5): framer -> clip flag -> buffer -> downlink -> deframer
    F = rx.frame_samples
    framers = [Framer(j, k, F, fs_ch, cfg.output_bits) for k in range(len(scn.tones))]
    bps = rx.downlink_bps
    buf = OnboardBuffer(rx.buffer_bytes, math.inf if bps == 0 else bps / 8.0,
                        rx.drop_policy)
    sinks = [None if w is None else ChannelSink(w, F, fs_ch, scn.epoch, t.freq_hz)
             for w, t in zip(writers, scn.tones, strict=True)]
    link = faults.downlink(j, len(scn.tones), frng)
    monitor = ClipMonitor(plan, adc_gain, F, rx.invalid_clip_fraction)

    def deliver(items):
        """Send the buffer's frames ``(k, raw)`` down the link to channel ``k``'s deframer."""
        for k, raw in items:
            if sinks[k] is not None and (got := link.send(k, raw)) is not None:
                sinks[k].take(got)

    n0, chunk = 0, first
    while chunk is not None:
        adc_clipped = int(rcv.adc.clipped[0])
        outs = rcv.process(chunk)
        if rcv.adc.clipped[0] > adc_clipped:  # the ADC clipped in this block: per frame
            monitor.count(n0, chunk)
        frames = []  # every channel's frames of this block, in the order they complete
        for k, o in enumerate(outs):
            for g, fr in framers[k].push(o):
                if monitor.invalid(g // F):
                    fr.header["invalid"] = 1
                frames.append(((g + F - 1) / fs_ch, k, fr))
        frames.sort(key=lambda e: (e[0], e[1]))
        for t_done, k, fr in frames:
            raw = fr.to_bytes()
            deliver(buf.push(len(raw), (k, raw), t_done))
        if progress:
            progress(chunk.size // D)
        n0 += chunk.size
        chunk = sky.block(n0, min(block, plan.n_adc - n0)) if n0 < plan.n_adc else None
    deliver(buf.flush())
    for sink, fr in zip(sinks, framers, strict=True):
        if sink is not None:
            sink.finish(fr.sequence)
    counters = rcv.counters()
    return {"plan": plan, "latches": latches_for(model, j, plan.adc_rate_hz, plan.t_adc0_s),
            "channels": [None if sinks[k] is None else
                         _channel_meta(scn, plan, k, adc_gain, gains[k], taps,
                                       counters, sinks[k], link.counters[k], buf.counters)
                         for k in range(len(scn.tones))]}


def _channel_meta(scn, plan: StationPlan, k: int, adc_gain: float, gain_word: int, taps,
                  counters: dict, sink: ChannelSink, link: dict, buffer: dict) -> dict:
    """``rings:receiver``, ``rings:nco``, captures and annotations of channel ``k``."""
    rx, cfg = scn.receiver, plan.config
    out_scale = scale_counts_per_unit(cfg, adc_gain, gain_word)
    rmeta = {
        "model": "firmware",
        "description": "bit-exact fixed-point chain: ADC, NCO x mixer, CIC, FIR, "
                       "requantiser (firmware_model/README.md)",
        "input_rate_hz": plan.adc_rate_hz, "decimation": cfg.decimation,
        "output_bits": cfg.output_bits,
        "lo_freq_hz": plan.lo_freq_hz, "if_hz": plan.if_hz[k],
        "adc_gain": adc_gain, "output_gain_word": int(gain_word),
        "adc_efficiency": efficiency(cfg.adc),
        "scale_counts_per_unit": out_scale, "agc_rms_fraction": rx.agc_rms_fraction,
        "noise_variance_ratio": cfg.noise_variance_ratio(taps),
        "sample_time_convention": "the sample of global index g at rings:time.start_s + "
                                  "g/sample_rate (g counted from the payload's first "
                                  "sample, delivered or not): the centre of its impulse "
                                  "response (firmware_model/README.md, timing)",
        "firmware": cfg.to_meta(taps),
        "counters": {"samples": sink.w.samples_written,
                     "adc_clipped_components": counters["adc_clipped"],
                     **counters["channels"][k], "frames_lost": sink.frames_lost,
                     "frames_corrupt": sink.frames_corrupt,
                     "frames_invalid": sink.frames_invalid, **link,
                     "buffer": dict(buffer)},
    }
    nco = IntegerNcoModel(plan.schedules[k], plan.adc_rate_hz, plan.t_adc0_s, plan.if_hz[k])
    return {"receiver": rmeta, "nco": nco.to_meta(), "captures": sink.captures,
            "annotations": sink.annotations}
