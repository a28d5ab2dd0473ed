"""ADC: complex (I/Q) sampling of the wide IF, 1 to 16 bits per component, with an AGC.

What it models
--------------
Two matched converters sample I and Q of the wideband IF at the ADC rate.  An analog AGC in
front of them scales the input (gain ``g``) so that its RMS per component is a configured
fraction of full scale; the gain settles before the scan and is held (VLBI practice, so the
scale does not depend on how the stream is cut up).  Full scale is the analog range
[-1, 1) after the gain.

Quantiser (per component), ``N`` bits, mid-rise (no level at zero)::

    code c = clip(floor(v * 2^(N-1)), -2^(N-1), 2^(N-1) - 1),      v = g * x
    level  = 2 c + 1     (odd integer: the reconstruction value in units of half an LSB,
                          format Q(N+1).0, i.e. level / 2^N is the analog value)

An input that falls outside full scale (the code clipped) is counted per component.  The
wire format of ``c`` is two's complement (``c`` itself, N bits) or offset binary
(``c + 2^(N-1)``), as configured; the first digital stage decodes it back to ``level``.

Mode ``vlbi2``: the optimal 2-bit VLBI quantiser (Thompson, Moran & Swenson 2017,
*Interferometry and Synthesis in Radio Astronomy*, 3rd ed., sec. 8.3, Table 8.1): thresholds
at 0 and +/-v0 with v0 = 0.9816 sigma and reconstruction levels +/-1, +/-n with n = 3.336,
which maximise the correlation efficiency (0.8825).  Here the comparators are those of the
2-bit uniform converter (thresholds 0, +/-0.5 FS), the AGC sets sigma = 0.5/0.9816 FS, and
the decoder maps codes to the levels ``(-53, -16, 16, 53)`` (``n`` = 53/16 = 3.3125, format
Q7.0 in units of 1/16; its efficiency differs from the optimum's by < 1e-4, see
:func:`efficiency`).

The float model (:func:`reference_levels`) and the Bussgang statistics (:func:`bussgang`)
beside the kernel are what the tests and the fast path use.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from scipy import special

from firmware_model.formats import QFormat
from firmware_model.jit import cached_njit
from firmware_model.params import check, param

VLBI2_THRESHOLD_SIGMA = 0.9816  # TMS 2017 Table 8.1, optimum 2-bit (four-level) quantiser
VLBI2_OUTER_LEVEL = 3.336  # same table: optimum outer level in units of the inner one
VLBI2_LEVELS = (-53, -16, 16, 53)  # decoder table: 16 * (-3.3125, -1, 1, 3.3125)
ENCODINGS = ("twos", "offset")
MODES = ("uniform", "vlbi2")


@dataclass(frozen=True)
class AdcConfig:
    """The ADC and its decoder (parameters declared with :func:`~firmware_model.params.param`).

    Parameters
    ----------
    bits : int, default 8
        Bits per component ``N``, 1 to 16.
    encoding : {"twos", "offset"}, default "twos"
        Wire format of the codes: two's complement ``c``, or offset binary ``c + 2^(N-1)``.
    mode : {"uniform", "vlbi2"}, default "uniform"
        Uniform mid-rise quantiser (levels ``2c + 1``), or the optimal 2-bit VLBI levels
        (:data:`VLBI2_LEVELS`; needs ``bits = 2``).
    rms_fraction : float, default 0.25
        Input AGC target, RMS per component as a fraction of full scale, in (0, 1]; unused
        in ``vlbi2`` mode, whose target is ``0.5 / 0.9816`` (:attr:`target_rms`).

    Raises
    ------
    ValueError
        One line naming an illegal parameter, its value and what it accepts
        (:func:`~firmware_model.params.check`); ``vlbi2`` with ``bits != 2``.
    """

    STAGE: ClassVar[str] = "adc"

    bits: int = param(8, lo=1, hi=16, unit="bits per component", key="adc_bits",
                      doc="ADC bits per component")
    encoding: str = param("twos", choices=ENCODINGS, unit="code word", key="adc_encoding",
                          doc="ADC output word, two's complement or offset binary")
    mode: str = param("uniform", choices=MODES, key="adc_mode",
                      doc="uniform mid-rise quantiser, or the optimal 2-bit VLBI one")
    rms_fraction: float = param(
        0.25, lo=0.0, hi=1.0, lo_open=True, unit="fraction of full scale",
        key="adc_rms_fraction",
        doc="input AGC, RMS per component as a fraction of ADC full scale")

    def __post_init__(self):
        check(self)
        if self.mode == "vlbi2" and self.bits != 2:
            raise ValueError(f"adc mode 'vlbi2' needs bits = 2, not {self.bits}")

    @property
    def target_rms(self) -> float:
        """RMS per component, in full-scale units, that the AGC settles on."""
        if self.mode == "vlbi2":
            return 0.5 / VLBI2_THRESHOLD_SIGMA
        return self.rms_fraction

    @property
    def level_table(self) -> np.ndarray:
        """Decoder: level of each code ``c + 2^(N-1)`` (index 0 = most negative code)."""
        if self.mode == "vlbi2":
            return np.array(VLBI2_LEVELS, dtype=np.int64)
        return 2 * np.arange(-(1 << (self.bits - 1)), 1 << (self.bits - 1), dtype=np.int64) + 1

    @property
    def level_format(self) -> QFormat:
        """Format of the decoded levels: ``Q(N+1).0`` (uniform), ``Q7.0`` (``vlbi2``)."""
        return QFormat(7) if self.mode == "vlbi2" else QFormat(self.bits + 1)

    @property
    def level_per_unit(self) -> float:
        """Level units per analog full-scale unit: ``2^N`` for the uniform quantiser
        (``level / 2^N`` is the analog value); ``16 * 2^2 = 64`` for ``vlbi2`` (the 2-bit
        uniform converter's scale in the decoder's units of 1/16)."""
        return float(1 << self.bits) * (16.0 if self.mode == "vlbi2" else 1.0)

    def gain_for(self, rms_per_component: float) -> float:
        """The input AGC's gain: ``target_rms / rms_per_component``.

        Parameters
        ----------
        rms_per_component : float
            RMS of the analog input per component (I or Q), in input units, > 0.

        Returns
        -------
        float
            The factor ``g`` that the converter's input ``g x`` is multiplied by; it is set
            once, before the scan, and held.
        """
        return self.target_rms / rms_per_component

    def to_meta(self) -> dict:
        """The ADC's part of ``rings:receiver.firmware``: bits, encoding, mode, AGC target
        (full-scale units), code and level formats and the decoder table."""
        return {"bits": self.bits, "encoding": self.encoding, "mode": self.mode,
                "agc_target_rms_fs": self.target_rms,
                "code_format": f"{self.bits}-bit " + ("two's complement" if self.encoding ==
                                                       "twos" else "offset binary"),
                "level_format": self.level_format.name,
                "level_table": self.level_table.tolist()}


@cached_njit(inline="always")
def quantise_one(v, half):
    """The quantiser (specification): two's-complement code of one component and whether it
    clipped.

    Parameters
    ----------
    v : float
        The analog component, already times the AGC gain (full scale ``[-1, 1)``).
    half : int
        ``2^(N-1)`` for an ``N``-bit converter.

    Returns
    -------
    code : int
        ``c = clip(floor(v * 2^(N-1)), -2^(N-1), 2^(N-1) - 1)``, the signed code (offset
        binary adds ``2^(N-1)``).
    clipped : int
        1 when ``floor(v * 2^(N-1))`` lay outside that range (``v >= 1`` or ``v < -1``),
        else 0.

    Notes
    -----
    Mid-rise: floor (rounding toward minus infinity) of the float64 product, which is exact
    (a power-of-two scale); code ``c`` stands for the centre of its interval,
    ``(2c + 1) / 2^N``.  A numba kernel (``inline="always"``).
    """
    q = math.floor(v * half)
    if q > half - 1:
        return half - 1, 1
    if q < -half:
        return -half, 1
    return int(q), 0


@cached_njit
def _adc(x, gain, bits, offset, codes, clipped):
    """Kernel of :meth:`Adc.codes`: :func:`quantise_one` per component, interleaved, clips
    added to ``clipped[0]``."""
    half = 1 << (bits - 1)
    nclip = 0
    for n in range(x.size):
        ci, ki = quantise_one(x[n].real * gain, half)
        cq, kq = quantise_one(x[n].imag * gain, half)
        codes[2 * n] = ci + half if offset else ci
        codes[2 * n + 1] = cq + half if offset else cq
        nclip += ki + kq
    clipped[0] += nclip


@cached_njit
def _adc_levels(xf, gain, bits, table, uniform, levels, clipped):
    """ADC and decoder in one pass over the interleaved components ``xf`` (the production
    path; equal to ``decode(codes)``, tested): ``quantise_one`` written with ``min``/``max``
    and, for the uniform quantiser, the level ``2 c + 1`` computed rather than looked up,
    which lets the loop vectorise (4x)."""
    half = 1 << (bits - 1)
    hf = float(half)
    nclip = 0
    for n in range(xf.size):
        q = math.floor(xf[n] * gain * hf)
        qc = min(max(q, -hf), hf - 1.0)
        nclip += qc != q
        if uniform:
            levels[n] = 2 * int(qc) + 1
        else:
            levels[n] = table[int(qc) + half]
    clipped[0] += nclip


@cached_njit
def _decode(codes, table, offset, half, out):
    """Kernel of :meth:`Adc.decode`: ``out[i] = table[c + 2^(N-1)]`` for each code."""
    for i in range(codes.size):
        out[i] = table[codes[i] if offset else codes[i] + half]


class Adc:
    """Streaming ADC: float complex input -> integer codes (and decoded levels).

    Parameters
    ----------
    config : AdcConfig
        Converter and decoder.
    gain : float
        The input AGC's gain ``g`` (:meth:`AdcConfig.gain_for`), held for the scan.

    Attributes
    ----------
    clipped : numpy.ndarray
        int64, shape (1,): components clipped so far (reset 0); :meth:`codes` and calling
        the ADC add to it, :meth:`decode` does not.

    Notes
    -----
    No datapath state: blocks of any size give the same words.
    """

    def __init__(self, config: AdcConfig, gain: float):
        self.config, self.gain = config, float(gain)
        self.clipped = np.zeros(1, dtype=np.int64)
        self._table = config.level_table

    def codes(self, x: np.ndarray) -> np.ndarray:
        """Interleaved I/Q codes (the specification path, :func:`quantise_one`).

        Parameters
        ----------
        x : numpy.ndarray
            Complex analog samples before the gain, one per ADC sample.

        Returns
        -------
        numpy.ndarray
            int64, ``2 x.size`` words ``I, Q, I, ...``: the two's-complement value ``c``
            (``N`` bits) or the offset-binary word ``c + 2^(N-1)`` in ``[0, 2^N - 1]``.
            Clipped components are added to :attr:`clipped`.
        """
        c = self.config
        out = np.empty(2 * x.size, dtype=np.int64)
        _adc(np.ascontiguousarray(x, dtype=np.complex128), self.gain, c.bits,
             c.encoding == "offset", out, self.clipped)
        return out

    def decode(self, codes: np.ndarray) -> np.ndarray:
        """The decoder: interleaved codes to levels.

        Parameters
        ----------
        codes : numpy.ndarray
            Integer codes in the configured encoding, as :meth:`codes` makes them (not
            range-checked: an illegal code indexes outside the table).

        Returns
        -------
        numpy.ndarray
            int64 levels, same size, format :attr:`AdcConfig.level_format`:
            :attr:`AdcConfig.level_table` at index ``c + 2^(N-1)`` (``2c + 1``, or the
            ``vlbi2`` table).
        """
        out = np.empty(codes.size, dtype=np.int64)
        _decode(codes, self._table, self.config.encoding == "offset",
                1 << (self.config.bits - 1), out)
        return out

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Levels straight from the analog input (codes not kept): the production path.

        Equal to ``decode(codes(x))`` bit for bit (tests/firmware_model/test_adc.py), with
        the same clip count added to :attr:`clipped`; a fused kernel (``_adc_levels``).
        Returns int64 interleaved levels, ``2 x.size`` of them.
        """
        out = np.empty(2 * x.size, dtype=np.int64)
        xf = np.ascontiguousarray(x, dtype=np.complex128).view(np.float64)
        _adc_levels(xf, self.gain, self.config.bits, self._table,
                    self.config.mode == "uniform", out, self.clipped)
        return out


