"""The metadata writer: what the ground may know, laid out as SigMF ``global`` fields.

This module is the double line of the data flow: it takes the session model (which knows the
truth) and writes only the ground's knowledge into each recording (the ``rings`` extension,
``rings.sigmf-ext.md``): the ground's orbit tables with their OD error (``rings:ephemeris``),
the a-priori target (``rings:target_apriori``), the epoch, the 1PPS latches of the timestamp
unit (``rings:time``), the receiver and its NCO model (``rings:receiver``, ``rings:nco``), and
what the channel holds (``rings:signal``).  It also names the files of a session.
"""

from __future__ import annotations

from pathlib import Path

from firmware_model.timestamp import TimestampConfig, latch
from rings_payload import __version__
from rings_payload.emulator.model import SessionModel
from rings_payload.geometry.timebase import format_utc
from rings_payload.recording import extension
from rings_payload.recording.format import paths_for
from rings_payload.scenario import Scenario

FRAME = "ECI: equator and mean equinox of date (see rings_payload.timebase)"
# (the text is data: recordings carry it, so it stays as the first recordings wrote it; the
# module is now rings_payload.geometry.timebase)
COUNTER_LEAD_S = 60.0  # the counter was started this long before the first 1PPS comparison


def recording_base(scn: Scenario, j: int, k: int) -> str:
    """File name stem of station ``j``'s recording of tone ``k``.

    Parameters
    ----------
    scn : Scenario
        The scenario.
    j, k : int
        Station and tone indices.

    Returns
    -------
    str
        ``SESSION_STATION_TONE`` (``[session].name``, station id, tone name).
    """
    return f"{scn.session.name}_{scn.stations[j].id}_{scn.tones[k].name}"


def output_paths(scn: Scenario, out_dir: Path) -> list[Path]:
    """Every file :func:`~rings_payload.emulator.session.generate` may write.

    Parameters
    ----------
    scn : Scenario
        The scenario.
    out_dir : Path
        The output folder.

    Returns
    -------
    list of Path
        The collection, ``truth.h5``, and the data and metadata files of every station and
        tone (an undelivered channel's included: the list is what is checked for existing
        outputs before anything is written).
    """
    paths = [out_dir / f"{scn.session.name}.sigmf-collection", out_dir / "truth.h5"]
    for j in range(len(scn.stations)):
        for k in range(len(scn.tones)):
            paths.extend(paths_for(out_dir / recording_base(scn, j, k)))
    return paths


def global_meta(model: SessionModel, j: int, k: int, sample_rate_hz: float, start_s: float,
                 receiver: dict, nco: dict, pps: dict) -> dict:
    """The SigMF ``global`` object of station ``j``'s recording of tone ``k``.

    Core fields and the ``rings`` extension, from the ground's knowledge only (module
    docstring).

    Parameters
    ----------
    model : SessionModel
        The session model; only its ground knowledge is written (``eph_ground``,
        ``target_prior``, the scenario's declared sigmas).
    j, k : int
        Station and tone indices.
    sample_rate_hz : float
        ``core:sample_rate``.
    start_s : float
        ``rings:time.start_s``: station time of global index 0.
    receiver, nco : dict
        ``rings:receiver`` and ``rings:nco``, from the receiver path that made the
        samples.
    pps : dict
        ``rings:time.gnss_1pps`` (:func:`pps_meta`).

    Returns
    -------
    dict
        The fields besides those the writer sets (``core:datatype``, ``core:version``,
        ``core:sha512``, ``core:num_channels``).
    """
    scn = model.scenario
    st, tone = scn.stations[j], scn.tones[k]
    return {
        "core:sample_rate": sample_rate_hz,
        "core:recorder": f"RINGS payload emulator {__version__} ({scn.receiver.model} receiver)",
        "core:hw": f"GEO satellite {st.id}: receive gain {scn.link.rx_gain_dbi} dBi, "
                   f"T_op {scn.link.ambient_temp_k + scn.link.sky_temp_k} K, "
                   f"tone channel '{tone.name}' at {tone.freq_hz:.6f} Hz",
        "core:author": "rings-payload emulator",
        "core:description": f"RINGS session {scn.session.name}, station {st.id}, "
                            f"tone {tone.name} (emulated)",
        "core:license": "https://creativecommons.org/publicdomain/zero/1.0/",
        "core:collection": scn.session.name,
        "core:extensions": [extension.DECLARATION],
        "rings:session": scn.session.name,
        "rings:station_id": st.id,
        "rings:station_index": j,
        "rings:tone_name": tone.name,
        "rings:tone_index": k,
        "rings:sky_freq_hz": tone.freq_hz,
        "rings:signal": signal_meta(tone),
        "rings:time": {"epoch_utc": format_utc(scn.epoch), "start_s": start_s,
                       "clock": scn.clock.preset, "gnss_1pps": pps,
                       "light_time": light_time_model(scn)},
        "rings:receiver": receiver,
        "rings:nco": nco,
        **orbit_meta(model, j),
    }


def light_time_model(scn) -> str:
    """``rings:time.light_time``: ``"relativistic"`` (the world of ``[propagation]
    .relativity``: a ground applies its consensus model) or ``"newtonian"`` (the emulator's
    vacuum, geocentric world, which only a Newtonian a priori fits)."""
    return "relativistic" if scn.propagation.relativity else "newtonian"


