"""The reference channel's FPGA cost: Yosys's generic synthesis, per stage and for ``N``
channels.

:func:`synthesise` writes the configuration's parameters (:mod:`.generate`), reads
``hdl/*.v`` into Yosys with them (``hierarchy -chparam``), runs ``synth -run begin:fine``
(the coarse, technology-independent netlist: ``$mul`` cells are the multipliers, ``$mem_v2``
the memories, ``$dff`` and kin the registers) and then a generic gate mapping (``techmap``,
``abc -fast``: cells in Yosys's internal gate library, memories left as memories) and reads
both ``stat -json``.  Hierarchy is kept, so every stage module is counted on its own:
``rings_decoder``, ``rings_nco``, ``rings_cic_path`` (twice: I and Q), each half-band and the
FIR (``rings_decim_fir``), and ``rings_channel`` itself: the mixer, the requantiser, the
saturation counters, the configuration registers and the 1PPS latch.

One ADC sample per clock: the design runs at ``f_adc`` (the xband-dor preset: 64 MHz), the
decimating filters time-share their multipliers over the clocks between outputs.  ``N``
channels are ``N`` copies of every stage but the decoder and the timestamp unit, which the
channels share (one ADC, one counter); the total counts them once.
"""

from __future__ import annotations

import json
import re
import subprocess
import tempfile
from pathlib import Path

from firmware_model.receiver import FirmwareConfig
from firmware_model.rtl import HDL_DIR, HDL_SOURCES, RtlError, generate, tool_missing

TIMEOUT_S = 600
#: modules a group of channels shares: one ADC decoder (the timestamp unit sits in the top)
SHARED = ("rings_decoder",)


def _stage_name(module: str, stat: dict) -> str:
    """A stage's name for a Yosys module (``$paramod$<hash>\\rings_cic_path`` ...); the
    decimating filter is the FIR where ``rings_channel`` holds it, a half-band's core where
    ``rings_halfband`` does."""
    base = module.split("\\")[-1]
    if base != "rings_decim_fir":
        return {"rings_decoder": "decoder", "rings_nco": "nco",
                "rings_cic_path": "cic (one of I, Q)",
                "rings_channel": "mixer, requantiser, counters, config, 1PPS latch"}.get(
                    base, base)
    parents = {p.split("\\")[-1] for p, s in stat["modules"].items()
               if module in s.get("num_cells_by_type", {})}
    return "half-band" if parents == {"rings_halfband"} else "fir"


def _coarse(stat: dict, module: str) -> dict:
    s = stat["modules"][module]
    by = s.get("num_cells_by_type", {})
    return {"multipliers": by.get("$mul", 0) + by.get("$macc", 0),
            "memory_bits": s.get("num_memory_bits", 0),
            "coarse_cells": s.get("num_cells", 0)}


def _yosys(script: str, work: Path) -> None:
    """Run ``script`` in Yosys in folder ``work``; its first error line on failure."""
    (work / "cost.ys").write_text(script, encoding="ascii")
    try:
        r = subprocess.run(["yosys", "-q", "-s", "cost.ys"], cwd=work, capture_output=True,
                           text=True, timeout=TIMEOUT_S, check=False)
    except subprocess.TimeoutExpired:
        raise RtlError(f"yosys did not finish within {TIMEOUT_S} s") from None
    if r.returncode:
        line = next((x for x in r.stderr.splitlines() + r.stdout.splitlines()
                     if "ERROR" in x), r.stderr.strip()[-200:])
        raise RtlError(f"yosys failed: {line}")


def _stat(path: Path) -> dict:
    """Yosys's ``stat -json`` (0.23 leaves a comma before the closing brace when there is
    no top module: removed)."""
    return json.loads(re.sub(r",\s*}\s*$", "}", path.read_text(encoding="utf-8")))


