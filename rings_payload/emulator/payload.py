"""The emulated payload of one GEO station: sky at the ADC rate -> the bit-exact receiver
(:mod:`firmware_model`) -> frames -> onboard buffer -> downlink -> SigMF recordings.

What happens, per station (all tone channels share one ADC, one timestamp unit and one
buffer, as on the real payload):

1. **Tuning.**  The first LO is fixed for the session at ``lo_freq_hz`` (or, when 0, the
   tones' mean sky frequency shifted by the predicted Doppler at mid-session, rounded to
   ``lo_step_hz``); tone ``k`` lands at ``f_IF,k = f_k - f_LO``.  Each channel's NCO follows
   ``f_IF,k - f_k d(dtau_pred)/dT`` from the ground's predicts, one polynomial per
   ``nco_update_s`` (:class:`firmware_model.nco.NcoSchedule`).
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
5. **Frames.**  Each channel's output is cut into frames; the station's buffer drops frames
   when the downlink cannot keep up; the ground's deframer checks each frame and starts a new
   SigMF capture (``core:global_index`` jumps) with an annotation where frames are missing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from firmware_model.adc import AdcConfig, efficiency
from firmware_model.buffer import OnboardBuffer
from firmware_model.cic import CicConfig
from firmware_model.fir import FirConfig
from firmware_model.framer import Frame, FrameError, Framer
from firmware_model.nco import NcoConfig, NcoSchedule
from firmware_model.receiver import OUTPUT_BITS, FirmwareConfig, StationReceiver, settle_gain
from firmware_model.requant import GAIN_FRAC_BITS
from firmware_model.timestamp import TimestampConfig, latch
from rings_payload.errors import ScenarioError
from rings_payload.geometry.timebase import format_utc
from rings_payload.numerics.splitphase import frac_product_array
from rings_payload.receiver import IntegerNcoModel
from rings_payload.recording.sigmf_io import RecordingWriter
from rings_payload.scenario import fault_station_index
from rings_payload.signal.linkbudget import undb
from rings_payload.signal.sky import SkyTone, add_thermal_noise, add_tones

COUNTER_LEAD_S = 60.0  # the counter was started this long before the first 1PPS comparison


def telemetry(scn, k: int) -> dict:
    """SkyTone arguments of tone ``k``'s telemetry (none unless ``modulation = pm-bpsk``);
    the data stream is the transmitter's, the same at both stations."""
    t = scn.tones[k]
    if t.modulation != "pm-bpsk":
        return {}
    return {"mod_index_rad": t.mod_index_rad, "symbol_rate_hz": t.symbol_rate_hz,
            "symbol_seed": (scn.seed * 1_000_003 + k) % (1 << 62)}


def sky_components(scn, k: int, delay, amplitude: float,
                   phase_rad: float) -> tuple[list[SkyTone], list[float]]:
    """What a station (through its light-time model ``delay``) receives of tone ``k``, as
    :class:`~rings_payload.signal.sky.SkyTone` components and their offsets from the tone's
    frequency (Hz).  A carrier (plain or with telemetry) is one component.  A noise source
    (``modulation = "noise"``, quasar-like) is ``noise_lines`` lines of equal power at
    frequencies uniform over ``noise_bandwidth_hz`` about the tone and with uniform random
    phases, drawn from the scenario's seed and the tone's index: the same emission at both
    stations, each delayed by its own light time; by the central limit theorem a
    Gaussian, noise-like signal with a flat band (its lines do not fall on a grid, so its
    autocorrelation has no repeat within a session)."""
    t = scn.tones[k]
    y = scn.target["frac_freq_offset"]
    if t.modulation != "noise":
        return [SkyTone(t.freq_hz, delay, amplitude, y, phase_rad, **telemetry(scn, k))], [0.0]
    rng = np.random.default_rng(np.random.SeedSequence(scn.seed, spawn_key=(0x9A5A, k)))
    off = (rng.random(t.noise_lines) - 0.5) * t.noise_bandwidth_hz
    ph = rng.random(t.noise_lines) * 2 * np.pi
    a = amplitude / math.sqrt(t.noise_lines)
    return ([SkyTone(t.freq_hz + float(o), delay, a, y, phase_rad + float(p))
             for o, p in zip(off, ph, strict=True)], [float(o) for o in off])


def rfi_offset_hz(model, j: int, k: int) -> float:
    """Where the ``[faults]`` interferer sits relative to tone ``k``'s nominal frequency in
    the station's frame: ``rfi_offset_hz`` from the tone as received at mid-session (the
    interferer itself has no Doppler)."""
    scn = model.scenario
    rate = float(model.predicts[j](np.array([0.5 * scn.duration_s]), deriv=1)[0])
    return scn.faults["rfi_offset_hz"] - scn.tones[k].freq_hz * rate


