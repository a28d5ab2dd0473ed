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
    """The fast receiver's logged NCO model (what ``rings:nco`` carries for it).

    Attributes
    ----------
    t0_s : float
        Station time where segment 0 starts, s from the epoch.
    update_s : float
        Segment length ``U``, s.
    p0_cycles, p1_hz, p2_hz_per_s : ndarray
        Per segment ``i``: the phase at its start (cycles, in [0, 1)), the frequency and
        the half second derivative of the phase, so that
        ``psi(T) = p0[i] + p1[i] u + p2[i] u^2`` with ``u = T - (t0_s + i U)``.
    """

    t0_s: float
    update_s: float
    p0_cycles: np.ndarray
    p1_hz: np.ndarray
    p2_hz_per_s: np.ndarray

    def breaks_s(self, t0_s: float, t1_s: float) -> np.ndarray:
        """Station times inside ``(t0_s, t1_s)`` where the next quadratic starts.

        Parameters
        ----------
        t0_s, t1_s : float
            The span of station time, s (open at both ends).

        Returns
        -------
        ndarray of float64
            ``t0_s + i update_s`` (the model's ``t0_s``) for the segments ``0 < i <
            len(p0_cycles)`` starting inside the span, ascending.  The phase is continuous
            there; its frequency and frequency slope may jump (each segment matches its
            own predicted increment and curvature).
        """
        i = np.arange(math.floor((t0_s - self.t0_s) / self.update_s) + 1,
                      math.ceil((t1_s - self.t0_s) / self.update_s))
        return self.t0_s + i[(i > 0) & (i < len(self.p0_cycles))] * self.update_s

    def cycles(self, t_s: np.ndarray) -> np.ndarray:
        """The phase the receiver removed at station times ``t_s``, cycles in [0, 1).

        Parameters
        ----------
        t_s : float or array_like
            Station times, s from the epoch.

        Returns
        -------
        ndarray of float64
            ``frac(psi(T))``, one per time (a scalar gives one element).

        Notes
        -----
        Segment ``i = floor((T - t0_s) / update_s)``, clamped to ``[0, len(p0) - 1]``: a
        time before ``t0_s`` or past the last segment extrapolates the first or the last
        quadratic.  With ``u = T - (t0_s + i update_s)`` the phase is evaluated in float64
        as ``p0[i] + (p1[i] + p2[i] u) u`` (Horner form), then wrapped.  The emulator
        applies the phase through this same method, so the ground removes exactly the
        phase that was applied.
        """
        t = np.ascontiguousarray(np.atleast_1d(t_s), dtype=float)
        out = np.empty(t.size)
        _nco_cycles(t, self.t0_s, self.update_s, self.p0_cycles, self.p1_hz, self.p2_hz_per_s, out)
        return out

    def to_meta(self) -> dict:
        """The ``rings:nco`` object of this model (coefficients as JSON lists, exact)."""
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
        """The model of a ``rings:nco`` object written by :meth:`to_meta`.

        Parameters
        ----------
        d : dict
            ``rings:nco`` with ``t0_s``, ``update_s``, ``p0_cycles``, ``p1_hz`` and
            ``p2_hz_per_s``.

        Returns
        -------
        NcoModel

        Raises
        ------
        KeyError, TypeError, ValueError
            A key is missing or a value is not numeric.
        """
        return cls(float(d["t0_s"]), float(d["update_s"]),
                   *(np.asarray(d[k], dtype=float) for k in ("p0_cycles", "p1_hz", "p2_hz_per_s")))

    @classmethod
    def from_predicts(cls, freq_hz: float, predict: DelayPolynomial, t0_s: float,
                      update_s: float, duration_s: float) -> NcoModel:
        """The NCO that follows the predicted sky phase ``-f dtau_pred(T)`` of a tone.

        Parameters
        ----------
        freq_hz : float
            The tone's sky frequency ``f``.
        predict : DelayPolynomial
            The predicted delay ``dtau_pred`` (the ground's a-priori model, relative to
            its reference), evaluated at station time.
        t0_s : float
            Station time of the first segment's start.
        update_s : float
            Segment length ``U``, s.
        duration_s : float
            Span to cover from ``t0_s``.

        Returns
        -------
        NcoModel
            ``n = max(1, ceil(duration_s / U - 1e-9)) + 1`` segments (one more than the
            span needs, so its last sample is covered).

        Notes
        -----
        With ``T_i = t0_s + i U``:

        * ``p2[i] = -f dtau_pred''(T_i + U/2) / 2``, half the phase's second derivative at
          the segment centre;
        * ``p1[i] = -f (dtau_pred(T_{i+1}) - dtau_pred(T_i)) / U - p2[i] U``, so the
          segment's phase increment equals the predicted one;
        * ``p0[0] = frac(-f dtau_pred(t0_s))`` (split precision,
          :meth:`~rings_payload.geometry.delaypoly.DelayPolynomial.cycles`) and
          ``p0[i+1] = frac(p0[i] + p1[i] U + p2[i] U^2)``: phase continuous.

        The phase removed, ``exp(-2j pi psi)``, thus takes out the predicted Doppler
        (``d psi / dT = -f d dtau_pred / dT``) and the predicted phase itself.
        """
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
        """Station times inside ``(t0_s, t1_s)`` where the next FTW interval starts.

        Parameters
        ----------
        t0_s, t1_s : float
            The span of station time, s (open at both ends).

        Returns
        -------
        ndarray of float64
            ``t_adc0_s + i L / adc_rate_hz`` (``L`` = ``interval_samples``) for the
            intervals ``0 < i < len(f0)`` starting inside the span, ascending: where the
            NCO's frequency word and ramp change.
        """
        L = self.schedule.interval_samples
        n0, n1 = ((t - self.t_adc0_s) * self.adc_rate_hz for t in (t0_s, t1_s))
        i = np.arange(math.floor(n0 / L) + 1, math.ceil(n1 / L))
        return self.t_adc0_s + i[(i > 0) & (i < len(self.schedule.f0))] * L / self.adc_rate_hz

    def cycles(self, t_s: np.ndarray) -> np.ndarray:
        """The phase the receiver removed at station times ``t_s``, cycles in [0, 1).

        Parameters
        ----------
        t_s : float or array_like
            Station times, s from the epoch (any, not only ADC sample times).

        Returns
        -------
        ndarray of float64
            ``frac(acc(n) / 2^W - if_hz T)``, ``n = (T - t_adc0_s) adc_rate_hz``.

        Notes
        -----
        ``acc(n) / 2^W`` is the accumulator phase at the real-valued ADC position ``n``,
        linear between samples (:meth:`firmware_model.nco.NcoSchedule.cycles_at`).  The IF
        term is formed as ``frac(if_hz t_adc0_s) + frac((if_hz / adc_rate_hz) n)``, the
        second in split precision
        (:func:`~rings_payload.numerics.splitphase.frac_product_array`), so that it keeps
        its precision over long recordings.
        """
        t = np.ascontiguousarray(np.atleast_1d(t_s), dtype=float)
        n = (t - self.t_adc0_s) * self.adc_rate_hz
        acc = self.schedule.cycles_at(n)
        ifc = (self.if_hz * self.t_adc0_s) % 1.0 + frac_product_array(
            self.if_hz / self.adc_rate_hz, n)
        c = acc - ifc
        return c - np.floor(c)

    def to_meta(self) -> dict:
        """The ``rings:nco`` object: ``model = "integer"``, the convention, the timing and
        the FTW schedule (:meth:`firmware_model.nco.NcoSchedule.to_meta`)."""
        return {"model": "integer", "convention":
                "recorded = input * exp(-2j*pi*psi(T)); psi = acc(n)/2^W - if_hz*T, "
                "n = (T - t_adc0_s)*adc_rate_hz; acc from the FTW schedule "
                "(firmware_model/README.md, NCO)",
                "adc_rate_hz": self.adc_rate_hz, "t_adc0_s": self.t_adc0_s,
                "if_hz": self.if_hz, **self.schedule.to_meta()}

    @classmethod
    def from_meta(cls, d: dict) -> IntegerNcoModel:
        """The model of a ``rings:nco`` object with ``model = "integer"``.

        Parameters
        ----------
        d : dict
            ``rings:nco`` with the schedule's fields (``acc0``, ``f0_ftw``, ``f1_ftw``,
            ``interval_samples``, ``update_samples``, ``acc_bits``, ``lut_addr_bits``,
            ``lut_amp_bits``) and ``adc_rate_hz``, ``t_adc0_s``, ``if_hz``.

        Returns
        -------
        IntegerNcoModel

        Raises
        ------
        KeyError, TypeError, ValueError
            A key is missing, a value is not numeric, or the schedule is inconsistent
            (:class:`firmware_model.nco.NcoSchedule` checks its interval).
        """
        return cls(NcoSchedule.from_meta(d), float(d["adc_rate_hz"]), float(d["t_adc0_s"]),
                   float(d["if_hz"]))


def nco_from_meta(d: dict) -> NcoModel | IntegerNcoModel:
    """The NCO model a recording declares (``rings:nco``).

    Parameters
    ----------
    d : dict
        The ``rings:nco`` object.

    Returns
    -------
    NcoModel or IntegerNcoModel
        :class:`IntegerNcoModel` where ``d["model"] == "integer"`` (the firmware receiver),
        :class:`NcoModel` otherwise (the fast receiver).

    Raises
    ------
    KeyError, TypeError, ValueError
        As the model's ``from_meta``.
    """
    if d.get("model") == "integer":
        return IntegerNcoModel.from_meta(d)
    return NcoModel.from_meta(d)


@cached_njit
def _nco_cycles(t, t0, upd, p0, p1, p2, out):
    """``out[n] = frac(psi(t[n]))`` of :meth:`NcoModel.cycles` (segment index clamped)."""
    last = p0.size - 1
    for n in range(t.size):
        i = int(math.floor((t[n] - t0) / upd))
        i = min(max(i, 0), last)
        u = t[n] - (t0 + i * upd)
        c = p0[i] + (p1[i] + p2[i] * u) * u
        out[n] = c - math.floor(c)
