"""Availability over 2030 from the offline DE421 ephemeris, against the paper's figures."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from rings_payload.cli import main
from rings_payload.errors import RingsError
from rings_payload.studies import availability as av


@pytest.fixture(scope="module")
def paper_case():
    return av.compute()  # 2030, 10 min, GEO at -100/80, DSN sites, SEL1


def test_2030_figures_match_the_paper(paper_case):
    r = paper_case
    assert r["samples"] == 365 * 144
    assert r["ground_two_station_pct"] == pytest.approx(49.66, abs=0.5)  # paper Sec. 5.3.1
    assert r["geo_pair_pct"] == pytest.approx(98.0, abs=0.5)
    assert r["ground_episodes_per_day"] == pytest.approx(3.0, abs=0.1)  # 'three episodes'
    assert r["ground_mean_episode_h"] == pytest.approx(4.0, abs=0.5)  # '4-hour'


def test_geo_losses_are_the_eclipse_seasons(paper_case):
    r = paper_case
    months = {s["first"][5:7] for s in r["geo_eclipse_seasons"]}
    assert months == {"02", "08"}  # seasons open late Feb and late Aug, around the equinoxes
    assert r["geo_losses_in_eclipse_pct"] > 90
    # a GEO satellite is eclipsed up to ~72 min a day for ~45 days twice a year: ~0.9 %
    for e in r["geo_eclipse_pct"]:
        assert 0.6 < e < 1.2


def test_other_targets_and_bad_input():
    r = av.compute(step_min=60, target="mars", sites=("goldstone", "madrid"))
    assert 0 <= r["ground_two_station_pct"] <= 100 and r["samples"] == 365 * 24
    with pytest.raises(RingsError, match="accepted: sel1"):
        av.parse_target("pluto")
    with pytest.raises(RingsError, match="LAT,LON"):
        av.parse_site("atlantis")
    assert av.parse_site("home:32.1,34.8") == ("home", 32.1, 34.8)


def test_cli(tmp_path):
    r = CliRunner().invoke(main, ["availability", "--step-min", "60", "--json",
                                  "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    for k in ("ground_two_station_pct", "geo_pair_pct", "ground_episodes_per_day", "samples"):
        assert k in d
    for name in ("availability.h5", "availability_24h.png", "availability_year.png"):
        assert (tmp_path / name).exists()
    r = CliRunner().invoke(main, ["availability", "--year", "2077"])
    assert r.exit_code == 2 and "DE421" in r.stderr
