"""Each station's clock as the ground estimates it from its recording: the GNSS 1PPS
comparisons the timestamp unit latched (``rings:time.gnss_1pps``), the fit window, the fit
(:func:`rings_payload.clocks.gnss.fit_clock_jumps`, with a jump where the comparisons show
one), and the clock term it leaves in the delay.
"""

from __future__ import annotations

import functools

from firmware_model.timestamp import comparisons_from_latches
from rings_payload.clocks.gnss import (
    ClockEstimate,
    best_window_s,
    fit_clock_jumps,
    predicted_residual_s,
)
from rings_payload.clocks.presets import PRESETS
from rings_payload.errors import RecordingError
from rings_payload.recording.reader import Recording

DEFAULT_CLOCK_WINDOW_S = 600.0


@functools.lru_cache(maxsize=64)
def _auto_window(preset: str, sigma_s: float, session_s: float) -> float:
    """:func:`~rings_payload.clocks.gnss.best_window_s` of a preset (cached), or
    :data:`DEFAULT_CLOCK_WINDOW_S` for a clock type the ground has no model of."""
    p = PRESETS.get(preset)
    if p is None:  # a clock the ground has no model of
        return DEFAULT_CLOCK_WINDOW_S
    return best_window_s(p.h, sigma_s, session_s)


def clock_window_for(rec: Recording, session_s: float) -> float:
    """The GNSS correction interval that minimises the predicted clock residual.

    Parameters
    ----------
    rec : Recording
        The recording; its ``rings:time.clock`` (a ``rings clock presets`` name) and
        ``rings:time.gnss_1pps.sigma_s`` (0 where absent) are used.
    session_s : float
        The span the correlator integrates over, s.

    Returns
    -------
    float
        The window ``W`` (s) minimising
        :func:`~rings_payload.clocks.gnss.predicted_residual_s` over 60 values from
        ``max(session_s, 2)`` to 86400 s (:func:`~rings_payload.clocks.gnss.best_window_s`);
        :data:`DEFAULT_CLOCK_WINDOW_S` for a clock type that is not a preset.
    """
    tm = rec.glob["rings:time"]
    sigma = (tm.get("gnss_1pps") or {}).get("sigma_s") or 0.0
    return _auto_window(str(tm.get("clock", "")), float(sigma), float(session_s))


def predicted_clock_sigma_s(rec: Recording, window_s: float, session_s: float) -> float:
    """Predicted rms of the residual clock error the correlator sees for one station.

    Parameters
    ----------
    rec : Recording
        The recording (its declared clock preset and GNSS comparisons).
    window_s : float
        The correction interval the clock is fitted over, s.
    session_s : float
        The span the correlator integrates over, s.

    Returns
    -------
    float
        :func:`~rings_payload.clocks.gnss.predicted_residual_s` (an order-1 fit: the
        session mean of ``x`` minus the window mean of the comparisons), s; 0 where the
        clock type is not a preset or the recording holds no comparisons.
    """
    tm = rec.glob["rings:time"]
    p = PRESETS.get(str(tm.get("clock", "")))
    pps = tm.get("gnss_1pps") or {}
    if p is None or not pps.get("t_s"):
        return 0.0
    return predicted_residual_s(p.h, float(pps.get("sigma_s") or 0.0), window_s, session_s)


