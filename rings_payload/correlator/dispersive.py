"""The dispersive term of the multi-tone fit: a differential electron column (TEC) estimated
with the delay from the tone plan where the plan allows it, and otherwise the size of the
error it leaves in the delay (issue 27, item 4; fourfit's and SFXC's "ionosphere" fit).

The model
---------
A cold plasma on station ``j``'s ray advances each tone's phase by ``a_j / f^2`` of delay,
``a_j = K TEC_j / c`` (:mod:`rings_payload.emulator.media`'s law, ``K`` =
:data:`~rings_payload.constants.K_PLASMA_M3_PER_S2`).  Tone ``k``'s differential phase delay
``t1 - t2`` is then ``tau_k = tau - a / (g f_k^2)``, ``tau`` the non-dispersive (vacuum,
infinite-frequency) delay and ``a = K dTEC / c`` with ``dTEC = TEC_1 - TEC_2`` (station 1
minus station 2; the ``1/g`` because station 2's part is a shift of its reception time).
Put into :mod:`.ambiguity`'s ``D_k = 2 pi f_k g (tau_apriori - tau_k - dx)`` the ``g``
cancels on the dispersive part, and the unwrapped phases relative to the reference tone are::

    u_k = 2 pi g (f_k - f_ref) (tau_apriori - tau) + 2 pi a (1/f_k - 1/f_ref),   k != ref.

The non-dispersive fit (:func:`~.ambiguity.solve_group_delay`) has the first term only; the
``a`` it leaves moves its delay by ``+ b a``, ``b`` the GLS weighting of ``1 / (g f_k
f_ref)`` over the tones (:attr:`DispersiveFit.bias_per_tecu_s` per TECU): for two tones ``a /
(g f_a f_b)``, the phase slope of the dispersion law between them.

The fit is solved in a well-conditioned basis: with ``x_k = f_k - f_ref`` and ``w_k =
x_k^2 / (f_k f_ref)`` (the second-order part of ``1/f_k - 1/f_ref = -x_k / f_ref^2 + w_k /
f_ref``, formed without cancellation), ``u_k = 2 pi g (c_1 x_k + c_2 w_k)`` with ``c_1 =
tau_apriori - tau - a / (g f_ref^2)`` (the a priori minus the group delay at ``f_ref``) and
``c_2 = a / (g f_ref)``; the generalised least squares is whitened by the Cholesky factor of
the phase covariance and solved by QR on unit-norm columns.  Then ``tau = tau_apriori - c_1 -
c_2 / f_ref``, ``a = g f_ref c_2``, the reference tone's phase delay ``tau - a / (g f_ref^2)
= tau_apriori - c_1 - 2 c_2 / f_ref``, and their covariance follows from ``c``'s, ``(A^T
C^-1 A)^-1``.  Two tones leave no freedom for ``a``: not estimable.

When the plan allows it
-----------------------
The fit's delay variance is the non-dispersive one's plus ``b^2 var(a)`` (nested GLS), and
the non-dispersive delay carries the bias ``b a``: the fit lowers the delay's mean-square
error exactly where the true ``|dTEC|`` exceeds the fit's TEC sigma.  ``auto`` fits where that
sigma, a property of the plan alone (the tone frequencies and their phase covariance, never
the estimate), is below :data:`AUTO_MAX_TEC_SIGMA_TECU` (1 TECU): every differential column of
1 TECU or more is then better removed than left.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_triangular

from rings_payload.constants import C_M_PER_S, K_PLASMA_M3_PER_S2, TECU_PER_M2
from rings_payload.errors import RecordingError

#: the choices of the dispersive term: leave it out, fit it, fit it where the plan allows
DISPERSIVE_MODES = ("none", "fit", "auto")
#: ``auto`` fits where the plan's TEC sigma is below this (module docstring)
AUTO_MAX_TEC_SIGMA_TECU = 1.0
#: ``a = K TEC / c`` of 1 TECU, s^-1 (``a / f^2`` is a delay)
A_PER_TECU = K_PLASMA_M3_PER_S2 * TECU_PER_M2 / C_M_PER_S


@dataclass
class DispersiveFit:
    """The two-term fit (delay and differential TEC) of one tone plan, with what the
    one-term fit's delay owes to the dispersive term.

    Attributes
    ----------
    n_tones : int
        Tones in the plan.
    estimable : bool
        Three or more tones: the TEC term can be fitted.
    bias_per_tecu_s : float
        The non-dispersive fit's delay shift per TECU of ``dTEC`` (s/TECU), its
        unmodelled error per TECU (module docstring; defined for two tones too).
    delay_s, delay_sigma_s : float or None
        The two-term fit's non-dispersive delay ``tau`` and its formal 1-sigma, s.
    dtec_tecu, dtec_sigma_tecu : float or None
        The differential TEC ``TEC_1 - TEC_2`` and its formal 1-sigma, TECU.
    correlation : float or None
        The correlation of the delay and the TEC estimates.
    phase_delay_s, phase_delay_sigma_s : float or None
        The reference tone's phase delay ``tau - a / (g f_ref^2)`` the fit predicts, and its
        sigma (what resolves the carrier cycle when the fit's delay is reported).
    """

    n_tones: int
    estimable: bool
    bias_per_tecu_s: float
    delay_s: float | None = None
    delay_sigma_s: float | None = None
    dtec_tecu: float | None = None
    dtec_sigma_tecu: float | None = None
    correlation: float | None = None
    phase_delay_s: float | None = None
    phase_delay_sigma_s: float | None = None

    def use(self, mode: str) -> bool:
        """Whether ``mode`` reports this fit's delay (``fit``; ``auto`` where the plan's
        TEC sigma is below :data:`AUTO_MAX_TEC_SIGMA_TECU`; never ``none``).

        Raises
        ------
        ValueError
            ``mode`` is not one of :data:`DISPERSIVE_MODES`, or is ``fit`` on a plan of
            fewer than three tones.
        """
        if mode not in DISPERSIVE_MODES:
            raise ValueError(f"dispersive = {mode!r}; accepted: {', '.join(DISPERSIVE_MODES)}")
        if mode == "fit" and not self.estimable:
            raise ValueError(f"dispersive = 'fit': {self.n_tones} tones leave no freedom for "
                             "the TEC term; accepted: a plan of 3 or more tones, or none / auto")
        return mode == "fit" or (mode == "auto" and self.estimable
                                 and self.dtec_sigma_tecu < AUTO_MAX_TEC_SIGMA_TECU)


def fit_dispersive(freqs_hz, u_rad, cov_rad2, tau_apriori_s: float, g: float = 1.0,
                   ref: int = 0) -> DispersiveFit:
    """The two-term GLS fit of the unwrapped relative phases (module docstring).

    Parameters
    ----------
    freqs_hz : array_like
        Sky frequency of each tone.
    u_rad : array_like
        The unwrapped phases relative to the reference tone, over the tones ``k != ref`` in
        index order (``dd_k + 2 pi cycles[k]`` of :func:`~.ambiguity.solve_group_delay`).
    cov_rad2 : array_like
        Their covariance (rad^2).
    tau_apriori_s : float
        The a-priori differential delay, s.
    g : float
        ``1 - d tau_2 / dt`` (:mod:`.ambiguity`).
    ref : int
        Index of the reference tone.

    Returns
    -------
    DispersiveFit
        With only ``bias_per_tecu_s`` for fewer than three tones.

    Examples
    --------
    >>> f = np.array([8.42e9, 8.4162e9, 8.4238e9, 8.4008e9, 8.4392e9])
    >>> x, a = f[1:] - f[0], 5.0 * A_PER_TECU  # 5 TECU, tau = tau_apriori
    >>> fit = fit_dispersive(f, 2 * np.pi * a * (1 / f[1:] - 1 / f[0]), np.eye(4), 0.0)
    >>> round(fit.dtec_tecu, 9), abs(fit.delay_s) < 1e-18
    (5.0, True)
    """
    f = np.asarray(freqs_hz, dtype=float)
    others = [k for k in range(f.size) if k != ref]
    x = f[others] - f[ref]
    fk = f[others]
    cov = np.asarray(cov_rad2, dtype=float).reshape(x.size, x.size)
    chol = np.linalg.cholesky(cov)
    ci = np.linalg.inv(cov)
    # the one-term fit's delay moves by (a / g) x^T C^-1 (x / (f_k f_ref)) / x^T C^-1 x
    bias = A_PER_TECU / g * float(x @ ci @ (x / (fk * f[ref])) / (x @ ci @ x))
    out = DispersiveFit(f.size, f.size >= 3, bias)
    if not out.estimable:
        return out
    design = 2 * np.pi * g * np.column_stack([x, x * x / (fk * f[ref])])
    aw = solve_triangular(chol, design, lower=True)
    uw = solve_triangular(chol, np.asarray(u_rad, dtype=float), lower=True)
    scale = np.linalg.norm(aw, axis=0)
    q, r = np.linalg.qr(aw / scale)
    c = np.linalg.solve(r, q.T @ uw) / scale
    rinv = solve_triangular(r, np.eye(2))
    cov_c = (rinv @ rinv.T) / np.outer(scale, scale)
    # tau, a and the reference tone's phase delay as linear forms in c (after tau_apriori)
    jac = np.array([[-1.0, -1.0 / f[ref]], [0.0, g * f[ref]], [-1.0, -2.0 / f[ref]]])
    val = jac @ c
    cv = jac @ cov_c @ jac.T
    sd = np.sqrt(np.diag(cv))
    out.delay_s, out.delay_sigma_s = tau_apriori_s + float(val[0]), float(sd[0])
    out.dtec_tecu, out.dtec_sigma_tecu = float(val[1]) / A_PER_TECU, float(sd[1]) / A_PER_TECU
    out.correlation = float(cv[0, 1] / (sd[0] * sd[1]))
    out.phase_delay_s, out.phase_delay_sigma_s = tau_apriori_s + float(val[2]), float(sd[2])
    return out


def truth_dtec_tecu(truth_path, station_ids, t1_s: float, t2_s: float) -> float:
    """The truth's differential slant TEC, station 1 at ``t1_s`` minus station 2 at ``t2_s``,
    read from ``truth.h5``'s ``/media/<id>`` (for the summary's errors only; 0 where the file
    has no media: the vacuum world).

    Parameters
    ----------
    truth_path : path-like
        The truth file (:class:`rings_payload.emulator.truth.Truth`'s ``path``).
    station_ids : sequence of str
        The two stations, in the correlator's order.
    t1_s, t2_s : float
        Their reception times (the correlation's epochs).

    Returns
    -------
    float
        TECU; the columns are the table's cubic splines, as the emulator's.

    Raises
    ------
    RecordingError
        ``/media`` is there but malformed (one line).
    """
    import h5py
    from scipy.interpolate import CubicSpline

    with h5py.File(truth_path, "r") as f:
        if "media" not in f:
            return 0.0
        tec = []
        try:
            for sid, t in zip(station_ids, (t1_s, t2_s), strict=True):
                g = f[f"media/{sid}"]
                tec.append(float(CubicSpline(g["t_s"][()], g["plasma_tec_m2"][()]
                                             + g["earth_tec_m2"][()])(t)))
        except (KeyError, ValueError, TypeError) as e:
            raise RecordingError(f"{truth_path}: /media unusable ({e}); accepted: the "
                                 "truth.h5 rings generate wrote") from e
    return (tec[0] - tec[1]) / TECU_PER_M2


__all__ = ["A_PER_TECU", "AUTO_MAX_TEC_SIGMA_TECU", "DISPERSIVE_MODES", "DispersiveFit",
           "fit_dispersive", "truth_dtec_tecu"]
