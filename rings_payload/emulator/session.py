"""One emulated session: scenario -> geometry, truth, the ground's knowledge -> recordings.

Everything random comes from ``numpy.random.SeedSequence(scenario.seed)``, spawned into
independent streams (orbit-determination errors, the target prior, transmitter phases, and
one thermal-noise stream per station and tone), so a scenario and seed give bit-identical
files whatever the block size or the order of work.

Above the line: :class:`SessionModel` knows the truth.  What crosses to the ground is only
what :func:`generate` writes into the recordings: the ground's orbit knowledge (with its OD
error), the a-priori target, the NCO model; the truth goes to ``truth.h5`` alone.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit

from firmware_model.adc import AdcConfig, efficiency
from rings_payload import __version__
from rings_payload.clocks import presets as clock_presets
from rings_payload.clocks.gnss import GNSS_CLASSES
from rings_payload.clocks.model import StationClock
from rings_payload.constants import C_M_PER_S
from rings_payload.emulator.payload import (
    firmware_config,
    latches_for,
    rfi_offset_hz,
    run_station,
    sky_components,
)
from rings_payload.errors import OutputExistsError
from rings_payload.geometry.delaypoly import DelayPolynomial
from rings_payload.geometry.lighttime import DelayReference, relative_delay_s
from rings_payload.geometry.orbits import (
    IntegratedOrbit,
    TableEphemeris,
    circular_mean_motion_rad_per_s,
    geo_initial_state,
    geostationary_radius_m,
)
from rings_payload.geometry.target import (
    FixedTarget,
    SEL1Target,
    TabulatedTarget,
    Target,
    perturbed_table,
)
from rings_payload.geometry.timebase import format_utc, gmst_rad
from rings_payload.receiver import FastReceiver, NcoModel
from rings_payload.recording import extension
from rings_payload.recording.sigmf_io import RecordingWriter, paths_for, write_collection
from rings_payload.scenario import Scenario, fault_station_index
from rings_payload.signal.linkbudget import LinkBudget, link_budget, undb
from rings_payload.signal.sky import add_thermal_noise, add_tones
from rings_payload.util.atomic import refuse_existing

EPHEMERIS_STEP_S = 10.0  # spacing of the ephemeris tables written to the metadata
MARGIN_S = 30.0  # ephemeris span beyond the session on either side
FRAME = "ECI: equator and mean equinox of date (see rings_payload.timebase)"


@dataclass
class SessionModel:
    scenario: Scenario
    eph_true: list[IntegratedOrbit]
    eph_ground: list[TableEphemeris]
    od_offset_m: list[np.ndarray]
    target_true: Target
    target_prior: TabulatedTarget
    delay_true: list[DelayPolynomial]
    predicts: list[DelayPolynomial]
    budgets: list[list[LinkBudget]]
    tx_phase_rad: np.ndarray
    noise_seeds: list[np.random.SeedSequence]
    clocks: list[StationClock | None]
    pps: list[tuple[np.ndarray, np.ndarray] | None]
    gnss_sigma_s: float | None

    @property
    def ids(self) -> list[str]:
        return [s.id for s in self.scenario.stations]

    def noise_rng(self, j: int, k: int) -> np.random.Generator:
        return np.random.default_rng(self.noise_seeds[j * len(self.scenario.tones) + k])


def make_target(scn: Scenario) -> Target:
    tg = scn.target
    if tg["kind"] == "sel1":  # emission times: ~5 s light time before the span
        return SEL1Target(scn.epoch, -MARGIN_S - 60.0, scn.duration_s + MARGIN_S + 60.0)
    return FixedTarget.from_radec(tg["ra_deg"], tg["dec_deg"], tg["range_m"])


def delay_model(eph, target, ref, t_lo, t_hi) -> DelayPolynomial:
    return DelayPolynomial.fit(lambda t: relative_delay_s(eph, target, ref, t), t_lo, t_hi)


def build(scn: Scenario) -> SessionModel:
    """Geometry, truth and the ground's knowledge for a scenario (no files)."""
    root = np.random.SeedSequence(scn.seed)
    ss_od, ss_target, ss_tx, ss_noise, ss_clock, ss_gnss = root.spawn(6)
    T = scn.duration_s
    lo, hi = -MARGIN_S, T + MARGIN_S
    g0 = gmst_rad(scn.epoch, 0.0)
    eph_true, eph_ground, offsets = [], [], []
    grid = lo + EPHEMERIS_STEP_S * np.arange(math.ceil((hi - lo) / EPHEMERIS_STEP_S) + 1)
    hi = float(grid[-1])
    for st, ss in zip(scn.stations, ss_od.spawn(len(scn.stations)), strict=True):
        s0 = geo_initial_state(g0 + math.radians(st.longitude_deg),
                               math.radians(st.inclination_deg), st.radius_m)
        eph_true.append(IntegratedOrbit(s0, lo - 1, hi + 1))
        rng = np.random.default_rng(ss)
        r = st.radius_m or geostationary_radius_m()
        sig = st.od_error_m / math.sqrt(3.0)
        d = np.concatenate([rng.normal(0, sig, 3),
                            rng.normal(0, sig * circular_mean_motion_rad_per_s(r), 3)])
        g = IntegratedOrbit(s0 + d, lo - 1, hi + 1)
        eph_ground.append(TableEphemeris(grid, *g.table(grid)))
        offsets.append(d[:3])
    target = make_target(scn)
    r0 = np.linalg.norm(target.position_m(0.0)[0]) / C_M_PER_S
    e_grid = np.arange(lo - r0 - 2 * EPHEMERIS_STEP_S, hi - r0 + 3 * EPHEMERIS_STEP_S,
                       EPHEMERIS_STEP_S)
    prior = perturbed_table(target, e_grid, scn.target["prior_direction_error_rad"],
                            scn.target["prior_range_error_m"], np.random.default_rng(ss_target))
    ref_t = DelayReference.at(eph_true[0], target, 0.0)
    ref_g = DelayReference.at(eph_ground[0], prior, 0.0)
    delay_true = [delay_model(e, target, ref_t, -2.0, T + 2.0) for e in eph_true]
    predicts = [delay_model(e, prior, ref_g, -2.0, T + 2.0) for e in eph_ground]
    fs = scn.receiver["channel_rate_hz"]
    budgets = []
    for e in eph_true:
        rng_m = float(np.linalg.norm(e.position_m(0.0)[0] - target.position_m(-r0)[0]))
        budgets.append([link_budget(scn.link, t.freq_hz, rng_m, fs, t.power_fraction)
                        for t in scn.tones])
    tx_phase = np.random.default_rng(ss_tx).uniform(0, 2 * np.pi, len(scn.tones))
    clocks, pps, sigma = _clocks(scn, ss_clock, ss_gnss)
    return SessionModel(scn, eph_true, eph_ground, offsets, target, prior, delay_true, predicts,
                        budgets, tx_phase, ss_noise.spawn(len(scn.stations) * len(scn.tones)),
                        clocks, pps, sigma)


