"""The validated scenario: typed sections, the two GEO stations and the tone plan, and
:func:`from_dict`, which checks a parsed TOML mapping into one (field by field against the
table, then the cross-field rules)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rings_payload.errors import ScenarioError
from rings_payload.geometry.timebase import parse_utc
from rings_payload.scenario.fields import FIELDS
from rings_payload.scenario.receiver import check_firmware
from rings_payload.scenario.sections import (
    Clock,
    FaultTable,
    Link,
    Noise,
    Propagation,
    Receiver,
    Session,
    Station,
    Target,
    Tone,
)
from rings_payload.util.fieldtable import check_table


@dataclass(frozen=True)
class Scenario:
    """A validated scenario.  Build one with :func:`load`, :func:`loads` or :func:`default`.

    Attributes
    ----------
    session, target, link, receiver, noise, clock, propagation, faults : Section
        The single-table sections (:mod:`.sections`), every key filled in.
    stations : tuple of Station
        Exactly two, station 1 (the baseline's reference) first.
    tones : tuple of Tone
        At least two; tone 0 is the ladder's reference.
    source : str
        Where it came from (the messages name it); not compared.
    epoch : numpy.datetime64
        ``[session].epoch_utc`` parsed (ns); not compared.
    """

    session: Session
    stations: tuple[Station, ...]
    target: Target
    link: Link
    tones: tuple[Tone, ...]
    receiver: Receiver
    noise: Noise
    clock: Clock
    propagation: Propagation
    faults: FaultTable
    source: str = field(default="<string>", compare=False)
    epoch: np.datetime64 = field(default=None, compare=False)

    @property
    def duration_s(self) -> float:
        """``[session].duration_s``."""
        return self.session.duration_s

    @property
    def seed(self) -> int:
        """``[session].seed``, the root of every random stream."""
        return self.session.seed

    def replace(self, **sections: dict) -> Scenario:
        """A copy with some sections' keys updated, re-validated, e.g.
        ``sc.replace(noise={"thermal": False})``."""
        raw = self.to_dict()
        for name, upd in sections.items():
            if name in ("stations", "tones"):
                raw[name] = upd
            else:
                raw[name] = {**raw[name], **upd}
        return from_dict(raw, source=self.source + " (modified)")

    def to_dict(self) -> dict:
        """The scenario as the mapping a TOML file parses to (unset optional floats left
        out): :func:`from_dict` of it gives this scenario again."""
        return {
            "session": self.session.as_dict(),
            "stations": [s.as_dict() for s in self.stations],
            "target": self.target.as_dict(),
            "link": self.link.as_dict(drop_nan=True),
            "tones": [t.as_dict() for t in self.tones],
            "receiver": self.receiver.as_dict(),
            "noise": self.noise.as_dict(),
            "clock": self.clock.as_dict(drop_nan=True),
            "propagation": self.propagation.as_dict(),
            "faults": self.faults.as_dict(),
        }


#: the sections that are single tables (stations and tones are arrays of tables)
TABLE_SECTIONS = ("session", "target", "link", "receiver", "noise", "clock", "propagation",
                  "faults")


def from_dict(raw: dict, source: str = "<dict>") -> Scenario:
    """Validate a parsed scenario mapping and make the :class:`Scenario`.

    Parameters
    ----------
    raw : dict
        The mapping a TOML file parses to (``[[stations]]`` and ``[[tones]]`` as lists
        of tables).
    source : str
        What the error messages name as the file.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        One line naming ``source``, the key, the value and what is accepted.  Besides
        each field's own check (:func:`~.fields.check_table`): an unknown section; a
        missing ``[session].epoch_utc`` or a bad one; other than 2 stations, both in the
        same orbital slot (longitude, inclination and radius) or with the same id; fewer
        than 2 tones, or repeated tone names or frequencies; two recordings or stimuli on
        one file name (:func:`_check_file_names`); a noise source wider than
        ``fir_pass_fraction x channel_rate_hz``; fewer than 64 channel samples in the
        session; the firmware receiver's rules
        (:func:`~.receiver.check_firmware`); ``nco_update_s`` shorter than one input
        sample (``channel_rate_hz x decimation``); and the ``[faults]`` rules (names that
        exist, firmware-only faults with the firmware receiver, a missing channel leaving
        at least 2 tones); a SEL1 target in a session outside the DE421 ephemeris
        (:func:`~rings_payload.geometry.ephemeris.check_span`).
    """
    if not isinstance(raw, dict):
        raise ScenarioError(f"{source}: expected a TOML document")
    sections = {s.rstrip("[]") for s in FIELDS}
    for key in raw:
        if key not in sections:
            raise ScenarioError(
                f"{source}: unknown section [{key}]; accepted sections: "
                + ", ".join(sorted(sections))
            )
    out: dict[str, Any] = {}
    for sec in TABLE_SECTIONS:
        out[sec] = check_table(sec, FIELDS[sec], raw.get(sec, {}), f"{source}: [{sec}]")
    if "epoch_utc" not in (raw.get("session") or {}):
        raise ScenarioError(f"{source}: [session].epoch_utc: missing; required (UTC start '...Z')")
    epoch = parse_utc(out["session"]["epoch_utc"], f"{source}: [session].epoch_utc")

    stations = []
    for i, st in enumerate(raw.get("stations", [])):
        d = check_table("stations", FIELDS["stations[]"], st, f"{source}: [[stations]][{i}]")
        stations.append(Station(**d))
    if len(stations) != 2:
        raise ScenarioError(
            f"{source}: [[stations]]: {len(stations)} given; accepted: exactly 2 GEO satellites"
        )
    if (stations[0].longitude_deg == stations[1].longitude_deg
            and stations[0].inclination_deg == stations[1].inclination_deg
            and stations[0].radius_m == stations[1].radius_m):
        raise ScenarioError(
            f"{source}: [[stations]].longitude_deg = {stations[0].longitude_deg!r} for both "
            "satellites: zero baseline; accepted: two different orbital slots")
    if stations[0].id == stations[1].id:
        raise ScenarioError(
            f"{source}: [[stations]].id = {stations[0].id!r} twice; ids must differ")

    tones = []
    for i, tn in enumerate(raw.get("tones", [])):
        d = check_table("tones", FIELDS["tones[]"], tn, f"{source}: [[tones]][{i}]")
        tones.append(Tone(**d))
    if len(tones) < 2:
        raise ScenarioError(
            f"{source}: [[tones]]: {len(tones)} given; accepted: at least 2 tones "
            "(a group delay needs a frequency separation)"
        )
    freqs = [t.freq_hz for t in tones]
    if len(set(freqs)) != len(freqs) or len({t.name for t in tones}) != len(tones):
        raise ScenarioError(f"{source}: [[tones]]: tone names and freq_hz must be unique")
    _check_file_names(stations, tones, source)

    rx = out["receiver"]
    for i, t in enumerate(tones):
        if t.modulation == "noise" and t.noise_bandwidth_hz > rx["fir_pass_fraction"] * \
                rx["channel_rate_hz"]:
            raise ScenarioError(
                f"{source}: [[tones]][{i}].noise_bandwidth_hz = {t.noise_bandwidth_hz!r}: "
                f"wider than the channel's passband; accepted: at most fir_pass_fraction x "
                f"channel_rate_hz = {rx['fir_pass_fraction'] * rx['channel_rate_hz']:g} Hz")
    input_rate = rx["channel_rate_hz"] * rx["decimation"]
    if out["session"]["duration_s"] * rx["channel_rate_hz"] < 64:
        raise ScenarioError(
            f"{source}: [session].duration_s = {out['session']['duration_s']!r}: fewer than 64 "
            f"samples at channel_rate_hz = {rx['channel_rate_hz']!r}; accepted: >= 64 samples"
        )
    if rx["model"] == "firmware":
        check_firmware(rx, source)
    if rx["nco_update_s"] * input_rate < 1:
        raise ScenarioError(
            f"{source}: [receiver].nco_update_s = {rx['nco_update_s']!r}: shorter than one input "
            f"sample (1/{input_rate:g} s); accepted: >= one input sample"
        )
    _check_faults(out["faults"], stations, tones, rx, source)
    if out["target"]["kind"] == "sel1":  # DE421's Sun; a fixed target needs no ephemeris
        from rings_payload.geometry.ephemeris import check_span

        check_span(epoch, out["session"]["duration_s"], f"{source}: [session].epoch_utc",
                   out["session"]["epoch_utc"])
    return Scenario(
        session=Session(**out["session"]), stations=tuple(stations),
        target=Target(**out["target"]), link=Link(**out["link"]), tones=tuple(tones),
        receiver=Receiver(**rx), noise=Noise(**out["noise"]), clock=Clock(**out["clock"]),
        propagation=Propagation(**out["propagation"]), faults=FaultTable(**out["faults"]),
        source=source, epoch=epoch,
    )


def _check_file_names(stations, tones, source: str) -> None:
    """Refuse two outputs on one file name: the recordings are ``SESSION_ID_TONE``, the
    stimuli ``SESSION_ID_stimulus``, so the ids, and the ``ID_TONE`` stems, must differ,
    compared ignoring case (as some file systems compare names: station ``A`` tone ``t_1``
    and station ``A_t`` tone ``1`` would share ``A_t_1``)."""
    ids = [s.id for s in stations]
    if len({i.casefold() for i in ids}) != len(ids):
        raise ScenarioError(f"{source}: [[stations]].id = {ids[0]!r} and {ids[1]!r}: the same "
                            "file names ignoring case; accepted: ids that differ other than "
                            "in case")
    seen: dict[str, tuple[str, str]] = {}
    for st in ids:
        for t in tones:
            stem = f"{st}_{t.name}".casefold()
            if stem in seen:
                (a, b) = seen[stem]
                raise ScenarioError(
                    f"{source}: [[stations]].id / [[tones]].name: station {a!r} tone {b!r} and "
                    f"station {st!r} tone {t.name!r} give the same file names ({st}_{t.name}, "
                    "ignoring case); accepted: ids and tone names whose ID_TONE differ")
            seen[stem] = (st, t.name)


def _check_faults(fl: dict, stations, tones, rx: dict, source: str) -> None:
    """Cross-field checks of ``[faults]``: the names it uses exist; the firmware-only faults
    need the firmware receiver; a missing channel leaves two to correlate."""
    ids = [s.id for s in stations]
    names = [t.name for t in tones]
    for key, accepted in (("station", ids), ("rfi_tone", names), ("missing_channel", names)):
        if fl[key] and fl[key] not in accepted:
            raise ScenarioError(f"{source}: [faults].{key} = {fl[key]!r}: unknown; accepted: "
                                + ", ".join(repr(a) for a in accepted) + " (or '')")
    if rx["model"] != "firmware":
        for key in ("frame_drop_probability", "frame_corrupt_probability", "agc_misgain_db"):
            if fl[key]:
                raise ScenarioError(f"{source}: [faults].{key} = {fl[key]!r}: frames and the "
                                    "ADC exist in the firmware receiver only; accepted: 0 with "
                                    "[receiver].model = 'fast'")
    if fl["missing_channel"] and len(tones) < 3:
        raise ScenarioError(f"{source}: [faults].missing_channel = {fl['missing_channel']!r}: "
                            f"{len(tones)} tones leave fewer than 2 to correlate; accepted: a "
                            "tone plan of 3 or more")
