"""Atomic outputs: write to a temporary file beside the target, then rename.

Nothing is overwritten unless ``force`` is true; a crash leaves either the old file or the
new one, never half of one.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from rings_payload.errors import OutputExistsError

_UMASK = os.umask(0)
os.umask(_UMASK)


def refuse_existing(paths, force: bool) -> None:
    for p in paths:
        if Path(p).exists() and not force:
            raise OutputExistsError(f"{p}: already exists; pass --force to overwrite it")


@contextlib.contextmanager
def atomic_path(path: str | Path, force: bool = False):
    """Yield a temporary path; on success it is renamed to ``path``."""
    path = Path(path)
    refuse_existing([path], force)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~_UMASK)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_text_atomic(path: str | Path, text: str, force: bool = False) -> None:
    with atomic_path(path, force) as tmp:
        tmp.write_text(text, encoding="utf-8")
