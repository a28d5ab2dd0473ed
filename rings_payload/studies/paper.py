"""The paper's simulation section, reproduced: angle-estimation runs and the Doppler table.

Angle runs (paper Sec. 5.2): theta ~ 22 deg and ~ 72 deg between the GEO baseline and SEL1,
120 s sessions sampled at 100 Hz and 1 kHz, S band (3 GHz) with the dual-frequency 100 kHz
tone, the paper's 4.5 dB single-sample SNR, perfect clocks ("perfect time synchronization was
assumed").  Epochs are found with Skyfield/DE421 directly (an independent geometry), then the
whole chain runs (scenario -> recordings -> correlator) and theta is estimated on 1 s slices,
raw and unfiltered as in the paper's figures.

Doppler table (paper Sec. 4.2): ``dV_r = 2 V_GEO sin(theta)`` and
``dphi = 4 pi df V_GEO sin(theta) T / c`` with df = 100 kHz, V = 3075 m/s, T = 300 s,
c = 3e8 m/s, recomputed; and measured from an emulated recording (the target in the GEO
orbital plane at theta from the baseline, the symmetric case the formula describes): the
tone-difference phase an uncompensated receiver would see (recorded phase plus the logged NCO
phase), differenced between the satellites, accumulated over T.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np

from rings_payload import scenario as scenario_mod
from rings_payload.budget.figures import DOPPLER
from rings_payload.correlator.pipeline import correlate, correlate_series
from rings_payload.emulator.session import generate
from rings_payload.emulator.truth import Truth
from rings_payload.geometry.ephemeris import de421, skyfield_time
from rings_payload.geometry.orbits import geostationary_radius_m
from rings_payload.geometry.target import l1_fraction
from rings_payload.geometry.timebase import format_utc, parse_utc
from rings_payload.recording.reader import open_recording

PAPER_DOPPLER = DOPPLER  # theta deg, dV_r m/s, dphi rad, cycles (paper Table 3)
DF_HZ, V_GEO, T_S, C_PAPER = 1e5, 3075.0, 300.0, 3e8


def theta_series_skyfield(day_utc: str, step_s: float = 60.0, geo_lon=(-100.0, 80.0)):
    """theta(t) over one UTC day between the GEO baseline and SEL1, computed directly with
    Skyfield (wgs84 points at the geostationary radius, DE421 Sun and Earth, SEL1 light time
    iterated).  Returns (offsets_s, theta_rad, ranges_m (2, n)).

    Parameters
    ----------
    day_utc : str
        Start of the day, a UTC timestamp
        (:func:`rings_payload.geometry.timebase.parse_utc`).
    step_s : float, optional
        Sampling step (s).
    geo_lon : sequence of two float, optional
        East longitudes of the two GEO satellites (degrees); the baseline points from the
        first to the second.

    Returns
    -------
    offsets_s : numpy.ndarray
        Seconds from ``day_utc``, ``0 .. 86400 - step_s``.
    theta_rad : numpy.ndarray
        ``arccos`` of the cosine between the baseline and the direction from the midpoint
        to SEL1, in [0, pi].
    ranges_m : numpy.ndarray
        Light-time ranges from each satellite to SEL1 (m), shape (2, n).

    Notes
    -----
    Both satellites are taken at the same instant; the SEL1 position in ``theta`` is the
    one of the second satellite's light-time solution (4 iterations).  Skyfield's GCRS
    positions throughout (an angle, so the frame's orientation does not matter).
    """
    from skyfield.api import wgs84

    from rings_payload.constants import C_M_PER_S, R_EARTH_EQ_M

    ep = parse_utc(day_utc)
    off = np.arange(0.0, 86400.0, step_s)
    r_geo = geostationary_radius_m()
    with de421() as (ts, eph):
        t = skyfield_time(ts, ep, off)
        sats = [wgs84.latlon(0.0, lon, elevation_m=r_geo - R_EARTH_EQ_M).at(t).position.m
                for lon in geo_lon]

        def l1(offsets):
            """Geocentric SEL1 (m), shape (3, n), at ``offsets`` seconds from the day."""
            tt = skyfield_time(ts, ep, offsets)
            return l1_fraction() * (eph["sun"] - eph["earth"]).at(tt).position.m

        ranges, tgt = [], None
        for p in sats:
            e = off.copy()
            for _ in range(4):
                tgt = l1(e)
                r = np.linalg.norm(p - tgt, axis=0)
                e = off - r / C_M_PER_S
            ranges.append(r)
    b = sats[1] - sats[0]
    s = tgt - 0.5 * (sats[0] + sats[1])
    cos = np.einsum("in,in->n", b, s) / (np.linalg.norm(b, axis=0) * np.linalg.norm(s, axis=0))
    return off, np.arccos(np.clip(cos, -1, 1)), np.array(ranges)


def find_epoch(theta_deg: float, day_utc: str = "2030-06-01T00:00:00Z") -> str:
    """The minute of ``day_utc`` at which theta (:func:`theta_series_skyfield`) is nearest
    ``theta_deg``.

    Parameters
    ----------
    theta_deg : float
        The wanted angle (degrees).
    day_utc : str, optional
        The day searched (UTC), on a 60 s grid.

    Returns
    -------
    str
        The epoch as a UTC timestamp with nanosecond digits.
    """
    off, th, _ = theta_series_skyfield(day_utc)
    i = int(np.argmin(np.abs(np.degrees(th) - theta_deg)))
    return format_utc(parse_utc(day_utc), float(off[i]))


def angle_scenario(epoch_utc: str, rate_hz: float, seed: int = 1):
    """The paper's angle-run scenario (module notes) at ``epoch_utc``.

    Parameters
    ----------
    epoch_utc : str
        Session epoch (UTC).
    rate_hz : float
        Channel rate (Hz).
    seed : int, optional
        Session seed.

    Returns
    -------
    Scenario
        The default scenario with target SEL1, tones at 3 GHz and 3 GHz + 100 kHz, the SNR
        overridden to 4.5 dB, the ideal clock with zero offsets and rates, the fast
        receiver and the vacuum (``[propagation]`` off: the paper's runs have neither
        relativity nor media, and its ideal clock keeps TT).  The default's OD errors and
        a-priori target errors stay on.
    """
    from rings_payload.emulator.model import PROPAGATION_OFF

    sc = scenario_mod.default().replace(propagation=PROPAGATION_OFF)
    st = [dict(vars(s), clock_offset_s=0.0, clock_rate=0.0) for s in sc.stations]
    tones = [{"name": "s3g", "freq_hz": 3.0e9, "power_fraction": 1.0},
             {"name": "s3g100k", "freq_hz": 3.0e9 + 1e5, "power_fraction": 1.0}]
    return sc.replace(session={"name": "angle-run", "epoch_utc": epoch_utc, "seed": seed},
                      stations=st, tones=tones, target={"kind": "sel1"},
                      link={"snr_override_db": 4.5}, clock={"preset": "ideal"},
                      receiver={"channel_rate_hz": rate_hz, "model": "fast"})


def angle_run(theta_deg: float, rate_hz: float, workdir: Path, seed: int = 1,
              slice_s: float = 1.0) -> dict:
    """One angle run of the paper's Sec. 5.2: emulate, correlate per slice, compare.

    Parameters
    ----------
    theta_deg : float
        The wanted angle (degrees; :func:`find_epoch` picks the epoch).
    rate_hz : float
        Channel rate (Hz).
    workdir : pathlib.Path
        Where the recordings are written.
    seed : int, optional
        Session seed.
    slice_s : float, optional
        Slice length for theta estimates (s).

    Returns
    -------
    dict
        The epoch and true theta, the per-slice ``series`` (``t1_s``, ``theta_rad``,
        ``theta_sigma_rad``, ``theta_error_rad``, ``safe``), the whole-session estimate,
        the slices' rms error, mean formal sigma and rms of ``error / sigma``, ``slips``
        (slices with ``|error / sigma| > 5``) and ``unsafe_slices`` (ambiguity not safe).
    """
    epoch = find_epoch(theta_deg)
    sc = angle_scenario(epoch, rate_hz, seed)
    run = generate(sc, workdir)
    truth = Truth.load(run["truth"])
    whole = correlate([run["collection"]]).summary(truth)
    rows = []
    for r in correlate_series([run["collection"]], slice_s):
        s = r.summary(truth)
        rows.append({"t1_s": s["t1_s"], "theta_rad": s["theta_rad"],
                     "theta_sigma_rad": s["theta_sigma_rad"],
                     "theta_error_rad": s["theta_error_rad"], "safe": s["ambiguity_safe"]})
    err = np.array([x["theta_error_rad"] for x in rows])
    sig = np.array([x["theta_sigma_rad"] for x in rows])
    z = err / sig
    return {
        "theta_target_deg": theta_deg, "epoch_utc": epoch, "rate_hz": rate_hz,
        "slices": len(rows), "slice_s": slice_s, "series": rows,
        "theta_true_deg": math.degrees(whole["theta_true_rad"]),
        "whole_session": {k: whole[k] for k in ("theta_rad", "theta_sigma_rad",
                                                "theta_error_rad", "delay_error_s",
                                                "delay_sigma_s", "ambiguity_safe")},
        "slice_rms_error_rad": float(np.sqrt(np.mean(err**2))),
        "slice_mean_sigma_rad": float(np.mean(sig)),
        "slice_normalised_rms": float(np.sqrt(np.mean(z**2))),
        "slips": int(np.sum(np.abs(z) > 5)),
        "unsafe_slices": int(sum(not x["safe"] for x in rows)),
    }


def doppler_table(measure: bool = True, seed: int = 3) -> list[dict]:
    """The paper's Table 3, recomputed and (optionally) measured.

    Parameters
    ----------
    measure : bool, optional
        Also run :func:`measured_doppler_phase` for each row (one emulation each).
    seed : int, optional
        Its session seed.

    Returns
    -------
    list of dict
        Per theta (5, 45, 85 deg): paper and recomputed ``dV_r = 2 V sin(theta)`` and
        ``dphi = 4 pi df V sin(theta) T / c`` (and cycles), ``flag`` where the phase differs
        from the paper by more than 5 %, a ``note`` with the ``T`` the printed phase implies,
        and ``dphi_measured_rad`` if measured.

    Notes
    -----
    The paper's own values: ``df = 100`` kHz, ``V = 3075`` m/s, ``T = 300`` s, ``c = 3e8``
    m/s (:data:`DF_HZ`, :data:`V_GEO`, :data:`T_S`, :data:`C_PAPER`).
    """
    rows = []
    for th, dv_p, dphi_p, cyc_p in PAPER_DOPPLER:
        s = math.sin(math.radians(th))
        dv = 2 * V_GEO * s
        dphi = 4 * math.pi * DF_HZ * V_GEO * s * T_S / C_PAPER
        row = {"theta_deg": th, "dV_r_paper": dv_p, "dV_r_recomputed": dv,
               "dphi_paper_rad": dphi_p, "dphi_recomputed_rad": dphi,
               "cycles_paper": cyc_p, "cycles_recomputed": dphi / (2 * math.pi),
               "flag": abs(dphi / dphi_p - 1) > 0.05,
               "note": (f"the printed phase follows from T = {T_S * dphi_p / dphi:.1f} s, not "
                        f"{T_S:g} s" if abs(dphi / dphi_p - 1) > 0.05 else "")}
        if measure:
            row["dphi_measured_rad"] = measured_doppler_phase(th, seed)
        rows.append(row)
    return rows


def measured_doppler_phase(theta_deg: float, seed: int = 3) -> float:
    """Differential tone-difference phase accumulated over T, from an emulated recording.

    Parameters
    ----------
    theta_deg : float
        Angle between the baseline and the target (degrees), in the equatorial plane.
    seed : int, optional
        Session seed.

    Returns
    -------
    float
        ``|dd(end) - dd(start)|`` scaled from the recording's span ``(n - 1) / f_s`` to
        :data:`T_S` (rad), with ``dd`` the difference between the satellites of the
        unwrapped phase of tone 1 minus tone 0 (recorded phase plus ``2 pi`` the logged NCO
        phase).

    Notes
    -----
    The default scenario for ``T_S`` seconds, noiseless, ideal zero-offset clocks, no OD
    error, fast receiver, ``cf32_le`` samples; the target at declination 0 and right
    ascension ``GMST(T_S / 2) + 80 deg + theta`` (the baseline's direction at the session
    centre, from the 100 W to the 80 E satellite).
    """
    from rings_payload.emulator.model import PROPAGATION_OFF
    from rings_payload.geometry.timebase import gmst_rad

    sc = scenario_mod.default().replace(propagation=PROPAGATION_OFF)  # the paper's vacuum
    ep = sc.epoch

    # baseline from GEO-W (-100 E) to GEO-E (80 E) points along longitude 80 E; at the session
    # centre it has rotated by omega T/2.  Target in the equatorial plane, theta from it.
    lon_b = gmst_rad(ep, T_S / 2) + math.radians(80.0)
    ra = math.degrees(lon_b + math.radians(theta_deg)) % 360.0
    st = [dict(vars(s), clock_offset_s=0.0, clock_rate=0.0, od_error_m=0.0)
          for s in sc.stations]
    sc = sc.replace(session={"duration_s": T_S, "seed": seed, "name": f"doppler{theta_deg}"},
                    stations=st, target={"ra_deg": ra, "dec_deg": 0.0},
                    noise={"thermal": False}, clock={"preset": "ideal"},
                    receiver={"output_datatype": "cf32_le", "model": "fast"})
    with tempfile.TemporaryDirectory() as d:
        run = generate(sc, d)
        total = []
        for j in range(2):
            ph = []
            for k in range(2):
                rec = open_recording(run["recordings"][j * 2 + k])
                n = rec.n_samples
                T = rec.start_s + np.arange(n) / rec.sample_rate_hz
                psi = rec.nco.cycles(T)
                ph.append(np.angle(rec.samples(0, n)) + 2 * np.pi * psi)
            total.append(np.unwrap(ph[1] - ph[0]))
        dd = total[0] - total[1]
        return float(abs(dd[-1] - dd[0]) * T_S / ((n - 1) / rec.sample_rate_hz))
