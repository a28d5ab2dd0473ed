"""An injected RTL bug is caught, with its stage and sample index (issue 31): the FIR's
rounding changed (truncation instead of RHAZ, ``RINGS_MUTATE_FIR_ROUND``) and the NCO
accumulator one bit narrower (``RINGS_MUTATE_NCO_WIDTH``).  The expected index is computed
here from the vector, independently of the testbench."""

from __future__ import annotations

import numpy as np
from rtl_helpers import VECTORS, needs_simulator, run

from firmware_model.nco import lut
from firmware_model.rtl import vector as vec

pytestmark = needs_simulator


def _first_truncation_difference(v: vec.Vector) -> int:
    """The first FIR output where floor and RHAZ of the accumulator differ (after SAT)."""
    x = v.read("cic")
    h = np.array(v.fir_taps, dtype=object)
    s, full = v.config.fir.coef_bits - 1, (1 << v.config.widths()["fir_out"] - 1) - 1
    d = v.config.fir.decimation
    for k in range(len(x) // d):
        j = k * d + d - 1
        acc = [sum(int(h[m]) * int(x[j - m, c]) for m in range(len(h)) if j - m >= 0)
               for c in (0, 1)]
        rhaz = [(a + (1 << (s - 1))) >> s if a >= 0 else -((-a + (1 << (s - 1))) >> s)
                for a in acc]
        trunc = [a >> s for a in acc]
        if [max(-full, min(full, r)) for r in rhaz] != [max(-full, min(full, t))
                                                        for t in trunc]:
            return k
    raise AssertionError("no output where truncation differs")


def _first_narrow_accumulator_difference(v: vec.Vector) -> int:
    """The first ADC sample whose LO words differ with a (W-1)-bit accumulator."""
    sch = v.channels[0].schedule
    assert len(set(sch["f0_ftw"])) == 1 and set(sch["f1_ftw"]) == {0}  # a constant FTW
    n_cfg = v.config.nco
    w, p = n_cfg.acc_bits - 1, n_cfg.lut_addr_bits
    cos, sin = lut(n_cfg)
    n = np.arange(v.n_samples, dtype=object)
    acc = (sch["acc0"] + n * sch["f0_ftw"][0]) % (1 << w)
    addr = np.array([int(a) >> (w - p) for a in acc])
    lo = v.read("lo")
    bad = np.nonzero((cos[addr] != lo[:, 0]) | (sin[addr] != lo[:, 1]))[0]
    return int(bad[0])


def test_fir_rounding_mutation_is_caught_at_the_fir(tmp_path):
    v = vec.load(VECTORS / "adc1_bit")
    [r] = run("adc1_bit", tmp_path, defines={"RINGS_MUTATE_FIR_ROUND": 1})
    by = {s["stage"]: s for s in r["stages"]}
    assert all(by[s]["mismatches"] == 0 for s in ("levels", "lo", "mixer", "cic"))
    k = _first_truncation_difference(v)
    assert by["fir"]["first_mismatch"]["sample"] == k
    assert r["problems"][0].startswith(f"stage fir: MISMATCH at sample {k}: expected (I, Q)")
    want = tuple(int(c) for c in v.read("fir")[k])
    assert f"expected (I, Q) = {want}, got" in r["problems"][0]


def test_nco_width_mutation_is_caught_at_the_lo(tmp_path):
    v = vec.load(VECTORS / "adc1_bit")
    [r] = run("adc1_bit", tmp_path, defines={"RINGS_MUTATE_NCO_WIDTH": 1})
    by = {s["stage"]: s for s in r["stages"]}
    assert by["levels"]["mismatches"] == 0
    n = _first_narrow_accumulator_difference(v)
    assert by["lo"]["first_mismatch"]["sample"] == n
    assert r["problems"][0].startswith(f"stage lo: MISMATCH at sample {n}:")
