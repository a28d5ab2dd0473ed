"""Link budget: Friis transmission and Johnson-Nyquist noise (paper Sec. 4.1, eqs. 14-27).

    S   = P_t G_t G_r lambda^2 / (4 pi R)^2                         (Friis, paper eq. 19)
    N_T = k_B T_op BW,   T_op = T_amb + T_sky                       (paper eqs. 13-16)
    SNR = S / N_T                                                    (paper eq. 23)

The emulator needs the SNR *per complex sample* at the channel rate ``f_s``:
``SNR_sample = S / (k_B T_op f_s)``; it equals the paper's ``S/N_T`` when ``BW = f_s``
(both 1 kHz in the paper).  With the paper's inputs Friis gives S = -160.5 dBW and
SNR = 13.4 dB, not the -169.5 dBW and 4.5 dB printed; ``rings budget`` reports this.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from rings_payload.constants import BOLTZMANN_J_PER_K, C_M_PER_S


def db(x: float) -> float:
    return 10.0 * math.log10(x)


def undb(x_db: float) -> float:
    return 10.0 ** (x_db / 10.0)


def friis_received_power_w(tx_power_w: float, tx_gain_dbi: float, rx_gain_dbi: float,
                           freq_hz: float, range_m: float) -> float:
    """Friis free-space received power (W)."""
    lam = C_M_PER_S / freq_hz
    gains = undb(tx_gain_dbi) * undb(rx_gain_dbi)
    return tx_power_w * gains * lam**2 / (4 * math.pi * range_m) ** 2


@dataclass(frozen=True)
class LinkBudget:
    freq_hz: float
    range_m: float
    wavelength_m: float
    tx_power_w: float
    tx_gain_dbi: float
    rx_gain_dbi: float
    free_space_loss_db: float
    received_power_w: float
    received_power_dbw: float
    system_temp_k: float
    noise_bandwidth_hz: float
    noise_power_w: float
    noise_power_dbw: float
    snr_db: float  # S / N_T in the link-budget bandwidth
    sample_rate_hz: float
    snr_per_sample_db: float  # what the emulator applies per complex sample
    snr_override_db: float | None

    def as_dict(self) -> dict:
        return asdict(self)


def link_budget(link, freq_hz: float, range_m: float, sample_rate_hz: float,
                power_fraction: float = 1.0) -> LinkBudget:
    """Budget for one tone from a scenario's ``[link]`` section."""
    lam = C_M_PER_S / freq_hz
    s = power_fraction * friis_received_power_w(
        link.tx_power_w, link.tx_gain_dbi, link.rx_gain_dbi, freq_hz, range_m)
    t_op = link.ambient_temp_k + link.sky_temp_k
    n_t = BOLTZMANN_J_PER_K * t_op * link.noise_bandwidth_hz
    override = link.snr_override_db
    override = None if override is None or math.isnan(override) else float(override)
    if override is not None:
        per_sample = override
    else:
        per_sample = db(s / (BOLTZMANN_J_PER_K * t_op * sample_rate_hz)) if t_op > 0 else math.inf
    return LinkBudget(
        freq_hz=freq_hz, range_m=range_m, wavelength_m=lam, tx_power_w=link.tx_power_w,
        tx_gain_dbi=link.tx_gain_dbi, rx_gain_dbi=link.rx_gain_dbi,
        free_space_loss_db=2 * db(4 * math.pi * range_m / lam), received_power_w=s,
        received_power_dbw=db(s), system_temp_k=t_op,
        noise_bandwidth_hz=link.noise_bandwidth_hz, noise_power_w=n_t,
        noise_power_dbw=db(n_t) if n_t > 0 else -math.inf,
        snr_db=db(s / n_t) if n_t > 0 else math.inf, sample_rate_hz=sample_rate_hz,
        snr_per_sample_db=per_sample, snr_override_db=override,
    )