@njit(cache=True)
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


def firmware_config(rx: dict) -> FirmwareConfig:
    """The firmware configuration a scenario's ``[receiver]`` table describes."""
    return FirmwareConfig(
        adc=AdcConfig(rx["adc_bits"], rx["adc_encoding"], rx["adc_mode"], rx["adc_rms_fraction"]),
        nco=NcoConfig(rx["nco_acc_bits"], rx["nco_lut_addr_bits"], rx["nco_lut_amp_bits"],
                      rx["nco_update_samples"]),
        cic=CicConfig(rx["cic_order"], rx["cic_ratio"], rx["cic_delay"]),
        fir=FirConfig(rx["fir_taps"], rx["fir_decimation"], rx["fir_coef_bits"],
                      rx["fir_pass_fraction"]),
        output_bits=OUTPUT_BITS.get(rx["output_datatype"], 16),
        output_rms_fraction=rx["agc_rms_fraction"],
        timestamp=TimestampConfig(rx["timestamp_frac_bits"]),
    )


@dataclass
class StationPlan:
    config: FirmwareConfig
    adc_rate_hz: float
    lo_freq_hz: float
    if_hz: list[float]
    t_adc0_s: float
    n_adc: int
    n_out: int
    schedules: list[NcoSchedule]


def plan_station(model, j: int) -> StationPlan:
    """Tuning, timing and NCO schedules of station ``j`` (see module docstring)."""
    scn = model.scenario
    rx = scn.receiver
    cfg = firmware_config(rx)
    fs_ch = rx["channel_rate_hz"]
    D = cfg.decimation
    fs = fs_ch * D
    T = scn.duration_s
    n_out = int(round(T * fs_ch))
    pred = model.predicts[j]
    freqs = np.array([t.freq_hz for t in scn.tones])
    rate_mid = float(pred(np.array([0.5 * T]), deriv=1)[0])
    lo = rx["lo_freq_hz"]
    if lo == 0.0:
        step = rx["lo_step_hz"]
        lo = round(float(np.mean(freqs)) * (1.0 - rate_mid) / step) * step
    if_hz = [float(f - lo) for f in freqs]
    k0 = cfg.first_output
    t0 = -((k0 * D + cfg.centre_offset_samples) / fs)
    n_adc = (k0 + n_out) * D
    interval = int(round(rx["nco_update_s"] * fs))
    n_int = -(-n_adc // interval) + 1
    t_chk = np.linspace(t0, t0 + n_adc / fs, 9)
    rates = pred(t_chk, deriv=1)
    edge = 0.5 * fs - 0.5 * fs_ch  # the channel must fit inside the ADC band
    schedules = []
    for k, tone in enumerate(scn.tones):
        f_nco = if_hz[k] - tone.freq_hz * rates
        if np.max(np.abs(f_nco)) > edge:
            raise ScenarioError(
                f"{scn.source}: tone {tone.name!r} at station {scn.stations[j].id} sits at "
                f"{np.max(np.abs(f_nco)):.0f} Hz from the LO ({lo:.0f} Hz) during the session; "
                f"accepted: within +/-{edge:.0f} Hz (half the ADC rate {fs:g} Hz less half a "
                "channel) -- raise [receiver].cic_ratio or set lo_freq_hz")
        f, fk = tone.freq_hz, if_hz[k]

        def freq_at(n, f=f, fk=fk):
            return fk - f * pred(t0 + np.asarray(n, dtype=float) / fs, deriv=1)

        # start the NCO on the predicted phase: acc/2^W - f_IF T = -f dtau_pred(T) at T_0
        ph0 = (fk * t0 - float(pred.cycles(f, np.array([t0]))[0])) % 1.0
        schedules.append(NcoSchedule.from_frequency(cfg.nco, freq_at, fs, interval, n_int, ph0))
    return StationPlan(cfg, fs, float(lo), if_hz, t0, n_adc, n_out, schedules)


class _ChannelSink:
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


def run_station(model, j: int, writers: list[RecordingWriter], progress=None) -> dict:
    """Emulate station ``j``'s payload into ``writers`` (one per tone); returns what the
    metadata needs: per channel the receiver and NCO descriptions, captures, annotations,
    and the station's 1PPS latches."""
    scn = model.scenario
    rx = scn.receiver
    plan = plan_station(model, j)
    cfg, fs, D = plan.config, plan.adc_rate_hz, plan.config.decimation
    fs_ch = rx["channel_rate_hz"]
    thermal = bool(scn.noise["thermal"])
    snr = [undb(model.budgets[j][k].snr_per_sample_db) for k in range(len(scn.tones))]
    tones = list(scn.tones)
    comps, comp_if = [], []  # every sky component of every tone, and its IF
    for k in range(len(tones)):
        c, off = sky_components(scn, k, model.delay_true[j], math.sqrt(snr[k]),
                                model.tx_phase_rad[k])
        comps += c
        comp_if += [plan.if_hz[k] + o for o in off]
    rng = model.noise_rng(j, 0)
    clock = model.clocks[j]
    sigma = math.sqrt(0.5 * ((D if thermal else 0.0) + sum(snr)))
    adc_gain = cfg.adc.gain_for(sigma) if sigma > 0 else 1.0
    fl = scn.faults
    faulty = j == fault_station_index(scn)
    frng = np.random.default_rng(np.random.SeedSequence(fl["seed"], spawn_key=(j,)))
    if faulty and fl["agc_misgain_db"]:  # the AGC settled at the wrong level
        adc_gain *= 10.0 ** (fl["agc_misgain_db"] / 20.0)
    rfi = None
    if faulty and fl["rfi_tone"]:  # a fixed-frequency carrier near a tone (station frame)
        k_rfi = [t.name for t in scn.tones].index(fl["rfi_tone"])
        rfi = (plan.if_hz[k_rfi] + rfi_offset_hz(model, j, k_rfi),
               math.sqrt(snr[k_rfi] * 10.0 ** (fl["rfi_power_db"] / 10.0)),
               float(frng.uniform(0.0, 1.0)))

    def analog(n0: int, count: int) -> np.ndarray:
        out = np.zeros(count, dtype=np.complex128)
        add_tones(out, comps, plan.t_adc0_s, fs, n0, clock, comp_if)
        if rfi is not None:
            f_if, amp, ph0 = rfi
            c = ph0 + frac_product_array(f_if / fs, n0 + np.arange(count, dtype=float))
            out += amp * np.exp(2j * np.pi * c)
        if thermal:
            add_thermal_noise(out, rng, float(D))
        return out

    block = rx["block_samples"] * D
    settle = min(plan.n_adc, (cfg.first_output + cfg.settle_outputs) * D)
    first = analog(0, min(plan.n_adc, max(block, settle)))
    probe = StationReceiver(cfg, adc_gain, plan.schedules)
    levels = probe.adc(first[:settle])
    gains = [settle_gain(cfg, s, probe.taps_int, levels) for s in plan.schedules]
    rcv = StationReceiver(cfg, adc_gain, plan.schedules, gains)
    bits = cfg.output_bits
    framers = [Framer(j, k, rx["frame_samples"], fs_ch, bits) for k in range(len(tones))]
    bps = rx["downlink_bps"]
    buf = OnboardBuffer(rx["buffer_bytes"], math.inf if bps == 0 else bps / 8.0,
                        rx["drop_policy"])
    sinks = [None if w is None else _ChannelSink(w, rx["frame_samples"], fs_ch, scn.epoch,
                                                 t.freq_hz)
             for w, t in zip(writers, scn.tones, strict=True)]

    drop_p = fl["frame_drop_probability"] if faulty else 0.0
    flip_p = fl["frame_corrupt_probability"] if faulty else 0.0
    link = [{"frames_dropped_on_link": 0, "frames_corrupted_on_link": 0} for _ in tones]

    def deliver(items):
        for k, raw in items:
            if sinks[k] is None:  # a channel the payload does not deliver (fault)
                continue
            if drop_p and frng.random() < drop_p:
                link[k]["frames_dropped_on_link"] += 1
                continue
            if flip_p and frng.random() < flip_p:
                link[k]["frames_corrupted_on_link"] += 1
                b = bytearray(raw)
                bit = int(frng.integers(0, 8 * len(b)))
                b[bit // 8] ^= 1 << (bit % 8)
                raw = bytes(b)
            sinks[k].take(raw)

    # ADC saturation monitor: components clipped per frame (the frame's ADC window is
    # [(k0 + f F) D + c0 - D/2, +F D)); frames above invalid_clip_fraction go out invalid
    F = rx["frame_samples"]
    w0 = cfg.first_output * D + cfg.centre_offset_samples - 0.5 * D
    clipped: dict[int, int] = {}
    limit = rx["invalid_clip_fraction"] * 2 * F * D

    def monitor(n0: int, x: np.ndarray) -> None:
        counts = np.zeros(x.size // (F * D) + 2, dtype=np.int64)
        f_lo = _clipped_per_window(x, adc_gain, n0, w0, float(F * D), counts)
        for i in np.flatnonzero(counts):
            clipped[f_lo + int(i)] = clipped.get(f_lo + int(i), 0) + int(counts[i])

    n0, chunk = 0, first
    while chunk is not None:
        adc_clipped = int(rcv.adc.clipped[0])
        outs = rcv.process(chunk)
        if rcv.adc.clipped[0] > adc_clipped:  # the ADC clipped in this block: per frame
            monitor(n0, chunk)
        frames = []  # every channel's frames of this block, in the order they complete
        for k, o in enumerate(outs):
            for g, fr in framers[k].push(o):
                if clipped.get(g // F, 0) > limit:
                    fr.header["invalid"] = 1
                frames.append(((g + F - 1) / fs_ch, k, fr))
        frames.sort(key=lambda e: (e[0], e[1]))
        for t_done, k, fr in frames:
            raw = fr.to_bytes()
            deliver(buf.push(len(raw), (k, raw), t_done))
        done = n0 + chunk.size
        if progress:
            progress(chunk.size // D)
        n0 = done
        chunk = analog(n0, min(block, plan.n_adc - n0)) if n0 < plan.n_adc else None
    deliver(buf.flush())
    for sink, fr in zip(sinks, framers, strict=True):
        if sink is not None:
            sink.finish(fr.sequence)
    taps = probe.taps_int
    kappa = cfg.noise_variance_ratio(taps)
    counters = rcv.counters()
    result = {"plan": plan, "channels": [],
              "latches": latches_for(model, j, plan.adc_rate_hz, plan.t_adc0_s)}
    for k in range(len(scn.tones)):
        if sinks[k] is None:
            result["channels"].append(None)
            continue
        # small-signal gain (counts per unit of analog amplitude): ADC levels, LUT peak, CIC
        # gain after its shift, FIR (unit DC gain), requantiser gain word Q.16
        out_scale = (cfg.adc.level_per_unit * adc_gain * cfg.nco.peak * cfg.cic.gain
                     * gains[k] / 2.0 ** GAIN_FRAC_BITS)
        rmeta = {
            "model": "firmware",
            "description": "bit-exact fixed-point chain: ADC, NCO x mixer, CIC, FIR, "
                           "requantiser (firmware_model/README.md)",
            "input_rate_hz": fs, "decimation": D, "output_bits": bits,
            "lo_freq_hz": plan.lo_freq_hz, "if_hz": plan.if_hz[k],
            "adc_gain": adc_gain, "output_gain_word": int(gains[k]),
            "adc_efficiency": efficiency(cfg.adc),
            "scale_counts_per_unit": out_scale, "agc_rms_fraction": rx["agc_rms_fraction"],
            "noise_variance_ratio": kappa,
            "sample_time_convention": "sample m at start_s + (global_index - first "
                                      "global_index)/sample_rate: the centre of its impulse "
                                      "response (firmware_model/README.md, timing)",
            "firmware": cfg.to_meta(taps),
            "counters": {"samples": sinks[k].w.samples_written,
                         "adc_clipped_components": counters["adc_clipped"],
                         **counters["channels"][k], "frames_lost": sinks[k].frames_lost,
                         "frames_corrupt": sinks[k].frames_corrupt,
                         "frames_invalid": sinks[k].frames_invalid, **link[k],
                         "buffer": dict(buf.counters)},
        }
        nco = IntegerNcoModel(plan.schedules[k], fs, plan.t_adc0_s, plan.if_hz[k])
        result["channels"].append({"receiver": rmeta, "nco": nco.to_meta(),
                                   "captures": sinks[k].captures,
                                   "annotations": sinks[k].annotations})
    return result


def latches_for(model, j: int, counter_rate_hz: float, t0_s: float) -> dict | None:
    """The 1PPS latches of station ``j``'s timestamp unit (None without GNSS comparisons):
    the counter runs at ``counter_rate_hz`` (the ADC rate) with station time ``t0_s`` at
    the counter value ``counter_at_t0``."""
    pps = model.pps[j]
    if pps is None:
        return None
    k_s, offset_s = pps
    frac_bits = model.scenario.receiver["timestamp_frac_bits"]
    margin = model.scenario.clock["pps_margin_s"]
    c0 = int(round((margin + COUNTER_LEAD_S) * counter_rate_hz))
    tsc = TimestampConfig(frac_bits, c0)
    words = latch(tsc, k_s + offset_s, t0_s, counter_rate_hz)
    return {"latch": words, "frac_bits": frac_bits, "counter_at_t0": c0,
            "t0_s": t0_s, "counter_rate_hz": counter_rate_hz,
            "quantisation_rms_s": tsc.quantisation_rms_s(counter_rate_hz)}
