"""The kernels compute the same bits whatever the process compiled before them.

numba compiles its complex product (``z * w``) once per process and reuses it in every later
kernel with the floating-point flags of the kernel that first needed it: FMA-contracted after
a ``fastmath={"contract"}`` kernel (the fringe rotation, the FX phasors), not after a plain
one.  A kernel's output then depended on the compile order, and through the on-disk cache
on what earlier processes had compiled (1-ulp differences in the tone phases).  The
rotation and FX kernels now write their products out (:mod:`rings_payload.numerics.phasor`).

Two cold processes (each its own empty cache) run the same kernels in opposite orders: a
plain kernel that uses numba's product (the sky chains) first, or the contracting ones
first.  Every output must be bit-identical.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

SCRIPT = r'''
import hashlib, json, sys
import numpy as np
from rings_payload.correlator import fx, rotation
from rings_payload.numerics import phasor

rng = np.random.default_rng(7)
N, L = 4096, 1024
bs = np.arange(0, N, L, dtype=np.int64)
bl = np.full(bs.size, L, dtype=np.int64)
# a curved phase (the exact chains) and nearly linear ones (rows x columns, or linear)
coef = np.array([[0.1, 0.0123, 3e-7], [0.2, -0.021, 0.0], [0.3, 0.031, 1e-13],
                 [0.4, 0.047, 2e-9]])


def rotate(raw):
    out = np.zeros(N, dtype=np.complex128)
    rotation._rotate_blocks(raw, 0, bs, bl, bs, 0, 0, bs.size, coef, 1e-8,
                            out.view(np.float64), np.full(bs.size, -1, dtype=np.int64),
                            np.zeros((0, L), dtype=np.complex128))
    return out


def run(name):
    if name == "sky":  # plain: numba's own complex product
        out = np.zeros(N, dtype=np.complex128)
        phasor.chains_add(out, 0, N, 0.25, 0.0173, 1e-9, 0.7)
        return out
    if name == "rot_f32":
        return rotate(rng_f32)
    if name == "rot_i16":
        return rotate(rng_i16)
    pr, pi = np.empty(N), np.empty(N)
    fx._delay_phasors(-0.0123, N, pr, pi)
    return np.concatenate([pr, pi])


rng_f32 = rng.standard_normal(2 * N).astype(np.float32)
rng_i16 = np.round(rng.standard_normal(2 * N) * 3000).astype(np.int16)
print(json.dumps({n: hashlib.sha256(run(n).tobytes()).hexdigest()
                  for n in sys.argv[1].split(",")}))
'''


def _start(order, cache):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    return subprocess.Popen([sys.executable, "-c", SCRIPT, ",".join(order)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_outputs_do_not_depend_on_what_was_compiled_before(tmp_path):
    orders = (["sky", "rot_f32", "rot_i16", "fx"], ["fx", "rot_i16", "rot_f32", "sky"])
    procs = [_start(o, tmp_path / f"cache{i}") for i, o in enumerate(orders)]
    results = []
    for p in procs:
        out, err = p.communicate(timeout=600)
        assert p.returncode == 0, err
        results.append(json.loads(out.strip().splitlines()[-1]))
    assert results[0] == results[1]
