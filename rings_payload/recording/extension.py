"""The ``rings`` SigMF extension namespace, as data.

This table is the single definition of the namespace: the writer fills it, the reader checks
it, and ``rings.sigmf-ext.md`` documents it (a test checks that the document lists every
field).  All fields live in the ``global`` object.  Times ``*_s`` are seconds from
``rings:time.epoch_utc``; positions are ECI metres (see :mod:`rings_payload.geometry.timebase`).
"""

from __future__ import annotations

NAME = "rings"
VERSION = "0.2.0"
#: the versions the reader takes (0.1.0 files hold a superset of what 0.2.0 requires)
READ_VERSIONS = ("0.1.0", "0.2.0")
DECLARATION = {"name": NAME, "version": VERSION, "optional": False}

#: (key, JSON type, required, description)
GLOBAL_FIELDS: tuple[tuple[str, str, bool, str], ...] = (
    ("rings:session", "string", True, "session name shared by every recording of a collection"),
    ("rings:station_id", "string", True, "the GEO satellite that made this recording"),
    ("rings:station_index", "integer", True, "0 for the reference station, 1 for the other"),
    ("rings:tone_name", "string", True, "name of the tone this channel records"),
    ("rings:tone_index", "integer", True, "index of the tone in the tone plan"),
    ("rings:sky_freq_hz", "double", True,
     "nominal sky frequency of the tone; the channel is centred on it (also core:frequency)"),
    ("rings:signal", "object", False,
     "what the channel holds: kind 'carrier', 'pm-bpsk' (telemetry on the carrier: "
     "mod_index_rad, symbol_rate_hz) or 'noise' (a quasar-like source: bandwidth_hz, lines; "
     "correlated in FX mode only); absent: a carrier"),
    ("rings:time", "object", True,
     "epoch_utc (session epoch, ns digits), start_s (station time of global index 0, the "
     "stream's first sample: sample g of the stream is at start_s + g/core:sample_rate), "
     "clock (the onboard clock type), gnss_1pps (the 1PPS comparisons at GNSS seconds t_s, "
     "with sigma_s and class: offset_s directly (fast receiver) or the timestamp unit's "
     "latched words latch with frac_bits, counter_at_t0, t0_s, counter_rate_hz)"),
    ("rings:receiver", "object", True,
     "receiver model ('firmware' or 'fast'), input_rate_hz, decimation, output_bits, "
     "scale_counts_per_unit, agc_rms_fraction, noise_variance_ratio, sample_time_convention, "
     "counters; the firmware adds lo_freq_hz, if_hz, gains and its full configuration"),
    ("rings:nco", "object", True,
     "the NCO phase the receiver applied, exact, so the ground can remove it: model "
     "'integer' (firmware: the FTW schedule f0_ftw, f1_ftw per interval_samples, acc0, "
     "acc_bits, lut_addr_bits, lut_amp_bits, update_samples, adc_rate_hz, t_adc0_s, if_hz) "
     "or the fast receiver's quadratic (t0_s, update_s, p0_cycles, p1_hz, p2_hz_per_s); "
     "convention"),
    ("rings:ephemeris", "object", False,
     "the ground's knowledge of this station's orbit (not the truth): frame, t_s, pos_m, "
     "vel_m_per_s, sigma_m (1-sigma 3-D error the ground assumes)"),
    ("rings:target_apriori", "object", False,
     "the ground's a-priori target trajectory at emission times: frame, t_s, pos_m, "
     "vel_m_per_s, direction_sigma_rad, range_sigma_m"),
)

OBJECT_KEYS = {
    "rings:signal": ("kind",),
    "rings:time": ("epoch_utc", "start_s", "clock"),
    "rings:receiver": ("model", "input_rate_hz", "decimation", "output_bits"),
    "rings:nco": ("model", "convention"),
    "rings:ephemeris": ("frame", "t_s", "pos_m", "vel_m_per_s"),
    "rings:target_apriori": ("frame", "t_s", "pos_m", "vel_m_per_s"),
}

#: the keys of a stimulus file's ``rings:stimulus`` (``rings stimulus``; see
#: rings.sigmf-ext.md, "Stimulus files") that a player needs
STIMULUS_KEYS = ("lo_freq_hz", "adc_rate_hz", "decimation", "samples", "scale_per_unit",
                 "full_scale", "rms_per_component", "clipped_components", "tones")

_JSON_TYPES = {"string": str, "integer": int, "double": (int, float), "object": dict}


def check_global(glob: dict, where: str) -> list[str]:
    """Problems with the ``rings`` fields of a global object (empty list when valid).

    Parameters
    ----------
    glob : dict
        A recording's SigMF ``global`` object.
    where : str
        What the messages name as the place (the metadata file).

    Returns
    -------
    list of str
        One line per problem, in :data:`GLOBAL_FIELDS` order: a required field missing, a
        value not of its JSON type (a boolean is never an integer or a double; an integer
        is a double), or an object lacking one of its :data:`OBJECT_KEYS`.  Optional fields
        that are absent are not problems; fields not in the table are not looked at.
    """
    problems = []
    for key, typ, required, _ in GLOBAL_FIELDS:
        if key not in glob:
            if required:
                problems.append(f"{where}: global {key!r} missing "
                                "(required by the rings extension)")
            continue
        v = glob[key]
        if isinstance(v, bool) or not isinstance(v, _JSON_TYPES[typ]):
            problems.append(f"{where}: global {key!r} = {str(v)[:40]!r} is not a JSON {typ}")
            continue
        for sub in OBJECT_KEYS.get(key, ()):
            if sub not in v:
                problems.append(f"{where}: global {key!r} lacks {sub!r}")
    return problems