def _clocks(scn: Scenario, ss_clock, ss_gnss):
    ck = scn.clock
    h = clock_presets.get(ck["preset"], "[clock].preset").h
    sigma = ck["gnss_sigma_s"]
    if math.isnan(sigma):
        sigma = GNSS_CLASSES[ck["gnss"]]
    margin, T = ck["pps_margin_s"], scn.duration_s
    fl = scn.faults
    jf = fault_station_index(scn)
    jumps = (fl["clock_step_s"], fl["clock_step_at_s"], fl["clock_freq_step"],
             fl["clock_freq_step_at_s"])
    clocks, pps = [], []
    for j, (st, sc_, sg) in enumerate(zip(scn.stations, ss_clock.spawn(len(scn.stations)),
                                          ss_gnss.spawn(len(scn.stations)), strict=True)):
        jj = jumps if j == jf and (jumps[0] or jumps[2]) else None
        if (not h and st.clock_offset_s == 0 and st.clock_rate == 0
                and st.clock_drift_per_s == 0 and jj is None):
            clocks.append(None)
            pps.append(None)
            continue
        c = StationClock(h, -margin - 5.0, T + margin + 5.0, np.random.default_rng(sc_),
                         st.clock_offset_s, st.clock_rate, st.clock_drift_per_s, jj)
        clocks.append(c)
        if sigma is None:
            pps.append(None)
            continue
        k, z = c.comparisons(-margin, T + margin, sigma, np.random.default_rng(sg))
        if j == jf and fl["gnss_outage_s"] > 0:  # no 1PPS edges while GNSS is lost
            a = fl["gnss_outage_start_s"]
            keep = (k < a) | (k >= a + fl["gnss_outage_s"])
            k, z = k[keep], z[keep]
        pps.append((k, z))
    return clocks, pps, sigma


def recording_base(scn: Scenario, j: int, k: int) -> str:
    return f"{scn.session['name']}_{scn.stations[j].id}_{scn.tones[k].name}"


def output_paths(scn: Scenario, out_dir: Path) -> list[Path]:
    paths = [out_dir / f"{scn.session['name']}.sigmf-collection", out_dir / "truth.h5"]
    for j in range(len(scn.stations)):
        for k in range(len(scn.tones)):
            paths.extend(paths_for(out_dir / recording_base(scn, j, k)))
    return paths


