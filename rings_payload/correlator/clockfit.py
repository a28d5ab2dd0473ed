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
    p = PRESETS.get(preset)
    if p is None:  # a clock the ground has no model of
        return DEFAULT_CLOCK_WINDOW_S
    return best_window_s(p.h, sigma_s, session_s)


def clock_window_for(rec: Recording, session_s: float) -> float:
    """The correction interval that minimises the predicted residual for the clock type the
    recording declares (``rings:time.clock``) and its GNSS comparison noise."""
    tm = rec.glob["rings:time"]
    sigma = (tm.get("gnss_1pps") or {}).get("sigma_s") or 0.0
    return _auto_window(str(tm.get("clock", "")), float(sigma), float(session_s))


def predicted_clock_sigma_s(rec: Recording, window_s: float, session_s: float) -> float:
    tm = rec.glob["rings:time"]
    p = PRESETS.get(str(tm.get("clock", "")))
    pps = tm.get("gnss_1pps") or {}
    if p is None or not pps.get("t_s"):
        return 0.0
    return predicted_residual_s(p.h, float(pps.get("sigma_s") or 0.0), window_s, session_s)


def pps_comparisons(rec: Recording) -> tuple[list, list]:
    """The 1PPS comparisons ``(t_s, offset_s)`` a recording carries: logged directly (fast
    receiver) or as the timestamp unit's latched counter words (firmware), converted here."""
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
    """The ground's clock estimate for one station from its recorded 1PPS comparisons."""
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
    """A window centred on the session holds only the comparisons recorded: cap it at the
    widest centred span they cover (so the predicted residual counts what is fitted)."""
    t = rec.gnss_1pps.get("t_s") or []
    if not t:
        return window_s
    return min(window_s, 2.0 * min(centre_s - min(t), max(t) - centre_s) + 1.0)
