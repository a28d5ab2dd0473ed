"""The cocotb test of one golden vector (run inside the simulator by :mod:`.run`).

Per channel of the vector: hold reset, write the configuration through the DUT's
configuration port (NCO ``acc0``, updates per interval, the schedule ``F0[]``, ``F1[]``, the
gain word, the timestamp counter's value at ADC sample 0, the FIR and half-band
coefficients; addresses in ``firmware_model/README.md``), release reset, raise the harness's
``run`` (it drives the ADC codes one per clock and logs every stage), wait for ``done``
(bounded: the harness stops ``max_latency_clocks`` after the last sample, whatever the DUT
does, and a timeout backs it up), then compare (:func:`firmware_model.rtl.tb.compare.
channel`).  ``report.json`` in the run folder holds every channel's verdict; the test fails
with the problems' lines.

The job comes in the environment variable ``RINGS_TB_JOB`` (JSON: ``vector``, ``channels``,
``max_latency_clocks``, ``counter_t0``, ``pps``, ``timeout_ns``), written by :mod:`.run`.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import cocotb
from cocotb.triggers import ClockCycles, RisingEdge, with_timeout

from firmware_model.rtl import vector as vec
from firmware_model.rtl.tb import compare

M64 = (1 << 64) - 1


def writes(v: vec.Vector, ch: vec.Channel, counter_t0: int) -> list[tuple[int, int]]:
    """The configuration port's ``(address, data)`` writes for channel ``ch``."""
    s = ch.schedule
    u, interval = s["update_samples"], s["interval_samples"]
    out = [(0x0000, s["acc0"]), (0x0001, interval // u), (0x0002, len(s["f0_ftw"])),
           (0x0003, ch.gain_word), (0x0004, counter_t0)]
    out += [(0x1000 + i, f) for i, f in enumerate(s["f0_ftw"])]
    out += [(0x2000 + i, f) for i, f in enumerate(s["f1_ftw"])]
    out += [(0x3000 + i, h) for i, h in enumerate(v.fir_taps)]
    out += [(0x4000 + i, h) for i, h in enumerate(v.hb_taps)]
    return [(a, d & M64) for a, d in out]


async def configure(dut, v: vec.Vector, ch: vec.Channel, counter_t0: int) -> None:
    """Reset held, every configuration write one clock each."""
    dut.rst.value = 1
    dut.run.value = 0
    await ClockCycles(dut.clk, 2)
    for addr, data in writes(v, ch, counter_t0):
        dut.cfg_addr.value = addr
        dut.cfg_data.value = data
        dut.cfg_we.value = 1
        await RisingEdge(dut.clk)
    dut.cfg_we.value = 0
    await ClockCycles(dut.clk, 2)


@cocotb.test()
async def golden_vector(dut):
    """Every channel of the job's vector through the DUT, every stage compared."""
    job = json.loads(os.environ["RINGS_TB_JOB"])
    v = vec.load(job["vector"])
    work = Path.cwd()
    reports = []
    for c in job["channels"]:
        ch = v.channels[c]
        await configure(dut, v, ch, job["counter_t0"])
        dut.rst.value = 0
        await ClockCycles(dut.clk, 2)
        dut.run.value = 1
        await with_timeout(RisingEdge(dut.done), job["timeout_ns"], "ns")
        dut.run.value = 0
        await ClockCycles(dut.clk, 2)
        reports.append(compare.channel(v, ch, work, job))
        for f in work.glob("out_*.txt"):  # kept for debugging, out of the next one's way
            f.replace(work / f"ch{c}_{f.name}")
    (work / "report.json").write_text(json.dumps(reports, indent=1), encoding="utf-8")
    problems = [p for r in reports for p in r["problems"]]
    assert not problems, "; ".join(problems)
