"""Scenarios: a TOML file, validated against a field table, in SI units with units in keys.

The accepted fields are *data* (:data:`FIELDS`): section, key, type, accepted range, default
and meaning.  The validator, ``rings scenario check`` and the docs all read this one table.
The embedded default (``data/default_scenario.toml``) is the paper's case: two GEO satellites
at 100 deg W and 80 deg E, a target at 0.7 AU (1e11 m), Ka band 32 GHz with a second tone
100 kHz away, the link-budget inputs of the paper's Table 1, a 120 s session at 1 kHz.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from firmware_model.adc import AdcConfig
from firmware_model.cic import CicConfig
from firmware_model.fir import FirConfig
from firmware_model.nco import NcoConfig
from firmware_model.receiver import OUTPUT_BITS, FirmwareConfig
from firmware_model.timestamp import TimestampConfig
from rings_payload.clocks.gnss import GNSS_CLASSES
from rings_payload.clocks.presets import PRESETS as CLOCK_PRESETS
from rings_payload.errors import ScenarioError
from rings_payload.geometry.timebase import parse_utc

INF = math.inf


@dataclass(frozen=True)
class Field:
    """One accepted scenario key: ``kind`` is 'float', 'int', 'str', 'bool' or 'choice'."""

    key: str
    kind: str
    default: Any
    lo: float = -INF
    hi: float = INF
    choices: tuple = ()
    doc: str = ""
    lo_open: bool = False

    def accepted(self) -> str:
        if self.kind == "choice":
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.kind in ("float", "int"):
            left = "(" if self.lo_open else "["
            lo = "-inf" if self.lo == -INF else f"{self.lo:g}"
            hi = "inf" if self.hi == INF else f"{self.hi:g}"
            return f"a{'n integer' if self.kind == 'int' else ' number'} in {left}{lo}, {hi}]"
        if self.kind == "bool":
            return "true or false"
        return "a string"


REQUIRED = object()

#: The field table.  Sections whose name ends in ``[]`` are TOML arrays of tables.
FIELDS: dict[str, tuple[Field, ...]] = {
    "session": (
        Field("name", "str", "rings-session", doc="name used for the collection file"),
        Field("epoch_utc", "str", REQUIRED, doc="UTC start of the recordings, '...Z'"),
        Field("duration_s", "float", 120.0, 0.0, 86400.0, lo_open=True, doc="session length"),
        Field("seed", "int", 0, 0, 2**63 - 1, doc="root of numpy.random.SeedSequence"),
    ),
    "stations[]": (
        Field("id", "str", REQUIRED, doc="station identifier, e.g. 'GEO-W'"),
        Field("longitude_deg", "float", REQUIRED, -180.0, 180.0, doc="east longitude at epoch"),
        Field("inclination_deg", "float", 0.0, 0.0, 10.0, doc="orbit inclination"),
        Field("radius_m", "float", 0.0, 0.0, 1e9,
              doc="orbit radius; 0 selects the geostationary radius including J2"),
        Field("od_error_m", "float", 0.0, 0.0, 1e4,
              doc="1-sigma 3-D position error of the ground's orbit knowledge"),
        Field("clock_offset_s", "float", 0.0, -1.0, 1.0, doc="clock time error at the epoch"),
        Field("clock_rate", "float", 0.0, -1e-6, 1e-6, doc="clock fractional frequency offset"),
        Field("clock_drift_per_s", "float", 0.0, -1e-9, 1e-9,
              doc="clock fractional frequency drift (aging) per second"),
    ),
    "target": (
        Field("kind", "choice", "fixed", choices=("fixed", "sel1"),
              doc="'fixed': fixed ECI direction and range; 'sel1': Sun-Earth L1"),
        Field("ra_deg", "float", 0.0, 0.0, 360.0, doc="right ascension (fixed target)"),
        Field("dec_deg", "float", 0.0, -90.0, 90.0, doc="declination (fixed target)"),
        Field("range_m", "float", 1.0e11, 1.0e6, 1.0e14, doc="geocentric range (fixed target)"),
        Field("frac_freq_offset", "float", 0.0, -1e-6, 1e-6,
              doc="spacecraft oscillator fractional frequency offset (unknown to the ground)"),
        Field("prior_direction_error_rad", "float", 0.0, 0.0, 1e-3,
              doc="error of the ground's a-priori target direction (random orientation)"),
        Field("prior_range_error_m", "float", 0.0, 0.0, 1e9,
              doc="error of the ground's a-priori target range"),
    ),
    "link": (
        Field("tx_power_w", "float", 20.0, 0.0, 1e5, lo_open=True, doc="spacecraft power"),
        Field("tx_gain_dbi", "float", 47.0, -10.0, 80.0, doc="spacecraft antenna gain"),
        Field("rx_gain_dbi", "float", 62.0, -10.0, 90.0, doc="GEO receive antenna gain"),
        Field("ambient_temp_k", "float", 290.0, 0.0, 1e4, doc="receiver ambient noise T_amb"),
        Field("sky_temp_k", "float", 2.7, 0.0, 1e4, doc="sky (CMB) temperature T_sky"),
        Field("noise_bandwidth_hz", "float", 1000.0, 0.0, 1e10, lo_open=True,
              doc="bandwidth of the link-budget noise power (paper: BW = 1 kHz)"),
        Field("snr_override_db", "float", math.nan, -60.0, 80.0,
              doc="if set, the per-sample SNR used instead of the link budget (reported)"),
    ),
    "tones[]": (
        Field("name", "str", REQUIRED, doc="tone name, used in file names"),
        Field("freq_hz", "float", REQUIRED, 1e6, 1e12, doc="sky frequency of the tone"),
        Field("power_fraction", "float", 1.0, 0.0, 1.0, lo_open=True,
              doc="fraction of the received power S in this tone (paper: 1)"),
        Field("modulation", "choice", "none", choices=("none", "pm-bpsk", "noise"),
              doc="'pm-bpsk': telemetry phase-modulated on this tone (NRZ, residual carrier); "
                  "'noise': a quasar-like noise source centred on freq_hz (FX mode only)"),
        Field("mod_index_rad", "float", 1.0, 0.0, 1.5707963267948966,
              doc="peak phase deviation of the telemetry (carrier keeps cos^2 of the power)"),
        Field("symbol_rate_hz", "float", 1e4, 1.0, 1e9, doc="telemetry symbol rate"),
        Field("noise_bandwidth_hz", "float", 2e4, 1.0, 1e9,
              doc="noise source: width of its flat band (at most fir_pass_fraction x "
                  "channel_rate_hz)"),
        Field("noise_lines", "int", 256, 8, 65536,
              doc="noise source: random-phase lines at random frequencies making it up"),
    ),
    "receiver": (
        Field("model", "choice", "firmware", choices=("firmware", "fast"),
              doc="'firmware': the bit-exact chain at the ADC rate (firmware_model/); "
                  "'fast': channel-rate synthesis with its statistics (Monte Carlo)"),
        Field("channel_rate_hz", "float", 1000.0, 1.0, 1e8, doc="complex output sample rate"),
        Field("decimation", "int", 4, 1, 4096,
              doc="fast model: input samples integrated per output sample"),
        Field("nco_update_s", "float", 1.0, 1e-3, 3600.0,
              doc="interval of the NCO's predict polynomials"),
        Field("output_datatype", "choice", "ci16_le", choices=("ci16_le", "ci8", "cf32_le"),
              doc="SigMF datatype of the recordings (cf32_le: fast model only)"),
        Field("agc_rms_fraction", "float", 0.25, 0.0, 1.0, lo_open=True,
              doc="output AGC: recorded RMS per component as a fraction of full scale"),
        Field("block_samples", "int", 4096, 16, 2**24,
              doc="output samples per processing block"),
        Field("adc_bits", "int", 8, 1, 16, doc="firmware: ADC bits per component"),
        Field("adc_mode", "choice", "uniform", choices=("uniform", "vlbi2"),
              doc="firmware: uniform mid-rise quantiser, or the optimal 2-bit VLBI one"),
        Field("adc_encoding", "choice", "twos", choices=("twos", "offset"),
              doc="firmware: ADC output word, two's complement or offset binary"),
        Field("adc_rms_fraction", "float", 0.25, 0.0, 1.0, lo_open=True,
              doc="firmware: input AGC, RMS per component as a fraction of ADC full scale"),
        Field("lo_freq_hz", "float", 0.0, 0.0, 1e12,
              doc="firmware: first LO frequency; 0: tuned to the tones' predicted centre"),
        Field("lo_step_hz", "float", 1000.0, 1e-3, 1e9,
              doc="firmware: synthesiser step the automatic LO tuning rounds to"),
        Field("nco_acc_bits", "int", 48, 16, 62, doc="firmware: NCO phase accumulator width"),
        Field("nco_lut_addr_bits", "int", 12, 2, 20, doc="firmware: NCO table address bits"),
        Field("nco_lut_amp_bits", "int", 14, 2, 18, doc="firmware: NCO table amplitude bits"),
        Field("nco_update_samples", "int", 256, 1, 2**24,
              doc="firmware: ADC samples between FTW updates"),
        Field("cic_order", "int", 4, 1, 8, doc="firmware: CIC order N"),
        Field("cic_ratio", "int", 64, 1, 65536, doc="firmware: CIC decimation R"),
        Field("cic_delay", "int", 1, 1, 2, doc="firmware: CIC differential delay M"),
        Field("fir_taps", "int", 63, 3, 1023, doc="firmware: compensation FIR length (odd)"),
        Field("fir_decimation", "int", 2, 1, 16, doc="firmware: FIR decimation"),
        Field("fir_coef_bits", "int", 16, 8, 24, doc="firmware: FIR coefficient width"),
        Field("fir_pass_fraction", "float", 0.8, 0.05, 0.95,
              doc="firmware: FIR passband edge as a fraction of the output Nyquist"),
        Field("timestamp_frac_bits", "int", 16, 0, 32,
              doc="firmware: TDC fraction bits of the 1PPS latch (0: bare sample counter)"),
        Field("frame_samples", "int", 250, 1, 2**20,
              doc="firmware: samples per frame (must divide the channel rate)"),
        Field("buffer_bytes", "int", 64 * 2**20, 1024, 2**40, doc="firmware: onboard buffer"),
        Field("downlink_bps", "float", 0.0, 0.0, 1e12,
              doc="firmware: downlink rate in bit/s; 0: unlimited"),
        Field("drop_policy", "choice", "drop-newest", choices=("drop-newest", "drop-oldest"),
              doc="firmware: which frames a full buffer drops"),
        Field("invalid_clip_fraction", "float", 0.2, 0.0, 1.0,
              doc="firmware: a frame whose ADC input clipped more than this fraction of its "
                  "components is sent flagged invalid"),
    ),
    "noise": (
        Field("thermal", "bool", True, doc="add thermal noise at the link budget's SNR"),
    ),
    "clock": (
        Field("preset", "choice", "ideal", choices=tuple(CLOCK_PRESETS),
              doc="onboard clock noise model (rings clock presets)"),
        Field("gnss", "choice", "carrier-phase", choices=tuple(GNSS_CLASSES),
              doc="GNSS 1PPS comparison class (timing noise of each comparison)"),
        Field("gnss_sigma_s", "float", math.nan, 0.0, 1e-3,
              doc="if set, the 1-sigma of each 1PPS comparison instead of the class value"),
        Field("pps_margin_s", "float", 900.0, 0.0, 86400.0,
              doc="1PPS comparisons recorded this long before and after the session"),
    ),
    "faults": (
        Field("seed", "int", 0, 0, 2**63 - 1, doc="root of the fault streams (frame losses)"),
        Field("station", "str", "", doc="station id the faults hit ('': the second station)"),
        Field("frame_drop_probability", "float", 0.0, 0.0, 1.0,
              doc="each downlinked frame is lost with this probability"),
        Field("frame_corrupt_probability", "float", 0.0, 0.0, 1.0,
              doc="each downlinked frame gets one flipped bit with this probability"),
        Field("clock_step_s", "float", 0.0, -1e-3, 1e-3, doc="clock phase (time) jump"),
        Field("clock_step_at_s", "float", 0.0, -86400.0, 86400.0, doc="when it happens"),
        Field("clock_freq_step", "float", 0.0, -1e-8, 1e-8,
              doc="clock fractional frequency jump"),
        Field("clock_freq_step_at_s", "float", 0.0, -86400.0, 86400.0, doc="when it happens"),
        Field("gnss_outage_start_s", "float", 0.0, -86400.0, 86400.0,
              doc="start of a GNSS outage (no 1PPS comparisons)"),
        Field("gnss_outage_s", "float", 0.0, 0.0, 86400.0, doc="its length (0: none)"),
        Field("agc_misgain_db", "float", 0.0, -40.0, 40.0,
              doc="the ADC's AGC gain off by this much (firmware receiver: clipping)"),
        Field("rfi_tone", "str", "", doc="tone name an interfering carrier sits near ('': none)"),
        Field("rfi_offset_hz", "float", 50.0, -1e6, 1e6, doc="its offset from that tone"),
        Field("rfi_power_db", "float", 0.0, -60.0, 60.0, doc="its power relative to the tone"),
        Field("missing_channel", "str", "",
              doc="tone name whose recording the faulty station does not deliver"),
    ),
}

_TABLE_SECTIONS = {"session", "target", "link", "receiver", "noise", "clock", "faults"}


def _check_value(f: Field, value: Any, where: str) -> Any:
    def bad(reason: str) -> ScenarioError:
        return ScenarioError(f"{where} = {value!r}: {reason}; accepted: {f.accepted()}")

    if f.kind == "bool":
        if not isinstance(value, bool):
            raise bad("not a boolean")
        return value
    if f.kind in ("str", "choice"):
        if not isinstance(value, str) or (not value and f.default != ""):
            raise bad("not a non-empty string")
        if f.kind == "choice" and value not in f.choices:
            raise bad("unknown value")
        return value
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise bad("not a number")
    if f.kind == "int":
        if not isinstance(value, int):
            raise bad("not an integer")
    else:
        value = float(value)
        if not math.isfinite(value):
            raise bad("not finite")
    if value < f.lo or value > f.hi or (f.lo_open and value == f.lo):
        raise bad("out of range")
    return value


def _check_table(section: str, fields: tuple[Field, ...], raw: Any, where: str) -> dict:
    if not isinstance(raw, dict):
        raise ScenarioError(f"{where}: expected a table, got {type(raw).__name__}")
    known = {f.key: f for f in fields}
    for key in raw:
        if key not in known:
            raise ScenarioError(
                f"{where}.{key}: unknown key; accepted keys: {', '.join(known)}"
            )
    out = {}
    for f in fields:
        if f.key in raw:
            out[f.key] = _check_value(f, raw[f.key], f"{where}.{f.key}")
        elif f.default is REQUIRED:
            raise ScenarioError(f"{where}.{f.key}: missing; required ({f.doc})")
        else:
            out[f.key] = f.default
    return out


@dataclass(frozen=True)
class Station:
    id: str
    longitude_deg: float
    inclination_deg: float
    radius_m: float
    od_error_m: float
    clock_offset_s: float = 0.0
    clock_rate: float = 0.0
    clock_drift_per_s: float = 0.0


@dataclass(frozen=True)
class Tone:
    name: str
    freq_hz: float
    power_fraction: float
    modulation: str = "none"
    mod_index_rad: float = 1.0
    symbol_rate_hz: float = 1e4
    noise_bandwidth_hz: float = 2e4
    noise_lines: int = 256


@dataclass(frozen=True)
class Scenario:
    """A validated scenario.  Build one with :func:`load`, :func:`loads` or :func:`default`."""

    session: dict
    stations: tuple[Station, ...]
    target: dict
    link: dict
    tones: tuple[Tone, ...]
    receiver: dict
    noise: dict
    clock: dict = field(default_factory=dict)
    faults: dict = field(default_factory=dict)
    source: str = field(default="<string>", compare=False)
    epoch: np.datetime64 = field(default=None, compare=False)

    @property
    def duration_s(self) -> float:
        return self.session["duration_s"]

    @property
    def seed(self) -> int:
        return self.session["seed"]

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
        def clean(d: dict) -> dict:
            return {k: v for k, v in d.items() if not (isinstance(v, float) and math.isnan(v))}

        return {
            "session": dict(self.session),
            "stations": [dict(vars(s)) for s in self.stations],
            "target": dict(self.target),
            "link": clean(self.link),
            "tones": [dict(vars(t)) for t in self.tones],
            "receiver": dict(self.receiver),
            "noise": dict(self.noise),
            "clock": clean(self.clock),
            "faults": dict(self.faults),
        }


def from_dict(raw: dict, source: str = "<dict>") -> Scenario:
    """Validate a parsed scenario mapping; errors name ``source`` and the key."""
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
    for sec in _TABLE_SECTIONS:
        out[sec] = _check_table(sec, FIELDS[sec], raw.get(sec, {}), f"{source}: [{sec}]")
    if "epoch_utc" not in (raw.get("session") or {}):
        raise ScenarioError(f"{source}: [session].epoch_utc: missing; required (UTC start '...Z')")
    epoch = parse_utc(out["session"]["epoch_utc"], f"{source}: [session].epoch_utc")

    stations = []
    for i, st in enumerate(raw.get("stations", [])):
        d = _check_table("stations", FIELDS["stations[]"], st, f"{source}: [[stations]][{i}]")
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
        d = _check_table("tones", FIELDS["tones[]"], tn, f"{source}: [[tones]][{i}]")
        tones.append(Tone(**d))
    if len(tones) < 2:
        raise ScenarioError(
            f"{source}: [[tones]]: {len(tones)} given; accepted: at least 2 tones "
            "(a group delay needs a frequency separation)"
        )
    freqs = [t.freq_hz for t in tones]
    if len(set(freqs)) != len(freqs) or len({t.name for t in tones}) != len(tones):
        raise ScenarioError(f"{source}: [[tones]]: tone names and freq_hz must be unique")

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
        _check_firmware(rx, source)
    if rx["nco_update_s"] * input_rate < 1:
        raise ScenarioError(
            f"{source}: [receiver].nco_update_s = {rx['nco_update_s']!r}: shorter than one input "
            f"sample (1/{input_rate:g} s); accepted: >= one input sample"
        )
    return Scenario(
        session=out["session"], stations=tuple(stations), target=out["target"], link=out["link"],
        tones=tuple(tones), receiver=rx, noise=out["noise"], clock=out["clock"],
        faults=_check_faults(out["faults"], stations, tones, rx, source), source=source,
        epoch=epoch,
    )


def _check_faults(fl: dict, stations, tones, rx: dict, source: str) -> dict:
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
    return fl


def firmware_config(rx: dict) -> FirmwareConfig:
    """The firmware configuration a scenario's ``[receiver]`` table describes."""
    return FirmwareConfig(
        adc=AdcConfig(rx["adc_bits"], rx["adc_encoding"], rx["adc_mode"], rx["adc_rms_fraction"]),
        nco=NcoConfig(rx["nco_acc_bits"], rx["nco_lut_addr_bits"], rx["nco_lut_amp_bits"],
                      rx["nco_update_samples"]),
        cic=CicConfig(rx["cic_order"], rx["cic_ratio"], rx["cic_delay"]),
        fir=FirConfig(rx["fir_taps"], rx["fir_decimation"], rx["fir_coef_bits"],
                      rx["fir_pass_fraction"]),
        output_bits=OUTPUT_BITS.get(rx["output_datatype"], 16),
        output_rms_fraction=rx["agc_rms_fraction"],
        timestamp=TimestampConfig(rx["timestamp_frac_bits"]),
    )


