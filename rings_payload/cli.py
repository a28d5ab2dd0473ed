"""The ``rings`` command line (click).  Commands are thin: they parse, call, and print.

Errors caused by input (:class:`~rings_payload.errors.RingsError`) print one line
``rings: error: ...`` on stderr and exit with status 2, without a traceback.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import click

from rings_payload import __version__
from rings_payload import scenario as scenario_mod
from rings_payload.errors import OutputExistsError, RingsError


class RingsGroup(click.Group):
    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except RingsError as e:
            click.echo(f"rings: error: {e}", err=True)
            ctx.exit(2)
        except OSError as e:  # unwritable or unreadable paths: one line, not a traceback
            where = e.filename or ""
            click.echo(f"rings: error: {where}: {e.strerror or e}", err=True)
            ctx.exit(2)


def _progress(total: int, label: str, quiet: bool):
    """A click progress bar on a terminal; nothing when quiet or not on a terminal."""
    if quiet or not sys.stderr.isatty():
        class _Null:
            def __enter__(self):
                return self

            def __exit__(self, *a):
                return False

            def update(self, n):
                pass
        return _Null()
    return _RateBar(click.progressbar(length=total, label=label, file=sys.stderr,
                                      show_eta=True, show_pos=True,
                                      item_show_func=lambda r: r))


class _RateBar:
    """A click progress bar that also shows the rate (items per second)."""

    def __init__(self, bar):
        import time

        self.bar, self.done, self._clock = bar, 0, time.monotonic
        self.t0 = self._clock()

    def __enter__(self):
        self.bar.__enter__()
        return self

    def __exit__(self, *a):
        return self.bar.__exit__(*a)

    def update(self, n):
        self.done += n
        dt = max(self._clock() - self.t0, 1e-9)
        rate = self.done / dt
        txt = f"{rate / 1e6:.2f} M/s" if rate >= 1e5 else f"{rate:,.1f}/s"
        self.bar.update(n, txt)


@click.group(cls=RingsGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="rings")
def main():
    """RINGS: GEO-based VLBI payload emulator and ground correlator."""


# ----------------------------------------------------------------------------- scenario
@main.group()
def scenario():
    """Print or check scenario files."""


@scenario.command("default")
def scenario_default():
    """Print the embedded default scenario (the paper's case) as TOML."""
    click.echo(scenario_mod.default_text(), nl=False)


@scenario.command("check")
@click.argument("file", type=click.Path(dir_okay=False, path_type=Path))
def scenario_check(file):
    """Validate FILE; print what it describes."""
    sc = scenario_mod.load(file)
    click.echo(f"{file}: ok")
    click.echo(_describe(sc))


def _describe(sc) -> str:
    from rings_payload.signal.linkbudget import link_budget

    lb = link_budget(sc.link, sc.tones[0].freq_hz, sc.target.range_m,
                     sc.receiver.channel_rate_hz, sc.tones[0].power_fraction)
    snr = (f"{lb.snr_per_sample_db:.2f} dB per sample (override)" if lb.snr_override_db is not None
           else f"{lb.snr_per_sample_db:.2f} dB per sample from the link budget")
    tones = ", ".join(f"{t.name} {t.freq_hz / 1e9:.6f} GHz" for t in sc.tones)
    sts = ", ".join(f"{s.id} at {s.longitude_deg:+.1f} deg" for s in sc.stations)
    return (f"  session {sc.session.name}: {sc.duration_s:g} s from {sc.session.epoch_utc}, "
            f"seed {sc.seed}\n  stations: {sts}\n  target: {sc.target.kind}\n"
            f"  tones: {tones}\n  link: S = {lb.received_power_dbw:.2f} dBW, "
            f"N_T = {lb.noise_power_dbw:.2f} dBW, {snr}\n"
            f"  receiver: {sc.receiver.model}, {sc.receiver.channel_rate_hz:g} Hz, "
            f"{sc.receiver.output_datatype}" + _describe_firmware(sc.receiver))


def _describe_firmware(rx) -> str:
    if rx.model != "firmware":
        return ""
    from rings_payload.scenario import firmware_config

    cfg = firmware_config(rx)
    adc = f"{cfg.adc.bits}-bit {cfg.adc.mode}"
    return (f"; ADC {adc} at {rx.channel_rate_hz * cfg.decimation:g} Hz, CIC N={cfg.cic.order} "
            f"R={cfg.cic.ratio}, FIR {cfg.fir.taps} taps /{cfg.fir.decimation}, NCO "
            f"{cfg.nco.acc_bits}-bit (table {cfg.nco.lut_addr_bits}x{cfg.nco.lut_amp_bits} bits)")


# ----------------------------------------------------------------------------- generate
def _load_scenario(path, seed):
    sc = scenario_mod.load(path) if path is not None else scenario_mod.default()
    if seed is not None:
        if seed < 0:
            raise RingsError(f"--seed = {seed}: accepted: a non-negative integer")
        sc = sc.replace(session={"seed": seed})
    return sc


def _generate(sc, out, force, quiet):
    from rings_payload.emulator.session import generate

    n = int(round(sc.duration_s * sc.receiver.channel_rate_hz))
    total = n * len(sc.stations) * len(sc.tones)
    with _progress(total, "emulating", quiet) as bar:
        return generate(sc, out, force=force, progress=bar.update)


@main.command()
@click.argument("scenario_file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--out", "out", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="output directory (created if missing)")
@click.option("--seed", type=int, default=None, help="override the scenario's seed")
@click.option("--force", is_flag=True, help="overwrite existing outputs")
@click.option("--quiet", is_flag=True, help="no progress bar")
def generate(scenario_file, out, seed, force, quiet):
    """Emulate the payload: write SigMF recordings, a collection and truth.h5 to OUT."""
    sc = _load_scenario(scenario_file, seed)
    res = _generate(sc, out, force, quiet)
    click.echo(f"wrote {len(res['recordings'])} recordings of {res['samples_per_recording']} "
               f"samples, {res['collection']}, {res['truth']}")


# ----------------------------------------------------------------------------- correlate
def _correlate(inputs, truth, out, force, plot=True, quiet=True):
    from rings_payload.correlator.pipeline import correlate, work_samples
    from rings_payload.correlator.products import jsonable, plot_residuals, write_product
    from rings_payload.emulator.truth import Truth

    out = Path(out)
    png = out.with_suffix(".png")
    for p in [out] + ([png] if plot else []):
        if p.exists() and not force:
            raise OutputExistsError(f"{p}: already exists; pass --force to overwrite it")
    tr = Truth.load(truth) if truth is not None else None
    quiet = quiet or not sys.stderr.isatty()
    with _progress(1 if quiet else work_samples(inputs), "correlating", quiet) as bar:
        res = correlate(inputs, progress=bar.update)
    summary = jsonable(res.summary(tr))
    write_product(out, res, summary, force=force)
    if plot:
        plot_residuals(png, res, force=force)
    return res, summary


def _fmt_summary(s: dict) -> str:
    lines = [
        f"session {s['session']}: stations {s['stations'][0]} -> {s['stations'][1]}, "
        f"baseline {s['baseline_m'] / 1e3:.3f} km",
        f"  differential delay  {s['delay_s']:.15f} s  +/- {s['delay_sigma_s']:.3e} s (group)",
        f"  angle theta         {s['theta_rad']:.12f} rad ({s['theta_deg']:.9f} deg) "
        f"+/- {s['theta_sigma_rad']:.3e} rad",
        f"  tone phase sigma    {s['tone_phase_sigma_rad']:.3e} rad (CRLB "
        f"{s['tone_phase_crlb_rad']:.3e} rad)",
        "  ambiguity ladder    " + ", ".join(
            f"{st['spacing_hz'] / 1e3:g} kHz ({st['margin_sigmas']:.3g} sigma, "
            f"{'safe' if st['safe'] else 'AT RISK'})" for st in s["ambiguity_ladder"]),
    ]
    ce = s.get("clock_estimate") or []
    if any(c["comparisons"] for c in ce):
        lines.append("  clocks              " + ", ".join(
            f"{c['station']}: x_hat {c['x_hat_s']:+.3e} s from {c['comparisons']} 1PPS "
            f"comparisons ({c['window_s']:.0f} s)" for c in ce))
        lines.append(f"                      predicted clock term {s['clock_sigma_s']:.3e} s "
                     f"(total sigma {s['delay_sigma_total_s']:.3e} s)")
    if s.get("phase_delay_s") is not None:
        lines.append(f"  phase delay         {s['phase_delay_s']:.15f} s +/- "
                     f"{s['phase_delay_sigma_s']:.3e} s (carrier cycle resolved)")
    if "delay_true_s" in s:
        lines.append(f"  vs truth: delay error {s['delay_error_s']:+.3e} s "
                     f"({s['delay_error_s'] / s['delay_sigma_s']:+.2f} sigma), theta error "
                     f"{s['theta_error_rad']:+.3e} rad")
        if "clock_differential_residual_s" in s:
            lines.append(f"            differential residual clock error "
                         f"{s['clock_differential_residual_s']:+.3e} s")
    return "\n".join(lines)


@main.command("correlate")
@click.argument("inputs", nargs=-1, required=True,
                type=click.Path(dir_okay=False, path_type=Path))
@click.option("--truth", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="truth.h5 from `rings generate`, to report errors")
@click.option("--out", required=True, type=click.Path(dir_okay=False, path_type=Path),
              help="result HDF5 (a PNG of the residual phases is written beside it)")
@click.option("--json", "as_json", is_flag=True, help="print one JSON object")
@click.option("--force", is_flag=True, help="overwrite existing outputs")
@click.option("--mode", type=click.Choice(["tones", "fx"]), default="tones", show_default=True,
              help="tones: tone phases and the ambiguity ladder; fx: DiFX-style FX "
                   "correlation of one wideband channel (visibilities to --out)")
@click.option("--tone", default=None, help="fx: the channel to correlate (default: the first)")
@click.option("--ap-s", type=click.FloatRange(1e-4, 60.0), default=0.05, show_default=True,
              help="fx: accumulation period")
@click.option("--fft-len", type=click.Choice([str(1 << k) for k in range(4, 17)]),
              default="1024", show_default=True,
              help="fx: FFT length = spectral channels per visibility")
@click.option("--scheduler", default=None,
              help="fx: dask scheduler address for the accumulation periods")
@click.option("--workers", type=click.IntRange(0, 256), default=0, show_default=True,
              help="fx: local Dask workers (0: serial)")
@click.option("--quiet", is_flag=True, help="no progress bar")
def correlate_cmd(inputs, truth, out, as_json, force, mode, tone, ap_s, fft_len, scheduler,
                  workers, quiet):
    """Correlate a .sigmf-collection (or .sigmf-meta files): delay, sigma, angle."""
    if mode == "fx":
        from rings_payload.correlator.fx import fx_correlate, work_samples
        from rings_payload.correlator.products import jsonable
        from rings_payload.emulator.truth import Truth
        from rings_payload.util.atomic import refuse_existing

        png = Path(out).with_suffix(".png")
        refuse_existing([out, png], force)
        quiet = quiet or as_json or not sys.stderr.isatty()
        total = 1 if quiet else work_samples(list(inputs), tone, ap_s, int(fft_len))
        with _progress(total, "FX correlating", quiet) as bar:
            res = fx_correlate(list(inputs), tone=tone, ap_s=ap_s, fft_len=int(fft_len),
                               scheduler=scheduler, workers=workers, progress=bar.update)
        summary = res.summary(Truth.load(truth) if truth else None)
        res.write(out, force)
        res.plot(png, force)
        if as_json:
            click.echo(json.dumps(jsonable(summary)))
        else:
            err = (f", error vs truth {summary['delay_error_s']:+.3e} s"
                   if "delay_error_s" in summary else "")
            click.echo(f"FX {summary['tone']}: delay {summary['delay_s']:.15f} s +/- "
                       f"{summary['delay_sigma_s']:.3e} s (residual "
                       f"{summary['residual_delay_s']:+.3e} s, rate "
                       f"{summary['residual_rate_hz']:+.4f} Hz, {summary['n_ap']} APs of "
                       f"{summary['ap_s'] * 1e3:.2f} ms, fringe SNR {summary['fringe_snr']:.1f})"
                       f"{err}")
            click.echo(f"wrote {out} (visibilities) and {png}")
        return
    _, summary = _correlate(list(inputs), truth, out, force, quiet=quiet or as_json)
    if as_json:
        click.echo(json.dumps(summary))
    else:
        click.echo(_fmt_summary(summary))
        click.echo(f"wrote {out} and {Path(out).with_suffix('.png')}")


# ----------------------------------------------------------------------------- clocks
@main.group()
def clock():
    """Clock presets."""


@clock.command("presets")
@click.option("--json", "as_json", is_flag=True, help="print a JSON list")
def clock_presets_cmd(as_json):
    """List the clock presets with their h-coefficients and analytic sigma_y(tau)."""
    from rings_payload.clocks.powerlaw import sigma_y
    from rings_payload.clocks.presets import PRESETS

    taus = (1, 10, 100, 1000, 10000)
    rows = [{"name": p.name, "description": p.description, "source": p.source,
             "h": {str(a): v for a, v in p.h.items()},
             "sigma_y": {str(t): float(sigma_y(p.h, t)) for t in taus}}
            for p in PRESETS.values()]
    if as_json:
        click.echo(json.dumps(rows))
        return
    click.echo(f"{'preset':14s} " + " ".join(f"{'sy(' + str(t) + 's)':>11s}" for t in taus)
               + "  h (alpha: value)")
    for r in rows:
        h = ", ".join(f"{a}: {v:.3g}" for a, v in r["h"].items()) or "-"
        click.echo(f"{r['name']:14s} " + " ".join(f"{r['sigma_y'][str(t)]:11.3e}" for t in taus)
                   + f"  {h}")
        click.echo(f"{'':14s} source: {r['source']}")


@main.command("clock-study")
@click.option("--clock", "preset", required=True, help="clock preset (rings clock presets)")
@click.option("--gnss", default="carrier-phase", show_default=True,
              help="GNSS timing class: none, ideal, plain, twstt, carrier-phase")
@click.option("--duration", default="1d", show_default=True, help="span, e.g. 1d, 6h, 3600s")
@click.option("--carrier-hz", type=float, default=32e9, show_default=True)
@click.option("--session-s", type=float, default=120.0, show_default=True,
              help="session length for the residual the correlator sees")
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--out", required=True, type=click.Path(file_okay=False, path_type=Path))
@click.option("--json", "as_json", is_flag=True, help="print the summary as JSON")
@click.option("--force", is_flag=True, help="overwrite existing outputs")
def clock_study(preset, gnss, duration, carrier_hz, session_s, seed, out, as_json, force):
    """Simulate a preset clock on two satellites, GNSS-disciplined; ADEV, residual, phase."""
    from rings_payload.clocks.gnss import gnss_sigma
    from rings_payload.clocks.presets import get
    from rings_payload.studies import clock_study as cs

    get(preset, "--clock")
    gnss_sigma(gnss, "--gnss")
    if not 1e6 <= carrier_hz <= 1e12:
        raise RingsError(f"--carrier-hz = {carrier_hz:g}: accepted: 1e6 to 1e12")
    dur = cs.parse_duration(duration)
    for name in ("clock_study.h5", "adev.png", "residual_vs_window.png", "phase_error.png",
                 "claims.md"):
        if (out / name).exists() and not force:
            raise OutputExistsError(f"{out / name}: already exists; pass --force to overwrite it")
    res = cs.run(preset, gnss, dur, carrier_hz, seed, session_s)
    paths = cs.write(out, res, force)
    if as_json:
        click.echo(json.dumps(cs.summary(res)))
        return
    click.echo(f"clock {preset} ({res['source']}), GNSS {gnss}, {dur:g} s")
    for r in res["oadev"][0][::3]:
        click.echo(f"  OADEV({r['tau_s']:g} s) = {r['oadev']:.3e} (95 % {r['ci95'][0]:.3e}.."
                   f"{r['ci95'][1]:.3e}), analytic {r['analytic']:.3e}")
    for r in res["residual_vs_window"]:
        click.echo(f"  window {r['window_s']:6g} s: differential residual "
                   f"{r['rms_differential_s'] * 1e12:8.2f} ps = "
                   f"{2 * math.pi * carrier_hz * r['rms_differential_s']:.3g} rad")
    click.echo(cs.claims_markdown(res["claims"]), nl=False)
    click.echo("wrote " + ", ".join(str(p) for p in paths))


# ----------------------------------------------------------------------------- availability
@main.command()
@click.option("--year", type=int, default=2030, show_default=True)
@click.option("--step-min", type=float, default=10.0, show_default=True,
              help="line-of-sight sampling step [minutes]")
@click.option("--geo-lon", "geo_lon", type=float, multiple=True,
              help="GEO satellite east longitude [deg], repeated (default -100 and 80)")
@click.option("--site", "sites", multiple=True,
              help="ground site: goldstone, canberra, madrid or [NAME:]LAT,LON (repeated; "
                   "default the three DSN complexes)")
@click.option("--target", default="sel1", show_default=True,
              help="sel1, a DE421 body (mars, venus, ...) or RA,DEC in degrees")
@click.option("--mask-deg", type=float, default=0.0, show_default=True,
              help="ground elevation mask")
@click.option("--grazing-km", type=float, default=0.0, show_default=True,
              help="height above the Earth a GEO line of sight must clear")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="write availability.h5 and the PNG figures here")
