"""The reference RTL of the receiver channel and its testbench (issue 31).

* ``hdl/*.v`` -- synthesisable Verilog-2005, one module per stage (decoder, NCO, CIC,
  decimating FIR for the half-bands and the FIR) and ``rings_channel`` that holds them with
  the mixer, the requantiser, the saturation counters and the 1PPS latch;
* :mod:`.generate` -- the Verilog parameters of a configuration, written from the model
  (:class:`~firmware_model.receiver.FirmwareConfig`, a golden vector's ``config.json``): no
  width is written by hand anywhere in the HDL;
* :mod:`.vector` -- a golden vector read for a testbench (configuration, schedules, gains,
  stage files), each missing piece named in one line;
* ``tb/`` -- the cocotb testbench (``cocotb_channel``), its Verilog harness and the runner
  that builds and runs any DUT against any vector (:mod:`.tb.run`);
* :mod:`.cost` -- the channel synthesised by Yosys: cells, flip-flops, multipliers and
  memory bits per stage and for ``N`` channels.

The port contract and the latencies are in ``firmware_model/README.md`` ("RTL port
contract"); the cost table in ``docs/rtl.md``.
"""

from __future__ import annotations

import shutil
from pathlib import Path

HDL_DIR = Path(__file__).resolve().parent / "hdl"
TB_DIR = Path(__file__).resolve().parent / "tb"
HDL_SOURCES = tuple(HDL_DIR / f"{m}.v" for m in (
    "rings_decoder", "rings_nco", "rings_cic", "rings_decim_fir", "rings_channel"))


class RtlError(ValueError):
    """Bad input to the RTL tools (a vector, a DUT, a tool missing): one line."""


def tool_missing(tool: str) -> str | None:
    """Why ``tool`` (``iverilog``, ``yosys``) cannot run here (None when it can): the skip
    reason of the tests, as the GNU Radio tests give theirs."""
    if shutil.which(tool) is None:
        pkg = {"iverilog": "iverilog", "vvp": "iverilog", "yosys": "yosys"}.get(tool, tool)
        return (f"{tool} not found on PATH (apt-get install {pkg}, as root; `make rtl-tools`"
                " does it)")
    return None


def simulator_missing() -> str | None:
    """Why the RTL simulations cannot run here: Icarus Verilog or cocotb missing."""
    for tool in ("iverilog", "vvp"):
        why = tool_missing(tool)
        if why:
            return why
    try:
        import cocotb_tools.runner  # noqa: F401
    except ImportError:
        return "cocotb not installed (pip install -e '.[test]')"
    return None
