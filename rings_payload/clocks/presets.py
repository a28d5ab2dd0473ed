"""Named clock presets: h-coefficients of S_y(f) = sum h_a f^a (one-sided), each with its source.

A flicker-FM floor ``sigma_floor`` corresponds to ``h_-1 = sigma_floor^2 / (2 ln 2)``;
a white-FM level ``sigma_y(tau) = s tau^-1/2`` to ``h_0 = 2 s^2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rings_payload.errors import ScenarioError

LN2 = math.log(2.0)


def _floor(sigma: float) -> float:
    """``h_-1`` of a flicker-FM floor ``sigma_y = sigma``: ``sigma^2 / (2 ln 2)``."""
    return sigma**2 / (2 * LN2)


def _wfm(s: float) -> float:
    """``h_0`` of a white-FM level ``sigma_y(tau) = s tau^-1/2``: ``2 s^2``."""
    return 2 * s**2


@dataclass(frozen=True)
class ClockPreset:
    """A named clock: its power-law coefficients and where they come from.

    Attributes
    ----------
    name : str
        The preset's name (``[clock].preset``, ``--clock``).
    description : str
        One line: what clock it is.
    source : str
        Where the numbers come from.
    h : dict
        ``{alpha: h_alpha}`` of the one-sided ``S_y(f) = sum h_alpha f^alpha``; empty for
        the ideal clock.
    """

    name: str
    description: str
    source: str
    h: dict  # alpha -> h_alpha


PRESETS: dict[str, ClockPreset] = {p.name: p for p in (
    ClockPreset("ideal", "a perfect clock (no noise)", "-", {}),
    ClockPreset(
        "paper-rb",
        "the paper's Rubidium: sigma_y = 1e-12 at 1000 s, taken as a flicker-FM floor",
        "paper Sec. 4.3 ('Allan deviation of approximately 1e-12 over 1000 seconds ... 3.6 ns "
        "over one hour')", {-1: _floor(1e-12)}),
    ClockPreset(
        "paper-cs",
        "the paper's Cesium: sigma_y = 1e-13, taken as a flicker-FM floor",
        "paper Sec. 4.3.3 ('Cesium standards offer Allan deviations on the order of 1e-13')",
        {-1: _floor(1e-13)}),
    ClockPreset(
        "space-rafs",
        "space Rubidium atomic frequency standard (Galileo RAFS class): 5e-12 tau^-1/2, "
        "flicker floor 5e-14",
        "Rochat et al. 1999 (Galileo RAFS goals: < 5e-13 at 100 s, floor <= 5e-14)",
        {0: _wfm(5e-12), -1: _floor(5e-14)}),
    ClockPreset(
        "space-phm",
        "space passive hydrogen maser (Galileo PHM): 1e-12 tau^-1/2, flicker floor 7e-15",
        "Mattioni et al., PTTI 2002; Berthoud et al. 2003 (PHM: 1e-12 tau^-1/2 for 1-1e4 s, "
        "floor ~7e-15)", {0: _wfm(1e-12), -1: _floor(7e-15)}),
    ClockPreset(
        "ground-hmaser",
        "ground active hydrogen maser (VLBI station reference): 1e-13 tau^-1/2, floor 1e-15",
        "order-of-magnitude values of VLBI station masers, consistent with the paper's Sec. 4.3 "
        "bound 'below 1e-14 over 1000 seconds' (rounded, not a data sheet)",
        {0: _wfm(1e-13), -1: _floor(1e-15)}),
    ClockPreset(
        "textbook-rb",
        "textbook Rubidium: h0 = 2e-22, h-1 = 4.5e-26, h-2 = 1e-30",
        "Brown & Hwang, Introduction to Random Signals and Applied Kalman Filtering, clock "
        "table", {0: 2e-22, -1: 4.5e-26, -2: 1e-30}),
    ClockPreset(
        "textbook-cs",
        "textbook Cesium beam: h0 = 2e-22, h-1 = 5e-27, h-2 = 1.5e-33",
        "Brown & Hwang, Introduction to Random Signals and Applied Kalman Filtering, clock "
        "table (values as widely quoted in GNSS clock-model literature; not re-checked "
        "against the book here)", {0: 2e-22, -1: 5e-27, -2: 1.5e-33}),
    ClockPreset(
        "ocxo",
        "oven-controlled crystal oscillator: h0 = 2e-25, h-1 = 7e-25, h-2 = 6e-25",
        "Brown & Hwang, Introduction to Random Signals and Applied Kalman Filtering, clock "
        "table (values as widely quoted; not re-checked against the book here)",
        {0: 2e-25, -1: 7e-25, -2: 6e-25}),
)}


def get(name: str, where: str = "clock preset") -> ClockPreset:
    """The preset called ``name``.

    Parameters
    ----------
    name : str
        A key of :data:`PRESETS`.
    where : str, optional
        What the name is (a scenario key, an option), named in the error message.

    Returns
    -------
    ClockPreset

    Raises
    ------
    ScenarioError
        ``name`` is not a preset.

    Examples
    --------
    >>> get("paper-cs").h[-1] == _floor(1e-13)
    True
    """
    try:
        return PRESETS[name]
    except KeyError as e:
        raise ScenarioError(f"{where} = {name!r}: unknown; accepted: "
                            + ", ".join(PRESETS)) from e