@click.option("--json", "as_json", is_flag=True, help="print the summary as JSON")
@click.option("--force", is_flag=True, help="overwrite existing outputs")
def availability(year, step_min, geo_lon, sites, target, mask_deg, grazing_km, out, as_json,
                 force):
    """Two-station line-of-sight availability: ground stations against a GEO pair."""
    from rings_payload.studies import availability as av

    if out is not None:
        for name in ("availability.h5", "availability_24h.png", "availability_year.png"):
            if (out / name).exists() and not force:
                raise OutputExistsError(f"{out / name}: already exists; pass --force")
    if not -90 <= mask_deg < 90:
        raise RingsError(f"--mask-deg = {mask_deg:g}: accepted: [-90, 90)")
    if not 0 <= grazing_km <= 1e4:
        raise RingsError(f"--grazing-km = {grazing_km:g}: accepted: [0, 10000]")
    for lon in geo_lon:
        if not -180 <= lon <= 360:
            raise RingsError(f"--geo-lon = {lon:g}: accepted: -180 to 360 degrees")
    res = av.compute(year, step_min, tuple(geo_lon) or (-100.0, 80.0),
                     tuple(sites) or tuple(av.SITES), target, mask_deg, grazing_km * 1e3)
    paths = av.write(out, res, force) if out is not None else []
    if as_json:
        click.echo(json.dumps(av.summary(res)))
        return
    click.echo(f"{res['target']} over {res['year']}, every {res['step_min']:g} min "
               f"({res['samples']} samples)")
    click.echo(f"  ground ({', '.join(res['sites'])}): >= 2 sites "
               f"{res['ground_two_station_pct']:.2f} % of the time (paper 49.66 %), "
               f"{res['ground_episodes_per_day']:.2f} episodes/day of "
               f"{res['ground_mean_episode_h']:.2f} h")
    click.echo(f"  GEO pair ({', '.join(f'{x:g}' for x in res['geo_lon_deg'])} deg E): "
               f"{res['geo_pair_pct']:.2f} % (paper 98 %)")
    click.echo("  GEO eclipse seasons: " + ", ".join(
        f"{s['first']}..{s['last']}" for s in res["geo_eclipse_seasons"])
        + f"; {res['geo_losses_in_eclipse_pct']:.1f} % of GEO-pair losses fall in an eclipse")
    if paths:
        click.echo("wrote " + ", ".join(str(p) for p in paths))


