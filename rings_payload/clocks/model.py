"""A station's clock: the time error x(t) that moves its sample times and LO phase.

The station clock reads ``T = t + x(t)`` at true time ``t``.  Sample ``n`` is taken when the
clock reads ``T_n``, i.e. at true time ``t_n = T_n - x(t_n)``; the LO, derived from the same
clock, has phase ``2 pi f (t + x(t))``, so a tone's recorded phase carries ``-2 pi f x``.
(Paper Sec. 4.3: a time error x gives a carrier phase error 2 pi f0 x.)

``x(t) = offset + rate t + drift t^2 / 2 + noise(t) + jumps(t)``: the power-law noise is
generated on a 1 s grid (:class:`~rings_payload.clocks.powerlaw.PowerLawGenerator`) and
interpolated to any sample time by a cubic spline -- smooth, so noise above 0.5 Hz is not
represented (for atomic clocks it is a white-PM floor far below the thermal noise of a
deep-space tone).  Faults add ``jumps(t) = step H(t - t_a) + dy (t - t_b) H(t - t_b)``: a
time (phase) jump and a frequency jump, exact at any instant (not smoothed by the spline).
An optional deterministic term ``extra(t)`` (the proper time of an orbiting clock against TT,
:mod:`rings_payload.emulator.propertime`) joins the smooth part.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.interpolate import CubicSpline

from rings_payload.clocks.powerlaw import PowerLawGenerator

TAU0_S = 1.0
CHUNK = 1 << 16


class StationClock:
    """One station clock's time error ``x(t)`` (module notes), on ``[t_lo_s, t_hi_s]``.

    Parameters
    ----------
    h : dict
        Power-law coefficients ``{alpha: h_alpha}`` of ``S_y(f)`` (a preset's ``h``); all
        zero or empty: no noise, and ``rng`` is not used.
    t_lo_s, t_hi_s : float
        Span (true time, s from the epoch).  The 1 s grid runs from ``floor(t_lo_s)`` over
        ``ceil(t_hi_s - floor(t_lo_s)) + 1`` points.
    rng : numpy.random.Generator
        The noise stream (:class:`~rings_payload.clocks.powerlaw.PowerLawGenerator`).
    offset_s : float, optional
        ``x(0)`` (s).
    rate : float, optional
        Fractional frequency offset (s/s).
    drift_per_s : float, optional
        Frequency drift ``D`` (1/s): the term ``D t^2 / 2``.
    jumps : tuple of 4 floats, optional
        ``(step_s, step_at_s, freq_step, freq_step_at_s)``: a time step of ``step_s`` from
        ``t >= step_at_s`` and a fractional-frequency step ``freq_step`` from
        ``t >= freq_step_at_s``.  None: no jumps.
    extra_s : callable, optional
        ``t_s -> seconds``: a smooth deterministic term added to ``x`` (evaluated on the
        1 s grid and splined with the rest).  None: none, and ``x`` is bit-identical to a
        clock built without the argument.

    Attributes
    ----------
    t_s : numpy.ndarray
        The 1 s grid (s).
    x_grid_s : numpy.ndarray
        ``x`` on that grid, jumps included (s).
    extra_grid_s : numpy.ndarray or None
        ``extra_s`` on that grid (s), part of ``x_grid_s``; None without it.

    Notes
    -----
    The noise is generated with ``f_min = 1 / (20 n tau0)`` (``n`` grid points) in chunks
    of :data:`CHUNK`; the smooth part ``offset + rate t + D t^2 / 2 + noise`` is a cubic
    spline (``scipy``'s not-a-knot, extrapolating outside the grid), the jumps are added
    exactly.
    """

    def __init__(self, h: dict, t_lo_s: float, t_hi_s: float, rng: np.random.Generator,
                 offset_s: float = 0.0, rate: float = 0.0, drift_per_s: float = 0.0,
                 jumps: tuple[float, float, float, float] | None = None,
                 extra_s: Callable | None = None):
        # jumps: (step_s, step_at_s, freq_step, freq_step_at_s)
        self.jumps = jumps
        lo = math.floor(t_lo_s)
        n = int(math.ceil(t_hi_s - lo)) + 1
        self.t_s = lo + TAU0_S * np.arange(n)
        noise = np.zeros(n)
        if any(v > 0 for v in h.values()):
            gen = PowerLawGenerator(h, TAU0_S, rng, f_min_hz=1.0 / (20.0 * n * TAU0_S))
            noise = np.concatenate([gen.next(min(CHUNK, n - i)) for i in range(0, n, CHUNK)])
        t = self.t_s
        smooth = offset_s + rate * t + 0.5 * drift_per_s * t * t + noise
        self.extra_grid_s = None if extra_s is None else np.asarray(extra_s(t), dtype=float)
        if self.extra_grid_s is not None:
            smooth = smooth + self.extra_grid_s
        self._spline = CubicSpline(self.t_s, smooth)
        self.x_grid_s = smooth + self._jumps(t)

    def _jumps(self, t):
        """``step H(t - t_a) + dy (t - t_b) H(t - t_b)`` (``H(0) = 1``), or 0.0 if none."""
        if not self.jumps:
            return 0.0
        step, t_a, dy, t_b = self.jumps
        return step * (t >= t_a) + dy * (t - t_b) * (t >= t_b)

    def x_s(self, t_s) -> np.ndarray:
        """The time error ``x(t)`` (s) at true times ``t_s`` (s from the epoch).

        Parameters
        ----------
        t_s : float or array_like
            True times (s).

        Returns
        -------
        numpy.ndarray
            ``x``, the shape of ``t_s``: the spline of the smooth part plus the jumps.
        """
        t = np.asarray(t_s, dtype=float)
        return self._spline(t) + self._jumps(t)

    def comparisons(self, t_lo_s: float, t_hi_s: float, sigma_s: float,
                    rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """1PPS comparisons ``z_k = x(t_k) + n_k`` at the integer seconds in the span.

        Parameters
        ----------
        t_lo_s, t_hi_s : float
            Span (true time, s); the edges are the integers ``ceil(t_lo_s)`` to
            ``floor(t_hi_s)``.
        sigma_s : float
            1-sigma of the white GNSS timing noise ``n_k`` (s).
        rng : numpy.random.Generator
            The noise stream (one normal per edge).

        Returns
        -------
        t_k : numpy.ndarray
            Edge times (s), float.
        z_k : numpy.ndarray
            ``x(t_k) + sigma_s N(0, 1)`` (s).
        """
        k = np.arange(math.ceil(t_lo_s), math.floor(t_hi_s) + 1, dtype=float)
        return k, self.x_s(k) + sigma_s * rng.standard_normal(k.size)