def _meta_global(model: SessionModel, j: int, k: int, sample_rate_hz: float, start_s: float,
                 receiver: dict, nco: dict, pps: dict) -> dict:
    scn = model.scenario
    st, tone = scn.stations[j], scn.tones[k]
    grid = model.eph_ground[j].t_s
    pos, vel = model.eph_ground[j].table(grid)
    pr = model.target_prior
    return {
        "core:sample_rate": sample_rate_hz,
        "core:recorder": f"RINGS payload emulator {__version__} ({scn.receiver['model']} receiver)",
        "core:hw": f"GEO satellite {st.id}: receive gain {scn.link['rx_gain_dbi']} dBi, "
                   f"T_op {scn.link['ambient_temp_k'] + scn.link['sky_temp_k']} K, "
                   f"tone channel '{tone.name}' at {tone.freq_hz:.6f} Hz",
        "core:author": "rings-payload emulator",
        "core:description": f"RINGS session {scn.session['name']}, station {st.id}, "
                            f"tone {tone.name} (emulated)",
        "core:license": "https://creativecommons.org/publicdomain/zero/1.0/",
        "core:collection": scn.session["name"],
        "core:extensions": [extension.DECLARATION],
        "rings:session": scn.session["name"],
        "rings:station_id": st.id,
        "rings:station_index": j,
        "rings:tone_name": tone.name,
        "rings:tone_index": k,
        "rings:sky_freq_hz": tone.freq_hz,
        "rings:signal": signal_meta(tone),
        "rings:time": {"epoch_utc": format_utc(scn.epoch), "start_s": start_s,
                       "clock": scn.clock["preset"], "gnss_1pps": pps},
        "rings:receiver": receiver,
        "rings:nco": nco,
        "rings:ephemeris": {"frame": FRAME, "t_s": grid.tolist(), "pos_m": pos.tolist(),
                            "vel_m_per_s": vel.tolist(), "sigma_m": st.od_error_m},
        "rings:target_apriori": {
            "frame": FRAME, "t_s": pr.t_s.tolist(), "pos_m": pr.pos_m.tolist(),
            "vel_m_per_s": pr.vel_m_per_s.tolist(),
            "direction_sigma_rad": scn.target["prior_direction_error_rad"],
            "range_sigma_m": scn.target["prior_range_error_m"]},
    }


def _pps_meta(model: SessionModel, j: int, latches: dict | None = None) -> dict:
    """``rings:time.gnss_1pps``: the timestamp unit's latched counter words (the ground
    converts them), or, without ``latches``, the comparisons themselves."""
    pps = model.pps[j]
    cls = model.scenario.clock["gnss"] if pps is not None else "none"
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


def generate(scn: Scenario, out_dir: str | Path, force: bool = False,
             progress: Callable[[int], None] | None = None) -> dict:
    """Write the recordings, the collection and ``truth.h5``; returns a summary."""
    from rings_payload.emulator.truth import write_truth

    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise OutputExistsError(f"{out_dir}: exists and is not a directory")
    refuse_existing(output_paths(scn, out_dir), force)
    out_dir.mkdir(parents=True, exist_ok=True)
    model = build(scn)
    metas, counters = [], {}
    jf = fault_station_index(scn)
    missing = scn.faults["missing_channel"]
    for j in range(len(scn.stations)):
        writers = [None if (j == jf and t.name == missing) else
                   RecordingWriter(out_dir / recording_base(scn, j, k),
                                   scn.receiver["output_datatype"], force)
                   for k, t in enumerate(scn.tones)]
        try:
            if scn.receiver["model"] == "firmware":
                res = run_station(model, j, writers, progress)
                pps = _pps_meta(model, j, res["latches"])
                chans = res["channels"]
            else:  # the same timestamp unit, counting at the firmware's ADC rate
                rate = scn.receiver["channel_rate_hz"] * firmware_config(scn.receiver).decimation
                pps = _pps_meta(model, j, latches_for(model, j, rate, 0.0))
                chans = [None if w is None else _fast_channel(model, j, k, w, progress)
                         for k, w in enumerate(writers)]
            for k, (w, ch) in enumerate(zip(writers, chans, strict=True)):
                if w is None:
                    continue
                ann = [{"core:sample_start": 0, "core:sample_count": w.samples_written,
                        "core:label": "scan",
                        "core:comment": f"tone {scn.tones[k].name}, station {scn.stations[j].id}"}]
                ann = sorted(ann + ch["annotations"], key=lambda a: a["core:sample_start"])
                g = _meta_global(model, j, k, scn.receiver["channel_rate_hz"], 0.0,
                                 ch["receiver"], ch["nco"], pps)
                metas.append(w.finish(g, ch["captures"], ann))
                counters[f"{scn.stations[j].id}/{scn.tones[k].name}"] = ch["receiver"]["counters"]
        except BaseException:
            for w in writers:
                if w is not None:
                    w.abort()
            raise
    coll = write_collection(out_dir / f"{scn.session['name']}.sigmf-collection", metas,
                            f"RINGS session {scn.session['name']}: {len(metas)} recordings",
                            force=force)
    truth_path = write_truth(out_dir / "truth.h5", model, force=force, events=counters)
    n_out = int(round(scn.duration_s * scn.receiver["channel_rate_hz"]))
    return {"collection": coll, "truth": truth_path, "recordings": metas,
            "samples_per_recording": n_out, "counters": counters, "model": model}