@main.command("paper")
@click.option("--out", required=True, type=click.Path(file_okay=False, path_type=Path))
@click.option("--quick", is_flag=True, help="coarser availability sampling, shorter clock study")
@click.option("--force", is_flag=True, help="overwrite existing outputs")
def paper_cmd(out, quick, force):
    """Reproduce what the paper reports into OUT: report.md with its figures."""
    from rings_payload.studies.report import write_report

    if (out / "report.md").exists() and not force:
        raise OutputExistsError(f"{out / 'report.md'}: already exists; pass --force")
    path = write_report(out, force=True if force else False, quick=quick)
    click.echo(f"wrote {path} (and its figures in {out})")


# ----------------------------------------------------------------------------- demo
@main.command()
@click.option("--out", default="demo-output", show_default=True,
              type=click.Path(file_okay=False, path_type=Path))
@click.option("--seed", type=int, default=None, help="override the default scenario's seed")
@click.option("--force", is_flag=True, help="overwrite a previous demo's outputs")
@click.option("--quiet", is_flag=True, help="no progress bar")
def demo(out, seed, force, quiet):
    """The whole chain on the embedded default scenario (the paper's case)."""
    from rings_payload.signal.linkbudget import link_budget

    sc = _load_scenario(None, seed)
    lb = link_budget(sc.link, sc.tones[0].freq_hz, sc.target.range_m,
                     sc.receiver.channel_rate_hz)
    click.echo("RINGS demo: the paper's default scenario (rings scenario default)")
    click.echo(f"  link budget (Friis, paper Table 1 inputs): S = {lb.received_power_dbw:.2f} dBW "
               f"(paper prints -169.5), N_T = {lb.noise_power_dbw:.2f} dBW (paper -174), "
               f"SNR = {lb.snr_db:.2f} dB (paper 4.5)")
    n = int(round(sc.duration_s * sc.receiver.channel_rate_hz))
    crlb = math.sqrt(1.0 / (n * 10 ** (lb.snr_per_sample_db / 10)))
    click.echo(f"  expected differential phase CRLB (1/(N SNR))^1/2 = {crlb:.3e} rad "
               f"for N = {n}")
    res = _generate(sc, out, force, quiet)
    click.echo(f"  wrote {len(res['recordings'])} SigMF recordings + {res['collection'].name} "
               f"+ truth.h5 in {out}/")
    _, summary = _correlate([res["collection"]], res["truth"], Path(out) / "result.h5", force)
    click.echo(_fmt_summary(summary))
    click.echo(f"  wrote {Path(out) / 'result.h5'} and {Path(out) / 'result.png'}")


