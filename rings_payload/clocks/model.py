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
"""

from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import CubicSpline

from rings_payload.clocks.powerlaw import PowerLawGenerator

TAU0_S = 1.0
CHUNK = 1 << 16


class StationClock:
    def __init__(self, h: dict, t_lo_s: float, t_hi_s: float, rng: np.random.Generator,
                 offset_s: float = 0.0, rate: float = 0.0, drift_per_s: float = 0.0,
                 jumps: tuple[float, float, float, float] | None = None):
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
        self._spline = CubicSpline(self.t_s, smooth)
        self.x_grid_s = smooth + self._jumps(t)

    def _jumps(self, t):
        if not self.jumps:
            return 0.0
        step, t_a, dy, t_b = self.jumps
        return step * (t >= t_a) + dy * (t - t_b) * (t >= t_b)

    def x_s(self, t_s) -> np.ndarray:
        t = np.asarray(t_s, dtype=float)
        return self._spline(t) + self._jumps(t)

    def comparisons(self, t_lo_s: float, t_hi_s: float, sigma_s: float,
                    rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """1PPS comparisons ``z_k = x(t_k) + n_k`` at the integer seconds in the span."""
        k = np.arange(math.ceil(t_lo_s), math.floor(t_hi_s) + 1, dtype=float)
        return k, self.x_s(k) + sigma_s * rng.standard_normal(k.size)
