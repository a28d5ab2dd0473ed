"""The numba cache follows the code a kernel is compiled from (firmware_model/jit.py).

numba's ``cache=True`` stamps a kernel's cache with its own module only: edit a helper the
kernel inlines from another module (or an njit function it calls there, or a constant it
freezes) and the next process runs the stale kernel.  Each step below is a new process (numba
starts cold, only the on-disk cache carries over), on a temporary package whose module ``b``
holds kernels built on module ``a``, twice: decorated with numba's ``njit(cache=True)``
(``trap``) and with :func:`firmware_model.jit.cached_njit_for` (``safe``).
"""

from __future__ import annotations

import importlib
import json
import os
import pkgutil
import subprocess
import sys
import textwrap

import pytest
from numba.core.dispatcher import Dispatcher

from firmware_model.jit import dependency_files

DECORATORS = {  # each package's njit
    "trap": "from numba import njit as _njit\n\n\n"
            "def njit(**kw):\n    return _njit(cache=True, **kw)\n",
    "safe": "from firmware_model.jit import cached_njit_for\n\n"
            "njit = cached_njit_for([__package__])\n",
}

A = '''
from {pkg}.deco import njit

K = {k}


@njit(inline="always")
def helper(x):
    return x + {k}


@njit()
def callee(x):
    return 10.0 * x + {k}
'''

B = '''
from {pkg}.a import K, callee, helper
from {pkg}.deco import njit


@njit()
def inlined(x):
    return helper(x)


@njit()
def called(x):
    return callee(x)


@njit()
def constant(x):
    return x * K
'''

RUN = '''
import json, sys
sys.path.insert(0, {root!r})
out = {{}}
for pkg in ("trap", "safe"):
    b = __import__(pkg + ".b", fromlist=["b"])
    out[pkg] = {{name: [getattr(b, name)(2.0), sum(getattr(b, name).stats.cache_hits.values())]
                for name in ("inlined", "called", "constant")}}
print(json.dumps(out))
'''


def _write_packages(root, k):
    for pkg, deco in DECORATORS.items():
        d = root / pkg
        d.mkdir(exist_ok=True)
        (d / "__init__.py").write_text("")
        (d / "deco.py").write_text(deco)
        (d / "a.py").write_text(textwrap.dedent(A.format(pkg=pkg, k=k)))
        (d / "b.py").write_text(textwrap.dedent(B.format(pkg=pkg)))


def _run(root, cache):
    """One cold process: every kernel's value at 2.0 and whether it came from the cache."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    r = subprocess.run([sys.executable, "-c", RUN.format(root=str(root))], env=env,
                       capture_output=True, text=True, timeout=300, check=False)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_an_edit_of_a_dependency_recompiles_the_kernel(tmp_path):
    root, cache = tmp_path / "src", tmp_path / "cache"
    root.mkdir()
    _write_packages(root, k="1.0")
    first = _run(root, cache)
    fresh = {"inlined": [3.0, 0], "called": [21.0, 0], "constant": [2.0, 0]}  # compiled
    assert first == {"trap": fresh, "safe": fresh}

    again = _run(root, cache)  # nothing edited: both caches serve every kernel
    cached = {name: [v, 1] for name, (v, _) in fresh.items()}
    assert again == {"trap": cached, "safe": cached}

    _write_packages(root, k="5.0")  # module a edited alone; b untouched
    after = _run(root, cache)
    # the trap: numba's own cache still serves the kernels compiled from the old a
    assert after["trap"] == cached
    # the dependency stamp recompiles them: the new helper, callee and constant
    assert after["safe"] == {"inlined": [7.0, 0], "called": [25.0, 0], "constant": [10.0, 0]}


def test_dependencies_are_the_project_modules_imported_transitively():
    from rings_payload.correlator import rotation

    deps = {p.relative_to(p.parents[1]).as_posix()
            for p in dependency_files(rotation.__file__, rotation.__name__,
                                      ["rings_payload", "firmware_model"])}
    # the kernels' own module, what they inline or call, what that imports in turn
    for want in ("correlator/rotation.py", "numerics/phasor.py", "geometry/delaypoly.py",
                 "numerics/splitphase.py", "recording/indexmap.py", "numerics/jit.py",
                 "firmware_model/jit.py", "rings_payload/__init__.py"):
        assert want in deps, want
    assert not any("site-packages" in d or d.startswith("numpy/") for d in deps)
    # firmware_model's kernels follow firmware_model only (it imports nothing else)
    from firmware_model import receiver

    fw = dependency_files(receiver.__file__, receiver.__name__, ["firmware_model"])
    names = {p.name for p in fw}
    assert {"receiver.py", "mixer.py", "cic.py", "nco.py", "formats.py"} <= names
    assert all(p.parent.name == "firmware_model" for p in fw)


def _kernel_modules():
    import firmware_model
    import rings_payload

    for pkg in (rings_payload, firmware_model):
        for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."):
            yield m.name


@pytest.mark.parametrize("package", ["rings_payload", "firmware_model"])
def test_every_project_kernel_uses_the_dependency_stamped_cache(package):
    """No kernel left on numba's ``cache=True`` (nor uncached)."""
    seen = 0
    for name in _kernel_modules():
        if not name.startswith(package + "."):
            continue
        mod = importlib.import_module(name)
        for obj in vars(mod).values():
            if isinstance(obj, Dispatcher) and obj.py_func.__module__ == name:
                seen += 1
                cache = type(obj._cache)
                assert cache.__module__ == "firmware_model.jit", (name, obj.py_func.__name__)
    assert seen >= 10