# ----------------------------------------------------------------------------- export
@main.group()
def export():
    """Export recordings to other formats."""


@export.command("vdif")
@click.argument("inputs", nargs=-1, required=True,
                type=click.Path(dir_okay=False, path_type=Path))
@click.option("--out", required=True, type=click.Path(path_type=Path),
              help="VDIF file to write (one thread per recording)")
@click.option("--bits", type=int, default=8, show_default=True,
              help="bits per sample component: 8, 4 or 2")
@click.option("--force", is_flag=True, help="overwrite an existing output")
def export_vdif_cmd(inputs, out, bits, force):
    """Write one station's .sigmf-meta recordings (or a .sigmf-collection) as VDIF."""
    from rings_payload.recording.vdif import export_vdif

    s = export_vdif(list(inputs), out, bits=bits, force=force)
    click.echo(f"wrote {s['path']}: {s['frames']} frames ({s['invalid_frames']} invalid), "
               f"station {s['station']}, threads {s['threads']}, {s['bits']}-bit complex, "
               f"{s['samples_per_frame']} samples/frame, {s['frames_per_second']} frames/s")
    click.echo("  conversion: " + ", ".join(
        f"thread {c['thread_id']} {c['datatype']} "
        + (f">> {c['shift']}" if c["shift"] is not None else
           f"threshold {c['threshold']:g}" if c["scale"] is None else f"x {c['scale']:.6g}")
        for c in s["conversion"]))