def pps_comparisons(rec: Recording) -> tuple[list, list]:
    """The 1PPS comparisons ``(t_s, offset_s)`` a recording carries.

    Parameters
    ----------
    rec : Recording
        The recording (``rings:time.gnss_1pps``).

    Returns
    -------
    t_s, offset_s : list of float
        GNSS seconds and, at each, the station clock reading minus GNSS time (s).  Logged
        directly by the fast receiver; the firmware's latched counter words are converted
        here (:func:`firmware_model.timestamp.comparisons_from_latches`:
        ``offset = t0_s + (latch / 2^frac_bits - counter_at_t0) / counter_rate_hz - t_s``).
        Empty lists where the recording holds none.

    Raises
    ------
    RecordingError
        The numbers of times and of latches (or offsets) differ, or a latch field is
        missing or unusable.
    """
    pps = rec.gnss_1pps
    t = pps.get("t_s", [])
    if "latch" in pps:
        words = pps["latch"]
        if len(t) != len(words):
            raise RecordingError(f"{rec.meta_path}: rings:time.gnss_1pps has {len(t)} times "
                                 f"but {len(words)} latches")
        try:
            z = comparisons_from_latches(words, t, int(pps["frac_bits"]),
                                         int(pps["counter_at_t0"]), float(pps["t0_s"]),
                                         float(pps["counter_rate_hz"]))
        except (KeyError, TypeError, ValueError) as e:
            raise RecordingError(f"{rec.meta_path}: rings:time.gnss_1pps latches unusable: "
                                 f"{e!r}; accepted: latch, frac_bits, counter_at_t0, t0_s, "
                                 "counter_rate_hz") from e
        return list(t), z.tolist()
    z = pps.get("offset_s", [])
    if len(t) != len(z):
        raise RecordingError(f"{rec.meta_path}: rings:time.gnss_1pps has {len(t)} times but "
                             f"{len(z)} offsets")
    return list(t), list(z)


def station_clock(rec: Recording, t_c_s: float, window_s: float, order: int) -> ClockEstimate:
    """The ground's clock estimate for one station from its recorded 1PPS comparisons.

    Parameters
    ----------
    rec : Recording
        The station's recording (any of its channels: they share the comparisons).
    t_c_s : float
        Centre of the fit window, s from the epoch.
    window_s : float
        Width of the window: comparisons with ``|t - t_c_s| <= window_s / 2`` are fitted.
    order : int
        Degree of the polynomial fitted (1: offset and rate).

    Returns
    -------
    ClockEstimate
        ``x_hat(t)``, the estimated time error of the station clock (reading minus true
        time, s), with one time or frequency jump modelled where the comparisons show one
        (:func:`~rings_payload.clocks.gnss.fit_clock_jumps`); ``ClockEstimate.zero()``
        (a perfect clock) where the recording holds no comparisons and declares GNSS class
        ``"none"``.

    Raises
    ------
    RecordingError
        The recording declares a GNSS class but holds no comparisons (an outage over the
        whole span), or the window holds no more than ``order`` comparisons.
    """
    pps = rec.gnss_1pps
    t, z = pps_comparisons(rec)
    if not t:
        if (pps.get("class") or "none") != "none":
            raise RecordingError(f"{rec.meta_path}: rings:time.gnss_1pps declares GNSS class "
                                 f"{pps.get('class')!r} but holds no GNSS comparisons (an "
                                 "outage?); accepted: comparisons around the session to "
                                 "correct the clock")
        return ClockEstimate.zero()
    try:
        return fit_clock_jumps(t, z, t_c_s, window_s, order, pps.get("sigma_s") or 0.0)
    except ValueError as e:
        raise RecordingError(f"{rec.meta_path}: {e}") from e


def capped_window(window_s: float, rec: Recording, centre_s: float) -> float:
    """A fit window capped at the widest span about ``centre_s`` the comparisons cover.

    A window centred on the session holds only the comparisons recorded, so the predicted
    residual (:func:`predicted_clock_sigma_s`) should count only what is fitted.

    Parameters
    ----------
    window_s : float
        The window wanted, s.
    rec : Recording
        The recording (``rings:time.gnss_1pps.t_s``).
    centre_s : float
        The window's centre, s from the epoch.

    Returns
    -------
    float
        ``min(window_s, 2 min(centre_s - t_first, t_last - centre_s) + 1)``; ``window_s``
        where the recording holds no comparisons.  The extra second keeps the outermost
        comparisons inside the fit's ``|t - t_c| <= W / 2``.
    """
    t = rec.gnss_1pps.get("t_s") or []
    if not t:
        return window_s
    return min(window_s, 2.0 * min(centre_s - min(t), max(t) - centre_s) + 1.0)
