"""What the RTL tests share: the skip when Icarus Verilog or cocotb is missing, the vectors,
one run of a vector through a DUT."""

from __future__ import annotations

from pathlib import Path

import pytest

from firmware_model.rtl import simulator_missing

ROOT = Path(__file__).resolve().parents[2]
VECTORS = ROOT / "iq_vectors"
MISSING = simulator_missing()
needs_simulator = pytest.mark.skipif(MISSING is not None, reason=MISSING or "")


def run(name_or_path, build: Path, **kw) -> list[dict]:
    """:func:`firmware_model.rtl.tb.run.run_vector` on a vector of ``iq_vectors/`` (by name)
    or a folder."""
    from firmware_model.rtl.tb.run import run_vector

    path = Path(name_or_path)
    return run_vector(path if path.is_dir() else VECTORS / str(name_or_path), build, **kw)


def assert_all_match(reports: list[dict], channels: int, stages: tuple[str, ...]) -> None:
    """Every channel, every stage: all outputs present and bit-exact, counters and 1PPS
    latches equal the model's."""
    assert len(reports) == channels
    for r in reports:
        assert r["problems"] == [], r["problems"]
        assert [s["stage"] for s in r["stages"]] == list(stages)
        for s in r["stages"]:
            assert s["outputs"] == s["expected"] > 0 and s["mismatches"] == 0, s
        assert r["latch"]["got"] == r["latch"]["expected"] and len(r["latch"]["got"]) == 4
        assert r["counters"]["got"]["fir_saturated"] == r["counters"]["expected"][
            "fir_saturated"]
