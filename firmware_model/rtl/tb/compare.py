"""The testbench's verdict on one channel: every stage's logged outputs against the vector.

The harness (``rings_tb.v``) logs ``<clock> <I> <Q>`` for every output a stage's valid marks
(``out_<stage>.txt``), the clock of ADC sample 0 (``out_input.txt``), the 1PPS latches and
the saturation counters.  :func:`channel` compares, per stage in the order of operations:

* the values, bit for bit from the stage's first sample: the first difference is reported as
  ``stage fir: MISMATCH at sample 123: expected (I, Q) = (..), got (..)``;
* the count: a stage whose valid never rose, one that stopped early (a stall) and one that
  produced more than the vector holds are each said in words;
* the latency: output ``k`` of a stage that decimates by ``D`` is complete with ADC sample
  ``n_k = (k + 1) D - 1``; it must appear at most ``max_latency_clocks`` clocks later (the
  allowance the datasheet states), and the measured range is reported.

Then the saturation counters against ``config.json``'s ``counters`` and the 1PPS latches
against :func:`firmware_model.timestamp.latch`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from firmware_model.rtl.vector import Channel, Vector
from firmware_model.timestamp import TimestampConfig, latch

VALID_PORT = {"levels": "levels_valid", "lo": "lo_valid", "mixer": "mixer_valid",
              "cic": "cic_valid", "fir": "fir_valid", "requant": "requant_valid"}


def valid_port(stage: str) -> str:
    """The DUT port that marks ``stage``'s outputs (``hb_valid[i-1]`` for ``halfband<i>``)."""
    if stage.startswith("halfband"):
        return f"hb_valid[{int(stage.removeprefix('halfband')) - 1}]"
    return VALID_PORT[stage]


UNKNOWN = -(1 << 62)  #: a value the simulator printed as x or z (undriven, unknown)


def _int(token: str) -> int:
    try:
        return int(token)
    except ValueError:  # x, z, or digits mixed with them
        return UNKNOWN


def read_log(path: Path, columns: int = 3) -> np.ndarray:
    """A harness log as int64, shape ``(n, columns)`` (empty when the file is); an ``x`` or
    ``z`` value becomes :data:`UNKNOWN`."""
    text = path.read_text(encoding="ascii") if path.exists() else ""
    return np.array([_int(t) for t in text.split()], dtype=np.int64).reshape(-1, columns)


def _show(values) -> tuple:
    return tuple("x" if v == UNKNOWN else v for v in values)


def stage_verdict(stage: str, log: np.ndarray, want: np.ndarray, decimation: int,
                  in0: int, max_latency: int, clocks: int) -> dict:
    """One stage's comparison (module docstring); ``problem`` is None when it passes."""
    got, cycles = log[:, 1:], log[:, 0]
    m = min(len(got), len(want))
    diff = np.nonzero((got[:m] != want[:m]).any(axis=1))[0]
    lat = cycles[:m] - (in0 + (np.arange(m) + 1) * decimation - 1)
    out = {"stage": stage, "outputs": int(len(got)), "expected": int(len(want)),
           "mismatches": int(diff.size), "first_mismatch": None,
           "latency_clocks": [int(lat.min()), int(lat.max())] if m else None, "problem": None}
    if diff.size:
        k = int(diff[0])
        e, g = tuple(int(x) for x in want[k]), _show(int(x) for x in got[k])
        out["first_mismatch"] = {"sample": k, "expected": list(e), "got": list(g)}
        out["problem"] = (f"stage {stage}: MISMATCH at sample {k}: expected (I, Q) = {e}, "
                          f"got {g} ({diff.size} of {m} samples differ)")
    elif len(got) == 0 and len(want):
        out["problem"] = (f"stage {stage}: the DUT never raised {valid_port(stage)} in "
                          f"{clocks} clocks ({len(want)} outputs expected)")
    elif len(got) < len(want):
        out["problem"] = (f"stage {stage}: only {len(got)} of {len(want)} outputs within "
                          f"{max_latency} clocks of the last input (the DUT stalled after "
                          f"output {len(got) - 1})")
    elif len(got) > len(want):
        out["problem"] = (f"stage {stage}: {len(got)} outputs, the vector holds "
                          f"{len(want)} (valid raised too often)")
    elif m and lat.max() > max_latency:
        k = int(np.argmax(lat > max_latency))
        out["problem"] = (f"stage {stage}: output {k} appeared {int(lat[k])} clocks after "
                          f"its last input; allowed: {max_latency}")
    elif m and lat.min() < 0:
        k = int(np.argmin(lat))
        out["problem"] = (f"stage {stage}: output {k} appeared {-int(lat[k])} clocks before "
                          "its last input arrived (the harness and the DUT disagree on time)")
    return out


