"""Scenario files: the default, validation errors that name key, value and range."""

from __future__ import annotations

import math

import pytest

from rings_payload import scenario
from rings_payload.errors import ScenarioError


def test_default_is_the_papers_case():
    sc = scenario.default()
    assert [s.longitude_deg for s in sc.stations] == [-100.0, 80.0]
    assert sc.target.range_m == 1.0e11
    assert sc.tones[0].freq_hz == 32e9
    assert sc.tones[1].freq_hz - sc.tones[0].freq_hz == pytest.approx(1e5)
    assert sc.duration_s == 120.0 and sc.receiver.channel_rate_hz == 1000.0
    lk = sc.link
    assert (lk.tx_power_w, lk.tx_gain_dbi, lk.rx_gain_dbi) == (20.0, 47.0, 62.0)
    assert lk.ambient_temp_k + lk.sky_temp_k == pytest.approx(292.7)
    assert lk.noise_bandwidth_hz == 1000.0
    assert math.isnan(lk.snr_override_db)  # SNR from Friis, not typed in


def test_default_text_round_trips():
    assert scenario.loads(scenario.default_text()) == scenario.default()


def _with(text: str, old: str, new: str) -> str:
    assert old in text
    return text.replace(old, new, 1)


@pytest.mark.parametrize(
    "old,new,expect",
    [
        ("duration_s = 120.0", "duration_s = -5.0", "[session].duration_s = -5.0: out of range"),
        ("tx_power_w = 20.0", "tx_power_w = \"lots\"", "tx_power_w = 'lots': not a number"),
        ("kind = \"fixed\"", "kind = \"mars\"", "one of 'fixed', 'sel1'"),
        ("longitude_deg = 80.0", "longitude_deg = 380.0", "[-180, 180]"),
        ("cic_ratio = 64", "cic_ratio = 2.5", "not an integer"),
        ("output_datatype = \"ci16_le\"", "output_datatype = \"ci12\"", "'ci16_le', 'ci8'"),
        ("epoch_utc = \"2030-06-01T00:00:00.000000000Z\"", "epoch_utc = \"2030-06-01 00:00\"",
         "only 'Z' is valid"),
        ("thermal = true", "thermal = 1", "true or false"),
        ("seed = 2030", "seed = 2030\ncolour = 3", "unknown key; accepted keys: name, epoch_utc"),
    ],
)
def test_invalid_values_are_named(old, new, expect):
    text = _with(scenario.default_text(), old, new)
    with pytest.raises(ScenarioError) as e:
        scenario.loads(text, "my.toml")
    msg = str(e.value)
    assert msg.startswith("my.toml")
    assert expect in msg
    assert "\n" not in msg


def test_structure_errors():
    text = scenario.default_text()
    one_station = text.split("[[stations]]")
    rest = text.split("[target]")[1]
    broken = one_station[0] + "[[stations]]" + one_station[1] + "[target]" + rest
    with pytest.raises(ScenarioError, match="exactly 2 GEO satellites"):
        scenario.loads(broken)
    with pytest.raises(ScenarioError, match="not valid TOML"):
        scenario.loads("[session\n")
    with pytest.raises(ScenarioError, match="unknown section"):
        scenario.loads(text + "\n[weather]\nrain = 1\n")
    with pytest.raises(ScenarioError, match="no such scenario file"):
        scenario.load("/nonexistent/x.toml")


def test_replace_revalidates():
    sc = scenario.default()
    with pytest.raises(ScenarioError, match="duration_s"):
        sc.replace(session={"duration_s": 0.0})
    assert sc.replace(noise={"thermal": False}).noise.thermal is False
