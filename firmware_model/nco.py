"""NCO: phase accumulator, sin/cos look-up table, and the open-loop frequency schedule.

Phase accumulator (``W`` bits, unsigned, wraps modulo 2^W)::

    acc[n+1] = (acc[n] + FTW[n]) mod 2^W,      phase[n] = acc[n] / 2^W cycles

The frequency tuning word follows the a-priori Doppler predicts as open-loop Delta-DOR
receivers do: the predicts are a polynomial per *interval* (``interval_samples`` ADC
samples); within interval ``i`` the FTW is stepped every ``update_samples`` samples::

    FTW = F0[i] + u * F1[i],     u = floor((n - S[i]) / update_samples),   S[i] = i * interval

(a frequency and a frequency rate, i.e. a phase quadratic in time).  ``F0`` and ``F1`` are
signed integers (two's complement, wrapped to ``W`` bits).  The accumulator is never reset:
``A[i+1] = acc[S[i+1]]``, so the phase is continuous.  Closed form inside an interval, used
by the ground to remove the very phase that was applied (``r = n - S[i] - u U``)::

    acc[n] = A[i] + U (u F0 + F1 u (u - 1) / 2) + r (F0 + u F1)     (mod 2^W)

Look-up table: the top ``P`` bits of ``acc`` address a table of ``2^P`` entries (phase
truncation), each ``cos`` and ``sin`` rounded (half away from zero) to ``A``-bit words
``Q1.(A-1)`` with peak ``2^(A-1) - 1``.  The table is built from one quarter wave and its
symmetries, so an HDL that stores only the quarter wave reproduces it exactly.  The local
oscillator is ``lo = cos - j sin = exp(-2 pi j phase)``.  Spurious-free dynamic range of a
phase-truncated DDS: SFDR = 6.02 P - 3.92 dB (Nicholas & Samueli 1987, Proc. 41st Annual
Frequency Control Symposium, 495), when ``A`` is large enough that amplitude rounding
(SQNR ~ 6.02 A + 1.76 dB) lies below it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from firmware_model.formats import QFormat, wrap
from firmware_model.jit import cached_njit
from firmware_model.params import check, param


@dataclass(frozen=True)
class NcoConfig:
    """The NCO (parameters declared with :func:`~firmware_model.params.param`)."""

    STAGE: ClassVar[str] = "nco"

    acc_bits: int = param(48, lo=16, hi=62, unit="bits (W), unsigned", key="nco_acc_bits",
                          doc="NCO phase accumulator width")
    lut_addr_bits: int = param(12, lo=2, hi=20, unit="bits (P), at most W",
                               key="nco_lut_addr_bits", doc="NCO table address bits")
    lut_amp_bits: int = param(14, lo=2, hi=18, unit="bits (A), word Q1.(A-1)",
                              key="nco_lut_amp_bits", doc="NCO table amplitude bits")
    update_samples: int = param(256, lo=1, hi=2**24, unit="ADC samples (U)",
                                key="nco_update_samples", doc="ADC samples between FTW updates")

    def __post_init__(self):
        check(self)
        if self.lut_addr_bits > self.acc_bits:
            raise ValueError(f"nco lut_addr_bits = {self.lut_addr_bits}; accepted: at most "
                             f"acc_bits = {self.acc_bits}")

    @property
    def amp_format(self) -> QFormat:
        return QFormat(1, self.lut_amp_bits - 1)

    @property
    def peak(self) -> int:
        return (1 << (self.lut_amp_bits - 1)) - 1

    @property
    def sfdr_theory_db(self) -> float:
        return 6.02 * self.lut_addr_bits - 3.92

    def to_meta(self) -> dict:
        return {"acc_bits": self.acc_bits, "lut_addr_bits": self.lut_addr_bits,
                "lut_amp_bits": self.lut_amp_bits, "lut_format": self.amp_format.name,
                "update_samples": self.update_samples, "lo": "cos - j sin (exp(-2 pi j phase))"}


def _rhaz_float(v: np.ndarray) -> np.ndarray:
    return np.sign(v) * np.floor(np.abs(v) + 0.5)


def lut(config: NcoConfig) -> tuple[np.ndarray, np.ndarray]:
    """``(cos, sin)`` tables, int64, ``2^P`` entries, built from a quarter wave."""
    size = 1 << config.lut_addr_bits
    q = size // 4
    k = np.arange(q + 1)
    quarter = _rhaz_float(config.peak * np.sin(2 * np.pi * k / size)).astype(np.int64)
    quarter[q] = config.peak
    sin = np.empty(size, dtype=np.int64)
    sin[: q + 1] = quarter
    sin[q + 1: 2 * q + 1] = quarter[q - 1::-1]
    sin[2 * q + 1: 3 * q + 1] = -quarter[1:]
    sin[3 * q + 1:] = -quarter[q - 1:0:-1]
    cos = np.roll(sin, -q)
    return cos, sin


@dataclass
class NcoSchedule:
    """The logged FTW schedule: per interval ``F0``, ``F1`` (signed ints) and the
    accumulator ``A`` at its start (what ``rings:nco`` carries)."""

    config: NcoConfig
    interval_samples: int
    f0: np.ndarray  # int64
    f1: np.ndarray  # int64
    acc0: int  # accumulator at ADC sample 0

    def __post_init__(self):
        U = self.config.update_samples
        if self.interval_samples < U or self.interval_samples % U:
            raise ValueError(f"NCO interval of {self.interval_samples} samples; accepted: a "
                             f"positive multiple of update_samples = {U}")
        self.f0 = np.ascontiguousarray(self.f0, dtype=np.int64)
        self.f1 = np.ascontiguousarray(self.f1, dtype=np.int64)
        self.a = np.empty(self.f0.size, dtype=np.int64)
        _chain_starts(self.f0, self.f1, int(self.acc0), self.interval_samples,
                      self.config.update_samples, self.config.acc_bits, self.a)

    @classmethod
    def from_frequency(cls, config: NcoConfig, freq_hz, adc_rate_hz: float,
                       interval_samples: int, n_intervals: int, phase0_cycles: float
                       ) -> NcoSchedule:
        """Quantise a frequency law ``freq_hz(n)`` (Hz at ADC sample index ``n``, vectorised)
        into the schedule: ``F0`` is the FTW of the interval's first update period (taken at
        its centre) and ``F1`` the step that matches the frequency at the last one."""
        U = config.update_samples
        if interval_samples % U:
            raise ValueError(f"interval of {interval_samples} samples is not a multiple of "
                             f"update_samples = {U}")
        nu = interval_samples // U
        scale = 2.0 ** config.acc_bits / adc_rate_hz
        s = np.arange(n_intervals, dtype=float) * interval_samples
        first = np.asarray(freq_hz(s + 0.5 * U), dtype=float) * scale
        last = np.asarray(freq_hz(s + (nu - 0.5) * U), dtype=float) * scale
        f0 = np.round(first)
        f1 = np.round((last - first) / max(nu - 1, 1))
        acc0 = int(round((phase0_cycles % 1.0) * 2.0 ** config.acc_bits)) % (
            1 << config.acc_bits)
        return cls(config, int(interval_samples), f0.astype(np.int64), f1.astype(np.int64),
                   acc0)

    def to_meta(self) -> dict:
        return {**self.config.to_meta(), "interval_samples": self.interval_samples,
                "acc0": int(self.acc0), "f0_ftw": self.f0.tolist(), "f1_ftw": self.f1.tolist()}

    @classmethod
    def from_meta(cls, d: dict) -> NcoSchedule:
        cfg = NcoConfig(int(d["acc_bits"]), int(d["lut_addr_bits"]), int(d["lut_amp_bits"]),
                        int(d["update_samples"]))
        return cls(cfg, int(d["interval_samples"]), np.asarray(d["f0_ftw"], dtype=np.int64),
                   np.asarray(d["f1_ftw"], dtype=np.int64), int(d["acc0"]))

    def acc_at(self, n: np.ndarray) -> np.ndarray:
        """Accumulator at integer ADC sample indices ``n`` (int64, closed form)."""
        n = np.ascontiguousarray(n, dtype=np.int64)
        out = np.empty(n.size, dtype=np.int64)
        _acc_at(n, self.f0, self.f1, self.a, self.interval_samples, self.config.update_samples,
                self.config.acc_bits, out)
        return out

    def cycles_at(self, n_real: np.ndarray) -> np.ndarray:
        """Phase in cycles [0, 1) at real-valued ADC sample positions (linear between
        samples, as the phase advances by FTW/2^W per sample)."""
        n_real = np.ascontiguousarray(n_real, dtype=float)
        out = np.empty(n_real.size)
        _cycles_at(n_real, self.f0, self.f1, self.a, self.interval_samples,
                   self.config.update_samples, self.config.acc_bits, out)
        return out


@cached_njit
def _acc_one(n, f0, f1, a, interval, U, W):
    i = n // interval
    if i < 0:
        i = 0
    if i > f0.size - 1:
        i = f0.size - 1
    k = n - i * interval
    u = k // U
    r = k - u * U
    acc = a[i] + U * (u * f0[i] + f1[i] * ((u * (u - 1)) // 2)) + r * (f0[i] + u * f1[i])
    return acc & ((1 << W) - 1), f0[i] + u * f1[i]


@cached_njit
def _chain_starts(f0, f1, acc0, interval, U, W, a):
    a[0] = acc0 & ((1 << W) - 1)
    for i in range(1, f0.size):
        a[i] = _acc_one(interval * i - 1, f0[:i], f1[:i], a[:i], interval, U, W)[0]
        a[i] = (a[i] + f0[i - 1] + ((interval - 1) // U) * f1[i - 1]) & ((1 << W) - 1)


@cached_njit
def _acc_at(n, f0, f1, a, interval, U, W, out):
    for j in range(n.size):
        out[j] = _acc_one(n[j], f0, f1, a, interval, U, W)[0]


@cached_njit
def _cycles_at(x, f0, f1, a, interval, U, W, out):
    inv = 1.0 / float(1 << W)
    for j in range(x.size):
        n = int(math.floor(x[j]))
        acc, ftw = _acc_one(n, f0, f1, a, interval, U, W)
        c = acc * inv + (x[j] - n) * (wrap(ftw, W) * inv)  # signed FTW: cycles per sample
        out[j] = c - math.floor(c)


@cached_njit
def next_update(ftw, i, u, f0, f1, nu):
    """The FTW schedule at an update boundary: returns the new ``(ftw, i, u)`` (interval
    ``i``, update ``u`` within it); ``ftw`` steps by ``F1`` per update, so it equals
    ``F0[i] + u F1[i]``, and restarts at ``F0[i+1]`` with the next interval."""
    u += 1
    if u == nu and i < f0.size - 1:
        return f0[i + 1], i + 1, 0
    return ftw + f1[i], i, u


@cached_njit
def nco_start(n0, f0, f1, a, interval, U, W):
    """State ``(acc, ftw, i, u, r)`` at ADC sample ``n0`` (``r``: sample within the
    update)."""
    acc, ftw = _acc_one(n0, f0, f1, a, interval, U, W)
    i = min(n0 // interval, f0.size - 1)
    k = n0 - i * interval
    return acc, ftw, i, k // U, k - (k // U) * U


@cached_njit
def _nco_block(n0, count, f0, f1, a, interval, U, W, P, cos_t, sin_t, lo):
    """LO samples for ADC samples n0 .. n0+count-1: interleaved (cos, sin) table words."""
    acc, ftw, i, u, r = nco_start(n0, f0, f1, a, interval, U, W)
    mask = (1 << W) - 1
    shift = W - P
    nu = interval // U
    j = 0
    while j < count:
        run = min(U - r, count - j)
        for q in range(j, j + run):  # constant FTW within an update period
            addr = acc >> shift
            lo[2 * q] = cos_t[addr]
            lo[2 * q + 1] = sin_t[addr]
            acc = (acc + ftw) & mask
        j += run
        r += run
        if r == U:
            r = 0
            ftw, i, u = next_update(ftw, i, u, f0, f1, nu)


class Nco:
    """Streaming NCO: produces the LO table words for consecutive ADC samples."""

    def __init__(self, schedule: NcoSchedule):
        self.s = schedule
        self.cos, self.sin = lut(schedule.config)

    def block(self, n0: int, count: int) -> np.ndarray:
        s, c = self.s, self.s.config
        lo = np.empty(2 * count, dtype=np.int64)
        _nco_block(int(n0), int(count), s.f0, s.f1, s.a, s.interval_samples, c.update_samples,
                   c.acc_bits, c.lut_addr_bits, self.cos, self.sin, lo)
        return lo
