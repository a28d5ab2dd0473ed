"""Commands on the ground's side: ``correlate`` and ``export``."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from rings_payload.cli.group import FiniteFloat, echo_json, main, progress
from rings_payload.errors import OutputExistsError, RingsError


# ----------------------------------------------------------------------------- correlate
def correlate_to_files(inputs, truth, out, force, plot=True, quiet=True, phase_fit="auto",
                       ground_model="consensus", dispersive="none"):
    """Tone-correlate a session and write its products (``rings correlate``, ``rings demo``).

    Parameters
    ----------
    inputs : list of str or Path
        A ``.sigmf-collection``, ``.sigmf`` archives or ``.sigmf-meta`` files.
    truth : str or Path or None
        ``truth.h5``, read only to report errors in the summary (never by the estimator).
    out : str or Path
        The result HDF5; the PNG of what the delay comes from goes beside it (``.png``).
    force : bool
        Overwrite existing outputs.
    plot : bool
        Write the PNG.
    quiet : bool
        No progress bar (also none when stderr is not a terminal).
    phase_fit : str
        The tone estimator's fit (:func:`~rings_payload.correlator.pipeline.correlate`).
    ground_model : str
        The a-priori delay model (:data:`~rings_payload.correlator.apriori.GROUND_MODELS`).
    dispersive : str
        The dispersive term (:data:`~rings_payload.correlator.dispersive.DISPERSIVE_MODES`).

    Returns
    -------
    result : CorrelationResult
        The correlation (:func:`~rings_payload.correlator.pipeline.correlate`).
    summary : dict
        Its summary, JSON-serialisable (:func:`~rings_payload.correlator.products.jsonable`).

    Raises
    ------
    OutputExistsError
        ``out`` (or the PNG) exists and ``force`` is false; checked before correlating.
    RecordingError
        As :func:`~rings_payload.correlator.pipeline.correlate`, or ``truth`` unreadable.
    """
    from rings_payload.correlator.figure import plot_observables
    from rings_payload.correlator.pipeline import correlate, work_samples
    from rings_payload.correlator.products import jsonable, write_product
    from rings_payload.emulator.truth import Truth

    out = Path(out)
    png = out.with_suffix(".png")
    for p in [out] + ([png] if plot else []):
        if p.exists() and not force:
            raise OutputExistsError(f"{p}: already exists; pass --force to overwrite it")
    tr = Truth.load(truth) if truth is not None else None
    quiet = quiet or not sys.stderr.isatty()
    with progress(1 if quiet else work_samples(inputs), "correlating", quiet) as bar:
        res = correlate(inputs, progress=bar.update, phase_fit=phase_fit,
                        ground_model=ground_model, dispersive=dispersive)
    summary = jsonable(res.summary(tr))
    write_product(out, res, summary, force=force)
    if plot:
        plot_observables(png, res, force=force)
    return res, summary


def _fit_words(s: dict) -> str:
    """How the reference tone's phases were fitted, in words for the summary line."""
    fits = s["tones"][0].get("phase_fit", ["line", "line"]) if s.get("tones") else ["line"]
    return "line fit" if all(f == "line" for f in fits) else "quadratic fit"


def _dispersive_line(s: dict) -> str:
    """The dispersive term in words: fitted (with the TEC) or unmodelled (with what the plan
    could fit and the bias per TECU the group delay carries)."""
    head = "  dispersive term     "
    if "dispersive_term" not in s:
        return ""
    if s["dispersive_term"] == "fitted":
        return (f"{head}fitted ({s['dispersive_mode']}): dTEC {s['dtec_tecu']:+.4g} +/- "
                f"{s['dtec_sigma_tecu']:.3g} TECU; without it the group delay "
                f"{s['delay_group_s']:.15f} s +/- {s['delay_group_sigma_s']:.3e} s")
    plan = (f"plan dTEC sigma {s['dtec_sigma_tecu']:.3g} TECU" if s["dispersive_estimable"]
            else f"{len(s['tones_hz'])} tones: not estimable")
    return (f"{head}unmodelled ({plan}); {s['dispersive_bias_per_tecu_s']:.3e} s of delay "
            "per TECU of differential TEC")


