"""Peak resident memory of generation + correlation for a short and a long session.

Each length runs in its own process (``rings generate`` then ``rings correlate``), and the
peak RSS is read from ``resource.getrusage(RUSAGE_CHILDREN)``.  Streaming keeps it from
growing with the recording length.  Usage::

    python benchmarks/memory.py [--short-s 60] [--long-s 1800] [--rate-hz 1e6] [--model fast]
                                [--decimation 4] [--block-samples 65536]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path


def peak_rss_mb(duration_s: float, rate_hz: float, model: str, decimation: int = 4,
                block_samples: int = 65536) -> dict:
    code = f"""
import json, resource, sys, time
from pathlib import Path
from rings_payload import scenario
from rings_payload.emulator.session import generate
from rings_payload.correlator.pipeline import correlate
sc = scenario.default().replace(session={{"duration_s": {duration_s}}},
                                receiver={{"model": "{model}", "channel_rate_hz": {rate_hz},
                                           "decimation": {decimation},
                                           "block_samples": {block_samples},
                                           "frame_samples": 1000}})
t0 = time.perf_counter()
run = generate(sc, sys.argv[1])
t1 = time.perf_counter()
rss_gen = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
correlate([run["collection"]])
t2 = time.perf_counter()
size = sum(p.stat().st_size for p in Path(sys.argv[1]).glob("*.sigmf-data"))
print(json.dumps({{"peak_rss_after_generate_mb": rss_gen,
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
                  "generate_s": t1 - t0, "correlate_s": t2 - t1, "data_bytes": size}}))
"""
    with tempfile.TemporaryDirectory() as d:
        out = subprocess.run([sys.executable, "-c", code, str(Path(d) / "run")], check=True,
                             capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--short-s", type=float, default=60.0)
    ap.add_argument("--long-s", type=float, default=1800.0)
    ap.add_argument("--rate-hz", type=float, default=1e6)
    ap.add_argument("--model", default="fast", choices=("fast", "firmware"))
    ap.add_argument("--decimation", type=int, default=4, help="fast receiver's dump length")
    ap.add_argument("--block-samples", type=int, default=65536)
    a = ap.parse_args()
    short = peak_rss_mb(a.short_s, a.rate_hz, a.model, a.decimation, a.block_samples)
    long = peak_rss_mb(a.long_s, a.rate_hz, a.model, a.decimation, a.block_samples)
    print(json.dumps({"rate_hz": a.rate_hz, "model": a.model, "block_samples": a.block_samples,
                      "short_s": a.short_s, "long_s": a.long_s, "short": short, "long": long,
                      "peak_rss_ratio": long["peak_rss_mb"] / short["peak_rss_mb"]}, indent=1))


if __name__ == "__main__":
    main()
