"""The fast receiver: channel-rate synthesis with the firmware's statistics, for Monte Carlo.

Two receivers produce recordings of the same form:

* ``firmware`` — the bit-exact fixed-point chain of :mod:`firmware_model` run at the ADC
  rate (:mod:`rings_payload.emulator.payload` drives it); its NCO is the integer accumulator, logged
  as its FTW schedule (:class:`~rings_payload.recording.nco.IntegerNcoModel`).
* ``fast`` — :class:`FastReceiver` below: channel-rate synthesis for Monte Carlo work, with
  the firmware's statistics: the ADC's quantisation loss (the correlation efficiency
  ``eta`` of its quantiser, :func:`firmware_model.adc.efficiency`) as extra white noise, the
  same output AGC level and requantiser.  Its NCO is a float quadratic
  (:class:`~rings_payload.recording.nco.NcoModel`).
  The emulator (:func:`fast_channel` below) synthesises the tone at the
  input rate already mixed with the NCO (one anchored recursion,
  :func:`rings_payload.signal.sky.add_tones` with ``lo``), integrates and dumps it, and draws
  the thermal noise at the output rate with the variance the dump leaves: circular white
  noise turned by a known phase and summed over ``D`` samples is circular white noise of
  ``D`` times the variance, so the statistics are those of mixing and dumping the noise
  (the path :meth:`FastReceiver.process` still takes for an RFI carrier).

Stages and conventions
----------------------
* Sample times: output sample ``m`` is stamped ``T_m = t0 + m / f_s``; it integrates the
  ``D`` input samples at ``T_m + (i - (D - 1)/2) / (D f_s)``, ``i = 0..D-1`` (centred).
* NCO: :class:`~rings_payload.recording.nco.NcoModel` (its conventions are there), built
  from the predicts.
* Decimator: integrate-and-dump over ``D`` input samples (a first-order CIC, gain 1/D).
  Its noise bandwidth is exactly ``f_s``, so the per-sample SNR at the output is
  ``S / (N0 f_s)``.
* Requantiser: :mod:`firmware_model.requant`; the AGC is settled on the channel's input power
  (signal plus noise, per output sample) and held for the scan, as VLBI recorders do, so the
  scale does not depend on how the stream is cut into blocks.
* ADC loss: the thermal noise is raised by ``1/eta - 1`` of its variance (noise-dominated
  input: the quantiser's output is ``alpha x + d`` with ``d`` uncorrelated, Bussgang 1952,
  and the tone-to-noise ratio drops by ``eta``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from firmware_model.adc import AdcConfig, efficiency
from firmware_model.requant import requantise
from rings_payload.emulator.components import sky_components
from rings_payload.geometry.timebase import format_utc
from rings_payload.numerics.jit import cached_njit
from rings_payload.recording.nco import NcoModel
from rings_payload.recording.writer import RecordingWriter
from rings_payload.signal.linkbudget import undb
from rings_payload.signal.sky import add_thermal_noise, add_tones

DATATYPE_BITS = {"ci16_le": 16, "ci8": 8, "cf32_le": None}


@cached_njit
def _mix_dump(x, psi_cycles, dec, out):
    """``out[m] = mean_i x[m D + i] exp(-2 pi j psi[m D + i])``, ``i < D``: mix and dump."""
    for m in range(out.size):
        acc = 0.0 + 0.0j
        for i in range(dec):
            n = m * dec + i
            ph = -2.0 * math.pi * psi_cycles[n]
            acc += x[n] * complex(math.cos(ph), math.sin(ph))
        out[m] = acc / dec


@dataclass
class FastReceiver:
    """One tone channel of the fast receiver (see module docstring).

    Parameters
    ----------
    channel_rate_hz : float
        Output sample rate ``f_s``.
    decimation : int
        ``D``, input samples integrated per output sample.
    nco : NcoModel
        The channel's NCO (the phase removed, logged as ``rings:nco``).
    datatype : str
        The recording's ``core:datatype``: ``ci16_le`` or ``ci8`` (requantised), or
        ``cf32_le`` (stored as complex64, no requantiser).
    agc_rms_fraction : float
        The output AGC's target: per-component RMS as a fraction of full scale
        ``2^(b-1) - 1``.
    input_power : float
        Mean ``|x|^2`` per output sample (signal plus noise) the AGC settles on.
    t0_s : float
        Station time of output sample 0.
    adc_efficiency : float
        ``eta`` of the ADC's quantiser, reported in the metadata.
    scale : float, optional
        The requantiser's gain, counts per unit; set at the first :meth:`record` when
        None.
    counters : dict
        ``saturated_components`` and ``samples``, as recorded so far.
    """

    channel_rate_hz: float
    decimation: int
    nco: NcoModel
    datatype: str
    agc_rms_fraction: float
    input_power: float = 1.0  # mean |x|^2 per output sample, what the AGC settles on
    t0_s: float = 0.0
    adc_efficiency: float = 1.0
    scale: float | None = None
    counters: dict = field(default_factory=lambda: {"saturated_components": 0, "samples": 0})

    @property
    def input_rate_hz(self) -> float:
        """``f_s D``, the rate the sky is synthesised at."""
        return self.channel_rate_hz * self.decimation

    def input_times(self, m0: int, count: int) -> np.ndarray:
        """Station times of the input samples feeding output samples ``m0 .. m0+count-1``.

        Parameters
        ----------
        m0 : int
            First output sample.
        count : int
            Number of output samples.

        Returns
        -------
        ndarray of float64
            ``count D`` times ``t0_s + (n - (D - 1) / 2) / (f_s D)``, ``n = m0 D ..
            (m0 + count) D - 1``: the window of output sample ``m`` is centred on
            ``t0_s + m / f_s``.
        """
        n = np.arange(m0 * self.decimation, (m0 + count) * self.decimation, dtype=float)
        return self.t0_s + (n - 0.5 * (self.decimation - 1)) / self.input_rate_hz

    def output_times(self, m0: int, count: int) -> np.ndarray:
        """Station times ``t0_s + m / f_s`` of output samples ``m0 .. m0+count-1``.

        Parameters
        ----------
        m0 : int
            First output sample.
        count : int
            Number of output samples.

        Returns
        -------
        ndarray of float64
        """
        return self.t0_s + np.arange(m0, m0 + count, dtype=float) / self.channel_rate_hz

    def process(self, sky: np.ndarray, t_in: np.ndarray) -> np.ndarray:
        """Mix, decimate and requantise one block of input samples.

        Parameters
        ----------
        sky : ndarray of complex
            Input samples, a whole number ``D`` per output sample (a remainder is ignored).
        t_in : ndarray
            Their station times (:meth:`input_times`), where the NCO phase is evaluated.

        Returns
        -------
        ndarray
            What the recording stores (:meth:`record`) of ``mean_D(sky exp(-2 pi j
            psi(t_in)))``.
        """
        out = np.empty(sky.size // self.decimation, dtype=np.complex128)
        _mix_dump(np.ascontiguousarray(sky, dtype=np.complex128), self.nco.cycles(t_in),
                  self.decimation, out)
        return self.record(out)

    def record(self, out: np.ndarray) -> np.ndarray:
        """Requantise channel-rate samples (already mixed and decimated).

        Parameters
        ----------
        out : ndarray of complex128
            Channel-rate samples, in the units where the tone amplitude is ``sqrt(SNR)``.

        Returns
        -------
        ndarray
            ``cf32_le``: the samples as complex64.  Otherwise the interleaved integer
            components of :func:`firmware_model.requant.requantise` at ``scale``; the first
            call sets ``scale = agc_rms_fraction (2^(b-1) - 1) / sqrt(input_power / 2)``
            and it is held from then on (saturations counted).
        """
        self.counters["samples"] += out.size
        bits = DATATYPE_BITS[self.datatype]
        if bits is None:
            return out.astype(np.complex64)
        if self.scale is None:
            rms = math.sqrt(self.input_power / 2.0)  # per component
            self.scale = self.agc_rms_fraction * (2 ** (bits - 1) - 1) / rms
        q, sat = requantise(out, self.scale, bits)
        self.counters["saturated_components"] += sat
        return q

    def meta(self) -> dict:
        """The ``rings:receiver`` object of the channel (``model = "fast"``, its rates,
        scale, AGC level, ``noise_variance_ratio`` 1 and counters)."""
        return {
            "model": "fast",
            "description": "channel-rate synthesis: NCO, integrate-and-dump decimator, ADC loss "
                           "as white noise, requantiser",
            "adc_efficiency": self.adc_efficiency, "noise_variance_ratio": 1.0,
            "input_rate_hz": self.input_rate_hz, "decimation": self.decimation,
            "output_bits": DATATYPE_BITS[self.datatype] or 32,
            "scale_counts_per_unit": self.scale, "agc_rms_fraction": self.agc_rms_fraction,
            "sample_time_convention": "the sample of global index g at rings:time.start_s "
                                      "+ g/sample_rate (start_s = t0_s): the centre of its "
                                      "integration window",
            "counters": dict(self.counters),
        }


@cached_njit
def _dump(x, dec, out):
    """Integrate and dump: ``out[m]`` is the mean of ``x[m dec .. m dec + dec - 1]``."""
    for m in range(out.size):
        acc = 0.0 + 0.0j
        for i in range(m * dec, m * dec + dec):
            acc += x[i]
        out[m] = acc / dec


def fast_channel(model, j: int, k: int, w: RecordingWriter, progress=None) -> dict:
    """Station ``j``'s channel of tone ``k`` through the fast receiver, into ``w``.

    Parameters
    ----------
    model : SessionModel
        The session model.
    j : int
        Station index.
    k : int
        Tone index.
    w : RecordingWriter
        The channel's writer (samples only; the caller finishes it).
    progress : callable, optional
        Told of the output samples written, per block.

    Returns
    -------
    dict
        ``receiver`` (``rings:receiver``), ``nco`` (``rings:nco``), ``captures`` (one, at
        global index 0) and ``annotations`` (none), as
        :func:`~rings_payload.emulator.payload.run_station` gives per channel.

    Notes
    -----
    ``round(duration_s f_s)`` output samples, from station time 0.  In units where the
    tone's amplitude is ``sqrt(SNR)`` (SNR per sample from the link budget), the thermal
    noise has variance ``1 / eta`` per output sample (the ADC loss, module docstring; 0
    without ``[noise].thermal``), drawn after the dump from the stream
    ``model.noise_rng(j, k)``; the AGC settles on the power ``SNR`` plus that variance.
    The NCO follows the predicts
    (:meth:`~rings_payload.recording.nco.NcoModel.from_predicts`, from station time 0,
    segments of ``nco_update_s``).  With an interferer on this tone
    (``[faults].rfi_*``), everything is synthesised at the input rate with noise of
    variance ``D / eta`` per input sample and mixed and dumped by
    :meth:`FastReceiver.process`.
    """
    scn = model.scenario
    rcv = scn.receiver
    fs, dec, T = rcv.channel_rate_hz, rcv.decimation, scn.duration_s
    n_out = int(round(T * fs))
    block = rcv.block_samples
    tone = scn.tones[k]
    snr = undb(model.budgets[j][k].snr_per_sample_db)
    eta = efficiency(AdcConfig(rcv.adc_bits, rcv.adc_encoding, rcv.adc_mode,
                               rcv.adc_rms_fraction))
    thermal = 1.0 / eta if scn.noise.thermal else 0.0
    nco = NcoModel.from_predicts(tone.freq_hz, model.predicts[j], 0.0, rcv.nco_update_s, T)
    rx = FastReceiver(fs, dec, nco, rcv.output_datatype, rcv.agc_rms_fraction,
                      input_power=snr + thermal, adc_efficiency=eta)
    # components at their offsets from the channel's LO (a noise source's lines), as IFs
    sky, sky_if = sky_components(scn, k, model.delay_of_tone(j, k), math.sqrt(snr),
                                 model.tx_phase_rad[k])
    rng, noise_var = model.noise_rng(j, k), float(dec) * thermal
    t_ref = rx.t0_s - 0.5 * (dec - 1) / rx.input_rate_hz  # input sample n at t_ref + n / f_in
    clock = model.clocks[j]
    faults = model.faults
    rfi = None
    if faults.rfi_tone(j) == tone.name:  # (offset_hz, amplitude, phase_cycles)
        rfi = faults.rfi_carrier(model, j, snr, faults.rng(j))
    for m0 in range(0, n_out, block):
        cnt = min(block, n_out - m0)
        if rfi is None:  # the tone mixed and dumped; the noise drawn after the dump
            x_in = np.zeros(cnt * dec, dtype=np.complex128)
            add_tones(x_in, sky, t_ref, rx.input_rate_hz, m0 * dec, clock, sky_if,
                      lo=nco.cycles)
            out = np.empty(cnt, dtype=np.complex128)
            _dump(x_in, dec, out)
            if noise_var > 0:
                add_thermal_noise(out, rng, thermal)
            w.write(rx.record(out))
        else:  # a fixed-frequency carrier near the tone (station frame), all at input rate
            t_in = rx.input_times(m0, cnt)  # station time
            sky_in = np.zeros(t_in.size, dtype=np.complex128)
            add_tones(sky_in, sky, t_ref, rx.input_rate_hz, m0 * dec, clock, sky_if)
            if noise_var > 0:
                add_thermal_noise(sky_in, rng, noise_var)
            sky_in += rfi[1] * np.exp(2j * np.pi * (rfi[0] * t_in + rfi[2]))
            w.write(rx.process(sky_in, t_in))
        if progress:
            progress(cnt)
    caps = [{"core:sample_start": 0, "core:global_index": 0,
             "core:datetime": format_utc(scn.epoch, rx.t0_s), "core:frequency": tone.freq_hz}]
    return {"receiver": rx.meta(), "nco": nco.to_meta(), "captures": caps, "annotations": []}
