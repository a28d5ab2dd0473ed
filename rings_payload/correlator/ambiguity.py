"""Group delay from per-tone differential phases, with hierarchical ambiguity resolution.

Per tone ``k`` the differential residual phase (station 1 at ``t1`` minus station 2 at the
a-priori aligned ``t2'``) is::

    D_k = 2 pi f_k g (tau_apriori - tau - dx) + 2 pi n_k,      g = 1 - d tau_2/dt

(``g`` converts a reception-time offset at station 2 into a phase; it differs from 1 by the
station's range rate over c, ~1e-5; ``dx`` is the differential residual clock error, whose
wander makes ``D_k`` wander by 2 pi f_k dx -- tens of radians at Ka band).  The group delay
uses each tone's phase relative to the reference tone, formed at each station before
differencing (``dd_k``): the wander shrinks to ``2 pi (f_k - f_r) dx``, a timing error the
delay sees as such.  ``dd_k`` is ambiguous by ``2 pi``, i.e. the delay by
``1/|f_k - f_r|``.  The ladder takes spacings from the narrowest to the widest (CCSDS
500.1-G-2, sec. 2; Curkendall & Border 2013), choosing at each stage the integer closest to
the previous stage's estimate; a stage is *safe* when half its ambiguity spacing exceeds
5 sigma of the previous estimate.  The final group delay is the generalised least-squares slope of
the unwrapped phases against frequency; with ``dispersive`` the same phases also fit a
differential-TEC term (:mod:`.dispersive`), whose non-dispersive delay is reported where asked.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rings_payload.correlator.dispersive import DispersiveFit, fit_dispersive

SAFE_SIGMAS = 5.0


@dataclass
class LadderStage:
    """One stage of the ambiguity ladder: one tone resolved against the reference tone.

    Attributes
    ----------
    spacing_hz : float
        ``|f_k - f_ref|`` of the stage's tone.
    ambiguity_s : float
        ``1 / spacing_hz``: the delay ambiguity of the stage's phase.
    margin_sigmas : float
        Half the ambiguity over the 1-sigma of the estimate the stage starts from (the
        a-priori sigma for the first stage, the previous stage's sigma after); ``inf``
        where that sigma is 0.
    safe : bool
        ``margin_sigmas >= SAFE_SIGMAS`` (5): the integer chosen is right unless the
        previous estimate is off by more than 5 sigma.
    delay_s : float
        The stage's delay estimate, with its integer cycle resolved.
    sigma_s : float
        Its formal 1-sigma from the tone's own phase variance alone (the diagonal of the
        covariance), ``sqrt(var_k) / (2 pi |f_k - f_ref| g)``.
    """

    spacing_hz: float
    ambiguity_s: float
    margin_sigmas: float  # half the ambiguity spacing / previous sigma
    safe: bool
    delay_s: float
    sigma_s: float


@dataclass
class DelaySolution:
    """The group delay with its ladder.

    Attributes
    ----------
    delay_s : float
        The reported delay, s: the generalised least-squares fit over every tone, without
        the dispersive term (the group delay) unless ``dispersive_fitted``.
    sigma_s : float
        Its formal 1-sigma from the phase covariance (no clock term), s.
    cycles : ndarray
        Per tone, the integer cycles added to its relative phase ``dd_k`` (0 for the
        reference tone): ``dd_k + 2 pi cycles[k]`` is the unwrapped phase.
    stages : list of LadderStage
        The ladder, narrowest spacing first.
    phase_delay_s, phase_delay_sigma_s : float or None
        The carrier phase delay of the reference tone, where the group delay pins its
        cycle (None otherwise).
    group_delay_s, group_sigma_s : float or None
        The fit without the dispersive term (the group delay) and its sigma, whichever is
        reported.
    dispersive : DispersiveFit or None
        The two-term fit of the same phases (:func:`~.dispersive.fit_dispersive`).
    dispersive_mode : str
        The ``dispersive`` asked for (:data:`~.dispersive.DISPERSIVE_MODES`).
    dispersive_fitted : bool
        ``delay_s`` and ``sigma_s`` are the two-term fit's non-dispersive delay.
    """

    delay_s: float
    sigma_s: float
    cycles: np.ndarray  # integer cycles added to each tone's D_k
    stages: list[LadderStage] = field(default_factory=list)
    phase_delay_s: float | None = None
    phase_delay_sigma_s: float | None = None
    group_delay_s: float | None = None
    group_sigma_s: float | None = None
    dispersive: DispersiveFit | None = None
    dispersive_mode: str = "none"
    dispersive_fitted: bool = False

    @property
    def all_safe(self) -> bool:
        """True where every stage of the ladder is safe (no stage: True)."""
        return all(s.safe for s in self.stages)


def solve_group_delay(freqs_hz, dd_rad, cov_rad2, tau_apriori_s: float,
                      sigma_apriori_s: float, g: float = 1.0, ref: int = 0,
                      d_ref_rad: float | None = None,
                      var_ref_rad2: float | None = None,
                      dispersive: str = "none") -> DelaySolution:
    """Group delay from per-tone differential phases, by the ambiguity ladder and GLS.

    Parameters
    ----------
    freqs_hz : array_like
        Sky frequency of each tone.
    dd_rad : array_like
        ``dd_rad[k]``: the differential (station 1 minus station 2) phase of tone ``k``
        relative to the reference tone, modulo 2 pi; ``dd_rad[ref]`` is not used (0).
    cov_rad2 : array_like
        Covariance of ``dd_rad`` over the tones ``k != ref``, in index order (rad^2).
    tau_apriori_s : float
        The a-priori differential delay ``t1 - t2'``, s.
    sigma_apriori_s : float
        Its 1-sigma, s: sets the first stage's margin.
    g : float
        ``1 - d tau_2 / dt`` at station 2's epoch (module docstring).
    ref : int
        Index of the reference tone.
    d_ref_rad, var_ref_rad2 : float, optional
        The reference tone's own differential phase ``D_ref`` and its variance: with them
        the carrier phase delay is resolved where the group delay pins its cycle.
    dispersive : str
        ``none`` (the group delay is reported), ``fit`` (the two-term fit's non-dispersive
        delay) or ``auto`` (that where the plan's TEC sigma allows it:
        :meth:`~.dispersive.DispersiveFit.use`).  The two-term fit is computed whatever
        the choice.

    Returns
    -------
    DelaySolution

    Raises
    ------
    ValueError
        ``dispersive`` unknown, or ``fit`` with fewer than three tones.

    Notes
    -----
    The model (module docstring) is ``dd_k = 2 pi (f_k - f_ref) g (tau_apriori - tau) +
    2 pi n_k``, ``tau`` the differential delay ``t1 - t2`` to estimate.  Each tone gives
    ``tau = tau_apriori - (dd_k + 2 pi n) / (2 pi (f_k - f_ref) g)`` for an integer ``n``.
    The stages take the tones in increasing ``|f_k - f_ref|``; each chooses ``n`` nearest
    to the previous estimate (the a-priori delay first), and its estimate and sigma become
    the next stage's start.  The final delay is the generalised least-squares slope
    ``beta = x^T C^-1 u / x^T C^-1 x`` of ``u_k = dd_k + 2 pi cycles[k]`` against ``x_k
    = f_k - f_ref``, ``tau = tau_apriori - beta / (2 pi g)``, with
    ``sigma = (x^T C^-1 x)^(-1/2) / (2 pi g)``.  The stages serve only to choose the
    integers; their own delays are reported, not combined.

    The phase delay: where ``0.5 / |f_ref| >= 5 sigma``, ``tau_ph = tau_apriori - (D_ref + 2
    pi n) / (2 pi f_ref g)`` with ``n`` nearest to the group delay, and sigma
    ``sqrt(var_ref_rad2) / (2 pi f_ref g)``.  It is skipped without ``d_ref_rad``.  Where
    the two-term fit is reported, its delay and sigma replace the group delay's, and the
    integer ``n`` is the one nearest to its predicted phase delay ``tau - a / (g f_ref^2)``,
    resolved where ``0.5 / |f_ref|`` is at least 5 of that prediction's sigma.  The ladder's
    integers come from the one-term stages either way.
    """
    f = np.asarray(freqs_hz, dtype=float)
    dd = np.asarray(dd_rad, dtype=float)
    others = [k for k in range(f.size) if k != ref]
    cov = np.asarray(cov_rad2, dtype=float).reshape(len(others), len(others))
    var = dict(zip(others, np.diag(cov), strict=True))
    order = sorted(others, key=lambda k: abs(f[k] - f[ref]))
    cycles = np.zeros(f.size)
    est, sig = tau_apriori_s, sigma_apriori_s
    stages = []
    for k in order:
        df = f[k] - f[ref]
        base = tau_apriori_s - dd[k] / (2 * np.pi * df * g)
        step = 1.0 / (df * g)  # delay change per added cycle (sign follows df)
        n = round((base - est) / step)
        cycles[k] = n  # dd_k + 2 pi cycles[k] is the unwrapped phase
        est = base - n * step
        margin = 0.5 / abs(df) / sig if sig > 0 else math.inf
        sig = math.sqrt(var[k]) / (2 * np.pi * abs(df) * g)
        stages.append(LadderStage(abs(df), 1 / abs(df), margin, margin >= SAFE_SIGMAS, est, sig))
    # generalised least squares: u_k = beta (f_k - f_ref), beta = 2 pi g (tau_apriori - tau)
    u = np.array([dd[k] + 2 * np.pi * cycles[k] for k in others])
    x = np.array([f[k] - f[ref] for k in others])
    ci = np.linalg.inv(cov)
    fisher = x @ ci @ x
    beta = (x @ ci @ u) / fisher
    delay = tau_apriori_s - beta / (2 * np.pi * g)
    sigma = 1.0 / math.sqrt(fisher) / (2 * np.pi * g)
    disp = fit_dispersive(f, u, cov, tau_apriori_s, g, ref)
    sol = DelaySolution(delay, sigma, cycles, stages, group_delay_s=delay, group_sigma_s=sigma,
                        dispersive=disp, dispersive_mode=dispersive,
                        dispersive_fitted=disp.use(dispersive))
    pred, pred_sigma = delay, sigma  # what pins the carrier cycle
    if sol.dispersive_fitted:
        sol.delay_s, sol.sigma_s = disp.delay_s, disp.delay_sigma_s
        pred, pred_sigma = disp.phase_delay_s, disp.phase_delay_sigma_s
    if d_ref_rad is not None and 0.5 / abs(f[ref]) >= SAFE_SIGMAS * pred_sigma:
        base = tau_apriori_s - d_ref_rad / (2 * np.pi * f[ref] * g)
        step = 1.0 / (f[ref] * g)
        n = round((base - pred) / step)
        sol.phase_delay_s = base - n * step
        sol.phase_delay_sigma_s = math.sqrt(var_ref_rad2 or 0.0) / (2 * np.pi * f[ref] * g)
    return sol
