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

    Parameters
    ----------
    text : str
        ``YYYY-MM-DDTHH:MM:SS[.fraction]Z``: up to 9 fraction digits, and ``Z`` as the only
        accepted zone designator.
    where : str, optional
        What the string is (a scenario key, an option), named in the error message.

    Returns
    -------
    numpy.datetime64
        The instant at nanosecond resolution (``datetime64[ns]``).

    Raises
    ------
    ScenarioError
        ``text`` is not a string of the accepted form, or not a valid calendar date and time
        (month 13, 30 February, ...).

    Notes
    -----
    The string is matched against the pattern first and then handed to numpy without its
    ``Z``, so numpy's calendar rules decide validity; a leap second (``:60``) is not accepted.

    Examples
    --------
    >>> print(parse_utc("2030-06-01T00:00:00.123456789Z"))
    2030-06-01T00:00:00.123456789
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

    Parameters
    ----------
    epoch : numpy.datetime64
        The reference instant (any ``datetime64`` unit; converted to nanoseconds).
    offset_s : float, optional
        Seconds added to ``epoch``.

    Returns
    -------
    str
        The UTC timestamp, always with nine fraction digits and a trailing ``Z``.

    Notes
    -----
    The offset is rounded to the nearest nanosecond (Python's ``round`` of
    ``offset_s * 1e9``: halves go to the even nanosecond) before it is added, so the epoch's
    own nanoseconds are kept exactly.

    Examples
    --------
    >>> ep = parse_utc("2030-06-01T00:00:00Z")
    >>> format_utc(ep, 1.5e-9)
    '2030-06-01T00:00:00.000000002Z'
    """
    t = epoch.astype("datetime64[ns]") + np.timedelta64(int(round(offset_s * 1e9)), "ns")
    return np.datetime_as_string(t, unit="ns") + "Z"


def seconds_between(later: np.datetime64, earlier: np.datetime64) -> float:
    """``later - earlier`` in seconds (exact to the nanosecond, then converted to float).

    Parameters
    ----------
    later, earlier : numpy.datetime64
        The two instants (any unit; both converted to nanoseconds first).

    Returns
    -------
    float
        ``later - earlier`` in seconds: the integer nanosecond difference times ``1e-9``
        (negative when ``later`` is the earlier instant).
    """
    dt_ns = (later.astype("datetime64[ns]") - earlier.astype("datetime64[ns]")).astype(np.int64)
    return int(dt_ns) * 1e-9


def julian_date_split(epoch: np.datetime64, t_s: np.ndarray | float) -> tuple:
    """Julian date of ``epoch + t_s`` as ``(whole_days, fraction)`` to keep precision.

    Parameters
    ----------
    epoch : numpy.datetime64
        The scenario epoch (UTC).
    t_s : float or numpy.ndarray
        Offsets from ``epoch`` in seconds.

    Returns
    -------
    whole_days : float
        The Julian date of 00:00 UTC of the epoch's day (an integer + 0.5), the same for
        every ``t_s``.
    fraction : float or numpy.ndarray
        Days since that midnight: the epoch's time of day plus ``t_s / 86400``.  It is not
        reduced to [0, 1): it exceeds 1 (or is negative) when ``epoch + t_s`` falls on
        another day.

    Notes
    -----
    ``JD = whole_days + fraction``, with ``whole_days = 2440587.5 + floor(ns / 86400e9)``
    from the epoch's nanoseconds since 1970-01-01T00:00 (JD 2440587.5).  UTC is used as
    the time argument throughout (see the module notes: UT1 = UTC, no leap second).
    """
    ns = int(epoch.astype("datetime64[ns]").astype(np.int64))
    days_since_unix, ns_of_day = divmod(ns, 86_400_000_000_000)
    frac = ns_of_day * 1e-9 / SECONDS_PER_DAY + np.asarray(t_s, dtype=float) / SECONDS_PER_DAY
    return float(_UNIX_EPOCH_JD + days_since_unix), frac


def earth_rotation_angle_rad(epoch: np.datetime64, t_s: np.ndarray | float) -> np.ndarray:
    """ERA(UT1) in radians, IERS Conventions (2010) eq. (5.15), UT1 taken equal to UTC.

    Parameters
    ----------
    epoch : numpy.datetime64
        The scenario epoch (UTC).
    t_s : float or numpy.ndarray
        Offsets from ``epoch`` in seconds.

    Returns
    -------
    numpy.ndarray or numpy.float64
        The Earth Rotation Angle in [0, 2 pi), the shape of ``t_s``.

    Notes
    -----
    ``ERA = 2 pi (0.7790572732640 + 1.00273781191135448 D_U)``, ``D_U = JD(UT1) - 2451545.0``.
    The whole turns ``1 x D_U`` are dropped before the sum: the code adds ``frac`` of the
    two parts of ``D_U`` (:func:`julian_date_split`) to ``0.7790572732640 +
    0.00273781191135448 D_U`` and reduces modulo one turn, which keeps the angle's precision
    (the product ``1.0027... x D_U`` in one float would lose ~1e-11 rad).
    """
    jd0, frac = julian_date_split(epoch, t_s)
    du_whole = jd0 - JD_J2000  # an integer + 0.5
    du = du_whole + frac
    turns = (
        np.mod(du_whole, 1.0) + np.mod(frac, 1.0) + 0.7790572732640 + 0.00273781191135448 * du
    )
    return 2.0 * np.pi * np.mod(turns, 1.0)


def gmst_rad(epoch: np.datetime64, t_s: np.ndarray | float) -> np.ndarray:
    """Greenwich mean sidereal time, IERS Conventions (2010) eq. (5.32) (TT taken as UT1).

    Parameters
    ----------
    epoch : numpy.datetime64
        The scenario epoch (UTC).
    t_s : float or numpy.ndarray
        Offsets from ``epoch`` in seconds.

    Returns
    -------
    numpy.ndarray or numpy.float64
        GMST in [0, 2 pi) radians, the shape of ``t_s``.

    Notes
    -----
    ``GMST = ERA + (0.014506 + 4612.156534 t + 1.3915817 t^2 - 0.00000044 t^3
    - 0.000029956 t^4)`` arcseconds, ``t`` in Julian centuries from J2000.0
    (``(JD - 2451545.0) / 36525``), reduced modulo 2 pi.  The IERS polynomial takes ``t``
    in TT; the code uses the UTC Julian date (TT - UTC ~ 69 s changes GMST by < 1e-9 rad).
    The polynomial term beyond ERA is precession in right ascension, so this is the angle
    of the mean equinox of date, the x axis of the project's ECI frame.
    """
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