def synthesise(cfg: FirmwareConfig, sched_intervals: int, work: Path | None = None) -> dict:
    """Synthesise one channel of ``cfg`` (module docstring).

    Returns
    -------
    dict
        ``modules``: per Yosys module its stage name, ``instances`` in one channel,
        ``cells`` (generic gates and memories), ``flip_flops`` (one-bit flip-flops of the
        gate netlist), ``multipliers`` (``$mul`` cells), ``memory_bits``; ``parameters``.
    """
    why = tool_missing("yosys")
    if why:
        raise RtlError(f"cannot synthesise: {why}")
    with tempfile.TemporaryDirectory(prefix="rings-yosys-") as tmp:
        work = Path(work or tmp)
        work.mkdir(parents=True, exist_ok=True)
        params = generate.write_build(cfg, work, sched_intervals, "rings rtl report")
        srcs = " ".join(str(s) for s in (*HDL_SOURCES, HDL_DIR / "rings_synth_top.v"))
        _yosys(f"read_verilog -I{work} {srcs}\n"
               "hierarchy -top rings_synth_top\n"
               "synth -top rings_synth_top -run begin:coarse\n"
               "setattr -mod -unset top\n"  # Yosys 0.23 breaks the JSON with a hierarchy
               "proc\nopt_expr\nopt_clean\nopt\nwreduce\nopt_clean\n"
               "tee -q -o coarse.json stat -json\n"  # $mul cells, memories: before alumacc
               "synth -run coarse:fine\n"
               "opt -fast -full\ntechmap\nopt -fast\nabc -fast\nopt -fast\n"
               "tee -q -o fine.json stat -json\n", work)
        coarse, fine = _stat(work / "coarse.json"), _stat(work / "fine.json")
    return {"parameters": {k: (v if isinstance(v, int) else generate.literal(v))
                           for k, v in params.items()},
            "modules": _modules(coarse, fine)}


def _modules(coarse: dict, fine: dict) -> list[dict]:
    """Per module: its counts and how many instances one channel holds."""
    out = []
    for m in coarse["modules"]:
        if set(coarse["modules"][m].get("num_cells_by_type", {})) <= set(coarse["modules"]):
            continue  # a wrapper: only instances (its modules are counted themselves)
        row = {"module": m, "stage": _stage_name(m, coarse),
               "instances": _instances(m, coarse),
               "cells": fine["modules"].get(m, {}).get("num_cells", 0),
               "flip_flops": _ff_bits(fine, m), **_coarse(coarse, m)}
        out.append(row)
    return out


def _instances(m: str, stat: dict) -> int:
    """How many times module ``m`` occurs in one channel (through the hierarchy)."""
    if m.lstrip("\\") == "rings_synth_top":
        return 1
    total = 0
    for parent, s in stat["modules"].items():
        n = s.get("num_cells_by_type", {}).get(m, 0)
        if n:
            total += n * _instances(parent, stat)
    return total


def _ff_bits(fine: dict, m: str) -> int:
    """Flip-flops of module ``m`` in the gate netlist (one cell per bit: ``$_DFF_*``,
    ``$_SDFF_*``, ``$_DFFE_*`` ...)."""
    by = fine["modules"].get(m, {}).get("num_cells_by_type", {})
    return sum(n for t, n in by.items() if t.startswith(("$_DFF", "$_SDFF", "$_ADFF",
                                                         "$_DFFE", "$_SDFFE", "$_SDFFCE",
                                                         "$_ALDFF", "$_DFFSR")))


def report(cfg: FirmwareConfig, channels: int, sched_intervals: int, adc_rate_hz: float,
           work: Path | None = None) -> dict:
    """The cost of one channel per stage and of ``channels`` channels (module docstring).

    Returns
    -------
    dict
        ``clock_hz`` (one ADC sample per clock), ``channels``, ``stages`` (per module:
        stage, instances per channel, cells, flip_flops, multipliers, memory_bits, each for
        one instance), ``per_channel`` and ``total`` (sums over instances; the total counts
        the shared modules once), ``parameters``, ``tool``.
    """
    if channels < 1:
        raise RtlError(f"channels = {channels}; accepted: a positive integer")
    syn = synthesise(cfg, sched_intervals, work)
    keys = ("cells", "flip_flops", "multipliers", "memory_bits")
    per = dict.fromkeys(keys, 0)
    shared = dict.fromkeys(keys, 0)
    for row in syn["modules"]:
        for k in keys:
            v = row[k] * row["instances"]
            per[k] += v
            if row["module"].split("\\")[-1] in SHARED:
                shared[k] += v
    total = {k: shared[k] + channels * (per[k] - shared[k]) for k in keys}
    ver = subprocess.run(["yosys", "-V"], capture_output=True, text=True, check=False)
    return {"clock_hz": adc_rate_hz, "clock": "one ADC sample per clock",
            "channels": channels, "schedule_intervals": sched_intervals,
            "stages": syn["modules"], "per_channel": per, "total": total,
            "shared": sorted(SHARED), "parameters": syn["parameters"],
            "tool": ver.stdout.strip()}
