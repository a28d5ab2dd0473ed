"""The one-channel golden vectors through the reference RTL under Icarus Verilog (cocotb):
every stage bit for bit, the counters, the 1PPS latches (issue 31)."""

from __future__ import annotations

import pytest
from rtl_helpers import assert_all_match, needs_simulator, run

pytestmark = needs_simulator
STAGES = ("levels", "lo", "mixer", "cic", "fir", "requant")


@pytest.mark.parametrize("name", ["adc1_bit", "adc2_vlbi", "adc12", "doppler_ramp"])
def test_vector_matches_every_stage(name, tmp_path):
    assert_all_match(run(name, tmp_path), 1, STAGES)