def reference_levels(x: np.ndarray, config: AdcConfig, gain: float) -> np.ndarray:
    """Numpy model of the ADC + decoder, for tests: interleaved levels.

    Parameters
    ----------
    x : numpy.ndarray
        Complex analog samples before the gain.
    config : AdcConfig
        Converter and decoder (the encoding plays no part).
    gain : float
        The input AGC's gain.

    Returns
    -------
    numpy.ndarray
        int64 levels ``I, Q, I, ...``, equal to ``Adc(config, gain)(x)``; clipping is not
        counted.
    """
    half = 1 << (config.bits - 1)
    v = np.stack([x.real, x.imag], axis=-1).ravel() * gain
    c = np.clip(np.floor(v * half), -half, half - 1).astype(np.int64)
    return config.level_table[c + half]


def _thresholds_and_levels(config: AdcConfig, sigma_fs: float):
    """Thresholds (in units of the input sigma) and decoded levels of each code interval."""
    half = 1 << (config.bits - 1)
    edges = np.arange(-half + 1, half) / half / sigma_fs  # code boundaries
    return edges, config.level_table.astype(float)


def bussgang(config: AdcConfig, sigma_fs: float | None = None) -> tuple[float, float, float]:
    """Gaussian-input statistics of the quantiser, per component, input sigma 1.

    Parameters
    ----------
    config : AdcConfig
        Converter and decoder.
    sigma_fs : float, optional
        Input sigma in full-scale units (default: the AGC target :attr:`~AdcConfig.target_rms`).

    Returns
    -------
    alpha : float
        ``E[x q]``, the Bussgang gain, in level units per sigma.
    var_q : float
        ``E[q^2]``, in level units squared.
    efficiency : float
        ``alpha^2 / var_q``: the correlation efficiency of two such quantisers for weak
        signals (2/pi for 1 bit; 0.8825 for ``vlbi2`` at its AGC target).

    Notes
    -----
    Exact Gaussian integrals (no sampling): the code boundaries ``k / 2^(N-1)`` FS
    (``k = -2^(N-1)+1 .. 2^(N-1)-1``) in units of sigma, the outer codes extending to
    +/-infinity (so clipping is included), ``q`` the decoded level of each code;
    ``alpha = sum_c q_c (phi(t_c) - phi(t_(c+1)))``, ``var_q = sum_c q_c^2 P(c)``
    (Thompson, Moran & Swenson 2017, sec. 8.3).
    """
    sigma_fs = config.target_rms if sigma_fs is None else sigma_fs
    t, lev = _thresholds_and_levels(config, sigma_fs)
    bounds = np.concatenate([[-np.inf], t, [np.inf]])
    p = np.diff(special.ndtr(bounds))  # P(code)
    pdf = np.exp(-0.5 * np.square(bounds)) / math.sqrt(2 * math.pi)
    pdf[~np.isfinite(bounds)] = 0.0
    ex = pdf[:-1] - pdf[1:]  # E[x; code] = phi(a) - phi(b)
    alpha = float(np.dot(lev, ex))
    var_q = float(np.dot(lev**2, p))
    return alpha, var_q, alpha**2 / var_q


def efficiency(config: AdcConfig, sigma_fs: float | None = None) -> float:
    """Correlation efficiency ``eta`` of the quantiser for a Gaussian input.

    Parameters
    ----------
    config : AdcConfig
        Converter and decoder.
    sigma_fs : float, optional
        Input sigma in full-scale units (default: the AGC target).

    Returns
    -------
    float
        ``alpha^2 / var_q`` of :func:`bussgang`, in (0, 1].
    """
    return bussgang(config, sigma_fs)[2]
