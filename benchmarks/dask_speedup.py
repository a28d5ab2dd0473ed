"""The budget Monte Carlo (sessions as tasks) and an FX correlation (chunks of accumulation
periods as tasks) serially and on 1 and 2 local Dask workers: wall time, speed-up, and a
check that the results are identical.  Usage::

    python benchmarks/dask_speedup.py [--sessions 8] [--duration-s 30] [--fx-duration-s 120]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time

import numpy as np

from rings_payload import scenario
from rings_payload.budget import montecarlo as mc
from rings_payload.util.parallel import map_tasks


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sessions", type=int, default=8)
    ap.add_argument("--duration-s", type=float, default=30.0)
    ap.add_argument("--fx-duration-s", type=float, default=120.0)
    a = ap.parse_args()
    sc = scenario.default().replace(session={"duration_s": a.duration_s},
                                    receiver={"model": "fast"})
    tasks = mc.tasks(sc, a.sessions, 0, ("snr", "clock", "od"))
    out, ref = {"tasks": len(tasks)}, None
    for workers in (0, 1, 2):
        t0 = time.perf_counter()
        res = map_tasks(mc.run_one, tasks, workers=workers)
        out[f"wall_s_workers_{workers}"] = time.perf_counter() - t0
        ref = ref or res
        out[f"identical_workers_{workers}"] = res == ref
    out["speedup_2_vs_1"] = out["wall_s_workers_1"] / out["wall_s_workers_2"]
    out["speedup_2_vs_serial"] = out["wall_s_workers_0"] / out["wall_s_workers_2"]
    out["fx"] = fx_speedup(a.fx_duration_s)
    print(json.dumps(out, indent=1))


def fx_speedup(duration_s: float) -> dict:
    from rings_payload.correlator.fx import fx_correlate
    from rings_payload.emulator.session import generate
    from rings_payload.tools.bench import fx_scenario

    out, ref = {"duration_s": duration_s}, None
    with tempfile.TemporaryDirectory() as d:
        run = generate(fx_scenario(duration_s), d)
        fx_correlate([run["collection"]])  # compile, verify the files
        for workers in (0, 1, 2):
            t0 = time.perf_counter()
            res = fx_correlate([run["collection"]], workers=workers)
            out[f"wall_s_workers_{workers}"] = time.perf_counter() - t0
            ref = ref or res
            out[f"identical_workers_{workers}"] = bool(
                np.array_equal(res.vis_fft_order, ref.vis_fft_order)
                and res.delay_s == ref.delay_s)
    out["speedup_2_vs_1"] = out["wall_s_workers_1"] / out["wall_s_workers_2"]
    out["speedup_2_vs_serial"] = out["wall_s_workers_0"] / out["wall_s_workers_2"]
    return out


if __name__ == "__main__":
    main()