def signal_meta(tone) -> dict:
    """``rings:signal``: what the channel holds (the correlators pick their channels by it)."""
    if tone.modulation == "noise":
        return {"kind": "noise", "bandwidth_hz": tone.noise_bandwidth_hz,
                "lines": tone.noise_lines}
    if tone.modulation == "pm-bpsk":
        return {"kind": "pm-bpsk", "mod_index_rad": tone.mod_index_rad,
                "symbol_rate_hz": tone.symbol_rate_hz}
    return {"kind": "carrier"}


@njit(cache=True)
def _dump(x, dec, out):
    """Integrate and dump: ``out[m]`` is the mean of ``x[m dec .. m dec + dec - 1]``."""
    for m in range(out.size):
        acc = 0.0 + 0.0j
        for i in range(m * dec, m * dec + dec):
            acc += x[i]
        out[m] = acc / dec


def _fast_channel(model: SessionModel, j: int, k: int, w: RecordingWriter, progress) -> dict:
    """One channel through the fast receiver (channel-rate synthesis)."""
    scn = model.scenario
    rcv = scn.receiver
    fs, dec, T = rcv["channel_rate_hz"], rcv["decimation"], scn.duration_s
    n_out = int(round(T * fs))
    block = rcv["block_samples"]
    tone = scn.tones[k]
    snr = undb(model.budgets[j][k].snr_per_sample_db)
    eta = efficiency(AdcConfig(rcv["adc_bits"], rcv["adc_encoding"], rcv["adc_mode"],
                               rcv["adc_rms_fraction"]))
    thermal = 1.0 / eta if scn.noise["thermal"] else 0.0
    nco = NcoModel.from_predicts(tone.freq_hz, model.predicts[j], 0.0, rcv["nco_update_s"], T)
    rx = FastReceiver(fs, dec, nco, rcv["output_datatype"], rcv["agc_rms_fraction"],
                      input_power=snr + thermal, adc_efficiency=eta)
    # components at their offsets from the channel's LO (a noise source's lines), as IFs
    sky, sky_if = sky_components(scn, k, model.delay_true[j], math.sqrt(snr),
                                 model.tx_phase_rad[k])
    rng, noise_var = model.noise_rng(j, k), float(dec) * thermal
    t_ref = rx.t0_s - 0.5 * (dec - 1) / rx.input_rate_hz  # input sample n at t_ref + n / f_in
    clock = model.clocks[j]
    fl = scn.faults
    rfi = None
    if j == fault_station_index(scn) and fl["rfi_tone"] == tone.name:
        rng_rfi = np.random.default_rng(np.random.SeedSequence(fl["seed"], spawn_key=(j,)))
        rfi = (rfi_offset_hz(model, j, k), math.sqrt(snr * 10.0 ** (fl["rfi_power_db"] / 10.0)),
               float(rng_rfi.uniform(0.0, 1.0)))
    for m0 in range(0, n_out, block):
        cnt = min(block, n_out - m0)
        if rfi is None:  # the tone mixed and dumped; the noise drawn after the dump
            x_in = np.zeros(cnt * dec, dtype=np.complex128)
            add_tones(x_in, sky, t_ref, rx.input_rate_hz, m0 * dec, clock, sky_if,
                      lo=nco.cycles)
            out = np.empty(cnt, dtype=np.complex128)
            _dump(x_in, dec, out)
            if noise_var > 0:
                add_thermal_noise(out, rng, thermal)
            w.write(rx.record(out))
        else:  # a fixed-frequency carrier near the tone (station frame), all at input rate
            t_in = rx.input_times(m0, cnt)  # station time
            sky_in = np.zeros(t_in.size, dtype=np.complex128)
            add_tones(sky_in, sky, t_ref, rx.input_rate_hz, m0 * dec, clock, sky_if)
            if noise_var > 0:
                add_thermal_noise(sky_in, rng, noise_var)
            sky_in += rfi[1] * np.exp(2j * np.pi * (rfi[0] * t_in + rfi[2]))
            w.write(rx.process(sky_in, t_in))
        if progress:
            progress(cnt)
    caps = [{"core:sample_start": 0, "core:global_index": 0,
             "core:datetime": format_utc(scn.epoch, rx.t0_s), "core:frequency": tone.freq_hz}]
    return {"receiver": rx.meta(), "nco": nco.to_meta(), "captures": caps, "annotations": []}
