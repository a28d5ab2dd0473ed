"""``rings rtl report``: the reference RTL channel's FPGA cost from Yosys
(:mod:`firmware_model.rtl.cost`), for a scenario's receiver and its channels (one per
tone)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import click

from rings_payload.cli.group import echo_json, load_scenario, main
from rings_payload.errors import RingsError


@main.group()
def rtl():
    """The reference RTL receiver channel (firmware_model/rtl)."""


@rtl.command("report")
@click.option("--scenario", "scenario_path", default="xband-dor", show_default=True,
              help="scenario file or preset whose [receiver] is synthesised")
@click.option("--channels", type=click.IntRange(1, 64), default=None,
              help="channels to count (default: one per tone of the scenario)")
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="also write the JSON report to this file")
@click.option("--force", is_flag=True, help="overwrite an existing --out")
def rtl_report(scenario_path, channels, out, force):
    """Synthesise one channel with Yosys; print cells, flip-flops, multipliers and memory
    bits per stage and for N channels as JSON.

    \f
    Parameters
    ----------
    scenario_path : str
        ``--scenario``: a scenario file or preset (default ``xband-dor``).
    channels : int or None
        ``--channels``: N (default: the scenario's tones).
    out : Path or None
        ``--out``: a JSON file, written atomically.
    force : bool
        ``--force``: overwrite ``--out``.
    """
    from firmware_model.rtl import RtlError, cost
    from rings_payload.scenario.receiver import firmware_config
    from rings_payload.util.atomic import refuse_existing, write_text_atomic

    if out is not None:
        refuse_existing([out], force)
    sc = load_scenario(scenario_path, None)
    if sc.receiver.model != "firmware":
        raise RingsError(f"--scenario {scenario_path}: [receiver] model = "
                         f"{sc.receiver.model!r}; accepted: a firmware receiver")
    cfg = firmware_config(sc.receiver)
    intervals = max(2, math.ceil(sc.session.duration_s / sc.receiver.nco_update_s))
    adc_rate = sc.receiver.channel_rate_hz * cfg.decimation
    try:
        rep = cost.report(cfg, channels or len(sc.tones), intervals, adc_rate)
    except RtlError as e:
        raise RingsError(str(e)) from None
    rep["scenario"] = str(scenario_path)
    if out is not None:
        write_text_atomic(out, json.dumps(rep, indent=1) + "\n", force=force)
    echo_json(rep, indent=1)
