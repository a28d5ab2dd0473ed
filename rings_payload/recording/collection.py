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
    """Write a ``.sigmf-collection`` naming each recording and its metadata's SHA-512.

    Parameters
    ----------
    path : str or Path
        The collection file to write (atomically: a temporary file renamed when complete).
    meta_paths : list of Path
        The recordings' ``.sigmf-meta`` files, in the order the collection lists them.
        Each stream's ``name`` is the file name without ``.sigmf-meta`` (no folder: the
        reader looks for it beside the collection).
    description : str
        ``core:description`` of the collection.
    force : bool
        Overwrite an existing ``path``.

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
    ``core:streams[i].hash`` is the SHA-512 (hex) of the metadata file's bytes as they are
    now; the metadata holds the data file's own ``core:sha512``, so the collection pins
    both.  The collection declares the ``rings`` extension.
    """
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
    """The ``.sigmf-meta`` paths of a collection, with their hashes checked.

    Parameters
    ----------
    path : str or Path
        A ``.sigmf-collection`` file.

    Returns
    -------
    list of Path
        ``DIR/NAME.sigmf-meta`` for each ``core:streams`` entry, in its order (``DIR``: the
        collection's folder).

    Raises
    ------
    RecordingError
        The file is missing or is not a collection (``collection.core:streams``), a stream
        has no ``name``, names a missing file, or has a ``hash`` that the metadata file's
        SHA-512 does not match (a stream without ``hash`` is not checked).
    """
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


def expand_collections(inputs) -> list[Path]:
    """The ``.sigmf-meta`` paths of ``inputs``, each ``.sigmf-collection`` replaced by its
    recordings (:func:`read_collection`), in order.

    Parameters
    ----------
    inputs : iterable of str or Path
        ``.sigmf-meta`` files and ``.sigmf-collection`` files.

    Returns
    -------
    list of Path
    """
    paths = []
    for p in map(Path, inputs):
        paths.extend(read_collection(p) if p.name.endswith(".sigmf-collection") else [p])
    return paths

