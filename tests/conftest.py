"""Shared fixtures and inputs: small scenarios derived from the embedded default, generated
once; an SDR-style capture."""

from __future__ import annotations

import functools
import json
import subprocess
from pathlib import Path

import pytest

from rings_payload import scenario
from rings_payload.emulator.session import generate

#: run by /usr/bin/python3 (GNU Radio's interpreter), not collected: no project imports
collect_ignore = ["recording/gr_channelise.py", "stream/gr_pull.py"]


#: GNU Radio's bindings are built for Debian's interpreter, not the project's
DEBIAN_PYTHON = "/usr/bin/python3"


@functools.cache
def gnuradio_missing() -> str | None:
    """Why GNU Radio 3.10 cannot be run here (None: it can)."""
    try:
        r = subprocess.run([DEBIAN_PYTHON, "-c", "from gnuradio import gr, zeromq; "
                            "print(gr.version())"], capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired) as e:
        return f"{DEBIAN_PYTHON} not usable: {e}"
    if r.returncode:
        return (f"GNU Radio not importable by {DEBIAN_PYTHON} (apt-get install gnuradio; "
                f"make test does it where apt is available): {r.stderr.strip()[-120:]}")
    return None


def short(sc=None, **sections):
    """The default scenario shortened to 10 s, in the vacuum (plus any section updates).

    The chain's tests compare the estimates with the vacuum's truth (each tone's phase the
    non-dispersive delay's, the clocks on TT): a ``propagation`` update, or the tests of the
    world (tests/emulator/test_world.py, tests/correlator/test_consensus.py, the demo and
    the budget's propagation rows), switch the world on.
    """
    from rings_payload.emulator.model import PROPAGATION_OFF

    sc = sc or scenario.default()
    upd = {"session": {"duration_s": 10.0, **sections.pop("session", {})},
           "propagation": PROPAGATION_OFF}
    upd.update(sections)
    return sc.replace(**upd)


def noise_off(**extra):
    """Thermal noise off, float recordings of the fast receiver (unless ``extra`` says
    otherwise), perfect orbit knowledge and clocks, exact prior range, the vacuum world
    (``[propagation]`` off: the tests of the world switch it on themselves)."""
    from rings_payload.emulator.model import PROPAGATION_OFF

    st = [dict(vars(s), od_error_m=0.0, clock_offset_s=0.0, clock_rate=0.0)
          for s in scenario.default().stations]
    return short(noise={"thermal": False},
                 receiver={"model": "fast", "output_datatype": "cf32_le", **extra},
                 stations=st, target={"prior_range_error_m": 0.0}, clock={"preset": "ideal"},
                 propagation=PROPAGATION_OFF)


def sdr_capture(base: Path, seconds: float = 0.5, fs: float = 256_000.0) -> Path:
    """A ci16 SigMF capture of a 12.5 kHz tone at 0.2 of full scale, as an SDR writes it
    (``rings receive --config``): ``base.sigmf-data`` and ``base.sigmf-meta``; returns the
    meta's path."""
    import numpy as np  # here: numpy must load after rings_payload pins its kernels (dispatch)

    n = int(seconds * fs)
    x = 0.2 * np.exp(2j * np.pi * 12_500.0 * np.arange(n) / fs)
    iq = np.empty(2 * n, dtype="<i2")
    iq[0::2], iq[1::2] = np.round(x.real * 32767), np.round(x.imag * 32767)
    iq.tofile(base.with_name(base.name + ".sigmf-data"))
    meta = {"global": {"core:datatype": "ci16_le", "core:sample_rate": fs,
                       "core:version": "1.2.6"},
            "captures": [{"core:sample_start": 0, "core:frequency": 8.4e9,
                          "core:datetime": "2026-12-14T00:00:00.000000Z"}],
            "annotations": []}
    p = base.with_name(base.name + ".sigmf-meta")
    p.write_text(json.dumps(meta))
    return p


@pytest.fixture(scope="session")
def default_run(tmp_path_factory):
    """The default scenario, 10 s, generated once."""
    out = tmp_path_factory.mktemp("default")
    return generate(short(), out)


@pytest.fixture(scope="session")
def noiseless_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("noiseless")
    return generate(noise_off(), out)


#: the campaign of the studies' tests: 2 days every 2 h (24 RINGS and 12 ground sessions)
CAMPAIGN_SHORT = {"days": 2.0, "cadence_h": 2.0}


@pytest.fixture(scope="session")
def campaign_noiseless():
    """:func:`rings_payload.studies.campaign.run` of :data:`CAMPAIGN_SHORT` without noise
    (here, not in a tests/studies/conftest.py: a second module named ``conftest`` would
    replace this one for every ``from conftest import`` collected after it)."""
    from rings_payload.studies import campaign as cp

    return cp.run(cp.Config(noise=False, **CAMPAIGN_SHORT))