def _latches(v: Vector, work: Path, pps: list, counter_t0: int) -> dict:
    """The 1PPS latches against the model's (:func:`firmware_model.timestamp.latch`)."""
    f = v.config.timestamp.frac_bits
    want = latch(TimestampConfig(f, counter_t0), [t for _, _, t in pps], 0.0, v.adc_rate_hz)
    path = work / "out_latch.txt"
    rows = path.read_text(encoding="ascii").split("\n") if path.exists() else []
    got = [_int(r.split()[1]) for r in rows if r.strip()]
    out = {"expected": [str(w) for w in want], "got": [str(g) for g in got], "problem": None}
    if got != want:
        k = next((i for i, (a, b) in enumerate(zip(got, want, strict=False)) if a != b),
                 min(len(got), len(want)))
        out["problem"] = (f"stage latch: MISMATCH at 1PPS edge {k} of {len(want)}: expected "
                          f"{want[k] if k < len(want) else 'none'}, got "
                          f"{got[k] if k < len(got) else 'none'}")
    return out


def _counters(v: Vector, ch: Channel, work: Path) -> dict:
    path = work / "out_counters.txt"
    have = {}
    if path.exists():
        for row in path.read_text(encoding="ascii").splitlines():
            name, value = row.split()
            have[name] = None if _int(value) == UNKNOWN else int(value)
    keys = ["cic_saturated", *(["halfband_saturated"] if v.config.halfband.count else []),
            "fir_saturated", "requant_saturated"]
    want = {k: ch.counters[k] for k in keys if k in ch.counters}
    bad = [k for k in want if have.get(k) != want[k]]
    return {"expected": want, "got": have,
            "problem": (f"counters: {bad[0]} = {have.get(bad[0])}, expected {want[bad[0]]}"
                        if bad else None)}


def channel(v: Vector, ch: Channel, work: Path, job: dict) -> dict:
    """Compare channel ``ch``'s logs in ``work`` with the vector (module docstring).

    Returns
    -------
    dict
        ``channel``, ``stages`` (per stage: outputs, expected, mismatches, first_mismatch,
        latency_clocks, problem), ``counters``, ``latch`` and ``problems`` (the lines, in the
        order of operations; empty when everything matches).
    """
    in0_log = read_log(work / "out_input.txt", 1)
    in0 = int(in0_log[0, 0]) if in0_log.size else 0
    max_lat, clocks = job["max_latency_clocks"], v.n_samples + job["max_latency_clocks"]
    stages = []
    for s in ("levels", *v.channel_stages()):
        want = v.read(s, ch.prefix)
        stages.append(stage_verdict(s, read_log(work / f"out_{s}.txt"), want,
                                    v.stage_decimation(s), in0, max_lat, clocks))
    rep = {"channel": ch.index, "stages": stages, "counters": _counters(v, ch, work),
           "latch": _latches(v, work, job["pps"], job["counter_t0"])}
    rep["problems"] = [x["problem"] for x in [*stages, rep["counters"], rep["latch"]]
                       if x["problem"]]
    if len(v.channels) > 1:
        rep["problems"] = [f"channel {ch.index}: {p}" for p in rep["problems"]]
    return rep
