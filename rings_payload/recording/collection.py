"""SigMF collections (``.sigmf-collection``): the recordings of one session, with hashes."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from sigmf import __specification__ as SIGMF_VERSION

from rings_payload.errors import RecordingError
from rings_payload.recording import extension
from rings_payload.util import jsontext
from rings_payload.util.atomic import write_text_atomic


def write_collection(path: str | Path, meta_paths: list[Path], description: str,
                     force: bool = False) -> Path:
    """Write a ``.sigmf-collection`` naming each recording and its metadata's SHA-512."""
    path = Path(path)
    streams = []
    for mp in meta_paths:
        streams.append({
            "name": mp.name[: -len(".sigmf-meta")],
            "hash": hashlib.sha512(Path(mp).read_bytes()).hexdigest(),
        })
    doc = {"collection": {
        "core:version": SIGMF_VERSION,
        "core:description": description,
        "core:extensions": [extension.DECLARATION],
        "core:streams": streams,
    }}
    write_text_atomic(path, jsontext.dumps(doc), force=force)
    return path


def read_collection(path: str | Path) -> list[Path]:
    """The ``.sigmf-meta`` paths of a collection, with their hashes checked."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        streams = doc["collection"]["core:streams"]
    except FileNotFoundError as e:
        raise RecordingError(f"{path}: no such collection file") from e
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError) as e:
        raise RecordingError(
            f"{path}: not a SigMF collection (collection.core:streams): {e}") from e
    out = []
    for i, s in enumerate(streams):
        if not isinstance(s, dict) or "name" not in s:
            raise RecordingError(f"{path}: core:streams[{i}] has no 'name'")
        mp = path.parent / (s["name"] + ".sigmf-meta")
        if not mp.exists():
            raise RecordingError(f"{path}: core:streams[{i}] names {mp.name}, which is missing")
        if "hash" in s and hashlib.sha512(mp.read_bytes()).hexdigest() != s["hash"]:
            raise RecordingError(f"{path}: {mp.name} does not match its hash in the collection")
        out.append(mp)
    return out
