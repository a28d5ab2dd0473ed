"""The Verilog parameters of a receiver configuration, generated from the model.

:func:`parameters` turns a :class:`~firmware_model.receiver.FirmwareConfig` into the
parameters of ``hdl/rings_channel.v``: every width comes from the model
(:meth:`FirmwareConfig.widths`, :meth:`CicConfig.register_widths`, :meth:`CicConfig.
pruned_bits`, the level table, :func:`firmware_model.nco.lut`), so the HDL holds no copy of
any of them.  Two choices are the RTL's own, derived here too: the MAC lanes of each
decimating filter (the fewest that finish one output before the next starts, at one ADC
sample per clock) and the depth of its circular buffer (``taps + decimation`` words, rounded
up to a power of two).  :func:`write_build` writes ``rings_params.vh`` (``localparam``
lines and the ``RINGS_PARAMS`` macro that passes them on) and the NCO's quarter-wave ROM
(``rings_nco_rom.vh``, the ``initial`` block that fills it) into a build folder.
"""

from __future__ import annotations

import math
from pathlib import Path

from firmware_model.formats import ceil_log2
from firmware_model.nco import lut
from firmware_model.receiver import FirmwareConfig
from firmware_model.requant import GAIN_FRAC_BITS
from firmware_model.rtl import RtlError

PARAMS_FILE = "rings_params.vh"
ROM_FILE = "rings_nco_rom.vh"
PRODUCT_BITS = 63  #: the requantiser's product f x G: at most 63 bits (datasheet, 6)
PIPELINE_CLOCKS = 1  #: clocks a MAC needs between two outputs beyond its tap walk


def lanes(taps: int, decimation: int, clocks_per_input: int) -> int:
    """MAC lanes of a decimating filter: the fewest ``P`` with ``ceil(taps / P)`` clocks of
    tap walk shorter than the ``decimation * clocks_per_input`` clocks between outputs.

    >>> lanes(31, 2, 32), lanes(31, 2, 8), lanes(11, 2, 4)
    (1, 3, 2)
    """
    budget = decimation * clocks_per_input - PIPELINE_CLOCKS
    if budget < 1:
        raise RtlError(f"a {taps}-tap filter decimating by {decimation} at one input per "
                       f"{clocks_per_input} clock(s) has no clock to compute in; accepted: "
                       "decimation x clocks per input >= 2")
    return math.ceil(taps / budget)


def _packed(values, bits: int = 8) -> tuple[int, int]:
    """``values`` packed little-end first into one integer of ``len(values) * bits`` bits."""
    word = 0
    for i, v in enumerate(values):
        if not 0 <= v < 1 << bits:
            raise RtlError(f"value {v} does not fit a {bits}-bit field of a packed parameter")
        word |= v << (bits * i)
    return word, bits * len(values)


