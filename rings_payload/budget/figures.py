"""The paper's figures, as printed, with where each appears; and the inputs the paper states
that a scenario does not hold.

These are the only numbers in the budget typed in from the paper.  Everything in the
*recomputed* column is computed from a scenario (whose default holds the paper's inputs)
and the stated inputs below, by the project's own code (:mod:`.recompute`).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Figure:
    """One figure of the paper (or a row the budget adds), as printed.

    Attributes
    ----------
    key : str
        Row key, ``group.name`` (e.g. ``"link.snr"``): what :func:`.recompute.recompute`
        and the report match on.
    term : str
        Human-readable description.
    unit : str
        Unit of ``paper`` and of the recomputed value (``"dB"``, ``"s"``, ``"rad"``, ...).
    paper : float or None
        The value as printed; None where the paper gives none.
    where : str
        Where it appears (section, table), or why it is not in the paper.
    """

    key: str
    term: str
    unit: str
    paper: float | None
    where: str


#: Inputs the paper states in its text that are not scenario fields.
STATED = {
    "baseline_m": 80_000e3,  # "an 80,000 km GEO-GEO baseline" (Sec. 4.4)
    "theta_small_rad": 1e-3,  # "for theta = 1 mrad" (Sec. 4.4)
    "od_ordinary_m": 10.0,  # "a 10-meter orbit determination error" (Sec. 4.4)
    "od_ordinary_range_m": (10.0, 100.0),  # "typically in the 10-100 meter range"
    "clock_span_s": 3600.0,  # "a drift of 3.6 nanoseconds over one hour" (Sec. 4.3.1)
    "cs_sigma_y": 1e-13,  # "Cesium ... 10^-13" (Sec. 4.3.3)
    "cs_residual_s": 30e-12,  # "residual errors ... around 30 ps" (Sec. 4.3.3)
    "clock_residual_s": 300e-12,  # "estimated at approximately 300 picoseconds" (Sec. 4.6)
    "snr_printed_db": 4.5,  # the SNR the paper derives and then uses (Sec. 4.1.4)
    "n_2min": 120_000,  # "120,000" samples (Sec. 4.1.5)
    "n_5min": 300_000,  # "300,000" samples
    "sampling_s": 1e-3,  # "a sampling interval of 1 millisecond"
    "ka_hz": 32e9,  # f_0 = 32 GHz throughout
    "snr_table_s": 30e-12,  # Table 2 spacecraft SNR (0.030 ns), for the implied tone span
}

#: Table 2 (tab:vlbi_comparison), both columns, nanoseconds as printed (None: '-')
TABLE2_NS: tuple[tuple[str, float | None, float | None], ...] = (
    ("Quasar-SNR (QSNR)", 0.033, None),
    ("Spacecraft SNR", 0.019, 0.030),
    ("Clock Instability", 0.004, 0.300),
    ("Dispersive Phase", 0.030, 0.030),
    ("Station Location Uncertainty", 0.010, 1.000),
    ("Earth Orientation", 0.013, 0.013),
    ("Troposphere Systematic (Zenith)", 0.012, None),
    ("Troposphere Fluctuations", 0.019, None),
    ("Ionospheric Effects", 0.019, None),
    ("Solar Plasma Effects", 0.006, 0.006),
    ("Quasar Coordinates", 0.020, None),
)
TABLE2_RSS_NS = (0.063, 1.044)
TABLE2_ANGLE_NRAD = (2.39, 3.73)

FIGURES: tuple[Figure, ...] = (
    Figure("link.received_power", "received power S", "dBW", -169.5, "Sec. 4.1.4, Table 1"),
    Figure("link.noise_power", "thermal noise N_T = k T BW", "dBW", -174.0, "Sec. 4.1.1"),
    Figure("link.snr", "single-sample SNR", "dB", 4.5, "Sec. 4.1.4"),
    Figure("snr.crlb_2min", "CRLB phase sigma, 2 min at 1 ms", "rad", 0.0054, "Sec. 4.1.5"),
    Figure("snr.crlb_5min", "CRLB phase sigma, 5 min at 1 ms", "rad", 0.0034, "Sec. 4.1.5"),
    Figure("snr.crlb_2min_printed_snr", "CRLB phase sigma, 2 min, the paper's 4.5 dB", "rad",
           0.0054, "Sec. 4.1.5"),
    Figure("snr.crlb_5min_printed_snr", "CRLB phase sigma, 5 min, the paper's 4.5 dB", "rad",
           0.0034, "Sec. 4.1.5"),
    Figure("snr.as_time", "SNR phase as time at 32 GHz, 0.0054/(2 pi f0)", "s", 27e-12,
           "Sec. 4.6"),
    Figure("table.snr", "Table 2: spacecraft SNR (dual frequency, 100 kHz)", "s", 0.030e-9,
           "Table 2"),
    Figure("table.snr_wide", "spacecraft SNR, wide Delta-DOR plan", "s", None,
           "(not in the paper)"),
    Figure("clock.rb_drift_1h", "Rb drift over 1 h (sigma_y x T)", "s", 3.6e-9, "Sec. 4.3.1"),
    Figure("clock.rb_phase_1h", "Rb drift over 1 h as phase at 32 GHz", "rad", 725.0,
           "Sec. 4.3.1"),
    Figure("clock.cs_drift_1h", "Cs drift over 1 h (sigma_y x T)", "s", 0.36e-9, "Sec. 4.3.3"),
    Figure("clock.cs_phase_1h", "Cs drift over 1 h as phase at 32 GHz", "rad", 72.5,
           "Sec. 4.3.3"),
    Figure("clock.cs_cycles_1h", "Cs drift over 1 h in cycles", "cycles", 11.5, "Sec. 4.3.3"),
    Figure("clock.cs_residual_phase", "Cs residual 30 ps as phase at 32 GHz", "rad", 6.0,
           "Sec. 4.3.3"),
    Figure("table.clock", "Table 2: clock instability (residual after GNSS)", "s", 0.300e-9,
           "Table 2, Sec. 4.6"),
    Figure("clock.residual_phase", "clock residual as phase at 32 GHz", "rad", 20.0,
           "Sec. 4.6"),
    Figure("timing.gnss_timestamp", "timestamp quantisation + GNSS timing noise", "s", None,
           "(inside the paper's clock term)"),
    Figure("od.fraction_10m", "10 m over the baseline", "1", 1.25e-7, "Sec. 4.4"),
    Figure("od.angle_10m", "10 m: angle error at theta = 1 mrad", "rad", 125e-12, "Sec. 4.4"),
    Figure("od.fraction", "0.5 m over the baseline", "1", 6.25e-9, "Sec. 4.4, 4.6"),
    Figure("od.angle", "0.5 m: angle error at theta = 1 mrad", "rad", 6.25e-9, "Sec. 4.4"),
    Figure("table.od", "Table 2: station location (OD 0.5 m) as time", "s", 1.0e-9,
           "Table 2, Sec. 4.6"),
    Figure("od.ordinary_10m", "ordinary GEO OD (10 m) as time", "s", None, "Sec. 4.4"),
    Figure("od.ordinary_100m", "ordinary GEO OD (100 m) as time", "s", None, "Sec. 4.4"),
    Figure("table.dispersive", "Table 2: dispersive phase", "s", 0.030e-9, "Table 2"),
    Figure("table.eop", "Table 2: Earth orientation", "s", 0.013e-9, "Table 2"),
    Figure("table.plasma", "Table 2: solar plasma", "s", 0.006e-9, "Table 2"),
    Figure("table.relativity", "relativity: truth minus the ground's consensus model", "s",
           None, "(not in the paper)"),
    Figure("table.ionosphere", "ionosphere and plasmasphere on the GEO rays", "s", None,
           "(the paper's terrestrial column only)"),
    Figure("table.rss", "Table 2: RSS (satellite VLBI)", "s", 1.044e-9, "Table 2"),
    Figure("table.angle", "Table 2: angular error (satellite VLBI)", "rad", 3.73e-9, "Table 2"),
    Figure("table.rss_ground", "Table 2: RSS (terrestrial VLBI)", "s", 0.063e-9, "Table 2"),
    Figure("table.angle_ground", "Table 2: angular error (terrestrial VLBI)", "rad", 2.39e-9,
           "Table 2"),
)

#: Table 3 (Doppler-induced phase error): theta deg, dV_r m/s, dphi rad, cycles
DOPPLER = ((5, 536.0, 44.90, 7.15), (45, 4348.7, 364.32, 57.98), (85, 6126.6, 513.26, 81.69))

FIGURES = FIGURES + (
    Figure("table.rss_printed_geo", "RSS of Table 2's printed satellite column", "s",
           1.044e-9, "Table 2"),
) + tuple(
    f for th, dv, dphi, _ in DOPPLER for f in (
        Figure(f"doppler.dv_{th}", f"Table 3: dV_r at theta = {th} deg", "m/s", dv, "Table 3"),
        Figure(f"doppler.dphi_{th}", f"Table 3: Doppler phase at theta = {th} deg (T = 300 s)",
               "rad", dphi, "Table 3")))


def by_key() -> dict[str, Figure]:
    """:data:`FIGURES` as ``{key: Figure}``."""
    return {f.key: f for f in FIGURES}
