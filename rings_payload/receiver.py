"""Receiver models as the rest of the project sees them, and the NCO models the ground
removes.

Two receivers produce recordings of the same form:

* ``firmware`` — the bit-exact fixed-point chain of :mod:`firmware_model` run at the ADC
  rate (:mod:`rings_payload.payload` drives it); its NCO is the integer accumulator, logged
  as its FTW schedule (:class:`IntegerNcoModel`).
* ``fast`` — :class:`FastReceiver` below: channel-rate synthesis for Monte Carlo work, with
  the firmware's statistics: the ADC's quantisation loss (the correlation efficiency
  ``eta`` of its quantiser, :func:`firmware_model.adc.efficiency`) as extra white noise, the
  same output AGC level and requantiser.  Its NCO is a float quadratic (:class:`NcoModel`).
  The emulator (:func:`rings_payload.session._fast_channel`) synthesises the tone at the
  input rate already mixed with the NCO (one anchored recursion,
  :func:`rings_payload.signal.sky.add_tones` with ``lo``), integrates and dumps it, and draws
  the thermal noise at the output rate with the variance the dump leaves: circular white
  noise turned by a known phase and summed over ``D`` samples is circular white noise of
  ``D`` times the variance, so the statistics are those of mixing and dumping the noise
  (the path :meth:`FastReceiver.process` still takes for an RFI carrier).

:func:`nco_from_meta` gives the ground either model from ``rings:nco``; both offer
``cycles(T)``, the phase the receiver removed at station times ``T``, and ``breaks_s(T0, T1)``,
where its piecewise model starts a new piece.

Stages and conventions
----------------------
* Sample times: output sample ``m`` is stamped ``T_m = t0 + m / f_s``; it integrates the
  ``D`` input samples at ``T_m + (i - (D - 1)/2) / (D f_s)``, ``i = 0..D-1`` (centred).
* NCO: phase-continuous, piecewise quadratic in cycles.  Segment ``i`` starts at
  ``T_i = t0 + i U``::

      psi(T) = p0[i] + p1[i] u + p2[i] u^2,   u = T - T_i,   recorded = input * exp(-2j pi psi)

  following the predicted sky phase ``-f dtau_pred(T)``: ``p2`` is half its second derivative
  at the segment centre, ``p1`` makes the segment's phase increment equal to the predicted
  one, and ``p0[i+1] = frac(psi_i(T_{i+1}))``.  The model is logged exactly (float64
  coefficients) so the ground removes the very phase that was applied.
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
from numba import njit

from firmware_model.nco import NcoSchedule
from firmware_model.requant import requantise
from rings_payload.geometry.delaypoly import DelayPolynomial
from rings_payload.numerics.splitphase import frac_product_array

DATATYPE_BITS = {"ci16_le": 16, "ci8": 8, "cf32_le": None}


@dataclass
class NcoModel:
    """The logged NCO model (what ``rings:nco`` carries)."""

    t0_s: float
    update_s: float
    p0_cycles: np.ndarray
    p1_hz: np.ndarray
    p2_hz_per_s: np.ndarray

    def breaks_s(self, t0_s: float, t1_s: float) -> np.ndarray:
        """Station times inside ``(t0_s, t1_s)`` where the next quadratic starts (its
        frequency slope may jump there)."""
        i = np.arange(math.floor((t0_s - self.t0_s) / self.update_s) + 1,
                      math.ceil((t1_s - self.t0_s) / self.update_s))
        return self.t0_s + i[(i > 0) & (i < len(self.p0_cycles))] * self.update_s

    def cycles(self, t_s: np.ndarray) -> np.ndarray:
        """``frac(psi(t))`` for station times ``t_s``."""
        t = np.ascontiguousarray(np.atleast_1d(t_s), dtype=float)
        out = np.empty(t.size)
        _nco_cycles(t, self.t0_s, self.update_s, self.p0_cycles, self.p1_hz, self.p2_hz_per_s, out)
        return out

    def to_meta(self) -> dict:
        return {
            "model": "phase-continuous piecewise quadratic, cycles",
            "convention": "recorded = input * exp(-2j*pi*psi(T)); psi = p0 + p1 u + p2 u^2, "
                          "u = T - (t0_s + i*update_s), i = floor((T - t0_s)/update_s)",
            "t0_s": self.t0_s, "update_s": self.update_s,
            "p0_cycles": self.p0_cycles.tolist(), "p1_hz": self.p1_hz.tolist(),
            "p2_hz_per_s": self.p2_hz_per_s.tolist(),
        }

    @classmethod
    def from_meta(cls, d: dict) -> NcoModel:
        return cls(float(d["t0_s"]), float(d["update_s"]),
                   *(np.asarray(d[k], dtype=float) for k in ("p0_cycles", "p1_hz", "p2_hz_per_s")))

    @classmethod
    def from_predicts(cls, freq_hz: float, predict: DelayPolynomial, t0_s: float,
                      update_s: float, duration_s: float) -> NcoModel:
        n = max(1, math.ceil(duration_s / update_s - 1e-9)) + 1
        t_i = t0_s + np.arange(n + 1) * update_s
        tau = predict(t_i)
        p2 = -freq_hz * predict(t_i[:-1] + 0.5 * update_s, deriv=2) / 2.0
        dpsi = -freq_hz * np.diff(tau)
        p1 = dpsi / update_s - p2 * update_s
        p0 = np.empty(n)
        p0[0] = (-predict.cycles(freq_hz, t_i[:1])[0]) % 1.0
        for i in range(n - 1):
            v = p0[i] + p1[i] * update_s + p2[i] * update_s**2
            p0[i + 1] = v - math.floor(v)
        return cls(float(t0_s), float(update_s), p0, p1, p2)


@dataclass
class IntegerNcoModel:
    """The firmware's NCO as the ground reconstructs it from ``rings:nco``: the integer
    accumulator phase at ADC sample position ``n = (T - t_adc0_s) f_adc`` minus the IF the
    fixed LO left, so that ``recorded = input * exp(-2j pi psi(T))`` as for
    :class:`NcoModel`::

        psi(T) = acc(n) / 2^W - f_IF T
    """

    schedule: NcoSchedule
    adc_rate_hz: float
    t_adc0_s: float
    if_hz: float

    def breaks_s(self, t0_s: float, t1_s: float) -> np.ndarray:
        """Station times inside ``(t0_s, t1_s)`` where the next FTW interval starts (its
        frequency and ramp change there)."""
        L = self.schedule.interval_samples
        n0, n1 = ((t - self.t_adc0_s) * self.adc_rate_hz for t in (t0_s, t1_s))
        i = np.arange(math.floor(n0 / L) + 1, math.ceil(n1 / L))
        return self.t_adc0_s + i[(i > 0) & (i < len(self.schedule.f0))] * L / self.adc_rate_hz

    def cycles(self, t_s: np.ndarray) -> np.ndarray:
        t = np.ascontiguousarray(np.atleast_1d(t_s), dtype=float)
        n = (t - self.t_adc0_s) * self.adc_rate_hz
        acc = self.schedule.cycles_at(n)
        ifc = (self.if_hz * self.t_adc0_s) % 1.0 + frac_product_array(
            self.if_hz / self.adc_rate_hz, n)
        c = acc - ifc
        return c - np.floor(c)

    def to_meta(self) -> dict:
        return {"model": "integer", "convention":
                "recorded = input * exp(-2j*pi*psi(T)); psi = acc(n)/2^W - if_hz*T, "
                "n = (T - t_adc0_s)*adc_rate_hz; acc from the FTW schedule "
                "(firmware_model/README.md, NCO)",
                "adc_rate_hz": self.adc_rate_hz, "t_adc0_s": self.t_adc0_s,
                "if_hz": self.if_hz, **self.schedule.to_meta()}

    @classmethod
    def from_meta(cls, d: dict) -> IntegerNcoModel:
        return cls(NcoSchedule.from_meta(d), float(d["adc_rate_hz"]), float(d["t_adc0_s"]),
                   float(d["if_hz"]))


def nco_from_meta(d: dict) -> NcoModel | IntegerNcoModel:
    """The NCO model a recording declares (``rings:nco``)."""
    if d.get("model") == "integer":
        return IntegerNcoModel.from_meta(d)
    return NcoModel.from_meta(d)


@njit(cache=True)
def _nco_cycles(t, t0, upd, p0, p1, p2, out):
    last = p0.size - 1
    for n in range(t.size):
        i = int(math.floor((t[n] - t0) / upd))
        i = min(max(i, 0), last)
        u = t[n] - (t0 + i * upd)
        c = p0[i] + (p1[i] + p2[i] * u) * u
        out[n] = c - math.floor(c)


@njit(cache=True)
def _mix_dump(x, psi_cycles, dec, out):
    for m in range(out.size):
        acc = 0.0 + 0.0j
        for i in range(dec):
            n = m * dec + i
            ph = -2.0 * math.pi * psi_cycles[n]
            acc += x[n] * complex(math.cos(ph), math.sin(ph))
        out[m] = acc / dec


@dataclass
class FastReceiver:
    """One tone channel of the fast receiver (see module docstring)."""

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
        return self.channel_rate_hz * self.decimation

    def input_times(self, m0: int, count: int) -> np.ndarray:
        """Station times of the input samples feeding output samples ``m0 .. m0+count-1``."""
        n = np.arange(m0 * self.decimation, (m0 + count) * self.decimation, dtype=float)
        return self.t0_s + (n - 0.5 * (self.decimation - 1)) / self.input_rate_hz

    def output_times(self, m0: int, count: int) -> np.ndarray:
        return self.t0_s + np.arange(m0, m0 + count, dtype=float) / self.channel_rate_hz

    def process(self, sky: np.ndarray, t_in: np.ndarray) -> np.ndarray:
        """Mix, decimate and requantise one block of input samples (at station times
        ``t_in``); returns what the recording stores."""
        out = np.empty(sky.size // self.decimation, dtype=np.complex128)
        _mix_dump(np.ascontiguousarray(sky, dtype=np.complex128), self.nco.cycles(t_in),
                  self.decimation, out)
        return self.record(out)

    def record(self, out: np.ndarray) -> np.ndarray:
        """Requantise channel-rate samples (already mixed and decimated)."""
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
        return {
            "model": "fast",
            "description": "channel-rate synthesis: NCO, integrate-and-dump decimator, ADC loss "
                           "as white noise, requantiser",
            "adc_efficiency": self.adc_efficiency, "noise_variance_ratio": 1.0,
            "input_rate_hz": self.input_rate_hz, "decimation": self.decimation,
            "output_bits": DATATYPE_BITS[self.datatype] or 32,
            "scale_counts_per_unit": self.scale, "agc_rms_fraction": self.agc_rms_fraction,
            "sample_time_convention": "sample m at t0_s + m/sample_rate, centre of its "
                                      "integration window",
            "counters": dict(self.counters),
        }
