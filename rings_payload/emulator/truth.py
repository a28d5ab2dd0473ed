"""``truth.h5``: what the emulator knows and the ground must not (never read by the correlator
except to compare its estimates when ``--truth`` is given).

Layout::

    /                      attrs: scenario_toml, seed, rings_version, epoch_utc, session
    /wavefront             t1_s (station-1 reception times), t2_s, emission_s,
                           delay_s (= t1 - t2, the truth's: relativistic when
                           [propagation].relativity), delay_newtonian_s (the Newtonian,
                           geocentric light time's), theta_rad, baseline_m
    /media/<id>            t_s, plasma_tec_m2, earth_tec_m2: each station's slant electron
                           columns (solar wind; ionosphere and plasmasphere), when a medium
                           or relativity is on
    /stations/<id>         attrs od_offset_m, index; datasets t_s, pos_m (true ECI table),
                           ground_pos_m (the ground's table at t_s: rings:ephemeris.pos_m)
    /target_apriori        t_s, pos_m: the ground's a-priori target (rings:target_apriori)
    /clock/<id>            attrs preset, tau0_s; datasets t_s, x_s (true clock time error on
                           its 1 s grid; absent for a perfect clock), proper_time_s (the
                           part of x_s that is the clock's proper time against TT, with
                           [propagation].relativity: emulator.propertime)
    /tones/<name>          attrs freq_hz, tx_phase_rad
    /link/<id>/<tone>      attrs: the link budget (LinkBudget fields)
    /faults                attrs: the scenario's [faults] table, and events_json: what the
                           payload did per recording (frames dropped and corrupted on the
                           link, buffer drops, ADC clipping, ...)

Size: the writer, the reader and the ground-model residual they share the layout of.

A truth file identifies its session so that it is never compared with another's recordings
(:meth:`Truth.check_recordings`): the session name, the stations and their indices, the
epoch, and what the ground was told (the tables every recording carries: they differ with
the seed, through the orbit-determination and prior errors, and with the target).  Files
written before ``session``, ``ground_pos_m`` and ``/target_apriori`` existed are still read:
their session comes from ``scenario_toml`` and only the tables go unchecked.
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np
from scipy.interpolate import CubicSpline

from rings_payload import __version__
from rings_payload.constants import C_M_PER_S
from rings_payload.errors import RecordingError
from rings_payload.geometry.angle import theta_of
from rings_payload.geometry.lighttime import wavefront_at_station1
from rings_payload.geometry.timebase import format_utc, parse_utc
from rings_payload.recording.safeio import regular_file
from rings_payload.scenario import dumps as scenario_dumps
from rings_payload.util.atomic import atomic_path

GRID_STEP_S = 0.5


def _text_attr(attrs, key: str) -> str | None:
    """An HDF5 attribute as text, or None where it is absent or not text."""
    v = attrs.get(key)
    if isinstance(v, bytes):
        v = v.decode("utf-8", "replace")
    return v if isinstance(v, str) else None


def write_truth(path: Path, model, force: bool = False, events: dict | None = None) -> Path:
    """Write ``truth.h5`` (layout in the module docstring).

    Parameters
    ----------
    path : Path
        The file to write (atomically).
    model : SessionModel
        The session model, truth included.
    force : bool
        Overwrite an existing file.
    events : dict, optional
        What the payload really did, per recording (its counters), kept beside the faults
        the scenario asked for (``/faults`` attribute ``events_json``).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OutputExistsError
        ``path`` exists and ``force`` is false.

    Notes
    -----
    The wavefront table is sampled every :data:`GRID_STEP_S` in station 1's true
    reception time ``t1`` from -1 s to ``duration_s + 1`` s; for each, the true ``t2``
    and emission time of the same wavefront, ``delay_s = t1 - t2``, ``theta_rad``
    (:func:`~rings_payload.geometry.angle.theta_of`) and the baseline ``|X_2(t2) -
    X_1(t1)|``, all from the true orbits and target.
    """
    scn = model.scenario
    T = scn.duration_s
    t1 = np.arange(-1.0, T + 1.0 + GRID_STEP_S, GRID_STEP_S)
    wf = wavefront_at_station1(model.eph_true[0], model.eph_true[1], model.target_true, t1)
    with atomic_path(path, force) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["scenario_toml"] = scenario_dumps(scn)
        f.attrs["seed"] = scn.seed
        f.attrs["rings_version"] = __version__
        f.attrs["epoch_utc"] = format_utc(scn.epoch)
        f.attrs["session"] = scn.session.name
        g = f.create_group("wavefront")
        g["t1_s"], g["t2_s"], g["emission_s"] = wf.t1_s, wf.t2_s, wf.e_s
        g["delay_s"] = wf.delay_s if model.delay_true is model.newtonian else \
            model.true_pair_delay_s(t1)
        g["delay_newtonian_s"] = wf.delay_s
        if model.delay_true is not model.newtonian:
            g["ground_model_residual_s"] = g["delay_s"][()] - ground_model_delay_s(model, t1)
        g["theta_rad"] = theta_of(wf)
        g["baseline_m"] = np.linalg.norm(wf.x2_m - wf.x1_m, axis=1)
        for j, st in enumerate(scn.stations):
            s = f.create_group(f"stations/{st.id}")
            s.attrs["od_offset_m"] = model.od_offset_m[j]
            s.attrs["index"] = j
            grid = model.eph_ground[j].t_s
            s["t_s"], s["pos_m"] = grid, model.eph_true[j].position_m(grid)
            s["ground_pos_m"] = model.eph_ground[j].table(grid)[0]
            for k, tone in enumerate(scn.tones):
                lg = f.create_group(f"link/{st.id}/{tone.name}")
                for key, v in model.budgets[j][k].as_dict().items():
                    lg.attrs[key] = np.nan if v is None else v
            clock = model.clocks[j]
            cg = f.create_group(f"clock/{st.id}")
            cg.attrs["preset"] = scn.clock.preset
            cg.attrs["tau0_s"] = 1.0
            if clock is not None:
                cg["t_s"], cg["x_s"] = clock.t_s, clock.x_grid_s
                if clock.extra_grid_s is not None:  # only the proper time, so far
                    cg["proper_time_s"] = clock.extra_grid_s
        for k, tone in enumerate(scn.tones):
            tg = f.create_group(f"tones/{tone.name}")
            tg.attrs["freq_hz"] = tone.freq_hz
            tg.attrs["tx_phase_rad"] = model.tx_phase_rad[k]
        if model.media is not None:
            for j, st in enumerate(scn.stations):
                mg = f.create_group(f"media/{st.id}")
                mg["t_s"] = model.media.t_s
                mg["plasma_tec_m2"] = model.media.plasma_m2[j]
                mg["earth_tec_m2"] = model.media.earth_m2[j]
        pg = f.create_group("target_apriori")
        pg["t_s"], pg["pos_m"] = model.target_prior.t_s, model.target_prior.pos_m
        fg = f.create_group("faults")
        for key, v in scn.faults.as_dict().items():
            fg.attrs[key] = v
        fg.attrs["events_json"] = json.dumps(events or {}, default=str)
    return path


def ground_model_delay_s(model, t1_s) -> np.ndarray:
    """What the ground's consensus model (:mod:`rings_payload.correlator.consensus`) gives
    for ``t1 - t2`` on the *true* orbits and target: the truth minus it is the ground
    model's own error, apart from its orbit and prior errors (``ground_model_residual_s``).
    """
    from rings_payload.correlator.consensus import ConsensusModel
    from rings_payload.geometry.delaypoly import DelayPolynomial, pair_delay_s

    cm = model.consensus  # the one the session's predicts came from (one DE421 read)
    if cm is None:
        T = model.scenario.duration_s
        r0 = float(np.linalg.norm(model.target_true.position_m(0.0)[0])) / C_M_PER_S
        cm = ConsensusModel(model.scenario.epoch, -r0 - 150.0, T + 62.0)
    ref = cm.light_time_s(model.eph_true[0], model.target_true, 0.0)[0]
    lo, hi = float(np.min(t1_s)) - 2.0, float(np.max(t1_s)) + 2.0
    d = [DelayPolynomial.fit(
        lambda t, e=e: cm.relative_delay_s(e, model.target_true, ref, t), lo, hi)
        for e in model.eph_true]
    return np.array([pair_delay_s(d, float(t)) for t in np.atleast_1d(t1_s)])


@dataclass
class Truth:
    """``truth.h5`` as the reports read it (:meth:`load`): the true delay and angle, the
    link budgets' SNRs and the clocks' true time errors.

    Attributes
    ----------
    path : Path
        The file.
    t1_s, delay_s, theta_rad : ndarray
        The wavefront table: station 1's true reception times, ``t1 - t2``, theta.
    snr_per_sample_db : dict
        ``(station_id, tone_name) -> dB``, from the link budgets.
    station_ids : list of str
        In station index order.
    clock_x : dict
        ``station_id -> (t_s, x_s)`` (the true time error on its grid), or None for a
        perfect clock.
    proper_time : dict
        ``station_id -> (t_s, proper_time_s)``: the part of ``x_s`` that is the clock's
        proper time against TT (``[propagation].relativity``); empty without it.
    session : str or None
        The session's name (None: not recorded).
    epoch_utc : str or None
        The session epoch, UTC.
    ground_tables : dict
        ``station_id -> (t_s, pos_m)``, the ground's orbit table each recording of that
        station carries (``rings:ephemeris``); empty in files written before it was kept.
    prior_table : tuple or None
        ``(t_s, pos_m)`` of the a-priori target (``rings:target_apriori``), or None.
    """

    path: Path
    t1_s: np.ndarray
    delay_s: np.ndarray
    theta_rad: np.ndarray
    snr_per_sample_db: dict  # (station_id, tone_name) -> dB
    station_ids: list
    clock_x: dict  # station_id -> (t_s, x_s) or None
    session: str | None = None
    epoch_utc: str | None = None
    ground_tables: dict = field(default_factory=dict)
    prior_table: tuple | None = None
    proper_time: dict = field(default_factory=dict)

    @classmethod
    def load(cls, path: str | Path) -> Truth:
        """Read a ``truth.h5``.

        Parameters
        ----------
        path : str or Path
            The file (:func:`write_truth`).

        Returns
        -------
        Truth

        Raises
        ------
        RecordingError
            The file is missing or not a regular file (a FIFO is never opened), is not
            HDF5, or lacks ``/wavefront``, ``/clock``, ``/link`` or ``/stations`` entries
            or has them malformed (tables of other lengths, not increasing, not numbers).
        """
        path = Path(path)
        regular_file(path, "truth file")
        try:
            with h5py.File(path, "r") as f:
                g = f["wavefront"]
                t1, d, th = g["t1_s"][()], g["delay_s"][()], g["theta_rad"][()]
                snr, ids, clk, tables, tau = {}, [], {}, {}, {}
                for sid in f["clock"]:
                    g = f[f"clock/{sid}"]
                    clk[sid] = (g["t_s"][()], g["x_s"][()]) if "x_s" in g else None
                    if "proper_time_s" in g:
                        tau[sid] = (g["t_s"][()], g["proper_time_s"][()])
                for sid in f["link"]:
                    st = f[f"stations/{sid}"]
                    ids.append((int(st.attrs["index"]), sid))
                    if "ground_pos_m" in st:
                        tables[sid] = (st["t_s"][()], st["ground_pos_m"][()])
                    for tn in f[f"link/{sid}"]:
                        snr[(sid, tn)] = float(f[f"link/{sid}/{tn}"].attrs["snr_per_sample_db"])
                prior = ((f["target_apriori/t_s"][()], f["target_apriori/pos_m"][()])
                         if "target_apriori" in f else None)
                session = _text_attr(f.attrs, "session")
                if session is None:  # an older file: the scenario's [session].name
                    toml = _text_attr(f.attrs, "scenario_toml")
                    try:
                        session = tomllib.loads(toml or "").get("session", {}).get("name")
                    except tomllib.TOMLDecodeError:
                        session = None
                epoch = _text_attr(f.attrs, "epoch_utc")
            return cls(path, t1, d, th, snr, [sid for _, sid in sorted(ids)], clk,
                       session if isinstance(session, str) else None, epoch, tables, prior,
                       tau)
        except FileNotFoundError as e:
            raise RecordingError(f"{path}: no such truth file") from e
        except (OSError, KeyError, ValueError, TypeError) as e:
            raise RecordingError(f"{path}: not a RINGS truth file (/wavefront, /link): "
                                 f"{str(e).splitlines()[0] if str(e) else type(e).__name__}; "
                                 "accepted: the truth.h5 rings generate wrote") from e

    def check_recordings(self, recs) -> None:
        """Refuse recordings this truth file was not written with.

        Parameters
        ----------
        recs : iterable of Recording
            The recordings the truth is to be compared with (their ``glob`` and
            ``meta_path``).

        Raises
        ------
        RecordingError
            One line naming the truth file and what differs: the session name
            (``rings:session``), the stations or their indices (``rings:station_id``,
            ``rings:station_index``), the epoch (``rings:time.epoch_utc``), or the ground's
            orbit (``rings:ephemeris``) or a-priori target (``rings:target_apriori``) tables
            the recordings carry (another seed or scenario); the last two only where the
            file holds them (module docstring).
        """
        recs = list(recs)
        accepted = "accepted: the truth.h5 written with these recordings"
        for r in recs:
            g = r.glob
            if self.session is not None and g["rings:session"] != self.session:
                raise RecordingError(f"{self.path}: truth of session {self.session!r}; "
                                     f"{r.meta_path.name} is of session "
                                     f"{g['rings:session']!r}; {accepted}")
            index = dict((sid, j) for j, sid in enumerate(self.station_ids))
            if index.get(r.station_id) != g["rings:station_index"]:
                raise RecordingError(f"{self.path}: truth of stations {self.station_ids}; "
                                     f"{r.meta_path.name} is of station {r.station_id!r} "
                                     f"(index {g['rings:station_index']}); {accepted}")
            if self.epoch_utc is not None and (
                    parse_utc(self.epoch_utc, f"{self.path}: epoch_utc")
                    != parse_utc(r.epoch_utc, f"{r.meta_path}: rings:time.epoch_utc")):
                raise RecordingError(f"{self.path}: truth of epoch {self.epoch_utc}; "
                                     f"{r.meta_path.name} has rings:time.epoch_utc "
                                     f"{r.epoch_utc}; {accepted}")
            for key, table in (("rings:ephemeris", self.ground_tables.get(r.station_id)),
                               ("rings:target_apriori", self.prior_table)):
                if table is None or key not in g:
                    continue
                t, pos = (np.asarray(g[key][k], dtype=float) for k in ("t_s", "pos_m"))
                same = (t.shape == table[0].shape and pos.shape == table[1].shape
                        and np.allclose(t, table[0], rtol=0, atol=1e-9)
                        and np.allclose(pos, table[1], rtol=1e-12, atol=1e-6))
                if not same:
                    raise RecordingError(
                        f"{self.path}: the {key} table this truth was written with differs "
                        f"from {r.meta_path.name}'s: another seed, target or scenario; "
                        f"{accepted}")

    def clock_x_s(self, station_id: str, t_s):
        """True clock time error of a station.

        Parameters
        ----------
        station_id : str
            The station.
        t_s : float or array_like
            Times, s (true time; the clock's own grid).

        Returns
        -------
        ndarray
            ``x(t)``, station clock reading minus true time (s), by cubic spline through the
            stored grid; zeros for a perfect clock or an unknown station.
        """
        c = self.clock_x.get(station_id)
        if c is None:
            return np.zeros_like(np.asarray(t_s, dtype=float))
        return CubicSpline(*c)(np.asarray(t_s, dtype=float))

    def __post_init__(self):
        try:
            self._delay = CubicSpline(self.t1_s, self.delay_s)
            self._theta = CubicSpline(self.t1_s, self.theta_rad)
        except ValueError as e:
            raise RecordingError(f"{self.path}: /wavefront unusable: {e}; accepted: the "
                                 "truth.h5 rings generate wrote") from e

    def delay_at(self, t1_s: float) -> float:
        """True differential delay ``t1 - t2`` of the wavefront station 1 received at true
        time ``t1_s`` (cubic spline through the table), s."""
        return float(self._delay(t1_s))

    def theta_at(self, t1_s: float) -> float:
        """True near-field angle theta of that wavefront (cubic spline), rad."""
        return float(self._theta(t1_s))

    def snr_linear(self, station_id: str, tone_name: str) -> float:
        """The link budget's SNR per channel sample of a station and tone, linear.

        Parameters
        ----------
        station_id : str
            The station.
        tone_name : str
            The tone.

        Returns
        -------
        float
            ``10^(snr_per_sample_db / 10)``.

        Raises
        ------
        KeyError
            No such station and tone in the file.
        """
        return 10 ** (self.snr_per_sample_db[(station_id, tone_name)] / 10.0)

    def crlb_phase_rad(self, ids, tone_name: str, n_samples: int) -> float:
        """The CRLB of the differential phase of one tone.

        Parameters
        ----------
        ids : list of str
            The stations (each contributes its own phase's bound).
        tone_name : str
            The tone.
        n_samples : int
            ``N``, the samples integrated per station.

        Returns
        -------
        float
            ``sqrt(sum_j 1 / (2 N SNR_j))``, rad: ``(1 / (N SNR))^(1/2)`` when both
            stations have the same SNR, the paper's ``Var(dphi) >= 1 / (N SNR)``
            (Sec. 4.1.5, the CRLB equation; Pourhomayoun and Fowler 2012).
        """
        return math.sqrt(sum(1.0 / (2 * n_samples * self.snr_linear(s, tone_name)) for s in ids))
