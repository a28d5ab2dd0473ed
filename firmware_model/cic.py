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
    """The CIC decimator (parameters declared with :func:`~firmware_model.params.param`).

    Parameters
    ----------
    order : int, default 4
        Number of integrator and comb stages ``N``, 1 to 8.
    ratio : int, default 64
        Decimation ``R``, 1 to 65536.
    delay : int, default 1
        Differential delay ``M``, 1 or 2.

    Raises
    ------
    ValueError
        One line naming an illegal parameter (:func:`~firmware_model.params.check`).
    """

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
        """Hogenauer's bit growth ``G = ceil(N log2(R M))``, computed exactly as
        ``ceil_log2((R M)^N)``; also the output shift."""
        return ceil_log2((self.ratio * self.delay) ** self.order)

    @property
    def gain(self) -> float:
        """DC gain after the output shift, ``(R M)^N / 2^G``, in (1/2, 1] (1 when ``R M``
        is a power of two)."""
        return (self.ratio * self.delay) ** self.order / 2.0 ** self.growth_bits

    @property
    def group_delay_samples(self) -> float:
        """Group delay ``N (R M - 1) / 2`` in input samples (a half-integer when
        ``N (R M - 1)`` is odd)."""
        return self.order * (self.ratio * self.delay - 1) / 2.0

    @property
    def span_samples(self) -> int:
        """Length of the impulse response, ``N (R M - 1) + 1`` input samples."""
        return self.order * (self.ratio * self.delay - 1) + 1

    def register_bits(self, in_bits: int) -> int:
        """Register width ``B = B_in + G`` of the integrators and combs for ``B_in``-bit
        input words (``in_bits``)."""
        return in_bits + self.growth_bits

    def response(self, f_cycles_per_input: np.ndarray) -> np.ndarray:
        """Closed-form magnitude response normalised to unit DC gain.

        Parameters
        ----------
        f_cycles_per_input : array_like of float
            Frequencies in cycles per input (ADC-rate) sample.

        Returns
        -------
        numpy.ndarray
            ``|sin(pi R M f) / (R M sin(pi f))|^N``; the limit 1 at ``f = 0``.
        """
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
        """The CIC's part of ``rings:receiver.firmware`` for ``B_in = in_bits``: order,
        ratio, delay, ``register_bits``, ``output_shift`` (= ``G``), gain, decimation phase,
        rounding and overflow behaviour."""
        return {"order": self.order, "ratio": self.ratio, "delay": self.delay,
                "register_bits": self.register_bits(in_bits), "output_shift": self.growth_bits,
                "gain": self.gain, "decimation_phase": "output after input j*R + R - 1",
                "rounding": "half away from zero", "overflow": "wrap (integrators, combs)"}


@cached_njit(inline="always")
def integrate(integ, c, v, B):
    """Push one input component through the ``N`` wrapping integrators (specification).

    Parameters
    ----------
    integ : numpy.ndarray
        int64 integrator state, shape ``(N, 2)`` (stage, component), updated in place.
    c : int
        Component, 0 = I, 1 = Q.
    v : int64
        Input word (``B_in`` bits).
    B : int
        Register width.

    Notes
    -----
    In cascade within one sample: ``I_1 = WRAP(I_1 + v, B)``, ``I_k = WRAP(I_k + I_(k-1),
    B)`` with the *new* ``I_(k-1)``.  A numba kernel (``inline="always"``).
    """
    for k in range(integ.shape[0]):
        v = wrap(integ[k, c] + v, B)
        integ[k, c] = v


@cached_njit(inline="always")
def comb(v, combs, ptr, c, B, shift, full):
    """The decimated output of one component: ``N`` combs, output shift and saturation.

    Parameters
    ----------
    v : int64
        The last integrator's value, or any int64 congruent to it modulo ``2^B`` (the
        fused path passes its modulo-2^64 sum).
    combs : numpy.ndarray
        int64 comb delay lines, shape ``(N, M, 2)``, updated in place.
    ptr : int
        The delay lines' shared slot (``0 .. M-1``; the caller advances it per output).
    c : int
        Component, 0 = I, 1 = Q.
    B : int
        Register width.
    shift : int
        Output shift ``G``.
    full : int
        ``2^(B_in-1) - 1``.

    Returns
    -------
    value : int64
        ``SAT(RHAZ(y, G), B_in)``: the output word, ``B_in`` bits, same format as the input.
    clipped : int
        1 if it saturated.

    Notes
    -----
    ``v = WRAP(v, B)``, then per stage ``k``: ``y = WRAP(v - z_k[j - M], B)`` where
    ``z_k[j - M]`` is the stage's input ``M`` outputs ago (the slot ``ptr``, which then takes
    the stage's present input).  A numba kernel (``inline="always"``).
    """
    v = wrap(v, B)
    for k in range(combs.shape[0]):
        old = combs[k, ptr, c]
        combs[k, ptr, c] = v
        v = wrap(v - old, B)
    return saturate(rhaz(v, shift), full)


@cached_njit(inline="always")
def comb_out(integ, combs, ptr, c, B, shift, full):
    """:func:`comb` of the last integrator of component ``c``.

    Parameters
    ----------
    integ : numpy.ndarray
        int64 integrator state ``(N, 2)``; its last stage, ``integ[N-1, c]``, is the comb's
        input ``v``.
    combs, ptr, c, B, shift, full
        As for :func:`comb`.

    Returns
    -------
    value, clipped
        As for :func:`comb`.
    """
    return comb(integ[integ.shape[0] - 1, c], combs, ptr, c, B, shift, full)


@cached_njit
def _cic(x, integ, combs, cptr, phase, R, M, B, shift, full, out, sat):
    """Kernel of :class:`Cic`: :func:`integrate` every sample, :func:`comb_out` every
    ``R``-th; returns the number of outputs written."""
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
    """Streaming CIC decimator; state carries across blocks of any size.

    Parameters
    ----------
    config : CicConfig
        ``N``, ``R``, ``M``.
    in_bits : int
        Input width ``B_in`` (the mixer's ``a + A + 1``).

    Attributes
    ----------
    B : int
        Register width ``B_in + G``.
    integ, combs, cptr, phase : numpy.ndarray
        int64 state: integrators ``(N, 2)``, comb delay lines ``(N, M, 2)``, comb pointer,
        decimation phase counter; all 0 at reset.
    saturated : numpy.ndarray
        int64, shape (1,): output components clipped so far (warm-up outputs included).

    Raises
    ------
    ValueError
        ``B > 62``.

    Notes
    -----
    Hogenauer (1981): integrators at the input rate, decimation, combs at the output rate,
    every register wrapping to ``B`` bits; output ``j`` after input ``n = j R + R - 1``.
    """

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
        """Filter and decimate the next block: int64 interleaved ``B_in``-bit words in, the
        int64 interleaved outputs completed in this block out (``B_in`` bits, formats
        unchanged; possibly none)."""
        c = self.config
        out = np.empty(2 * ((x.size // 2 + c.ratio) // c.ratio), dtype=np.int64)
        m = _cic(x, self.integ, self.combs, self.cptr, self.phase, c.ratio, c.delay, self.B,
                 c.growth_bits, self.full, out, self.saturated)
        return out[: 2 * m]
