"""Timestamp unit: a 64-bit sample counter at the ADC rate, latched at each GNSS 1PPS edge.

The counter advances by one per ADC sample clock, and the ADC clock comes from the onboard
oscillator, so a clock ahead by ``x`` makes every sample, and every count, early by ``x``:
*station time* is the counter read through ``T = T0 + (C - C0) / f_adc``.  At each 1PPS
edge (GNSS time ``k`` seconds, arriving with the receiver's timing noise ``e_k``) the unit
latches the counter and a time-to-digital converter's fraction of a count, as one word::

    L_k = floor((C0 + (T_k - T0) f_adc) * 2^F)      (Q64.F: count . fraction)
    T_k = k + x(k) + e_k                            (station time of the edge)

so ``T(L_k) - k = x(k) + e_k + q_k`` with ``q_k`` the timestamp quantisation, uniform in
``[-2^-F / f_adc, 0]`` (rms ``2^-F / (f_adc sqrt(12))``).  ``F = 0`` is a bare counter.
The ground turns the latches back into comparisons with :func:`comparisons_from_latches`.
The clock noise itself is not modelled here: the unit takes the station times of the
edges, whatever produced them (:mod:`rings_payload.clocks`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from firmware_model.params import check, param

COUNTER_BITS = 64


@dataclass(frozen=True)
class TimestampConfig:
    """The timestamp unit (parameters declared with :func:`~firmware_model.params.param`).

    Parameters
    ----------
    frac_bits : int, default 16
        TDC fraction bits ``F`` of the latch (``Q64.F``), 0 to 32; 0 is a bare counter.
    counter_at_t0 : int, default 0
        Counter value ``C0`` at station time ``T0`` (ADC sample 0), 0 to 2^64 - 1: the
        counter runs free since power-on and is never reset by the chain.

    Raises
    ------
    ValueError
        One line naming an illegal parameter (:func:`~firmware_model.params.check`).
    """

    STAGE: ClassVar[str] = "timestamp"

    frac_bits: int = param(16, lo=0, hi=32, unit="bits (F), latch Q64.F",
                           key="timestamp_frac_bits",
                           doc="TDC fraction bits of the 1PPS latch (0: bare sample counter)")
    counter_at_t0: int = param(0, lo=0, hi=2**COUNTER_BITS - 1, unit="ADC clock cycles",
                               doc="counter value at station time T0 (free-running since "
                                   "power-on)")

    def __post_init__(self):
        check(self)

    def quantisation_rms_s(self, adc_rate_hz: float) -> float:
        """RMS of the latch quantisation, seconds: ``2^-F / (f_adc sqrt(12))`` (uniform in
        ``[-2^-F / f_adc, 0]``) for the ADC rate ``adc_rate_hz``."""
        return 2.0 ** -self.frac_bits / adc_rate_hz / math.sqrt(12.0)


def latch(config: TimestampConfig, edge_station_s: np.ndarray, t0_s: float,
          adc_rate_hz: float) -> list[int]:
    """The 1PPS latches: the word the unit latches at each edge.

    Parameters
    ----------
    config : TimestampConfig
        ``F`` and ``C0``.
    edge_station_s : array_like of float
        Station times ``T_k`` of the 1PPS edges, seconds.
    t0_s : float
        Station time ``T0`` of ADC sample 0 (counter value ``counter_at_t0``).
    adc_rate_hz : float
        ``f_adc``, counts per second of station time.

    Returns
    -------
    list of int
        Python ints ``L_k = floor((C0 + (T_k - T0) f_adc) 2^F) mod 2^(64+F)`` (``Q64.F``:
        count . TDC fraction; the count wraps modulo 2^64).

    Notes
    -----
    Truncation (floor), not rounding: the latched time lies in ``[-2^-F / f_adc, 0]`` of
    the edge.  ``(T_k - T0) f_adc`` is one float64 product; its split into whole counts and
    a fraction makes the scaling by ``2^F`` exact.
    """
    out = []
    one = 1 << config.frac_bits
    for t in np.asarray(edge_station_s, dtype=float):
        # counts since T0: an integer part (exact) and a fraction, so the 2^F scaling is exact
        counts = (t - t0_s) * adc_rate_hz
        whole = math.floor(counts)
        frac = counts - whole
        word = (config.counter_at_t0 + whole) * one + math.floor(frac * one)
        out.append(int(word) % (1 << (COUNTER_BITS + config.frac_bits)))
    return out


def comparisons_from_latches(latches, k_s, frac_bits: int, counter_at_t0: int, t0_s: float,
                             adc_rate_hz: float) -> np.ndarray:
    """The ground's clock comparisons ``T(L_k) - k`` (seconds) from latched words.

    Parameters
    ----------
    latches : sequence of int
        Latched words ``L_k`` (``Q64.F``), as :func:`latch` makes them.
    k_s : sequence of float
        The GNSS second ``k`` of each edge.
    frac_bits : int
        ``F``.
    counter_at_t0 : int
        ``C0``, the counter at station time ``t0_s``.
    t0_s : float
        Station time ``T0`` of counter value ``C0``.
    adc_rate_hz : float
        ``f_adc``.

    Returns
    -------
    numpy.ndarray
        float64 ``T0 - k + (L_k - C0 2^F) / (2^F f_adc)`` per edge, i.e. ``x(k) + e_k +
        q_k`` (clock offset, timing noise, quantisation).

    Raises
    ------
    ValueError
        ``latches`` and ``k_s`` of different lengths.

    Notes
    -----
    ``L_k - C0 2^F`` is split exactly into whole counts and the fraction before the
    division.  The counter's wrap is not undone: a latch whose count wrapped past 2^64
    since ``C0`` comes out ``2^64 / f_adc`` early.
    """
    one = 1 << int(frac_bits)
    if len(latches) != len(k_s):
        raise ValueError(f"{len(latches)} latches but {len(k_s)} GNSS seconds")
    base = int(counter_at_t0) * one
    try:  # the counts since t0 (exact integers) fit int64 for sessions up to months
        counts = np.array([int(w) - base for w in latches], dtype=np.int64)
    except OverflowError:  # a counter far from t0: the same, one latch at a time
        counts = None
    out = np.empty(len(latches))
    if counts is not None:
        whole, frac = np.divmod(counts, one)
        out[:] = (t0_s - np.asarray(k_s, dtype=float)) + (whole + frac / one) / adc_rate_hz
        return out
    for i, (w, k) in enumerate(zip(latches, k_s, strict=True)):
        whole, frac = divmod(int(w) - base, one)
        out[i] = (t0_s - float(k)) + (whole + frac / one) / adc_rate_hz
    return out
