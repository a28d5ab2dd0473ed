"""The testbench on bad input (issue 31): a DUT that never raises valid ends in bounded time
saying which stage; a vector folder missing a stage's taps or coefficients says which; the
reference RTL is Verilog-2005 and its parameters are the model's."""

from __future__ import annotations

import json
import shutil
import subprocess
import time

import pytest
from rtl_helpers import VECTORS, needs_simulator, run

from firmware_model.rtl import HDL_DIR, HDL_SOURCES, RtlError, generate
from firmware_model.rtl import vector as vec

PORTS = """(clk, rst, cfg_we, cfg_addr, cfg_data, adc_valid, adc_i, adc_q, pps, pps_frac,
    levels_valid, levels_i, levels_q, lo_valid, lo_cos, lo_sin, mixer_valid, mixer_i, mixer_q,
    cic_valid, cic_i, cic_q, hb_valid, hb_i, hb_q, fir_valid, fir_i, fir_q, requant_valid,
    requant_i, requant_q, latch_valid, latch, cic_saturated, halfband_saturated, fir_saturated,
    requant_saturated);
  input clk, rst, cfg_we, adc_valid, pps;
  input [15:0] cfg_addr; input [63:0] cfg_data; input [ADC_BITS-1:0] adc_i, adc_q;
  input [31:0] pps_frac;
  output levels_valid, lo_valid, mixer_valid, cic_valid, fir_valid, requant_valid, latch_valid;
  output [31:0] levels_i, levels_q, lo_cos, lo_sin, mixer_i, mixer_q, cic_i, cic_q, hb_valid;
  output [127:0] hb_i, hb_q, latch;
  output [31:0] fir_i, fir_q, requant_i, requant_q;
  output [31:0] cic_saturated, halfband_saturated, fir_saturated, requant_saturated;
"""


def _dead_dut(path, v):
    """A DUT with the contract's parameters and ports whose valids never rise."""
    params = generate.parameters(v.config, 8)
    decl = ", ".join(f"parameter [{p[1] - 1}:0] {k} = 0" if isinstance(p, tuple) else
                     f"parameter {k} = 0" for k, p in params.items())
    outs = ("levels_valid lo_valid mixer_valid cic_valid fir_valid requant_valid latch_valid "
            "hb_valid").split()
    body = "".join(f"  assign {o} = 0;\n" for o in outs)
    path.write_text(f"module dead_channel #({decl}) {PORTS}{body}endmodule\n")
    return path


@needs_simulator
def test_a_dut_that_never_raises_valid_ends_in_bounded_time(tmp_path):
    v = vec.load(VECTORS / "adc1_bit")
    dut = _dead_dut(tmp_path / "dead.v", v)
    t0 = time.monotonic()
    [r] = run("adc1_bit", tmp_path / "b", rtl=[dut], top="dead_channel", max_latency=64)
    assert time.monotonic() - t0 < 120
    assert r["problems"][0] == (f"stage levels: the DUT never raised levels_valid in "
                                f"{v.n_samples + 64} clocks ({v.n_samples} outputs expected)")
    assert any(p.startswith("stage fir: the DUT never raised fir_valid") for p in r["problems"])


def _copy(tmp_path, name="adc1_bit"):
    d = tmp_path / name
    shutil.copytree(VECTORS / name, d)
    return d


def test_a_vector_missing_a_stage_file_says_which(tmp_path):
    d = _copy(tmp_path, "wideband3")
    (d / "ch1_halfband2.sigmf-data").unlink()
    with pytest.raises(RtlError, match=r"stage 'ch1_halfband2' has no taps file "
                                       r"ch1_halfband2\.sigmf-data \(config\.json lists it\)"):
        vec.load(d)


@pytest.mark.parametrize("section,what", [("fir", "firmware.fir.coefficients"),
                                          ("halfband", "firmware.halfband.coefficients")])
def test_a_vector_missing_coefficients_says_which(tmp_path, section, what):
    d = _copy(tmp_path, "wideband3")
    meta = json.loads((d / "config.json").read_text())
    del meta["firmware"][section]["coefficients"]
    (d / "config.json").write_text(json.dumps(meta))
    with pytest.raises(RtlError, match=f"config.json lacks {what}"):
        vec.load(d)


@pytest.mark.parametrize("name", ["adc1_bit", "adc2_vlbi", "adc12", "doppler_ramp",
                                  "wideband3"])
def test_parameters_are_the_models_widths(name):
    v = vec.load(VECTORS / name)
    p = generate.parameters(v.config, 8)
    w = v.meta["firmware"]["widths_bits"]
    assert (p["LEVEL_BITS"], p["MIX_BITS"], p["CIC_REG_BITS"], p["FIR_ACC_BITS"],
            p["FIR_OUT_BITS"], p["OUT_BITS"]) == (w["levels"], w["mixer"], w["cic_registers"],
                                                  w["fir_acc"], w["fir_out"], w["output"])
    assert p["CIC_OUT_SHIFT"] == v.meta["firmware"]["cic"]["output_shift"]
    assert p["CIC_WIDTHS"][0] == sum(w["cic_registers"] << (8 * j)
                                     for j in range(2 * v.config.cic.order))


@pytest.mark.skipif(shutil.which("iverilog") is None, reason="iverilog not installed")
def test_the_reference_rtl_is_verilog_2005(tmp_path):
    v = vec.load(VECTORS / "wideband3")
    generate.write_build(v.config, tmp_path, 33, "test")
    r = subprocess.run(["iverilog", "-g2005", f"-I{tmp_path}", "-s", "rings_synth_top", "-o",
                        str(tmp_path / "x"), *map(str, HDL_SOURCES),
                        str(HDL_DIR / "rings_synth_top.v")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
