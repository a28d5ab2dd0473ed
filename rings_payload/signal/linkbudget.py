"""Link budget: Friis transmission and Johnson-Nyquist noise (paper Sec. 4.1, eqs. 25-42).

    S   = P_t G_t G_r lambda^2 / (4 pi R)^2                         (Friis, paper eq. 34)
    N_T = k_B T_op BW,   T_op = T_amb + T_sky                       (paper eqs. 25, 27)
    SNR = S / N_T                                                    (paper eq. 33)

(Equation numbers count the paper's numbered equations in order, its one ``align`` row
included: eq. 34 is ``eq:Friis``, 25 ``eq:T_op``, 27 ``eq:NoisePower``, 33
``eq:SNR_simple``.)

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
    """``10 log10(x)``: a power ratio in decibels.

    Parameters
    ----------
    x : float
        A power ratio (> 0; ``math.log10`` raises ``ValueError`` at 0 or below).

    Returns
    -------
    float
        The ratio in dB.

    Examples
    --------
    >>> db(100.0)
    20.0
    """
    return 10.0 * math.log10(x)


def undb(x_db: float) -> float:
    """``10^(x_db / 10)``: decibels to a power ratio (the inverse of :func:`db`).

    Parameters
    ----------
    x_db : float
        A power ratio in dB.

    Returns
    -------
    float
        The linear ratio.

    Examples
    --------
    >>> undb(30.0)
    1000.0
    """
    return 10.0 ** (x_db / 10.0)


def friis_received_power_w(tx_power_w: float, tx_gain_dbi: float, rx_gain_dbi: float,
                           freq_hz: float, range_m: float) -> float:
    """Friis free-space received power (W).

    Parameters
    ----------
    tx_power_w : float
        Transmitted power ``P_t`` (W).
    tx_gain_dbi, rx_gain_dbi : float
        Antenna gains ``G_t``, ``G_r`` (dBi).
    freq_hz : float
        Carrier frequency (Hz); ``lambda = c / freq_hz`` with the exact ``c``.
    range_m : float
        Transmitter-receiver distance ``R`` (m).

    Returns
    -------
    float
        ``S = P_t G_t G_r lambda^2 / (4 pi R)^2`` (W), paper eq. (34).

    Examples
    --------
    The paper's Table 1 inputs (20 W, 47 dBi, 62 dBi, 32 GHz, 1e11 m):

    >>> round(db(friis_received_power_w(20.0, 47.0, 62.0, 32e9, 1e11)), 1)
    -160.5
    """
    lam = C_M_PER_S / freq_hz
    gains = undb(tx_gain_dbi) * undb(rx_gain_dbi)
    return tx_power_w * gains * lam**2 / (4 * math.pi * range_m) ** 2


@dataclass(frozen=True)
class LinkBudget:
    """One tone's link budget (what :func:`link_budget` returns; ``truth.h5`` keeps it).

    Attributes
    ----------
    freq_hz, range_m, wavelength_m : float
        Tone frequency (Hz), range (m) and wavelength ``c / freq_hz`` (m).
    tx_power_w, tx_gain_dbi, rx_gain_dbi : float
        The ``[link]`` inputs (W, dBi, dBi).
    free_space_loss_db : float
        ``20 log10(4 pi R / lambda)`` (dB).
    received_power_w, received_power_dbw : float
        ``S``: Friis times the tone's power fraction (W, dBW).
    system_temp_k : float
        ``T_op = T_amb + T_sky`` (K).
    noise_bandwidth_hz, noise_power_w, noise_power_dbw : float
        ``BW`` and ``N_T = k_B T_op BW`` (Hz, W, dBW; ``-inf`` dBW when ``N_T = 0``).
    snr_db : float
        ``S / N_T`` in the link-budget bandwidth (dB; ``inf`` when ``N_T = 0``).
    sample_rate_hz : float
        The channel's complex sample rate ``f_s`` (Hz).
    snr_per_sample_db : float
        What the emulator applies per complex sample: ``S / (k_B T_op f_s)`` in dB, or the
        override when one is set (``inf`` when ``T_op = 0``).
    snr_override_db : float or None
        ``[link].snr_override_db`` when set (not NaN), else None.
    """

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
        """The fields as a plain ``dict`` (``dataclasses.asdict``)."""
        return asdict(self)


def link_budget(link, freq_hz: float, range_m: float, sample_rate_hz: float,
                power_fraction: float = 1.0) -> LinkBudget:
    """Budget for one tone from a scenario's ``[link]`` section.

    Parameters
    ----------
    link : object
        The scenario's ``[link]`` section: ``tx_power_w``, ``tx_gain_dbi``,
        ``rx_gain_dbi``, ``ambient_temp_k``, ``sky_temp_k``, ``noise_bandwidth_hz`` and
        ``snr_override_db`` (NaN or None: not set).
    freq_hz : float
        The tone's frequency (Hz).
    range_m : float
        Range to the target (m).
    sample_rate_hz : float
        The channel's complex sample rate ``f_s`` (Hz), for the SNR per sample.
    power_fraction : float, optional
        The fraction of the transmitted power in this tone (multiplies ``S``).

    Returns
    -------
    LinkBudget
        Every intermediate, in linear units and dB.

    Notes
    -----
    ``S = power_fraction x P_t G_t G_r lambda^2 / (4 pi R)^2``, ``T_op = T_amb + T_sky``,
    ``N_T = k_B T_op BW`` (paper eqs. 34, 25, 27; ``k_B`` exact, not the paper's 1.38e-23),
    ``SNR = S / N_T`` and ``SNR_sample = S / (k_B T_op f_s)``.  An override replaces only
    ``snr_per_sample_db``; ``snr_db`` stays the computed one.
    """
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
