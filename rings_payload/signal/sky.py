"""The sky signal at one GEO receiver, at the receiver's input rate: every tone of the plan
and the thermal noise.

Each receiver sees tone k with phase (paper eqs. 6-9, in the time domain)::

    Phi_jk(t) = 2 pi f_k (1 + y) (t - tau_j(t)) + phi_k

with ``tau_j(t)`` the light time solved per sample (Doppler follows from ``d tau/dt``; it is
not added as a separate formula), ``y`` the spacecraft oscillator's fractional frequency
offset and ``phi_k`` a common transmitter phase.  The receiver's nominal LO removes
``2 pi f_k t`` exactly, so the sky samples here carry (in cycles, relative to the model
reference ``tau_ref``, whose common phase is absorbed in ``phi_k``)::

    c = -frac(f_k dtau_j(t)) + y f_k (t - dtau_j(t)) + phi_k / (2 pi)

and, for a receiver clock ahead by ``x(t)`` (its LO phase is ``2 pi f (t + x)``), ``-f_k x``;
plus, for a tone carrying telemetry (``modulation = "pm-bpsk"``), the phase ``m d_i / (2 pi)``
cycles with ``d_i = +/-1`` the symbol sent at emission time (index ``floor((t - dtau) R)``): a
residual carrier of power ``cos^2 m`` and data sidebands, a wideband signal common to both
stations (the FX mode's); plus thermal noise: circular complex Gaussian of variance ``D`` per
input sample when the tone amplitude is ``sqrt(SNR)``, so that after a D-sample average the
per-sample SNR is ``SNR``.

Evaluating ``c`` exactly (split precision, a Chebyshev series and two trigonometric calls per
sample and tone) costs ~50 ns a sample; :func:`add_tones` does it at six points per block of
:data:`ANCHOR_SAMPLES` and runs a quadratic phase between them as a phasor recursion
(``p <- p r``, ``r <- r rr``), checked per block against the exact phase, for ~2 ns a sample
and tone.  ``exact=True`` keeps the per-sample evaluation (:func:`_sky_multi`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import uint64

from rings_payload.geometry.delaypoly import DelayPolynomial, series_at
from rings_payload.numerics.jit import cached_njit
from rings_payload.numerics.phasor import (
    OFFSETS,
    anchor_offsets,
    chains_add,
    check_tolerance,
    fit_block,
)
from rings_payload.numerics.splitphase import frac_product


@cached_njit(inline="always")
def symbol(i, seed):
    """The transmitter's data symbol ``i`` (+1 or -1): bit 0 of splitmix64(i, seed), a
    counter-based generator, so any symbol is known exactly at any delay.

    Parameters
    ----------
    i : int
        Symbol index (a negative index wraps modulo 2^64).
    seed : int
        The tone's symbol seed.

    Returns
    -------
    float
        ``+1.0`` if bit 0 of the mixed word is set, else ``-1.0``.

    Notes
    -----
    ``z = i + seed * 0x9E3779B97F4A7C15 (mod 2^64)``, then SplitMix64's output function
    (Steele, Lea & Flood 2014, with Stafford's "Mix13": xor-shifts 30, 27, 31 and
    multipliers ``0xBF58476D1CE4E5B9``, ``0x94D049BB133111EB``).  Compiled for the sky
    kernels (``inline="always"``).
    """
    z = uint64(i) + uint64(seed) * uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> uint64(30))) * uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> uint64(27))) * uint64(0x94D049BB133111EB)
    z = z ^ (z >> uint64(31))
    return 1.0 if (z & uint64(1)) else -1.0


TRANSITION = 0.5  # fraction of a symbol over which the data level turns (raised cosine)


@cached_njit(inline="always")
def data_level(u, seed):
    """The modulating data at ``u`` symbols (emission time x symbol rate): the level of
    symbol ``floor(u)``, turning to the next one with a raised-cosine transition over the
    last :data:`TRANSITION` of the symbol (a compact spectrum, as shaped telemetry has).

    Parameters
    ----------
    u : float
        Position in symbols: emission time (s) times the symbol rate (Hz).
    seed : int
        The tone's symbol seed (:func:`symbol`).

    Returns
    -------
    float
        In [-1, 1]: ``d_i`` for ``r = u - floor(u) < 1 - TRANSITION``, else
        ``(1 - w) d_i + w d_{i+1}`` with ``w = sin^2(pi/2 (r - (1 - TRANSITION)) /
        TRANSITION)`` (from 0 to 1 over the transition).
    """
    i = math.floor(u)
    r = u - i
    d0 = symbol(int(i), seed)
    if r < 1.0 - TRANSITION:
        return d0
    w = math.sin(0.5 * math.pi * (r - (1.0 - TRANSITION)) / TRANSITION) ** 2
    return (1.0 - w) * d0 + w * symbol(int(i) + 1, seed)


@cached_njit(inline="always")
def _tone_cycles(fp, f, q, dtau, t, y, phi, x, if_c0, if_step, npos):
    """Tone phase (cycles in [0, 1), before modulation) for one sample: ``fp`` is
    ``frac(f tau0[i])``, ``q`` the series of interval ``i``, ``t`` the true time, ``x`` the
    clock error, ``npos`` the sample position whose IF phase ``f_IF T`` is added."""
    c = -(fp + f * q) + y * f * (t - dtau) + phi - f * x
    if if_step != 0.0:  # IF offset: f_IF T_n = f_IF T_0 + (f_IF / f_s) (n0 + n)
        c += if_c0 + frac_product(npos, if_step)
    return c - math.floor(c)


@cached_njit
def _sky_multi(t, x_lo, f, y, phi_cycles, amp, t_lo, h, tau0, coef, if_c0, if_step, n0,
               mod_cycles, sym_rate, sym_seed, out):
    """The reference synthesis, every phase evaluated at every sample: true times ``t``,
    clock errors ``x_lo`` (empty: none); the series once per sample, each tone's
    ``frac(f tau0[i])`` once per polynomial interval."""
    nt = f.size
    fp = np.zeros(nt)
    last = -1
    for n in range(t.size):
        i, q = series_at(t[n], t_lo, h, tau0, coef)
        if i != last:
            for k in range(nt):
                fp[k] = frac_product(f[k], tau0[i])
            last = i
        dtau = tau0[i] + q
        xn = x_lo[n] if x_lo.size else 0.0
        acc = 0.0 + 0.0j
        for k in range(nt):
            c = _tone_cycles(fp[k], f[k], q, dtau, t[n], y, phi_cycles[k], xn, if_c0[k],
                             if_step[k], float(n0 + n))
            if sym_rate[k] > 0.0:  # telemetry: the symbol sent at emission time t - dtau
                c += mod_cycles[k] * data_level((t[n] - dtau) * sym_rate[k], sym_seed[k])
            ph = 2.0 * math.pi * c
            acc += amp[k] * complex(math.cos(ph), math.sin(ph))
        out[n] += acc


ANCHOR_SAMPLES = 512  # block of the anchored synthesis (rings_payload.numerics.phasor)
# Largest difference between the quadratic and the exact phase at the check anchors, in
# cycles, for a block to be synthesised by recursion; blocks beyond it (a clock time or
# frequency jump inside them) are evaluated sample by sample with _sky_multi.  Smooth
# delays and clocks stay ~1e-9 cycles off (the float64 limit of f * dtau, see
# geometry.delaypoly), far below a tone's thermal phase noise.  Late in long sessions the
# time's own rounding sets a coarser floor (phasor.check_tolerance).
PHASE_TOL_CYCLES = 1e-8


@cached_njit
def _sky_anchored(count, T0, rate, n0, x_anch, lo_anch, f, y, phi_cycles, amp, t_lo, h, tau0,
                  coef, if_c0, if_step, mod_cycles, sym_rate, sym_seed, L, tol, out, bad):
    """The tones of :func:`_sky_multi` over ``count`` samples at station times
    ``T0 + (n0 + n) / rate``, exact at the anchors (clock errors ``x_anch`` there, 6 per
    block), by :mod:`rings_payload.numerics.phasor` recursion between; the symbol position (emission
    time times symbol rate) linear per block; ``lo_anch``: a mixer phase subtracted (cycles,
    at the anchors).  Blocks that fail the check are flagged in ``bad`` and left
    untouched."""
    nt = f.size
    c = np.empty((nt, 6))
    u = np.empty((nt, 6))
    fit = np.empty((nt, 3))
    tp = 2.0 * math.pi
    for b in range(bad.size):
        s = b * L
        lb = min(L, count - s)
        for j in range(6):
            o = 1.0 if j == 1 else OFFSETS[j] * lb
            npos = float(n0 + s) + o
            xj = x_anch[6 * b + j]
            t = T0 + npos / rate - xj
            i, q = series_at(t, t_lo, h, tau0, coef)
            dtau = tau0[i] + q
            for k in range(nt):
                c[k, j] = _tone_cycles(frac_product(f[k], tau0[i]), f[k], q, dtau, t, y,
                                       phi_cycles[k], xj, if_c0[k], if_step[k],
                                       npos) - lo_anch[6 * b + j]
                u[k, j] = (t - dtau) * sym_rate[k]
        ok = True
        for k in range(nt):
            good, fit[k, 0], fit[k, 1], fit[k, 2] = fit_block(c[k], lb, tol)
            ok = ok and good and abs(0.5 * (u[k, 0] + u[k, 5]) - u[k, 3]) <= tol
        if not ok:
            bad[b] = True
            continue
        for k in range(nt):
            c0, beta, alpha = fit[k, 0], fit[k, 1], fit[k, 2]
            if sym_rate[k] == 0.0:
                chains_add(out, s, lb, c0, beta, alpha, amp[k])
                continue
            # telemetry: the carrier phasor times exp(2 pi j m d), d = data_level, one chain
            pk = amp[k] * complex(math.cos(tp * c0), math.sin(tp * c0))
            rk = complex(math.cos(tp * (beta + alpha)), math.sin(tp * (beta + alpha)))
            rrk = complex(math.cos(tp * 2.0 * alpha), math.sin(tp * 2.0 * alpha))
            mck = complex(math.cos(tp * mod_cycles[k]), math.sin(tp * mod_cycles[k]))
            mu = (u[k, 5] - u[k, 0]) / lb
            for n in range(lb):
                dl = data_level(u[k, 0] + mu * n, sym_seed[k])
                if dl == 1.0:
                    v = pk * mck
                elif dl == -1.0:
                    v = pk * mck.conjugate()
                else:
                    g = tp * mod_cycles[k] * dl
                    v = pk * complex(math.cos(g), math.sin(g))
                out[s + n] += v
                pk *= rk
                rk *= rrk


def add_tones(out: np.ndarray, tones: list, t_ref_s: float, sample_rate_hz: float, n0: int,
              clock=None, if_hz: list[float] | None = None, exact: bool = False,
              lo=None) -> None:
    """Add all ``tones`` of one station (they share its delay model) to ``out``, sampled at
    the station times ``T_n = t_ref_s + (n0 + n) / sample_rate_hz`` by a receiver whose clock
    (and LO) is ahead by ``clock.x_s(T)`` (None: a perfect clock), each tone at its IF
    offset ``if_hz`` from the LO (phase ``f_IF T_n``, formed as
    ``frac(f_IF t_ref) + frac((n0 + n) f_IF / f_s)``).

    ``exact``: every phase at every sample (:func:`_sky_multi`, the reference); otherwise
    the anchored recursion (module notes above; agreement to :data:`PHASE_TOL_CYCLES`,
    tested).  The true time of a sample is ``t = T - x(T)`` (``x`` evaluated at the station
    time: the difference is ``x x'``, below 1e-20 s for the clocks modelled).

    ``lo``: a mixer after the sky, ``T -> psi(T)`` cycles (vectorised, e.g. the fast
    receiver's NCO): the tones are added times ``exp(-2 pi j psi(T_n))``, the mixing
    folded into the same recursion.

    Parameters
    ----------
    out : numpy.ndarray
        complex128 samples, added to in place; its size is the sample count.
    tones : list of SkyTone
        The station's tones.  Only ``tones[0].delay`` and ``tones[0].y`` are read: every
        tone is given the first one's delay model and oscillator offset.
    t_ref_s : float
        Station time of sample 0 of the stream (s from the epoch); ``out[0]`` is stream
        sample ``n0``.
    sample_rate_hz : float
        The input sample rate ``f_s`` (Hz).
    n0 : int
        Index of ``out[0]`` in the station's sample stream.
    clock : object, optional
        The receiver clock, with ``x_s(T)`` (s, vectorised over station times); None: perfect.
    if_hz : list of float, optional
        Each tone's IF offset from the LO (Hz); None: all 0.
    exact : bool, optional
        Evaluate every phase at every sample instead of the anchored recursion.
    lo : callable, optional
        ``T -> psi(T)``, a mixer phase (cycles) removed from the tones.

    Notes
    -----
    Tone k of sample n, at true time ``t = T_n - x`` with ``dtau = dtau(t)`` and ``x`` the
    clock error at ``T_n``, adds ``amp_k exp(2 pi j c)`` with (cycles)::

        c = -frac(f_k dtau) + y f_k (t - dtau) + phi_k - f_k x + f_IF,k T_n
            + m_k d((t - dtau) R_k) / (2 pi) - psi(T_n)

    (``d`` :func:`data_level`, present for tones with a symbol rate ``R_k > 0``).  The
    anchored path evaluates ``c`` at six anchors per block of :data:`ANCHOR_SAMPLES`
    (clock and ``lo`` at those station times only), fits a quadratic per tone
    (:func:`rings_payload.numerics.phasor.fit_block`) and runs the phasor recursion;
    blocks whose check fails against the tolerance of
    :func:`rings_payload.numerics.phasor.check_tolerance` (``PHASE_TOL_CYCLES``, or the
    float64 time's own limit for ``max|f| x`` the delay model's rate bound) are redone
    with the exact evaluation.
    """
    count = out.size
    if count == 0:
        return
    d = tones[0].delay
    arr = lambda v, dt=float: np.array(v, dtype=dt)  # noqa: E731
    if_hz = [0.0] * len(tones) if if_hz is None else if_hz
    f = arr([tn.freq_hz for tn in tones])
    phi = arr([tn.phase_cycles for tn in tones])
    amp = arr([tn.amplitude for tn in tones])
    if_c0 = arr([(fi * t_ref_s) % 1.0 for fi in if_hz])
    if_step = arr([fi / sample_rate_hz for fi in if_hz])
    mod = (arr([tn.mod_cycles for tn in tones]), arr([tn.symbol_rate_hz for tn in tones]),
           arr([tn.symbol_seed for tn in tones], np.int64))

    def reference(a: int, b: int) -> None:
        """Add the exact synthesis of samples ``a`` to ``b`` (excluded) to ``out[a:b]``.

        Parameters
        ----------
        a, b : int
            Sample range within ``out``.
        """
        T = t_ref_s + (n0 + np.arange(a, b, dtype=float)) / sample_rate_hz
        x = np.zeros(0) if clock is None else np.ascontiguousarray(clock.x_s(T), dtype=float)
        t = T if clock is None else T - x
        if lo is None:
            _sky_multi(t, x, f, tones[0].y, phi, amp, d.t_lo_s, d.h_s, d.tau0_s, d.coef,
                       if_c0, if_step, int(n0) + a, *mod, out[a:b])
            return
        part = np.zeros(b - a, dtype=np.complex128)
        _sky_multi(t, x, f, tones[0].y, phi, amp, d.t_lo_s, d.h_s, d.tau0_s, d.coef, if_c0,
                   if_step, int(n0) + a, *mod, part)
        out[a:b] += part * np.exp(-2j * np.pi * np.asarray(lo(T)))

    if exact:
        reference(0, count)
        return
    L = ANCHOR_SAMPLES
    offs = anchor_offsets(count, L)
    nb = offs.shape[0]
    T_anch = t_ref_s + (n0 + offs.ravel()) / sample_rate_hz
    x = np.zeros(offs.size) if clock is None else np.ascontiguousarray(clock.x_s(T_anch),
                                                                        dtype=float)
    lo_anch = np.zeros(offs.size) if lo is None else np.ascontiguousarray(lo(T_anch),
                                                                          dtype=float)
    bad = np.zeros(nb, dtype=np.bool_)
    tol = check_tolerance(PHASE_TOL_CYCLES, float(np.max(np.abs(f))) * d.max_rate,
                          float(np.max(np.abs(T_anch))))
    _sky_anchored(count, float(t_ref_s), float(sample_rate_hz), int(n0), x, lo_anch, f,
                  tones[0].y, phi, amp, d.t_lo_s, d.h_s, d.tau0_s, d.coef, if_c0, if_step,
                  *mod, L, tol, out, bad)
    for b in np.flatnonzero(bad):
        reference(int(b) * L, min(count, (int(b) + 1) * L))


class SkyTone:
    """One tone as one station sees it: frequency, delay model, amplitude, the spacecraft
    oscillator's offset, the common transmitter phase and any telemetry modulation.

    Parameters
    ----------
    freq_hz : float
        Sky frequency ``f_k`` (Hz).
    delay : DelayPolynomial
        The station's ``dtau(t)`` model (true geometry).
    amplitude : float
        Tone amplitude (linear; module notes: ``sqrt(SNR)`` against noise of variance
        ``D`` per input sample).
    frac_freq_offset : float
        ``y``, the spacecraft oscillator's fractional frequency offset (stored as ``y``).
    phase_rad : float
        ``phi_k``, the common transmitter phase (rad; stored as ``phase_cycles`` in [0, 1)).
    mod_index_rad : float, optional
        Telemetry modulation index ``m`` (rad; stored as ``mod_cycles = m / (2 pi)``).
    symbol_rate_hz : float, optional
        Telemetry symbol rate (Hz); 0: an unmodulated tone.
    symbol_seed : int, optional
        The seed of the symbol stream (:func:`symbol`).
    """

    def __init__(self, freq_hz: float, delay: DelayPolynomial, amplitude: float,
                 frac_freq_offset: float, phase_rad: float, mod_index_rad: float = 0.0,
                 symbol_rate_hz: float = 0.0, symbol_seed: int = 0):
        self.mod_cycles = mod_index_rad / (2 * np.pi)
        self.symbol_rate_hz, self.symbol_seed = float(symbol_rate_hz), int(symbol_seed)
        self.freq_hz, self.delay, self.amplitude = float(freq_hz), delay, float(amplitude)
        self.y, self.phase_cycles = float(frac_freq_offset), (phase_rad / (2 * np.pi)) % 1.0


@cached_njit
def _add_noise(rng, sigma, out):
    """``out[n] += sigma (N1 + j N2)``, the normals drawn real part first."""
    for n in range(out.size):
        re = rng.standard_normal()
        im = rng.standard_normal()
        out[n] += complex(re * sigma, im * sigma)


def add_thermal_noise(out: np.ndarray, rng: np.random.Generator, variance: float) -> None:
    """Add circular complex Gaussian noise of ``variance`` per sample to ``out`` (complex128),
    in place: real and imaginary parts ``N(0, variance / 2)`` taken alternately from
    ``rng.standard_normal`` (numba's implementation of numpy's ziggurat on ``rng``'s bit
    generator: the same numbers as ``rng.standard_normal(2 * out.size)``, tested, without the
    temporary arrays).

    Parameters
    ----------
    out : numpy.ndarray
        complex128 samples, added to in place.
    rng : numpy.random.Generator
        The noise stream (advanced by ``2 * out.size`` normals).
    variance : float
        ``E|n|^2`` per complex sample (>= 0).
    """
    _add_noise(rng, math.sqrt(variance / 2.0), out)
