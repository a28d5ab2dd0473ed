"""The scenario's field table: every accepted key as data, and the checks that read it.

Each :class:`Field` names a key, its kind, its default (or :data:`REQUIRED`), its accepted
range or choices, and its meaning.  The validator (:func:`check_table`), the typed sections
(:mod:`.sections`), ``rings scenario check`` and the generated reference (docs/scenario.md)
all read this one table.  Sections whose name ends in ``[]`` are TOML arrays of tables.
Every value is SI, with its unit in the key.

The ``[receiver]`` keys that set a firmware parameter are not declared here: they are made
(:func:`firmware_fields`) from the parameter's declaration in ``firmware_model``
(:mod:`firmware_model.params`), so the scenario accepts exactly what the firmware's
configuration accepts.
"""

from __future__ import annotations

import math

from firmware_model.params import Param, walk
from firmware_model.receiver import FirmwareConfig
from rings_payload.clocks.gnss import GNSS_CLASSES
from rings_payload.clocks.presets import PRESETS as CLOCK_PRESETS
from rings_payload.util.fieldtable import REQUIRED, Field

_KINDS = {int: "int", float: "float", str: "str"}


def firmware_field(p: Param) -> Field:
    """The scenario field of a firmware parameter: its key, type, default, legal range or
    choices, and meaning (``"firmware: "`` + its doc unless it declares a
    ``scenario_doc``)."""
    return Field(p.key, "choice" if p.choices else _KINDS[p.kind], p.default, p.lo, p.hi,
                 p.choices, p.scenario_doc or f"firmware: {p.doc}", p.lo_open)


#: scenario key -> the firmware parameter it sets (the keys whose value is the parameter's)
FIRMWARE_PARAMS: dict[str, Param] = {
    p.key: p for _, p in walk(FirmwareConfig) if p.key is not None and p.key_map is None}


def firmware_fields(*keys: str) -> tuple[Field, ...]:
    """The scenario fields of the firmware parameters set by ``keys``, in that order."""
    return tuple(firmware_field(FIRMWARE_PARAMS[k]) for k in keys)


#: The field table.  Sections whose name ends in ``[]`` are TOML arrays of tables.
FIELDS: dict[str, tuple[Field, ...]] = {
    "session": (
        Field("name", "name", "rings-session",
              doc="session name, the first part of every output file name"),
        Field("epoch_utc", "str", REQUIRED, doc="UTC start of the recordings, '...Z'"),
        Field("duration_s", "float", 120.0, 0.0, 86400.0, lo_open=True, doc="session length"),
        Field("seed", "int", 0, 0, 2**63 - 1, doc="root of numpy.random.SeedSequence"),
    ),
    "stations[]": (
        Field("id", "name", REQUIRED,
              doc="station identifier, e.g. 'GEO-W' (used in file names)"),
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
        Field("name", "name", REQUIRED, doc="tone name, used in file names"),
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
        *firmware_fields("agc_rms_fraction"),
        Field("block_samples", "int", 4096, 16, 2**24,
              doc="output samples per processing block"),
        *firmware_fields("adc_bits", "adc_mode", "adc_encoding", "adc_rms_fraction"),
        Field("lo_freq_hz", "float", 0.0, 0.0, 1e12,
              doc="firmware: first LO frequency; 0: tuned to the tones' predicted centre"),
        Field("lo_step_hz", "float", 1000.0, 1e-3, 1e9,
              doc="firmware: synthesiser step the automatic LO tuning rounds to"),
        *firmware_fields("nco_acc_bits", "nco_lut_addr_bits", "nco_lut_amp_bits",
                         "nco_update_samples", "cic_order", "cic_ratio", "cic_delay", "cic_prune",
                         "hb_count", "hb_taps", "hb_coef_bits",
                         "fir_taps", "fir_decimation", "fir_coef_bits", "fir_pass_fraction",
                         "timestamp_frac_bits"),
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
    "propagation": (
        Field("relativity", "bool", False,
              doc="truth: light time solved in the BCRS with TDB and the Shapiro delay of the "
                  "Sun, Earth, Moon and Jupiter (false: Newtonian, geocentric)"),
        Field("solar_plasma_scale", "float", 0.0, 0.0, 100.0,
              doc="truth: solar-wind electron density, times the Leblanc et al. (1998) "
                  "model (0: none)"),
        Field("ionosphere_vtec_tecu", "float", 0.0, 0.0, 300.0,
              doc="truth: vertical TEC of the Chapman-layer ionosphere (0: none)"),
        Field("ionosphere_hmax_m", "float", 350e3, 150e3, 1000e3,
              doc="height of the ionosphere's peak density"),
        Field("ionosphere_scale_height_m", "float", 60e3, 10e3, 300e3,
              doc="scale height H of the Chapman layer"),
        Field("plasmasphere_scale", "float", 0.0, 0.0, 100.0,
              doc="truth: plasmasphere and trough density, times the Sheeley et al. (2001) "
                  "model (0: none)"),
        Field("plasmapause_l", "float", 4.5, 2.0, 10.0,
              doc="plasmapause L-shell (dipole aligned with the spin axis)"),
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

