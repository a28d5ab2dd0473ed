"""The ``rings`` SigMF extension namespace, as data.

This table is the single definition of the namespace: the writer fills it, the reader checks
it, and ``rings.sigmf-ext.md`` documents it (a test checks that the document lists every
field).  All fields live in the ``global`` object.  Times ``*_s`` are seconds from
``rings:time.epoch_utc``; positions are ECI metres (see :mod:`rings_payload.geometry.timebase`).

The fields' values are checked here too, in one place (:func:`check_global`,
:func:`check_stimulus`): types, shapes (a table's rows one per time, three components
each), finiteness, ranges and order (times strictly increasing), so that the code reading a
checked field needs no more than ``float()`` and indexing, and a malformed file is one line
naming the field, its value and what is accepted, never a traceback further on.

Size: over 300 code lines because the value checks of every field of the namespace live
here beside the table that defines them (the issue's rule: check types in one place).
"""

from __future__ import annotations

import math

from rings_payload.errors import RingsError
from rings_payload.geometry.timebase import parse_utc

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
     "latched words latch with frac_bits, counter_at_t0, t0_s, counter_rate_hz), "
     "light_time ('relativistic': the ground applies its consensus model; 'newtonian': "
     "an emulated vacuum, geocentric world; absent: newtonian, as files from before it)"),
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
        is a double), an object lacking one of its :data:`OBJECT_KEYS`, or a value that
        fails its check (at most one problem per field: the first; ``"{where}: {field} =
        {value}: {why}; accepted: {what}"``).  Optional fields that are absent are not
        problems; fields not in the table are not looked at.
    """
    return _check_fields(glob, where, [(k, t, r) for k, t, r, _ in GLOBAL_FIELDS])


#: a stimulus file's fields (``rings stimulus``; rings.sigmf-ext.md, "Stimulus files"):
#: (key, JSON type, required)
STIMULUS_FIELDS = (
    ("rings:session", "string", True), ("rings:station_id", "string", True),
    ("rings:station_index", "integer", True), ("rings:time", "object", True),
    ("rings:ephemeris", "object", False), ("rings:target_apriori", "object", False),
    ("rings:stimulus", "object", True),
)


def check_stimulus(glob: dict, where: str) -> list[str]:
    """Problems with the ``rings`` fields of a stimulus file's global object.

    Parameters
    ----------
    glob : dict
        The stimulus' SigMF ``global`` object.
    where : str
        What the messages name as the place.

    Returns
    -------
    list of str
        As :func:`check_global`, for :data:`STIMULUS_FIELDS` (``rings:stimulus`` with its
        :data:`STIMULUS_KEYS`).
    """
    return _check_fields(glob, where, STIMULUS_FIELDS)


def _check_fields(glob: dict, where: str, fields) -> list[str]:
    """:func:`check_global` over ``fields``, ``(key, JSON type, required)`` each."""
    problems = []
    for key, typ, required in fields:
        if key not in glob:
            if required:
                problems.append(f"{where}: global {key!r} missing "
                                "(required by the rings extension)")
            continue
        v = glob[key]
        if isinstance(v, bool) or not isinstance(v, _JSON_TYPES[typ]):
            problems.append(f"{where}: global {key!r} = {str(v)[:40]!r} is not a JSON {typ}")
            continue
        subs = STIMULUS_KEYS if key == "rings:stimulus" else OBJECT_KEYS.get(key, ())
        missing = [sub for sub in subs if sub not in v]
        for sub in missing:
            problems.append(f"{where}: global {key!r} lacks {sub!r}")
        if missing:
            continue
        try:
            _VALUES[key](v, key)
        except _Bad as e:
            problems.append(f"{where}: {e}")
    return problems


# ----------------------------------------------------------------------------- values
# Each ``_check_*`` takes a field's value (already of its JSON type, with its OBJECT_KEYS)
# and its name, and raises _Bad with the first problem: the readers then need no more than
# ``float(...)``, ``int(...)`` and indexing to use it.
class _Bad(Exception):
    """One problem with a value: ``str(e)`` is ``"{field} = {value}: {why}; accepted: ..."``."""


def _show(v) -> str:
    """``v`` as a message shows it: ``repr``, cut to 40 characters."""
    s = repr(v)
    return s if len(s) <= 40 else s[:37] + "..."


def _bad(name: str, v, why: str, accepted: str) -> _Bad:
    """The problem ``"{name} = {v}: {why}; accepted: {accepted}"``."""
    return _Bad(f"{name} = {_show(v)}: {why}; accepted: {accepted}")


def _number(v, name: str, lo: float = -math.inf, hi: float = math.inf,
            lo_open: bool = False) -> float:
    """``v`` as a finite float in ``[lo, hi]`` (``(lo, hi]`` if ``lo_open``)."""
    accepted = (f"a number {'>' if lo_open else '>='} {lo:g}" if math.isfinite(lo)
                else "a finite number")
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise _bad(name, v, "not a number", accepted)
    try:
        x = float(v)
    except OverflowError as e:
        raise _bad(name, v, "too large", accepted) from e
    if not math.isfinite(x) or x < lo or (lo_open and x == lo) or x > hi:
        raise _bad(name, v, "out of range", accepted + (f" and <= {hi:g}" if hi < math.inf
                                                         else ""))
    return x


def _integer(v, name: str, lo: int, hi: int) -> int:
    """``v`` as an int in ``[lo, hi]`` (a JSON integer; an integral float is not one)."""
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        accepted = f"an integer >= {lo}" if hi >= _I64 else f"an integer from {lo} to {hi}"
        integral = isinstance(v, int) and not isinstance(v, bool)
        raise _bad(name, v, "out of range" if integral else "not an integer", accepted)
    return v


def _text(v, name: str) -> str:
    """``v``, a non-empty string."""
    if not isinstance(v, str) or not v:
        raise _bad(name, v, "not a non-empty string", "a name (a non-empty string)")
    return v


def _list(v, name: str, min_len: int = 0) -> list:
    """``v``, a list of at least ``min_len`` items."""
    if not isinstance(v, list):
        raise _bad(name, v, "not a list", f"a list of at least {min_len} items")
    if len(v) < min_len:
        raise _Bad(f"{name}: {len(v)} items; accepted: at least {min_len}")
    return v


def _numbers(v, name: str, n: int | None = None, increasing: bool = False,
             min_len: int = 0) -> list:
    """``v``, a list of finite numbers (``n`` of them, strictly increasing if asked)."""
    _list(v, name, min_len)
    if n is not None and len(v) != n:
        raise _Bad(f"{name}: {len(v)} values for {n} times in t_s; accepted: one per time")
    for i, x in enumerate(v):
        _number(x, f"{name}[{i}]")
        if increasing and i and not x > v[i - 1]:
            raise _bad(f"{name}[{i}]", x, f"not after {name}[{i - 1}] = {_show(v[i - 1])}",
                       "strictly increasing times")
    return v


def _integers(v, name: str, n: int, lo: int, hi: int, per: str = "time in t_s") -> list:
    """``v``, a list of ``n`` integers in ``[lo, hi]``, one per ``per``."""
    _list(v, name)
    if len(v) != n:
        raise _Bad(f"{name}: {len(v)} values for {n}; accepted: one per {per}")
    for i, x in enumerate(v):
        _integer(x, f"{name}[{i}]", lo, hi)
    return v


def _vectors(v, name: str, n: int) -> None:
    """``v``, ``n`` rows of 3 finite numbers."""
    _list(v, name)
    if len(v) != n:
        raise _Bad(f"{name}: {len(v)} rows for {n} times in t_s; accepted: one [x, y, z] "
                   "per time")
    for i, row in enumerate(v):
        if not isinstance(row, list) or len(row) != 3:
            raise _bad(f"{name}[{i}]", row, "not 3 components", "[x, y, z], 3 numbers")
        for c, x in enumerate(row):
            _number(x, f"{name}[{i}][{c}]")


def _optional(d: dict, key: str, name: str, fn, *args) -> None:
    """``fn(d[key], name.key, *args)`` where ``key`` is present and not null."""
    if d.get(key) is not None:
        fn(d[key], f"{name}.{key}", *args)


def _check_table(v: dict, name: str) -> None:
    """``rings:ephemeris`` or ``rings:target_apriori``: a table of positions and velocities."""
    _text(v["frame"], f"{name}.frame")
    t = _numbers(v["t_s"], f"{name}.t_s", increasing=True)
    if len(t) < 2:
        raise _bad(f"{name}.t_s", t, f"{len(t)} times", "at least 2 increasing times")
    _vectors(v["pos_m"], f"{name}.pos_m", len(t))
    _vectors(v["vel_m_per_s"], f"{name}.vel_m_per_s", len(t))
    for key in ("sigma_m", "direction_sigma_rad", "range_sigma_m"):
        _optional(v, key, name, _number, 0.0)


_U64 = (1 << 64) - 1
_I64 = (1 << 63) - 1


def _check_pps(p, name: str) -> None:
    """``rings:time.gnss_1pps``: the comparisons' times and either offsets or latches."""
    if p is None:
        return
    if not isinstance(p, dict):
        raise _bad(name, p, "not an object", "an object (class, sigma_s, t_s, ...) or null")
    _optional(p, "class", name, _text)
    _optional(p, "sigma_s", name, _number, 0.0)
    t = _numbers(p.get("t_s", []), f"{name}.t_s", increasing=True)
    if "latch" in p:
        _integers(p["latch"], f"{name}.latch", len(t), 0, (1 << 96) - 1)  # Q64.F, F <= 32
        _integer(p.get("frac_bits"), f"{name}.frac_bits", 0, 32)
        _integer(p.get("counter_at_t0"), f"{name}.counter_at_t0", 0, _U64)
        _number(p.get("t0_s"), f"{name}.t0_s")
        _number(p.get("counter_rate_hz"), f"{name}.counter_rate_hz", 0.0, lo_open=True)
    elif "offset_s" in p:
        _numbers(p["offset_s"], f"{name}.offset_s", n=len(t))
    elif t:
        raise _Bad(f"{name}: {len(t)} times but neither offset_s nor latch; accepted: one "
                   "of them, one value per time")


def _check_time(v: dict, name: str) -> None:
    """``rings:time``: the epoch (a UTC timestamp), start_s, the clock, the 1PPS."""
    try:
        parse_utc(v["epoch_utc"], f"{name}.epoch_utc")
    except RingsError as e:
        raise _Bad(str(e)) from e
    _number(v["start_s"], f"{name}.start_s")
    _text(v["clock"], f"{name}.clock")
    _check_pps(v.get("gnss_1pps"), f"{name}.gnss_1pps")


def _check_receiver(v: dict, name: str) -> None:
    """``rings:receiver``: rates, decimation and word widths."""
    _text(v["model"], f"{name}.model")
    _number(v["input_rate_hz"], f"{name}.input_rate_hz", 0.0, lo_open=True)
    _integer(v["decimation"], f"{name}.decimation", 1, _I64)
    _integer(v["output_bits"], f"{name}.output_bits", 1, 64)
    _optional(v, "noise_variance_ratio", name, _number, 0.0, math.inf, True)
    _optional(v, "scale_counts_per_unit", name, _number, 0.0, math.inf, True)
    if v.get("counters") is not None and not isinstance(v["counters"], dict):
        raise _bad(f"{name}.counters", v["counters"], "not an object", "an object of counts")


def _check_nco(v: dict, name: str) -> None:
    """``rings:nco``: the firmware's FTW schedule or the fast receiver's quadratic."""
    _text(v["model"], f"{name}.model")
    if v["model"] == "integer":
        bits = _integer(v.get("acc_bits"), f"{name}.acc_bits", 1, 63)
        _integer(v.get("lut_addr_bits"), f"{name}.lut_addr_bits", 1, bits)
        _integer(v.get("lut_amp_bits"), f"{name}.lut_amp_bits", 1, 32)
        _integer(v.get("update_samples"), f"{name}.update_samples", 1, _I64)
        _integer(v.get("interval_samples"), f"{name}.interval_samples", 1, _I64)
        _integer(v.get("acc0"), f"{name}.acc0", -_I64, _I64)
        f0 = _list(v.get("f0_ftw"), f"{name}.f0_ftw", 1)
        _integers(f0, f"{name}.f0_ftw", len(f0), -_I64, _I64)
        _integers(v.get("f1_ftw"), f"{name}.f1_ftw", len(f0), -_I64, _I64, "f0_ftw")
        _number(v.get("adc_rate_hz"), f"{name}.adc_rate_hz", 0.0, lo_open=True)
        for key in ("t_adc0_s", "if_hz"):
            _number(v.get(key), f"{name}.{key}")
        return
    _number(v.get("t0_s"), f"{name}.t0_s")
    _number(v.get("update_s"), f"{name}.update_s", 0.0, lo_open=True)
    p0 = _numbers(v.get("p0_cycles"), f"{name}.p0_cycles", min_len=1)
    for key in ("p1_hz", "p2_hz_per_s"):
        v_k = _numbers(v.get(key), f"{name}.{key}")
        if len(v_k) != len(p0):
            raise _Bad(f"{name}.{key}: {len(v_k)} values for {len(p0)} segments in p0_cycles; "
                       "accepted: one per segment")


def _check_signal(v: dict, name: str) -> None:
    """``rings:signal``: its kind, and the numbers of that kind."""
    kinds = ("carrier", "pm-bpsk", "noise")
    if v["kind"] not in kinds:
        raise _bad(f"{name}.kind", v["kind"], "unknown", ", ".join(kinds))
    for key in ("mod_index_rad", "symbol_rate_hz", "bandwidth_hz"):
        _optional(v, key, name, _number, 0.0)


def _check_stimulus(v: dict, name: str) -> None:
    """``rings:stimulus``: the LO, the rates and the tones a player needs."""
    _number(v["lo_freq_hz"], f"{name}.lo_freq_hz")
    _number(v["adc_rate_hz"], f"{name}.adc_rate_hz", 0.0, lo_open=True)
    _integer(v["decimation"], f"{name}.decimation", 1, _I64)
    _integer(v["samples"], f"{name}.samples", 0, _I64)
    tones = _list(v["tones"], f"{name}.tones", 1)
    for i, tone in enumerate(tones):
        where = f"{name}.tones[{i}]"
        if not isinstance(tone, dict):
            raise _bad(where, tone, "not an object", "{name, freq_hz, if_hz, ...}")
        _text(tone.get("name"), f"{where}.name")
        _number(tone.get("freq_hz"), f"{where}.freq_hz", 0.0, lo_open=True)
        _number(tone.get("if_hz"), f"{where}.if_hz")


_VALUES = {
    "rings:session": _text,
    "rings:station_id": _text,
    "rings:station_index": lambda v, name: _integer(v, name, 0, 1),
    "rings:tone_name": _text,
    "rings:tone_index": lambda v, name: _integer(v, name, 0, _I64),
    "rings:sky_freq_hz": lambda v, name: _number(v, name, 0.0, lo_open=True),
    "rings:signal": _check_signal,
    "rings:time": _check_time,
    "rings:receiver": _check_receiver,
    "rings:nco": _check_nco,
    "rings:ephemeris": _check_table,
    "rings:target_apriori": _check_table,
    "rings:stimulus": _check_stimulus,
}
