"""Epochs with nanosecond digits; Earth rotation against published values."""

from __future__ import annotations

import numpy as np
import pytest

from rings_payload.errors import ScenarioError
from rings_payload.geometry.timebase import (
    earth_rotation_angle_rad,
    format_utc,
    gmst_rad,
    parse_utc,
)


def test_nanoseconds_survive():
    ep = parse_utc("2030-06-01T00:00:00.123456789Z")
    assert format_utc(ep) == "2030-06-01T00:00:00.123456789Z"
    assert format_utc(ep, 1.5e-9) == "2030-06-01T00:00:00.123456791Z"


@pytest.mark.parametrize("bad", ["2030-06-01T00:00:00", "2030-06-01T00:00:00+00:00",
                                 "2030-13-01T00:00:00Z", "2030-06-01T00:00:00.1234567890Z"])
def test_bad_epochs(bad):
    with pytest.raises(ScenarioError):
        parse_utc(bad)


def test_era_and_gmst_at_j2000():
    # J2000.0 = 2000-01-01T12:00:00 (UT1 taken = UTC here).  ERA = 2 pi * 0.7790572732640
    # (IERS Conventions 2010 eq. 5.15); IAU 1982 GMST = 18h 41m 50.54841s (Aoki et al.
    # 1982, A&A 105, 359), i.e. 280.46061837504 deg.
    ep = parse_utc("2000-01-01T12:00:00Z")
    era = earth_rotation_angle_rad(ep, 0.0)
    assert era == pytest.approx(2 * np.pi * 0.7790572732640, abs=1e-12)
    # IAU 2006 GMST differs from the IAU 1982 value by design by 0.014506" at J2000
    # (Capitaine et al. 2003, A&A 412, 567): allow 0.02"
    gmst_deg = np.degrees(gmst_rad(ep, 0.0))
    assert gmst_deg == pytest.approx(280.46061837504, abs=0.02 / 3600)


def test_sidereal_rate():
    # one mean solar day advances GMST by 2 pi * 0.00273790935 mod 2 pi (IAU 1982 ratio of
    # mean sidereal to mean solar time, 1.00273790935)
    ep = parse_utc("2030-06-01T00:00:00Z")
    d = gmst_rad(ep, 86400.0) - gmst_rad(ep, 0.0)
    assert d == pytest.approx(2 * np.pi * 0.00273790935, abs=2e-8)