# ----------------------------------------------------------------------------- budget
@main.command("budget")
@click.option("--sessions", type=click.IntRange(2, 100000), default=30, show_default=True,
              help="Monte Carlo sessions per error source")
@click.option("--scenario", "scenario_file", type=click.Path(dir_okay=False, path_type=Path),
              default=None, help="scenario (default: the embedded paper case)")
@click.option("--receiver", type=click.Choice(["fast", "firmware", "scenario"]), default="fast",
              show_default=True, help="receiver for the Monte Carlo ('scenario': as the "
              "scenario says; the fast path is validated against the firmware)")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path),
              default=Path("budget-output"), show_default=True)
@click.option("--json", "as_json", is_flag=True, help="print the rows as a JSON list")
@click.option("--scheduler", default=None, help="dask scheduler address, e.g. tcp://HOST:8786 "
              "(default: a local cluster)")
@click.option("--workers", type=click.IntRange(0, 256), default=2, show_default=True,
              help="local cluster workers (0: run serially, no Dask)")
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--no-doppler", is_flag=True, help="skip the emulated Doppler-table phases")
@click.option("--force", is_flag=True, help="overwrite existing outputs")
@click.option("--quiet", is_flag=True, help="no progress bar")
def budget_cmd(sessions, scenario_file, receiver, out, as_json, scheduler, workers, seed,
               no_doppler, force, quiet):
    """The paper's error budget: printed, recomputed from its inputs, measured (Monte Carlo)."""
    from rings_payload.budget import montecarlo as mc
    from rings_payload.budget import report
    from rings_payload.util.atomic import refuse_existing

    refuse_existing([out / n for n in report.OUTPUTS], force)
    sc = _load_scenario(scenario_file, None)
    if receiver != "scenario":
        sc = sc.replace(receiver={"model": receiver})
    with _progress(sessions * len(mc.SOURCES), "budget sessions", quiet or as_json) as bar:
        res = report.run(sc, sessions, seed=seed, scheduler=scheduler, workers=workers,
                         progress=bar.update, doppler=not no_doppler)
    paths = report.write(out, res["rows"], res["results"], res["meta"], force=force)
    if as_json:
        click.echo(json.dumps(res["rows"], indent=1, default=float))
        return
    click.echo(f"RINGS error budget: {sc.source}, {sessions} sessions per source "
               f"({res['meta']['receiver']} receiver, {res['meta']['scheduler']})")
    click.echo(report.markdown(res["rows"]))
    click.echo("wrote " + ", ".join(str(p) for p in paths))