def format_summary(s: dict) -> str:
    """The lines ``rings correlate`` prints of a tone-mode summary.

    Parameters
    ----------
    s : dict
        A :meth:`~rings_payload.correlator.pipeline.CorrelationResult.summary`.

    Returns
    -------
    str
        The delay and angle with their sigmas, the tone phase sigma against its CRLB, the
        ambiguity ladder (each stage safe or AT RISK), the clock estimates where there
        were comparisons, the phase delay where resolved, the dispersive term (fitted or
        unmodelled), and the errors where the summary has the truth.
    """
    lines = [
        f"session {s['session']}: stations {s['stations'][0]} -> {s['stations'][1]}, "
        f"baseline {s['baseline_m'] / 1e3:.3f} km",
        f"  differential delay  {s['delay_s']:.15f} s  +/- {s['delay_sigma_s']:.3e} s "
        f"({'non-dispersive' if s.get('dispersive_term') == 'fitted' else 'group'})",
        f"  angle theta         {s['theta_rad']:.12f} rad ({s['theta_deg']:.9f} deg) "
        f"+/- {s['theta_sigma_rad']:.3e} rad",
        f"  tone phase sigma    {s['tone_phase_sigma_rad']:.3e} rad (CRLB "
        f"{s['tone_phase_crlb_rad']:.3e} rad, {_fit_words(s)})",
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
    if _dispersive_line(s):
        lines.append(_dispersive_line(s))
    if "delay_true_s" in s:
        lines.append(f"  vs truth: delay error {s['delay_error_s']:+.3e} s "
                     f"({s['delay_error_s'] / s['delay_sigma_s']:+.2f} sigma), theta error "
                     f"{s['theta_error_rad']:+.3e} rad")
        if s.get("dtec_error_tecu") is not None:
            lines.append(f"            dTEC error {s['dtec_error_tecu']:+.3e} TECU (truth "
                         f"{s['dtec_true_tecu']:+.4g} TECU)")
        if "clock_differential_residual_s" in s:
            lines.append(f"            differential residual clock error "
                         f"{s['clock_differential_residual_s']:+.3e} s")
    return "\n".join(lines)


def refuse_clobbering(out, inputs) -> None:
    """Refuse a ``--out`` that is one of the inputs (a recording's meta or data, a member
    of a collection, the truth file) or whose PNG beside it would be ``--out`` itself.

    Parameters
    ----------
    out : path-like
        The result file; its PNG is ``out`` with the suffix ``.png``.
    inputs : list of path-like
        What the command reads (collections are expanded where readable).

    Raises
    ------
    RingsError
        One line naming ``--out`` and what is accepted.
    """
    from rings_payload.recording.collection import expand_collections
    from rings_payload.util.atomic import refuse_inputs

    out = Path(out)
    if out.suffix == ".png":
        raise RingsError(f"--out {out}: the PNG written beside the result would be this same "
                         "file; accepted: a result path not ending in .png (e.g. result.h5)")
    try:
        metas = expand_collections([p for p in inputs if str(p).endswith(".sigmf-collection")])
    except RingsError:
        metas = []  # the reader says what is wrong with it, later
    read = []
    for p in [*inputs, *metas]:
        read.append(Path(p))
        if str(p).endswith(".sigmf-meta"):
            read.append(Path(str(p)[: -len(".sigmf-meta")] + ".sigmf-data"))
    refuse_inputs([out, out.with_suffix(".png")], read)


@main.command("correlate")
@click.argument("inputs", nargs=-1, required=True,
                type=click.Path(dir_okay=False, path_type=Path))
@click.option("--truth", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="truth.h5 from `rings generate`, to report errors")
@click.option("--out", required=True, type=click.Path(dir_okay=False, path_type=Path),
              help="result HDF5 (a PNG of what the delay comes from is written beside it)")
@click.option("--json", "as_json", is_flag=True, help="print one JSON object")
@click.option("--force", is_flag=True, help="overwrite existing outputs")
@click.option("--mode", type=click.Choice(["tones", "fx"]), default="tones", show_default=True,
              help="tones: tone phases and the ambiguity ladder; fx: DiFX-style FX "
                   "correlation of one wideband channel (visibilities to --out)")
@click.option("--tone", default=None, help="fx: the channel to correlate (default: the first)")
@click.option("--ap-s", type=FiniteFloat(1e-4, 60.0), default=0.05, show_default=True,
              help="fx: accumulation period")
@click.option("--fft-len", type=click.Choice([str(1 << k) for k in range(4, 17)]),
              default="1024", show_default=True,
              help="fx: FFT length = spectral channels per visibility")
@click.option("--scheduler", default=None,
              help="fx: dask scheduler address for the accumulation periods")
@click.option("--workers", type=click.IntRange(0, 256), default=0, show_default=True,
              help="fx: local Dask workers (0: serial)")
@click.option("--phase-fit", type=click.Choice(["auto", "line", "quadratic"]), default="auto",
              show_default=True, help="tones: the fit of each channel's segment phases "
                   "(auto: a quadratic where the declared a-priori errors would bias a line)")
@click.option("--ground-model", type=click.Choice(["consensus", "no-shapiro", "newtonian"]),
              default="consensus", show_default=True,
              help="tones: the a-priori delay model (consensus: relativistic, IERS terms; "
                   "no-shapiro: without the gravitational delay; newtonian: geocentric)")
@click.option("--dispersive", type=click.Choice(["none", "fit", "auto"]), default="none",
              show_default=True,
              help="tones: the dispersive term (none: the group delay, TEC unmodelled; fit: "
                   "a differential-TEC term in the multi-tone fit, 3+ tones; auto: fit where "
                   "the plan's TEC sigma is below 1 TECU)")
@click.option("--quiet", is_flag=True, help="no progress bar")
@click.option("--max-archive-bytes", type=click.IntRange(min=1), default=None,
              help="the most a .sigmf archive may expand to (default 2 GiB)")
def correlate_cmd(inputs, truth, out, as_json, force, mode, tone, ap_s, fft_len, scheduler,
                  workers, phase_fit, ground_model, dispersive, quiet, max_archive_bytes):
    """Correlate a .sigmf-collection (or .sigmf-meta files): delay, sigma, angle.

    \f
    Parameters
    ----------
    inputs : tuple of Path
        The recordings.
    truth : Path or None
        ``--truth``: ``truth.h5``, to report errors.
    out : Path
        ``--out``: the result HDF5 (the PNG beside it).
    as_json : bool
        ``--json``: print the summary as one JSON object.
    force : bool
        ``--force``: overwrite existing outputs.
    mode : str
        ``--mode``: ``tones`` (:func:`correlate_to_files`) or ``fx``
        (:func:`~rings_payload.correlator.fx.fx_correlate`).
    tone : str or None
        ``--tone``, fx: the channel.
    ap_s : float
        ``--ap-s``, fx: the accumulation period.
    fft_len : str
        ``--fft-len``, fx: the FFT length (a power of two from 16 to 65536, as text).
    scheduler : str or None
        ``--scheduler``, fx: a Dask scheduler address.
    workers : int
        ``--workers``, fx: local Dask workers (0: serial).
    phase_fit : str
        ``--phase-fit``, tones: ``auto``, ``line`` or ``quadratic``.
    ground_model : str
        ``--ground-model``, tones: ``consensus``, ``no-shapiro`` or ``newtonian``.
    dispersive : str
        ``--dispersive``, tones: ``none``, ``fit`` or ``auto``.
    quiet : bool
        ``--quiet``: no progress bar.
    max_archive_bytes : int or None
        ``--max-archive-bytes``: each ``.sigmf`` archive's cap on what it expands to
        (:func:`~rings_payload.recording.archive.extract_archive`; None: its default).
    """
    from rings_payload.recording.archive import expand_archives

    refuse_clobbering(out, list(inputs) + ([truth] if truth else []))
    inputs = expand_archives(inputs, max_archive_bytes)  # checked from the headers, unpacked
    if mode == "fx":
        from rings_payload.correlator.fx import fx_correlate, work_samples
        from rings_payload.emulator.truth import Truth
        from rings_payload.util.atomic import refuse_existing

        png = Path(out).with_suffix(".png")
        refuse_existing([out, png], force)
        quiet = quiet or as_json or not sys.stderr.isatty()
        total = 1 if quiet else work_samples(list(inputs), tone, ap_s, int(fft_len))
        with progress(total, "FX correlating", quiet) as bar:
            res = fx_correlate(list(inputs), tone=tone, ap_s=ap_s, fft_len=int(fft_len),
                               scheduler=scheduler, workers=workers, progress=bar.update)
        summary = res.summary(Truth.load(truth) if truth else None)
        res.write(out, force)
        res.plot(png, force)
        if as_json:
            echo_json(summary)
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
    _, summary = correlate_to_files(list(inputs), truth, out, force, quiet=quiet or as_json,
                                    phase_fit=phase_fit, ground_model=ground_model,
                                    dispersive=dispersive)
    if as_json:
        echo_json(summary)
    else:
        click.echo(format_summary(summary))
        click.echo(f"wrote {out} and {Path(out).with_suffix('.png')}")


# ----------------------------------------------------------------------------- export
@main.group()
def export():
    """Export recordings (VDIF) and correlator products (CCSDS TDM) to other formats."""


@export.command("vdif")
@click.argument("inputs", nargs=-1, required=True,
                type=click.Path(dir_okay=False, path_type=Path))
@click.option("--out", required=True, type=click.Path(path_type=Path),
              help="VDIF file to write (one thread per recording)")
@click.option("--bits", type=int, default=8, show_default=True,
              help="bits per sample component: 8, 4 or 2")
@click.option("--force", is_flag=True, help="overwrite an existing output")
def export_vdif_cmd(inputs, out, bits, force):
    """Write one station's .sigmf-meta recordings (or a .sigmf-collection) as VDIF.

    \f
    Parameters
    ----------
    inputs : tuple of Path
        The recordings (:func:`~rings_payload.recording.vdif.export_vdif`).
    out : Path
        ``--out``: the VDIF file.
    bits : int
        ``--bits``: bits per sample component, 8, 4 or 2.
    force : bool
        ``--force``: overwrite an existing output.
    """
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


@main.command("import")
@click.argument("description", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--stimulus", "stimulus_meta", required=True,
              type=click.Path(dir_okay=False, path_type=Path),
              help="the station's rings stimulus (.sigmf-meta) the receiver digitised")
@click.option("--out", required=True, type=click.Path(file_okay=False, path_type=Path))
@click.option("--force", is_flag=True, help="overwrite existing outputs")
def import_cmd(description, stimulus_meta, out, force):
    """Turn the channels a foreign receiver made from a stimulus into recordings.

    \f
    Parameters
    ----------
    description : Path
        The receiver description (TOML: ``[receiver]``, ``[[channels]]``;
        :mod:`rings_payload.recording.foreign`).
    stimulus_meta : Path
        ``--stimulus``: the stimulus the receiver digitised.
    out : Path
        ``--out``: the output folder.
    force : bool
        ``--force``: overwrite existing outputs.
    """
    from rings_payload.recording.foreign import import_channels

    for p in import_channels(description, stimulus_meta, out, force=force):
        click.echo(f"wrote {p}")

