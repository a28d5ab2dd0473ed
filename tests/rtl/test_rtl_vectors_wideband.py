"""The wideband golden vector (three channels, three half-bands) through the reference RTL,
every stage of every channel bit for bit (issue 31)."""

from __future__ import annotations

from rtl_helpers import assert_all_match, needs_simulator, run

pytestmark = needs_simulator


def test_wideband3_matches_every_stage_of_every_channel(tmp_path):
    reports = run("wideband3", tmp_path)
    assert_all_match(reports, 3, ("levels", "lo", "mixer", "cic", "halfband1", "halfband2",
                                  "halfband3", "fir", "requant"))
    # the channels differ (their own NCOs): the same outputs would hide a schedule not loaded
    firs = [tuple(tuple(row.split()[1:]) for row in (tmp_path / "wideband3" /
                                                     f"ch{c}_out_fir.txt").read_text().split("\n"))
            for c in range(3)]
    assert len(set(firs)) == 3
