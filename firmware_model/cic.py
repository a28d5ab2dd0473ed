"""CIC decimator (Hogenauer 1981, IEEE Trans. ASSP 29, 155): ``N`` integrators at the input
rate, decimation by ``R``, ``N`` combs of differential delay ``M`` at the output rate.

Transfer function at the input rate and its magnitude (``f`` in cycles per input sample)::

    H(z) = ((1 - z^(-R M)) / (1 - z^(-1)))^N,     |H(f)| = |sin(pi R M f) / sin(pi f)|^N

DC gain ``(R M)^N``; Hogenauer's register width ``B = B_in + ceil(N log2(R M))`` holds it,
and with two's-complement wrap-around in every register the output is exact even though the
integrators overflow.  The output keeps ``B_in`` bits: it is shifted right by
``G = ceil(N log2(R M))`` with round half away from zero (so the gain is ``(RM)^N / 2^G``,
exactly 1 when ``R M`` is a power of two) and saturated symmetrically (counted).

Decimation phase: output ``j`` is taken after input sample ``n = j R + R - 1`` (counted
from the first sample the filter sees), so its impulse response spans input samples
``n - N (R M - 1) .. n``, centred at ``n - N (R M - 1) / 2``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from firmware_model.formats import ceil_log2, rhaz, saturate, wrap
from firmware_model.jit import cached_njit
from firmware_model.params import check, param


@dataclass(frozen=True)
class CicConfig:
    """The CIC decimator (parameters declared with :func:`~firmware_model.params.param`)."""

    STAGE: ClassVar[str] = "cic"

    order: int = param(4, lo=1, hi=8, unit="stages (N)", key="cic_order", doc="CIC order N")
    ratio: int = param(64, lo=1, hi=65536, unit="input samples per output (R)",
                       key="cic_ratio", doc="CIC decimation R")
    delay: int = param(1, lo=1, hi=2, unit="output samples (M)", key="cic_delay",
                       doc="CIC differential delay M")

    def __post_init__(self):
        check(self)

    @property
    def growth_bits(self) -> int:
        return ceil_log2((self.ratio * self.delay) ** self.order)

    @property
    def gain(self) -> float:
        return (self.ratio * self.delay) ** self.order / 2.0 ** self.growth_bits

    @property
    def group_delay_samples(self) -> float:
        return self.order * (self.ratio * self.delay - 1) / 2.0

    @property
    def span_samples(self) -> int:
        return self.order * (self.ratio * self.delay - 1) + 1

    def register_bits(self, in_bits: int) -> int:
        return in_bits + self.growth_bits

    def response(self, f_cycles_per_input: np.ndarray) -> np.ndarray:
        """Closed-form |H(f)| / H(0) (unit DC gain)."""
        f = np.asarray(f_cycles_per_input, dtype=float)
        rm = self.ratio * self.delay
        num, den = np.sin(np.pi * rm * f), rm * np.sin(np.pi * f)
        with np.errstate(invalid="ignore", divide="ignore"):
            r = np.where(np.abs(den) < 1e-300, 1.0, num / np.where(den == 0, 1.0, den))
        return np.abs(r) ** self.order

    def impulse_response(self) -> np.ndarray:
        """Integer impulse response (length ``N (R M - 1) + 1``), DC sum ``(R M)^N``."""
        h = np.ones(1, dtype=np.int64)
        box = np.ones(self.ratio * self.delay, dtype=np.int64)
        for _ in range(self.order):
            h = np.convolve(h, box)
        return h

    def to_meta(self, in_bits: int) -> dict:
        return {"order": self.order, "ratio": self.ratio, "delay": self.delay,
                "register_bits": self.register_bits(in_bits), "output_shift": self.growth_bits,
                "gain": self.gain, "decimation_phase": "output after input j*R + R - 1",
                "rounding": "half away from zero", "overflow": "wrap (integrators, combs)"}


@cached_njit(inline="always")
def integrate(integ, c, v, B):
    """Push one input component through the ``N`` wrapping integrators."""
    for k in range(integ.shape[0]):
        v = wrap(integ[k, c] + v, B)
        integ[k, c] = v


@cached_njit(inline="always")
def comb(v, combs, ptr, c, B, shift, full):
    """The decimated output of component ``c`` from the last integrator's value ``v`` (any
    int64 congruent to it modulo ``2^B``): ``N`` combs, then the output shift and
    saturation; returns ``(value, clipped)``."""
    v = wrap(v, B)
    for k in range(combs.shape[0]):
        old = combs[k, ptr, c]
        combs[k, ptr, c] = v
        v = wrap(v - old, B)
    return saturate(rhaz(v, shift), full)


@cached_njit(inline="always")
def comb_out(integ, combs, ptr, c, B, shift, full):
    """:func:`comb` of the last integrator of component ``c``."""
    return comb(integ[integ.shape[0] - 1, c], combs, ptr, c, B, shift, full)


@cached_njit
def _cic(x, integ, combs, cptr, phase, R, M, B, shift, full, out, sat):
    m = 0
    for n in range(x.size // 2):
        integrate(integ, 0, x[2 * n], B)
        integrate(integ, 1, x[2 * n + 1], B)
        phase[0] += 1
        if phase[0] == R:
            phase[0] = 0
            for c in range(2):
                r, s = comb_out(integ, combs, cptr[0], c, B, shift, full)
                sat[0] += s
                out[2 * m + c] = r
            cptr[0] = (cptr[0] + 1) % M
            m += 1
    return m


class Cic:
    """Streaming CIC decimator; state carries across blocks of any size."""

    def __init__(self, config: CicConfig, in_bits: int):
        self.config, self.in_bits = config, in_bits
        self.B = config.register_bits(in_bits)
        if self.B > 62:
            raise ValueError(f"cic registers would need {self.B} bits (input {in_bits} + "
                             f"growth {config.growth_bits}); accepted: at most 62 — lower the "
                             "order, ratio or input width")
        self.integ = np.zeros((config.order, 2), dtype=np.int64)
        self.combs = np.zeros((config.order, config.delay, 2), dtype=np.int64)
        self.cptr = np.zeros(1, dtype=np.int64)
        self.phase = np.zeros(1, dtype=np.int64)
        self.saturated = np.zeros(1, dtype=np.int64)
        self.full = (1 << (in_bits - 1)) - 1

    def __call__(self, x: np.ndarray) -> np.ndarray:
        c = self.config
        out = np.empty(2 * ((x.size // 2 + c.ratio) // c.ratio), dtype=np.int64)
        m = _cic(x, self.integ, self.combs, self.cptr, self.phase, c.ratio, c.delay, self.B,
                 c.growth_bits, self.full, out, self.saturated)
        return out[: 2 * m]
