"""The reference channel's FPGA cost from Yosys (issue 31): per stage the multipliers and
memory bits the design implies, the N-channel total, and ``rings rtl report``."""

from __future__ import annotations

import json
import shutil

import pytest
from click.testing import CliRunner
from rtl_helpers import VECTORS

from firmware_model.rtl import cost
from firmware_model.rtl import vector as vec
from rings_payload.cli import main

pytestmark = pytest.mark.skipif(shutil.which("yosys") is None,
                                reason="yosys not found on PATH (apt-get install yosys)")


def test_cost_per_stage_follows_the_design():
    v = vec.load(VECTORS / "wideband3")
    c = v.config
    rep = cost.report(c, 3, 33, v.adc_rate_hz)
    by = {}
    for row in rep["stages"]:
        by.setdefault(row["stage"], []).append(row)
    [nco] = by["nco"]
    rom = ((1 << c.nco.lut_addr_bits) // 4 + 1) * (c.nco.lut_amp_bits - 1)
    sched = 2 * 64 * c.nco.acc_bits  # F0[], F1[]: 33 intervals -> 64 entries
    assert nco["memory_bits"] == rom + sched and nco["multipliers"] == 0
    [fir] = by["fir"]
    depth = 1 << (c.fir.taps + c.fir.decimation - 1).bit_length()
    mix = c.widths()["mixer"]
    assert fir["multipliers"] == 2  # one lane: I and Q
    assert fir["memory_bits"] == 2 * depth * mix + c.fir.taps * c.fir.coef_bits
    assert sum(r["instances"] for r in by["half-band"]) == 3
    assert sum(r["multipliers"] * r["instances"] for r in by["half-band"]) == 2 * (2 + 1 + 1)
    [top] = by["mixer, requantiser, counters, config, 1PPS latch"]
    assert top["multipliers"] == 6  # mixer 4, requantiser 2
    [cic] = by["cic (one of I, Q)"]
    assert cic["instances"] == 2 and cic["flip_flops"] >= 2 * c.cic.order * (mix + 6)
    per, tot = rep["per_channel"], rep["total"]
    assert per["multipliers"] == 2 + 2 * 4 + 6
    dec = by["decoder"][0]
    assert tot["flip_flops"] == dec["flip_flops"] + 3 * (per["flip_flops"] - dec["flip_flops"])
    assert rep["clock_hz"] == v.adc_rate_hz


def test_rings_rtl_report_writes_json_and_refuses_to_overwrite(tmp_path):
    out = tmp_path / "cost.json"
    r = CliRunner().invoke(main, ["rtl", "report", "--channels", "5", "--out", str(out)])
    assert r.exit_code == 0, r.output
    rep = json.loads(out.read_text())
    assert rep == json.loads(r.output)
    assert rep["channels"] == 5 and rep["clock_hz"] == 64e6
    assert rep["parameters"]["HB_COUNT"] == 5 and rep["parameters"]["CIC_RATIO"] == 125
    assert rep["total"]["multipliers"] == 5 * rep["per_channel"]["multipliers"]
    again = CliRunner().invoke(main, ["rtl", "report", "--out", str(out)])
    assert again.exit_code == 2 and "already exists" in again.output
