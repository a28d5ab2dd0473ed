"""Power-law clock noise: generation of the time error x(t) and its analytic Allan variance.

Model (IEEE Std 1139; NIST SP 1065 sec. 5): one-sided fractional-frequency PSD
``S_y(f) = sum_a h_a f^a`` for ``a`` in {2, 1, 0, -1, -2} (white PM, flicker PM, white FM,
flicker FM, random-walk FM), up to the high cut-off ``f_h = 1/(2 tau0)``.  Analytic Allan
variances (SP 1065 Table 5; Barnes et al. 1971)::

    white PM    3 f_h h2 / (4 pi^2 tau^2)
    flicker PM  h1 (1.038 + 3 ln(2 pi f_h tau)) / (4 pi^2 tau^2)
    white FM    h0 / (2 tau)
    flicker FM  2 ln2 h_-1
    RW FM       (2 pi^2 / 3) h_-2 tau

Generation, streaming in bounded memory (the state is a few dozen floats).  The FM terms
are generated so that ``x_n`` are exact samples ``x(n tau0)`` of a continuous-time process
(``y_n`` is the average of ``y(t)`` over ``[n tau0, (n + 1) tau0]``); the formulas above for
white, flicker and RW FM hold for such samples at every ``tau = m tau0``, ``m >= 1``, not
only for ``tau >> tau0``:

* white PM: ``x_n`` white, variance ``h2 f_h / (4 pi^2)`` (its formula is exact at every m);
* white FM: ``y_n`` white, variance ``h0 / (2 tau0)`` (the average of white ``y(t)``);
* RW FM: ``y(t)`` a Brownian motion ``W`` of diffusion ``2 pi^2 h_-2`` per second, ``y_n =
  W_n + dW_n / 2 + sqrt(2 pi^2 h_-2 tau0 / 12) z`` its exact average over the step (``dW_n``
  the step's increment; ``y_n = W_n`` alone, as before issue 18, adds ``1 / (2 m^2)`` to the
  variance ratio: 22 % in deviation at ``tau0``); ``x_{n+1} = x_n + tau0 y_n``;
* flicker FM: ``y(t)`` a sum of Ornstein-Uhlenbeck relaxations with corners four per decade
  from ``f_min / 2`` to past ``10 / tau0``, weighted (non-negative least squares) so that
  the sum's PSD is ``h_-1 / f`` within 0.01 dB over ``[4 f_min, 1 / tau0]`` (0.2 dB at the
  fit's top, ``10 / tau0``; :func:`relaxation_bank`) -- the classical
  superposition-of-relaxations construction of 1/f noise (van der Ziel 1950, *Physica* 16,
  359) -- each stepped with its exact average over the step (:func:`_ou_step`; two normals
  per relaxation per sample).  Its Allan deviation, computed exactly from these coefficients
  (tests/clocks/test_flicker_fm.py), is ``sqrt(2 ln2 h_-1)`` within 2e-4 at every ``tau =
  m tau0`` from ``tau0`` to ``1 / (80 f_min)`` (5e-4 at ``1 / (40 f_min)``, half the span
  with the emulator's ``f_min``).  The step averages' spectrum is not ``h_-1 / f`` up to
  ``f_h``: it is ``sum_k h_-1 sinc^2((f + k / tau0) tau0) / |f + k / tau0|`` (aliased),
  0.85 ``h_-1 / f`` at ``f_h``.  A discrete bank fitted to ``h_-1 / f`` on ``[0, f_h]``
  (the generator before issue 18; 1.15 ``h_-1 / f`` at ``f_h``) has more power than that
  near ``f_h``, and an exact Allan deviation 9.0 %, 3.9 %, 1.7 % and 0.35 % above
  ``sqrt(2 ln2 h_-1)`` at ``tau0, 2 tau0, 4 tau0, 8 tau0``;
* flicker PM: a sum of stationary AR(1) sequences on ``x`` with poles four per decade from
  ``f_min`` to ``f_h``, fitted so that its PSD is ``h_1 / (4 pi^2 f)`` on ``[4 f_min, f_h]``
  (:func:`flicker_bank`), the discrete process for which the formula above (an
  approximation for ``2 pi f_h tau >> 1``) is meant; its exact Allan deviation is 3.3 %
  below the formula at ``tau0`` and within 0.5 % from ``2 tau0`` on.

Every sample draws the same number of normal deviates in the same order, so a series is
bit-identical whatever the chunk sizes.

Size: over 400 lines with its numpydoc, under 300 of code; the analytic variances, the
generator and the spectra the rest of the package integrates (``psd_y``, the wander) belong
together.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import nnls

from rings_payload.numerics.jit import cached_njit

ALPHAS = (2, 1, 0, -1, -2)
NAMES = {2: "white PM", 1: "flicker PM", 0: "white FM", -1: "flicker FM", -2: "random-walk FM"}


def avar_components(h: dict, tau_s, tau0_s: float = 1.0) -> dict:
    """Analytic Allan variance of each power-law term at ``tau_s`` (dict alpha -> array).

    Parameters
    ----------
    h : dict
        ``{alpha: h_alpha}`` of ``S_y(f) = sum h_alpha f^alpha`` (one-sided; missing
        alphas count as 0).
    tau_s : float or array_like
        Averaging times (s).
    tau0_s : float, optional
        Sample spacing (s), setting the high cut-off ``f_h = 1 / (2 tau0_s)`` of the PM
        terms.

    Returns
    -------
    dict
        ``{alpha: sigma_y^2(tau)}`` for every alpha in :data:`ALPHAS` (arrays the shape of
        ``tau_s``), by the formulas of the module notes (NIST SP 1065 Table 5).
    """
    tau = np.asarray(tau_s, dtype=float)
    fh = 0.5 / tau0_s
    out = {}
    for a in ALPHAS:
        ha = float(h.get(a, 0.0))
        if a == 2:
            v = 3 * fh * ha / (4 * np.pi**2 * tau**2)
        elif a == 1:
            v = ha * (1.038 + 3 * np.log(2 * np.pi * fh * tau)) / (4 * np.pi**2 * tau**2)
        elif a == 0:
            v = ha / (2 * tau)
        elif a == -1:
            v = 2 * np.log(2) * ha + 0 * tau
        else:
            v = 2 * np.pi**2 / 3 * ha * tau
        out[a] = v
    return out


def sigma_y(h: dict, tau_s, tau0_s: float = 1.0):
    """Analytic Allan deviation of the sum of the power-law terms.

    Parameters
    ----------
    h : dict
        ``{alpha: h_alpha}`` (as :func:`avar_components`).
    tau_s : float or array_like
        Averaging times (s).
    tau0_s : float, optional
        Sample spacing (s), for the PM terms' cut-off.

    Returns
    -------
    numpy.ndarray or numpy.float64
        ``sqrt(sum_alpha sigma_alpha^2(tau))``, the shape of ``tau_s``.

    Examples
    --------
    A flicker-FM floor: ``h_-1 = sigma^2 / (2 ln 2)`` gives ``sigma`` at every tau.

    >>> float(sigma_y({-1: 1e-24 / (2 * np.log(2))}, 1000.0))
    1e-12
    """
    return np.sqrt(sum(avar_components(h, tau_s, tau0_s).values()))


def dominant_alpha(h: dict, tau_s: float, tau0_s: float = 1.0) -> int:
    """The power-law term with the largest Allan variance at ``tau_s``.

    Parameters
    ----------
    h : dict
        ``{alpha: h_alpha}`` (as :func:`avar_components`).
    tau_s : float
        Averaging time (s).
    tau0_s : float, optional
        Sample spacing (s).

    Returns
    -------
    int
        That ``alpha`` (2, 1, 0, -1 or -2); on a tie the first in :data:`ALPHAS` order, so
        an all-zero ``h`` gives 2.
    """
    comp = avar_components(h, tau_s, tau0_s)
    return max(comp, key=lambda a: float(comp[a]))


def psd_y(h: dict, f_hz: np.ndarray) -> np.ndarray:
    """The one-sided fractional-frequency PSD ``S_y(f) = sum_a h_a f^a`` (1/Hz).

    Parameters
    ----------
    h : dict
        ``{alpha: h_alpha}`` (missing alphas: 0).
    f_hz : ndarray
        Fourier frequencies, Hz (positive).

    Returns
    -------
    ndarray
        ``S_y`` at ``f_hz``; the powers are integer products (``f^-2`` as ``1 / (f f)``).

    Examples
    --------
    White FM ``h_0`` plus random-walk FM ``h_-2 / f^2`` at 0.5 Hz:

    >>> round(float(psd_y({0: 2e-24, -2: 1e-24}, np.array([0.5]))[0]) * 1e24, 12)
    6.0
    """
    f = np.asarray(f_hz, dtype=float)
    sy = np.zeros_like(f)
    for a in ALPHAS:  # the terms a clock has (integer powers: no general pow)
        if h.get(a, 0.0):
            sy += float(h[a]) * (f ** a if a >= -1 else 1.0 / (f * f))
    return sy


def line_residual_rms_s(h: dict, span_s: float, f_h_hz: float = 5.0) -> float:
    """Rms of the time error about its least-squares line over a span: the clock's *wander*.

    A receiver that removes a clock's offset and rate over a span still sees what is left
    of ``x(t)``; at carrier frequency ``f`` it is ``2 pi f`` times this in phase.

    Parameters
    ----------
    h : dict
        ``{alpha: h_alpha}`` of ``S_y(f)`` (as :func:`avar_components`).
    span_s : float
        The span ``T`` (s).
    f_h_hz : float, optional
        High cut-off of the integral (Hz); the default is the Nyquist rate of the
        correlator's 0.1 s segments.

    Returns
    -------
    float
        ``sqrt(int_0^f_h S_x(f) [1 - c0^2 - c1^2] df)`` (s), averaged over the span.

    Notes
    -----
    ``S_x(f) = S_y(f) / (2 pi f)^2``.  A sinusoid of random phase at frequency ``f`` keeps,
    after the fit of ``1`` and ``t`` over ``[-T/2, T/2]``, the fraction ``1 - c0^2 - c1^2`` of
    its mean square, with ``a = pi f T``, ``c0 = sin(a) / a`` (its projection on the constant)
    and ``c1 = sqrt(3) (sin(a) - a cos(a)) / a^2`` (on ``sqrt(12) t / T``); the fraction goes
    as ``a^4 / 45`` for small ``a``, so even random-walk FM (``S_x ~ f^-4``) is integrable.
    The integral is a trapezoid sum over 20 000 log-spaced frequencies from ``1e-6 / T``.

    Examples
    --------
    White FM ``h_0`` over ``T``: the residual of a random walk about its line,
    ``sqrt(h_0 T / 30)`` (a Brownian bridge's rms about its line is ``sqrt(D T / 15)`` with
    ``D = h_0 / 2``, the walk's diffusion per second squared).

    >>> round(line_residual_rms_s({0: 1e-22}, 120.0, 1e4) / math.sqrt(1e-22 * 120 / 30), 3)
    1.0
    """
    f = np.geomspace(1e-6 / span_s, f_h_hz, 20000)
    a = np.pi * f * span_s
    sa, ca = np.sin(a), np.cos(a)
    small = a < 1e-2
    keep = np.where(small, a**4 / 45.0,
                    1.0 - (sa / np.where(small, 1.0, a)) ** 2
                    - 3.0 * ((sa - a * ca) / np.where(small, 1.0, a * a)) ** 2)
    return float(np.sqrt(np.trapezoid(psd_y(h, f) / (2 * np.pi * f) ** 2 * keep, f)))


def _ar1_psd(f, rho, tau0):
    """One-sided PSD of a unit-variance AR(1) sequence sampled every ``tau0``."""
    return 2 * tau0 * (1 - rho**2) / (1 - 2 * rho * np.cos(2 * np.pi * f * tau0) + rho**2)


def flicker_bank(h_flicker: float, tau0_s: float, f_min_hz: float, per_decade: int = 4):
    """Poles ``rho`` and amplitudes of AR(1) processes whose sum has PSD ``h/f``.

    Parameters
    ----------
    h_flicker : float
        ``h`` of the one-sided PSD ``h / f`` to synthesise (units of the process squared).
    tau0_s : float
        Sample spacing (s); the fit runs up to ``f_h = 1 / (2 tau0_s)``.
    f_min_hz : float
        Lowest frequency of the 1/f shape (Hz).
    per_decade : int, optional
        Poles per decade.

    Returns
    -------
    rho : numpy.ndarray
        AR(1) coefficients ``exp(-2 pi f_k tau0)`` of the kept poles.
    amp : numpy.ndarray
        Their amplitudes ``sqrt(w_k h_flicker)`` (multiplying unit-variance AR(1)
        sequences).

    Notes
    -----
    Corner frequencies ``f_k = f_min 10^(k / per_decade) / 2``, ``k = 0 ..
    ceil(per_decade log10(f_h / f_min)) + 1``, those below ``2 f_h`` kept.  The weights
    ``w_k >= 0`` solve ``sum_k w_k S_k(f) f = 1`` in the least-squares sense (``nnls``) on
    400 log-spaced frequencies in ``[4 f_min, f_h]``, ``S_k`` the one-sided PSD of a
    unit-variance AR(1) sequence (:func:`_ar1_psd`); poles with ``w_k = 0`` are dropped.
    """
    fh = 0.5 / tau0_s
    n_dec = math.log10(fh / f_min_hz)
    fk = f_min_hz * 10 ** (np.arange(int(math.ceil(n_dec * per_decade)) + 2) / per_decade) / 2
    fk = fk[fk < 2 * fh]
    rho = np.exp(-2 * np.pi * fk * tau0_s)
    fgrid = np.geomspace(4 * f_min_hz, fh, 400)
    A = np.stack([_ar1_psd(fgrid, r, tau0_s) for r in rho], axis=1) * fgrid[:, None]
    w, _ = nnls(A, np.ones_like(fgrid))  # relative fit of S(f) f = 1
    keep = w > 0
    return rho[keep], np.sqrt(w[keep] * h_flicker)


def _ou_psd(f, fc):
    """One-sided PSD of a unit-variance Ornstein-Uhlenbeck process of corner ``fc`` (Hz)."""
    return 2.0 / (np.pi * fc) / (1.0 + (f / fc) ** 2)


def relaxation_bank(h_flicker: float, tau0_s: float, f_min_hz: float, per_decade: int = 4):
    """Corners and amplitudes of continuous-time relaxations whose sum has PSD ``h/f``.

    Parameters
    ----------
    h_flicker : float
        ``h`` of the one-sided PSD ``h / f`` to synthesise (units of the process squared
        times Hz^0: ``h_-1`` for flicker FM).
    tau0_s : float
        Sample spacing (s); the fit runs up to ``f_top = 10 / tau0_s`` (20 times
        ``f_h = 1 / (2 tau0_s)``), so the samples' Allan variance does not feel its top.
    f_min_hz : float
        Lowest frequency of the 1/f shape (Hz).
    per_decade : int, optional
        Corners per decade.

    Returns
    -------
    fc_hz : numpy.ndarray
        Corner frequencies ``f_k`` (Hz) of the kept relaxations (Ornstein-Uhlenbeck
        processes of rate ``2 pi f_k``).
    amp : numpy.ndarray
        Their amplitudes ``sqrt(w_k h_flicker)`` (multiplying unit-variance processes).

    Notes
    -----
    Corners ``f_k = f_min 10^(k / per_decade) / 2``, ``k = 0 .. ceil(per_decade
    log10(f_top / f_min)) + 1``.  The weights ``w_k >= 0`` solve ``sum_k w_k L_k(f) f = 1``
    in the least-squares sense (``nnls``) on 400 log-spaced frequencies in ``[4 f_min,
    f_top]``, ``L_k(f) = 2 / (pi f_k (1 + (f / f_k)^2))`` the one-sided PSD of a
    unit-variance relaxation; those with ``w_k = 0`` are dropped.

    Examples
    --------
    The sum's PSD is ``h / f`` within 0.01 dB from ``4 f_min`` to ``2 f_h``:

    >>> fc, amp = relaxation_bank(2.0, 1.0, 1e-5)
    >>> f = np.geomspace(4e-5, 1.0, 500)
    >>> s_db = 10 * np.log10(f * sum(a * a * _ou_psd(f, c) for c, a in zip(fc, amp)) / 2.0)
    >>> bool(np.abs(s_db).max() < 0.01)
    True
    """
    f_top = 10.0 / tau0_s
    n_dec = math.log10(f_top / f_min_hz)
    fk = f_min_hz * 10 ** (np.arange(int(math.ceil(n_dec * per_decade)) + 2) / per_decade) / 2
    fgrid = np.geomspace(4 * f_min_hz, f_top, 400)
    A = np.stack([_ou_psd(fgrid, c) for c in fk], axis=1) * fgrid[:, None]
    w, _ = nnls(A, np.ones_like(fgrid))  # relative fit of S(f) f = 1
    keep = w > 0
    return fk[keep], np.sqrt(w[keep] * h_flicker)


def _ou_step(fc_hz, tau0_s: float):
    """Exact one-step coefficients of unit-variance relaxations and their step averages.

    Over one step, given the state ``u`` at its start, ``u' = rho u + b z1`` and the
    average over the step ``ubar = cm u + c1 z1 + c2 z2`` (``z1``, ``z2`` standard normals)
    reproduce the joint law of ``(u(tau0), (1/tau0) int_0^tau0 u dt)``: with ``L = 2 pi f_c
    tau0``, ``g = 1 - e^-L``, ``Var(u'|u) = 1 - e^-2L``, ``E[ubar|u] = u g / L``,
    ``Cov(u', ubar|u) = g^2 / L`` and ``Var(ubar|u) = (2 L - 3 + 4 e^-L - e^-2L) / L^2``
    (its numerator summed as the series ``sum_{k>=3} (-1)^k (4 - 2^k) L^k / k!`` for
    ``L < 1``, where the closed form cancels).  Returns ``(rho, b, cm, c1, c2)`` arrays.
    """
    L = 2 * np.pi * np.asarray(fc_hz, dtype=float) * tau0_s
    g = -np.expm1(-L)
    b = np.sqrt(-np.expm1(-2 * L))
    k = np.arange(3, 40)
    terms = np.array([(-1.0) ** j * (4.0 - 2.0**j) / math.factorial(j) for j in k])
    series = (np.minimum(L, 1.0)[:, None] ** k[None, :] * terms[None, :]).sum(axis=1)
    num = np.where(L < 1.0, series, 2 * L - 3 + 4 * np.exp(-L) - np.exp(-2 * L))
    c1 = g * g / (L * b)
    c2 = np.sqrt(np.maximum(num / (L * L) - c1 * c1, 0.0))
    return np.exp(-L), b, g / L, c1, c2


@cached_njit
def _generate(z, n, tau0, s_wpm, rho_pm, a_pm, s_wfm, fm, a_fm, s_rw, state_pm, state_fm,
              state, out):
    """``n`` samples of x into ``out`` from the normals ``z`` (``draws`` per sample, in a
    fixed order), advancing the flicker states and ``state`` in place; ``fm`` holds the rows
    ``rho, b, cm, c1, c2`` of :func:`_ou_step`."""
    # state = [x_integrated, y_randomwalk]
    k = 0
    npm = rho_pm.size
    nfm = a_fm.size
    for i in range(n):
        x = state[0]
        fpm = 0.0
        for j in range(npm):
            state_pm[j] = rho_pm[j] * state_pm[j] + math.sqrt(1 - rho_pm[j] ** 2) * z[k]
            k += 1
            fpm += a_pm[j] * state_pm[j]
        out[i] = x + s_wpm * z[k] + fpm
        k += 1
        y = s_wfm * z[k]
        k += 1
        for j in range(nfm):  # the relaxation's average over the step, then its new state
            u = state_fm[j]
            y += a_fm[j] * (fm[2, j] * u + fm[3, j] * z[k] + fm[4, j] * z[k + 1])
            state_fm[j] = fm[0, j] * u + fm[1, j] * z[k]
            k += 2
        dw = s_rw * z[k]  # the random walk's step, and its average over the step
        y += state[1] + 0.5 * dw + s_rw * z[k + 1] / math.sqrt(12.0)
        k += 2
        state[1] += dw
        state[0] = x + tau0 * y


class PowerLawGenerator:
    """Streaming generator of the noise part of x(t) (seconds) at spacing ``tau0_s``.

    ``f_min_hz`` is the lowest frequency at which flicker terms keep their 1/f shape; choose
    it below ``1 / span`` of the series you need.  Flicker states start from their stationary
    distribution, so there is no warm-up transient.

    Parameters
    ----------
    h : dict
        ``{alpha: h_alpha}`` of ``S_y(f)`` (missing alphas: 0).
    tau0_s : float
        Sample spacing (s).
    rng : numpy.random.Generator
        The normal deviates: the flicker states' initial values at construction, then
        ``draws`` per sample in :meth:`next`.
    f_min_hz : float
        Lowest frequency of the flicker terms' 1/f shape (Hz).

    Notes
    -----
    Per sample ``i``: ``x_i = X_i + s_wpm z + sum_j a_pm,j p_j``, then ``X_{i+1} = X_i +
    tau0 y_i`` with ``y_i = s_wfm z + sum_j a_fm,j qbar_j + W_i + dW / 2 + s_rw z / sqrt(12)``
    and ``W_{i+1} = W_i + dW``, ``dW = s_rw z`` (``p`` the flicker-PM AR(1) states, ``qbar_j``
    the flicker-FM relaxations' averages over the step (:func:`_ou_step`), ``z`` fresh
    normals); ``X_0 = W_0 = 0``.  So the series starts at ``x_0 = 0`` plus its PM noise, and
    its FM part is the samples of a continuous ``x(t)`` (module notes).  Flicker PM is a
    flicker bank on ``x`` with ``h = h_1 / (4 pi^2)`` (``S_x = S_y / (2 pi f)^2``).
    """

    def __init__(self, h: dict, tau0_s: float, rng: np.random.Generator, f_min_hz: float):
        self.h = {a: float(h.get(a, 0.0)) for a in ALPHAS}
        self.tau0_s = float(tau0_s)
        self.rng = rng
        fh = 0.5 / tau0_s
        self.s_wpm = math.sqrt(self.h[2] * fh / (4 * np.pi**2))
        self.s_wfm = math.sqrt(self.h[0] / (2 * tau0_s))
        self.s_rw = math.sqrt(2 * np.pi**2 * self.h[-2] * tau0_s)
        empty = np.zeros(0)
        if self.h[1] > 0:  # S_x = h1 / (4 pi^2 f)
            self.rho_pm, self.a_pm = flicker_bank(self.h[1] / (4 * np.pi**2), tau0_s, f_min_hz)
        else:
            self.rho_pm, self.a_pm = empty, empty
        if self.h[-1] > 0:
            self.fc_fm, self.a_fm = relaxation_bank(self.h[-1], tau0_s, f_min_hz)
        else:
            self.fc_fm, self.a_fm = empty, empty
        self.fm_step = np.array(_ou_step(self.fc_fm, tau0_s)).reshape(5, self.a_fm.size)
        self.draws = self.rho_pm.size + 2 * self.a_fm.size + 4
        init = rng.standard_normal(self.rho_pm.size + self.a_fm.size)
        self.state_pm = init[: self.rho_pm.size].copy()
        self.state_fm = init[self.rho_pm.size:].copy()
        self.state = np.zeros(2)

    def next(self, n: int) -> np.ndarray:
        """The next ``n`` samples of x (seconds).

        Parameters
        ----------
        n : int
            Number of samples.

        Returns
        -------
        numpy.ndarray
            The samples; consecutive calls continue one series, bit-identical whatever the
            chunk sizes.
        """
        z = self.rng.standard_normal(n * self.draws)
        out = np.empty(n)
        _generate(z, n, self.tau0_s, self.s_wpm, self.rho_pm, self.a_pm, self.s_wfm,
                  self.fm_step, self.a_fm, self.s_rw, self.state_pm, self.state_fm, self.state,
                  out)
        return out