# ----------------------------------------------------------------------------- firmware
@main.command("receive")
@click.argument("input_meta", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--config", "config", required=True, type=click.Path(dir_okay=False, path_type=Path),
              help="receiver configuration (TOML: [receiver] and [[channels]])")
@click.option("--out", required=True, type=click.Path(file_okay=False, path_type=Path))
@click.option("--station", default="SDR", show_default=True, help="station id to record")
@click.option("--force", is_flag=True, help="overwrite existing outputs")
@click.option("--quiet", is_flag=True, help="no progress bar")
def receive_cmd(input_meta, config, out, station, force, quiet):
    """Run the bit-exact receiver on an external SigMF recording taken at the ADC rate."""
    from rings_payload.emulator.receive import receive

    size = (Path(str(input_meta)[: -len(".sigmf-meta")] + ".sigmf-data").stat().st_size
            if str(input_meta).endswith(".sigmf-meta") and
            Path(str(input_meta)[: -len(".sigmf-meta")] + ".sigmf-data").exists() else 0)
    with _progress(max(1, size // 4), "receiving", quiet) as bar:
        paths = receive(input_meta, config, out, station=station, force=force,
                        progress=bar.update)
    for p in paths:
        click.echo(f"wrote {p}")


@main.group()
def vectors():
    """Golden vectors of the bit-exact receiver (iq_vectors/)."""


@vectors.command("list")
@click.option("--json", "as_json", is_flag=True, help="print a JSON list")
def vectors_list(as_json):
    """The golden vectors and what each exercises."""
    from rings_payload.tools.vectors import STAGES, VECTORS

    rows = [{"name": v.name, "adc_bits": v.config.adc.bits, "adc_mode": v.config.adc.mode,
             "adc_rate_hz": v.adc_rate_hz, "adc_samples": v.n_samples,
             "decimation": v.config.decimation, "stages": list(STAGES),
             "description": v.description} for v in VECTORS]
    if as_json:
        click.echo(json.dumps(rows, indent=1))
        return
    for r in rows:
        click.echo(f"{r['name']:14s} {r['adc_bits']:2d}-bit {r['adc_mode']:8s} "
                   f"{r['adc_rate_hz'] / 1e3:6.0f} kHz x {r['adc_samples']:6d}, "
                   f"/{r['decimation']}: {r['description']}")


@vectors.command("verify")
@click.option("--dir", "vec_dir", type=click.Path(file_okay=False, path_type=Path),
              default=None, help="vector directory (default: the repository's iq_vectors/)")
def vectors_verify(vec_dir):
    """Regenerate every vector and compare bit for bit; exit 0 only if all match."""
    from rings_payload.tools.vectors import DEFAULT_DIR, verify

    rows = verify(vec_dir or DEFAULT_DIR)
    for r in rows:
        if r["ok"]:
            click.echo(f"{r['name']}: OK (all stages bit-exact)")
        else:
            click.echo(f"{r['name']}: MISMATCH at stage {r['stage']}, sample {r['sample']}: "
                       f"{r['detail']}")
    if not all(r["ok"] for r in rows):
        sys.exit(1)


@main.command("bench")
@click.option("--json", "as_json", is_flag=True, help="print one JSON object")
@click.option("--samples", type=click.IntRange(1024, 1 << 30), default=1 << 22,
              show_default=True, help="ADC samples per firmware timing")
@click.option("--duration", "duration_s", type=click.FloatRange(1.0, 3600.0), default=None,
              help="session length of the end-to-end emulator timing [default: the default "
                   "scenario's, 120 s]")
@click.option("--fx-duration", "fx_duration_s", type=click.FloatRange(1.0, 3600.0),
              default=120.0, show_default=True, help="recording length of the FX timing")
@click.option("--firmware-only", is_flag=True, help="time the bit-exact chain alone")
def bench_cmd(as_json, samples, duration_s, fx_duration_s, firmware_only):
    """Throughput of the bit-exact path, the emulator and FX correlation, each against its
    bound measured in the same run, on one core (native thread pools held to one thread)."""
    from rings_payload.tools.bench import emulator_bench, firmware_bench, fx_bench, one_core

    with one_core():
        r = firmware_bench(samples)
        if not firmware_only:
            r.update(emulator_bench(duration_s))
            r.update(fx_bench(fx_duration_s))
        r["threads"] = 1
    if as_json:
        click.echo(json.dumps(r, indent=1))
        return
    click.echo(f"firmware (bit-exact, {r['channels']} channels, default scenario): "
               f"{r['firmware_msps']:.2f} Msps at the ADC rate; numpy complex64 Gaussian "
               f"generation: {r['rng_msps']:.2f} Msps; ratio {r['firmware_ratio_to_rng']:.3f}")
    if not firmware_only:
        click.echo(f"emulator end to end (ci16 to disk): {r['emulator_msps']:.2f} Msps of ADC "
                   f"samples; ratio to numpy's generator {r['emulator_ratio_to_rng']:.3f}")
        click.echo(f"FX correlation: {r['fx_msps_per_stream']:.3f} Msps per stream; ratio to "
                   f"scipy.fft of the same samples {r['fx_ratio_to_fft']:.3f} "
                   f"({r['fx_ratio_to_fft_with_sha512']:.3f} counting the SHA-512 check of "
                   f"the two files, {r['sha512_s']:.2f} s)")
        click.echo(f"tone correlation of that session's four recordings: "
                   f"{r['tone_msps']:.2f} Msps")


if __name__ == "__main__":  # pragma: no cover
    main()