def orbit_meta(model: SessionModel, j: int) -> dict:
    """``rings:ephemeris`` (the ground's table of station ``j``'s orbit, with the OD error
    the ground assumes) and ``rings:target_apriori`` (the a-priori target at emission
    times): what every file of station ``j`` carries of the geometry.

    Parameters
    ----------
    model : SessionModel
        The session model.
    j : int
        Station index.

    Returns
    -------
    dict
        The two fields, in this order.
    """
    scn, st = model.scenario, model.scenario.stations[j]
    grid = model.eph_ground[j].t_s
    pos, vel = model.eph_ground[j].table(grid)
    pr = model.target_prior
    return {
        "rings:ephemeris": {"frame": FRAME, "t_s": grid.tolist(), "pos_m": pos.tolist(),
                            "vel_m_per_s": vel.tolist(), "sigma_m": st.od_error_m},
        "rings:target_apriori": {
            "frame": FRAME, "t_s": pr.t_s.tolist(), "pos_m": pr.pos_m.tolist(),
            "vel_m_per_s": pr.vel_m_per_s.tolist(),
            "direction_sigma_rad": scn.target.prior_direction_error_rad,
            "range_sigma_m": scn.target.prior_range_error_m},
    }


def pps_meta(model: SessionModel, j: int, latches: dict | None = None) -> dict:
    """``rings:time.gnss_1pps`` of station ``j``.

    Parameters
    ----------
    model : SessionModel
        The session model (its 1PPS comparisons ``pps[j]``, the GNSS class and sigma).
    j : int
        Station index.
    latches : dict, optional
        :func:`latches_for`'s latched counter words (the ground converts them); without
        them the comparisons themselves (``offset_s``: station clock reading minus GNSS
        time).

    Returns
    -------
    dict
        ``class``, ``sigma_s``, ``t_s`` (GNSS seconds), ``convention`` and the latch fields
        or ``offset_s``.  Without comparisons (a perfect clock, or no GNSS): class
        ``"none"``, ``sigma_s`` None and empty lists.
    """
    pps = model.pps[j]
    cls = model.scenario.clock.gnss if pps is not None else "none"
    d = {"class": cls, "sigma_s": model.gnss_sigma_s if pps is not None else None,
         "t_s": [] if pps is None else pps[0].tolist()}
    if latches is not None:
        d.update(convention="latch = floor((counter_at_t0 + (T_edge - t0_s) * counter_rate_hz) "
                            "* 2^frac_bits), T_edge the station time of the 1PPS edge of GNSS "
                            "second t_s", **latches)
    else:
        d.update(convention="offset_s = station clock reading minus GNSS time at each 1PPS "
                            "edge", offset_s=[] if pps is None else pps[1].tolist())
    return d


def signal_meta(tone) -> dict:
    """``rings:signal``: what the channel holds (the correlators pick their channels by it).

    Parameters
    ----------
    tone : Tone
        The tone's section of the scenario.

    Returns
    -------
    dict
        ``{"kind": "noise", "bandwidth_hz", "lines"}``, ``{"kind": "pm-bpsk",
        "mod_index_rad", "symbol_rate_hz"}`` or ``{"kind": "carrier"}``.
    """
    if tone.modulation == "noise":
        return {"kind": "noise", "bandwidth_hz": tone.noise_bandwidth_hz,
                "lines": tone.noise_lines}
    if tone.modulation == "pm-bpsk":
        return {"kind": "pm-bpsk", "mod_index_rad": tone.mod_index_rad,
                "symbol_rate_hz": tone.symbol_rate_hz}
    return {"kind": "carrier"}


def latches_for(model, j: int, counter_rate_hz: float, t0_s: float) -> dict | None:
    """The 1PPS latches of station ``j``'s timestamp unit.

    Parameters
    ----------
    model : SessionModel
        The session model (its comparisons ``(k_s, offset_s)``).
    j : int
        Station index.
    counter_rate_hz : float
        The counter's rate (the ADC rate).
    t0_s : float
        Station time at the counter value ``counter_at_t0``.

    Returns
    -------
    dict or None
        ``latch`` (the words, Python ints, Q64.F), ``frac_bits``, ``counter_at_t0``,
        ``t0_s``, ``counter_rate_hz`` and ``quantisation_rms_s``; None without GNSS
        comparisons.

    Notes
    -----
    Each edge of GNSS second ``k`` is at station time ``k + offset_k`` and latches
    ``floor((counter_at_t0 + (T_edge - t0_s) counter_rate_hz) 2^F)``
    (:func:`firmware_model.timestamp.latch`, ``F`` = ``timestamp_frac_bits``).  The
    counter is taken to have started :data:`COUNTER_LEAD_S` before the first comparison:
    ``counter_at_t0 = round((pps_margin_s + COUNTER_LEAD_S) counter_rate_hz)``.
    """
    pps = model.pps[j]
    if pps is None:
        return None
    k_s, offset_s = pps
    frac_bits = model.scenario.receiver.timestamp_frac_bits
    margin = model.scenario.clock.pps_margin_s
    c0 = int(round((margin + COUNTER_LEAD_S) * counter_rate_hz))
    tsc = TimestampConfig(frac_bits, c0)
    words = latch(tsc, k_s + offset_s, t0_s, counter_rate_hz)
    return {"latch": words, "frac_bits": frac_bits, "counter_at_t0": c0,
            "t0_s": t0_s, "counter_rate_hz": counter_rate_hz,
            "quantisation_rms_s": tsc.quantisation_rms_s(counter_rate_hz)}
