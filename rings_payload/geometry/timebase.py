"""Epochs and Earth rotation.

Epochs are UTC strings ``YYYY-MM-DDTHH:MM:SS[.fraction]Z`` (the form SigMF's
``core:datetime`` requires), held as ``numpy.datetime64[ns]`` so nanosecond digits survive
(``sigmf``'s own parser truncates to microseconds).  Inside the physics, time is a float64
offset ``t_s`` in seconds from the scenario epoch.

Assumptions, stated once: UT1 = UTC (|UT1-UTC| < 0.9 s moves only the longitude at which a
GEO satellite is placed, by < 4 arcsec) and no leap second inside a session.

Earth rotation: Earth Rotation Angle, IERS Conventions (2010) eq. (5.15); Greenwich mean
sidereal time from ERA plus the IAU 2006 precession polynomial, IERS (2010) eq. (5.32).  The
project's inertial frame ("ECI") is the true-of-date-like frame whose x axis is the mean
equinox of date, z the Earth's rotation axis; precession and nutation over a session are
below anything the emulator models, and scenarios give target directions in this frame.
"""

from __future__ import annotations

import re

import numpy as np

from rings_payload.constants import JD_J2000, SECONDS_PER_DAY
from rings_payload.errors import ScenarioError

_UTC_RE = re.compile(r"^(\d{4})-(\d{2})-(\d{2})T(\d{2}):(\d{2}):(\d{2})(?:\.(\d{1,9}))?Z$")
_ARCSEC_RAD = np.pi / (180.0 * 3600.0)
_UNIX_EPOCH_JD = 2_440_587.5


def parse_utc(text: str, where: str = "epoch_utc") -> np.datetime64:
    """Parse a ``...Z`` UTC string to ``datetime64[ns]`` without losing nanoseconds.

    Raises :class:`ScenarioError` naming ``where`` when the string is not of the accepted form.
    """
    m = _UTC_RE.match(text) if isinstance(text, str) else None
    if m is None:
        raise ScenarioError(
            f"{where} = {text!r}: not a UTC timestamp; accepted: "
            "'YYYY-MM-DDTHH:MM:SS[.fraction up to 9 digits]Z' (only 'Z' is valid)"
        )
    try:
        return np.datetime64(text[:-1], "ns")
    except ValueError as e:
        raise ScenarioError(f"{where} = {text!r}: not a valid calendar date/time") from e


def format_utc(epoch: np.datetime64, offset_s: float = 0.0) -> str:
    """Format ``epoch + offset_s`` as ``YYYY-MM-DDTHH:MM:SS.nnnnnnnnnZ`` (nanosecond digits).

    The offset is rounded to the nearest nanosecond.
    """
    t = epoch.astype("datetime64[ns]") + np.timedelta64(int(round(offset_s * 1e9)), "ns")
    return np.datetime_as_string(t, unit="ns") + "Z"


def seconds_between(later: np.datetime64, earlier: np.datetime64) -> float:
    """``later - earlier`` in seconds (exact to the nanosecond, then converted to float)."""
    dt_ns = (later.astype("datetime64[ns]") - earlier.astype("datetime64[ns]")).astype(np.int64)
    return int(dt_ns) * 1e-9


def julian_date_split(epoch: np.datetime64, t_s: np.ndarray | float) -> tuple:
    """Julian date of ``epoch + t_s`` as ``(whole_days, fraction)`` to keep precision."""
    ns = int(epoch.astype("datetime64[ns]").astype(np.int64))
    days_since_unix, ns_of_day = divmod(ns, 86_400_000_000_000)
    frac = ns_of_day * 1e-9 / SECONDS_PER_DAY + np.asarray(t_s, dtype=float) / SECONDS_PER_DAY
    return float(_UNIX_EPOCH_JD + days_since_unix), frac


def earth_rotation_angle_rad(epoch: np.datetime64, t_s: np.ndarray | float) -> np.ndarray:
    """ERA(UT1) in radians, IERS Conventions (2010) eq. (5.15), UT1 taken equal to UTC."""
    jd0, frac = julian_date_split(epoch, t_s)
    du_whole = jd0 - JD_J2000  # an integer + 0.5
    du = du_whole + frac
    turns = (
        np.mod(du_whole, 1.0) + np.mod(frac, 1.0) + 0.7790572732640 + 0.00273781191135448 * du
    )
    return 2.0 * np.pi * np.mod(turns, 1.0)


def gmst_rad(epoch: np.datetime64, t_s: np.ndarray | float) -> np.ndarray:
    """Greenwich mean sidereal time, IERS Conventions (2010) eq. (5.32) (TT taken as UT1)."""
    jd0, frac = julian_date_split(epoch, t_s)
    t_cent = ((jd0 - JD_J2000) + frac) / 36525.0
    poly_arcsec = (
        0.014506
        + 4612.156534 * t_cent
        + 1.3915817 * t_cent**2
        - 0.00000044 * t_cent**3
        - 0.000029956 * t_cent**4
    )
    return np.mod(earth_rotation_angle_rad(epoch, t_s) + poly_arcsec * _ARCSEC_RAD, 2.0 * np.pi)