def _check_firmware(rx: dict, source: str) -> None:
    """Cross-field checks of the firmware receiver (one-line errors naming the field)."""
    def bad(key, why):
        return ScenarioError(f"{source}: [receiver].{key} = {rx[key]!r}: {why}")

    if rx["output_datatype"] == "cf32_le":
        raise bad("output_datatype", "the firmware receiver records integers; accepted: "
                  "ci16_le, ci8 (or model = 'fast')")
    if rx["fir_taps"] % 2 == 0:
        raise bad("fir_taps", "accepted: an odd number (linear-phase FIR)")
    if rx["adc_mode"] == "vlbi2" and rx["adc_bits"] != 2:
        raise bad("adc_bits", "adc_mode = 'vlbi2' is a 2-bit quantiser; accepted: 2")
    try:
        cfg = firmware_config(rx)
    except ValueError as e:
        raise ScenarioError(f"{source}: [receiver]: {e}") from e
    adc_rate = rx["channel_rate_hz"] * cfg.decimation
    upd = rx["nco_update_s"] * adc_rate
    if abs(upd - round(upd)) > 1e-6 or round(upd) % rx["nco_update_samples"]:
        raise bad("nco_update_s", f"is {upd:g} ADC samples at {adc_rate:g} Hz; accepted: a "
                  f"multiple of nco_update_samples = {rx['nco_update_samples']}")
    fps = rx["channel_rate_hz"] / rx["frame_samples"]
    if fps != int(fps):
        raise bad("frame_samples", f"does not divide channel_rate_hz = "
                  f"{rx['channel_rate_hz']:g}; accepted: a divisor (whole frames per second)")


def loads(text: str, source: str = "<string>") -> Scenario:
    """Parse and validate scenario TOML text."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"{source}: not valid TOML: {e}") from e
    return from_dict(raw, source)


def load(path: str | Path) -> Scenario:
    """Read and validate a scenario file (the file is only read, never modified)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError as e:
        raise ScenarioError(f"{p}: no such scenario file") from e
    except (OSError, UnicodeDecodeError) as e:
        raise ScenarioError(f"{p}: cannot read scenario file: {e}") from e
    return loads(text, str(p))


def default_text() -> str:
    """The embedded default scenario, as TOML text (what ``rings scenario default`` prints)."""
    return resources.files("rings_payload").joinpath("data/default_scenario.toml").read_text(
        encoding="utf-8"
    )


def default() -> Scenario:
    """The embedded default scenario (the paper's case)."""
    return loads(default_text(), "<default scenario>")