def parameters(cfg: FirmwareConfig, sched_intervals: int) -> dict:
    """The ``rings_channel`` parameters of configuration ``cfg`` (module docstring).

    Parameters
    ----------
    cfg : FirmwareConfig
        The receiver.
    sched_intervals : int
        Schedule intervals the NCO's schedule memory holds (its depth, rounded up to a
        power of two; at least 2).

    Returns
    -------
    dict
        Name -> int, or ``(int, bits)`` for a packed vector; in the HDL's order.
    """
    w = cfg.widths()
    a, n, c, hb, f = cfg.adc, cfg.nco, cfg.cic, cfg.halfband, cfg.fir
    if n.lut_addr_bits < 3:
        raise RtlError(f"nco lut_addr_bits = {n.lut_addr_bits}; accepted by the reference "
                       "RTL: at least 3 (its quarter-wave ROM)")
    lev = w["levels"]
    table = [int(v) & ((1 << lev) - 1) for v in a.level_table]
    vlbi2 = _packed(table, lev) if a.mode == "vlbi2" else (0, 4 * lev)
    dropped = c.pruned_bits()
    shifts = [b - p for b, p in zip(dropped, (0, *dropped[:-1]), strict=True)]
    hb_lanes = [lanes(hb.taps, 2, c.ratio * 2 ** i) for i in range(hb.count)]
    hb_depth = [ceil_log2(hb.taps + 2)] * hb.count
    fir_in = c.ratio * 2 ** hb.count
    return {
        "ADC_BITS": a.bits, "ADC_OFFSET": int(a.encoding == "offset"),
        "ADC_VLBI2": int(a.mode == "vlbi2"), "LEVEL_BITS": lev, "VLBI2_TABLE": vlbi2,
        "ACC_BITS": n.acc_bits, "LUT_ADDR_BITS": n.lut_addr_bits,
        "LUT_AMP_BITS": n.lut_amp_bits, "UPDATE_SAMPLES": n.update_samples,
        "SCHED_ADDR_BITS": max(1, ceil_log2(max(2, sched_intervals))),
        "MIX_BITS": w["mixer"], "CIC_ORDER": c.order, "CIC_RATIO": c.ratio,
        "CIC_DELAY": c.delay, "CIC_REG_BITS": w["cic_registers"],
        "CIC_WIDTHS": (_packed(c.register_widths(w["mixer"]))[0], 128),
        "CIC_SHIFTS": (_packed(shifts)[0], 128), "CIC_OUT_SHIFT": c.growth_bits - dropped[-1],
        "HB_COUNT": hb.count, "HB_TAPS": hb.taps, "HB_COEF_BITS": hb.coef_bits,
        "HB_ACC_BITS": w.get("halfband_acc", 1),
        "HB_LANES": (_packed(hb_lanes)[0], 48), "HB_DEPTH_BITS": (_packed(hb_depth)[0], 48),
        "FIR_TAPS": f.taps, "FIR_DEC": f.decimation, "FIR_COEF_BITS": f.coef_bits,
        "FIR_ACC_BITS": w["fir_acc"], "FIR_OUT_BITS": w["fir_out"],
        "FIR_LANES": lanes(f.taps, f.decimation, fir_in),
        "FIR_DEPTH_BITS": ceil_log2(f.taps + f.decimation),
        "OUT_BITS": w["output"], "GAIN_BITS": PRODUCT_BITS - w["fir_out"],
        "GAIN_FRAC_BITS": GAIN_FRAC_BITS,
        "TS_FRAC_BITS": cfg.timestamp.frac_bits,
    }


def literal(v) -> str:
    """A parameter's value as a Verilog constant (a packed one sized, in hexadecimal)."""
    if isinstance(v, tuple):
        value, bits = v
        return f"{bits}'h{value:x}"
    return str(int(v))


def params_vh(params: dict, source: str) -> str:
    """``rings_params.vh``: one ``localparam`` per parameter (packed ones sized) and the
    macro ``RINGS_PARAMS`` (``.NAME(NAME), ...``) for an instantiation."""
    lines = [f"// generated by firmware_model.rtl.generate from {source}; do not edit"]
    for k, v in params.items():
        size = f"[{v[1] - 1}:0] " if isinstance(v, tuple) else ""
        lines.append(f"localparam {size}{k} = {literal(v)};")
    lines.append("`define RINGS_PARAMS " + ", ".join(f".{k}({k})" for k in params))
    return "\n".join(lines) + "\n"


def rom_vh(cfg: FirmwareConfig) -> str:
    """The quarter-wave ROM's contents, ``sin[0 .. 2^P/4]`` of :func:`firmware_model.nco.lut`
    (magnitudes, ``A - 1`` bits), as the ``initial`` block ``rings_nco.v`` includes."""
    sin = lut(cfg.nco)[1]
    q = (1 << cfg.nco.lut_addr_bits) // 4
    a = cfg.nco.lut_amp_bits - 1
    body = "".join(f"    rom[{k}] = {a}'h{int(v):x};\n" for k, v in enumerate(sin[: q + 1]))
    return ("// generated by firmware_model.rtl.generate (firmware_model.nco.lut); do not edit\n"
            f"initial begin\n{body}end\n")


def write_build(cfg: FirmwareConfig, build_dir: Path, sched_intervals: int,
                source: str) -> dict:
    """Write ``rings_params.vh`` and ``rings_nco_rom.vh`` for ``cfg`` into ``build_dir``;
    returns the parameters."""
    build_dir.mkdir(parents=True, exist_ok=True)
    (build_dir / ROM_FILE).write_text(rom_vh(cfg), encoding="ascii")
    params = parameters(cfg, sched_intervals)
    (build_dir / PARAMS_FILE).write_text(params_vh(params, source), encoding="ascii")
    return params


def gain_bits(cfg: FirmwareConfig) -> int:
    """Width of the gain word the reference RTL accepts (``Q.16``, unsigned)."""
    return PRODUCT_BITS - cfg.widths()["fir_out"]

