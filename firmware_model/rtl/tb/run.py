"""Build a DUT with the harness under Icarus Verilog (cocotb's runner) and run golden vectors
through it: the testbench's entry point, for the reference RTL or a team's own.

``python -m firmware_model.rtl.tb.run --rtl top.v [--rtl more.v] --top NAME [VECTOR ...]``
(``make rtl-test RTL="top.v more.v" TOP=NAME``) runs every vector of ``iq_vectors/`` (or
those named, by name or folder) and prints one line per vector: ``OK`` with the latency of
each stage, or the problems (stage, sample, expected, got).  Exit status 0 only when all
pass; 2 with one line for bad input.  Without ``--rtl`` the reference RTL
(``firmware_model/rtl/hdl``) is the DUT.

:func:`run_vector` does one vector: writes ``rings_params.vh`` (the DUT's parameters,
:mod:`firmware_model.rtl.generate`), ``tb_params.vh``, the stimulus (``stim.hex``: the ADC
codes; ``pps.hex``: 1PPS edges) into its own build folder, builds, runs
:mod:`firmware_model.rtl.tb.cocotb_channel` and returns its ``report.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from firmware_model.rtl import HDL_SOURCES, TB_DIR, RtlError, generate, simulator_missing
from firmware_model.rtl import vector as vec

VECTOR_DIR = Path(__file__).resolve().parents[3] / "iq_vectors"
MAX_LATENCY_CLOCKS = 1024  #: the testbench's default allowance, per stage (datasheet)
CLOCK_NS = 10  #: the harness's clock period (rings_tb.v)


def pps_edges(v: vec.Vector) -> list[tuple[int, int, float]]:
    """The 1PPS edges the harness drives: ``(ADC sample n, TDC fraction, station time s)``
    at four places spread over the vector, fractions of a clock that exercise every bit
    range; the time-to-digital split is the model's (:func:`firmware_model.timestamp.
    latch`: whole counts and the floor of the fraction times ``2^F``)."""
    f = v.config.timestamp.frac_bits
    out = []
    for n, phi in ((1, 0.0), (v.n_samples // 3, 0.5), (v.n_samples // 2 + 7, 0.999),
                   (v.n_samples - 3, 0.3)):
        t = (n + phi) / v.adc_rate_hz
        counts = t * v.adc_rate_hz
        whole = int(np.floor(counts))
        out.append((whole, int(np.floor((counts - whole) * (1 << f))), t))
    return out


def _stimulus(v: vec.Vector, work: Path, pps) -> None:
    mask = (1 << v.config.adc.bits) - 1
    codes = v.read("adc") & mask
    words = (codes[:, 0] << 16) | codes[:, 1]
    (work / "stim.hex").write_text("\n".join(f"{w:08x}" for w in words) + "\n",
                                   encoding="ascii")
    (work / "pps.hex").write_text("".join(f"{n:08x}{fr:08x}\n" for n, fr, _ in pps),
                                  encoding="ascii")


def run_vector(path: str | Path, build_root: Path, rtl: list[Path] | None = None,
               top: str = "rings_channel", defines: dict | None = None,
               channels: list[int] | None = None,
               max_latency: int = MAX_LATENCY_CLOCKS) -> list[dict]:
    """Run one golden vector through a DUT (module docstring); returns each channel's
    verdict (:func:`firmware_model.rtl.tb.compare.channel`)."""
    why = simulator_missing()
    if why:
        raise RtlError(f"cannot simulate: {why}")
    from cocotb_tools.runner import get_runner

    v = vec.load(path)
    work = Path(build_root) / v.name
    work.mkdir(parents=True, exist_ok=True)
    intervals = max(len(ch.schedule["f0_ftw"]) for ch in v.channels)
    params = generate.write_build(v.config, work, intervals, str(v.path))
    for ch in v.channels:
        if ch.gain_word >= 1 << params["GAIN_BITS"]:
            raise RtlError(f"{v.path}: channel {ch.index}'s gain word {ch.gain_word} needs more "
                           f"than the RTL's {params['GAIN_BITS']} bits")
        if ch.schedule["interval_samples"] % ch.schedule["update_samples"]:
            raise RtlError(f"{v.path}: channel {ch.index}: interval_samples is not a "
                           "multiple of update_samples; accepted by the RTL: a multiple")
    pps = pps_edges(v)
    (work / "tb_params.vh").write_text(
        f"localparam N_SAMPLES = {v.n_samples};\nlocalparam N_PPS = {len(pps)};\n"
        f"localparam TAIL_CLOCKS = {max_latency};\n", encoding="ascii")
    _stimulus(v, work, pps)
    sources = [TB_DIR / "rings_tb.v", *(rtl if rtl else HDL_SOURCES)]
    for s in sources:
        if not Path(s).is_file():
            raise RtlError(f"--rtl {s}: no such file; accepted: Verilog source files")
    chans = list(range(len(v.channels))) if channels is None else channels
    clocks = (v.n_samples + max_latency + 2000) * len(chans) + 100 * 1024
    job = {"vector": str(v.path), "channels": chans, "max_latency_clocks": max_latency,
           "counter_t0": (1 << 64) - v.n_samples // 2,  # the counter wraps mid-vector
           "pps": pps, "timeout_ns": clocks * CLOCK_NS}
    runner = get_runner("icarus")
    (work / "report.json").unlink(missing_ok=True)
    runner.build(sources=sources, hdl_toplevel="rings_tb", includes=[work],
                 defines={"RINGS_TOP": top, **(defines or {})}, build_dir=work, always=True,
                 log_file=work / "build.log")
    try:
        runner.test(test_module="firmware_model.rtl.tb.cocotb_channel",
                    hdl_toplevel="rings_tb", build_dir=work, test_dir=work,
                    extra_env={"RINGS_TB_JOB": json.dumps(job)}, log_file=work / "sim.log")
    except SystemExit:  # cocotb's runner exits when a test fails: the verdict says why
        pass
    report = work / "report.json"
    if not report.exists():
        tail = (work / "sim.log").read_text(errors="replace").splitlines()[-5:]
        raise RtlError(f"{v.name}: the simulation ended without a verdict: "
                       + " | ".join(t.strip() for t in tail))
    return json.loads(report.read_text(encoding="utf-8"))


def summary(name: str, reports: list[dict]) -> str:
    """One line: ``name: OK (...)`` with each stage's latency, or the problems."""
    problems = [p for r in reports for p in r["problems"]]
    if problems:
        return f"{name}: FAIL: " + "; ".join(problems)
    lat = ", ".join(f"{s['stage']} {s['latency_clocks'][1]}" for s in reports[0]["stages"]
                    if s["latency_clocks"])
    return f"{name}: OK (every stage bit-exact; latency in clocks: {lat})"


def main(argv=None) -> int:
    """The command line (module docstring)."""
    ap = argparse.ArgumentParser(prog="python -m firmware_model.rtl.tb.run",
                                 description="golden vectors through an RTL receiver channel")
    ap.add_argument("vectors", nargs="*", help="vector names or folders (default: all)")
    ap.add_argument("--rtl", action="append", type=Path, help="a Verilog source of the DUT")
    ap.add_argument("--top", default="rings_channel", help="the DUT's module name")
    ap.add_argument("--build", type=Path, default=Path("rtl-build"), help="build folder")
    ap.add_argument("--max-latency", type=int, default=MAX_LATENCY_CLOCKS,
                    help="clocks a stage's output may lag its last input")
    a = ap.parse_args(argv)
    names = a.vectors or sorted(p.name for p in VECTOR_DIR.iterdir()
                                if (p / "config.json").is_file())
    ok = True
    try:
        if a.max_latency < 1:
            raise RtlError(f"--max-latency {a.max_latency}: accepted: a positive integer")
        for name in names:
            path = Path(name) if Path(name).is_dir() else VECTOR_DIR / name
            reports = run_vector(path, a.build, a.rtl, a.top, max_latency=a.max_latency)
            print(summary(Path(name).name, reports), flush=True)
            ok = ok and not any(r["problems"] for r in reports)
    except RtlError as e:
        print(f"rtl-test: error: {e}", file=sys.stderr)
        return 2
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
