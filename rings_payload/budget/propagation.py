"""The budget's propagation terms: relativity, the solar plasma and the Earth's ionosphere and
plasmasphere, each as the angle error it causes, from the truth's own world
(:mod:`rings_payload.emulator.lighttime_truth`, :mod:`rings_payload.emulator.media`).

These are biases of a session, not noise: the same geometry gives the same error.  Each is
written as the delay equivalent of the angle error, ``B sin(theta) dtheta / c``, *signed*
(the budget's random terms are sigmas).  The ground inverts the measured delay ``tau_m`` for
theta on its own model ``G``: ``G(theta_hat) = tau_m``, and ``dG / dtheta = -B sin(theta) /
c``, so a delay the ground does not model, ``d = tau_m - G(theta)``, gives
``B sin(theta) dtheta / c = -d``.

* **relativity**: ``d`` is the truth's ``t1 - t2`` (barycentric light time) minus the ground's
  consensus model's on the true orbits and target
  (:func:`rings_payload.emulator.truth.ground_model_delay_s`); 0 in a Newtonian world, where
  the ground's model is the truth's.
* **plasma, ionosphere**: each tone's phase is delayed by ``-K dTEC / (c f^2)``, with
  ``dTEC`` station 1's slant column at ``t1`` minus station 2's at ``t2``; the group delay the
  plan measures is the ground's own one-term bias (:func:`dispersive_delay_s`):
  ``K dTEC / (c f_a f_b)`` for two tones.  The
  ground does not correct it (``rings correlate --dispersive`` can, where the plan allows).
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

from rings_payload.constants import TECU_PER_M2

#: the propagation terms (delay equivalent of the angle error, signed), in table order
PROPAGATION_TERMS = ("relativity", "plasma", "ionosphere")


def session_world(model, t1_s: float) -> dict:
    """What the truth's world puts into the wavefront station 1 receives at ``t1_s``.

    Parameters
    ----------
    model : SessionModel
        :func:`rings_payload.emulator.model.build` output.
    t1_s : float
        Station 1's reception time (s from the epoch).

    Returns
    -------
    dict
        ``residual_s``: the truth's ``t1 - t2`` minus the ground's consensus model's on the
        true orbits (0 without relativity); ``plasma_dtec_m2`` and ``earth_dtec_m2``: the
        solar-wind and the ionosphere-plus-plasmasphere slant columns, station 1 at ``t1``
        minus station 2 at ``t2 = t1 - (t1 - t2)`` (m^-2; 0 where the medium is off).
    """
    from rings_payload.emulator.truth import ground_model_delay_s

    out = {"residual_s": 0.0, "plasma_dtec_m2": 0.0, "earth_dtec_m2": 0.0}
    tau = float(model.true_pair_delay_s(t1_s)[0])
    if model.delay_true is not model.newtonian:
        out["residual_s"] = tau - float(ground_model_delay_s(model, np.array([t1_s]))[0])
    media = model.media
    if media is not None:
        for key, cols in (("plasma_dtec_m2", media.plasma_m2), ("earth_dtec_m2", media.earth_m2)):
            out[key] = float(CubicSpline(media.t_s, cols[0])(t1_s)
                             - CubicSpline(media.t_s, cols[1])(t1_s - tau))
    return out


def dispersive_delay_s(freqs_hz, phase_sigmas_rad, dtec_m2: float) -> float:
    """The group delay a tone plan measures from a differential slant TEC ``dtec_m2``: the
    ground's own bias of its one-term fit
    (:func:`rings_payload.correlator.dispersive.fit_dispersive`'s ``bias_per_tecu_s``).

    Parameters
    ----------
    freqs_hz, phase_sigmas_rad : sequence of float
        The tone plan and each tone's differential phase sigma (independent between tones:
        the relative phases' covariance ``var_k delta_kl + var_ref``, as the correlator
        forms it).
    dtec_m2 : float
        Station 1's slant TEC minus station 2's (m^-2).

    Returns
    -------
    float
        Seconds, with ``g = 1``: ``K dtec / (c f_a f_b)`` for two tones.
    """
    from rings_payload.correlator.dispersive import fit_dispersive

    f = np.asarray(freqs_hz, dtype=float)
    var = np.square(np.asarray(phase_sigmas_rad, dtype=float))
    cov = np.diag(var[1:]) + var[0]
    fit = fit_dispersive(f, np.zeros(f.size - 1), cov, 0.0)
    return fit.bias_per_tecu_s * dtec_m2 / TECU_PER_M2


def angle_terms_s(world: dict, freqs_hz, phase_sigmas_rad) -> dict:
    """The propagation terms (:data:`PROPAGATION_TERMS`) as the delay equivalent of the
    angle error, signed (module notes).

    Parameters
    ----------
    world : dict
        :func:`session_world` output.
    freqs_hz, phase_sigmas_rad : sequence of float
        The tone plan and its phase sigmas.

    Returns
    -------
    dict
        ``relativity = -residual_s``, ``plasma`` and ``ionosphere`` ``= -``
        :func:`dispersive_delay_s` of the solar-wind and the Earth's ``dTEC`` (s).
    """
    return {"relativity": -world["residual_s"],
            "plasma": -dispersive_delay_s(freqs_hz, phase_sigmas_rad, world["plasma_dtec_m2"]),
            "ionosphere": -dispersive_delay_s(freqs_hz, phase_sigmas_rad,
                                              world["earth_dtec_m2"])}


def world_of(scn):
    """The world the propagation terms are those of: the scenario's own where any of its
    ``[propagation]`` is on, else the reference world
    (:data:`rings_payload.emulator.model.PROPAGATION_WORLD`), so that the budget of a
    vacuum scenario still says what the world would add.

    Parameters
    ----------
    scn : Scenario
        The scenario.

    Returns
    -------
    Propagation
        A ``[propagation]`` section.
    """
    from rings_payload.emulator.media import any_medium
    from rings_payload.emulator.model import PROPAGATION_WORLD

    p = scn.propagation
    if p.relativity or any_medium(p):
        return p
    return scn.replace(propagation=PROPAGATION_WORLD).propagation


def world_at_centre(scn) -> dict:
    """:func:`session_world` at ``t1 = duration_s / 2`` of the scenario in :func:`world_of`.

    Parameters
    ----------
    scn : Scenario
        The scenario.

    Returns
    -------
    dict
        :func:`session_world` output (one :func:`~rings_payload.emulator.model.build`,
        ~1.5 s with relativity on).
    """
    from rings_payload.emulator.model import build

    w = scn.replace(propagation=vars(world_of(scn)))
    return session_world(build(w), 0.5 * scn.duration_s)
