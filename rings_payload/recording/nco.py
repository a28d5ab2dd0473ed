"""The NCO models a recording declares (``rings:nco``): the phase the receiver removed, which
the ground puts back.

* :class:`IntegerNcoModel` — the firmware receiver's integer phase accumulator, logged as its
  FTW schedule (:class:`firmware_model.nco.NcoSchedule`); the ground replays it exactly.
* :class:`NcoModel` — the fast receiver's float NCO: phase-continuous, piecewise quadratic in
  cycles.  Segment ``i`` starts at ``T_i = t0 + i U``::

      psi(T) = p0[i] + p1[i] u + p2[i] u^2,   u = T - T_i,   recorded = input * exp(-2j pi psi)

  following the predicted sky phase ``-f dtau_pred(T)``: ``p2`` is half its second derivative
  at the segment centre, ``p1`` makes the segment's phase increment equal to the predicted
  one, and ``p0[i+1] = frac(psi_i(T_{i+1}))``.  The model is logged exactly (float64
  coefficients) so the ground removes the very phase that was applied.

:func:`nco_from_meta` gives the ground either model from ``rings:nco``; both offer
``cycles(T)``, the phase the receiver removed at station times ``T`` (cycles, wrapped to
[0, 1)), and ``breaks_s(T0, T1)``, where its piecewise model starts a new piece.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from firmware_model.nco import NcoSchedule
from rings_payload.geometry.delaypoly import DelayPolynomial
from rings_payload.numerics.jit import cached_njit
from rings_payload.numerics.splitphase import frac_product_array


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


@cached_njit
def _nco_cycles(t, t0, upd, p0, p1, p2, out):
    last = p0.size - 1
    for n in range(t.size):
        i = int(math.floor((t[n] - t0) / upd))
        i = min(max(i, 0), last)
        u = t[n] - (t0 + i * upd)
        c = p0[i] + (p1[i] + p2[i] * u) * u
        out[n] = c - math.floor(c)
