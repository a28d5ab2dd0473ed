"""SigMF writer and reader (SigMF specification v1.2.x).

Writer: streams sample blocks to ``NAME.sigmf-data`` (through a temporary file, renamed
when complete), hashes them on the way (``core:sha512``), then writes ``NAME.sigmf-meta``
atomically after checking it against the sigmf-python schema.  Reader: parses and validates
the metadata, checks the ``rings`` extension, and memory-maps the samples (raw integers, no
autoscaling; sigmf-python would scale by 2^-(N-1)).  Nanosecond ``core:datetime`` digits are
parsed here, since ``sigmf``'s parser stops at microseconds.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import jsonschema
import numpy as np
from sigmf import __specification__ as SIGMF_VERSION
from sigmf import schema as sigmf_schema

from rings_payload.errors import RecordingError, ScenarioError
from rings_payload.geometry.timebase import parse_utc
from rings_payload.recording import extension
from rings_payload.util import jsontext
from rings_payload.util.atomic import _UMASK, refuse_existing, write_text_atomic

#: datatype -> (numpy dtype of one component, components per sample)
DATATYPES = {
    "ci16_le": (np.dtype("<i2"), 2),
    "ci8": (np.dtype("i1"), 2),
    "cf32_le": (np.dtype("<f4"), 2),
    # wider or unsigned words: the golden vectors' intermediate stages and ADC codes
    "ci32_le": (np.dtype("<i4"), 2),
    "cu16_le": (np.dtype("<u2"), 2),
}


@functools.cache
def _validator():
    schema = sigmf_schema.get_schema()
    return jsonschema.validators.validator_for(schema)(schema)


def validate_meta(meta: dict) -> None:
    """Check metadata as ``sigmf.validate.validate`` does (schema, declared extension
    namespaces, sorted ``core:sample_start``) but with the schema compiled once: sigmf
    re-checks the schema itself on every call (~90 ms).  Raises ``ValueError``."""
    err = jsonschema.exceptions.best_match(_validator().iter_errors(meta))
    if err is not None:
        raise err
    declared = {"core"} | {x.get("name") for x in meta["global"].get("core:extensions", [])}
    used = {k.split(":")[0] for k in meta["global"] if ":" in k}
    for key in ("captures", "annotations"):
        for item in meta.get(key, []):
            used |= {k.split(":")[0] for k in item if ":" in k}
        starts = [item.get("core:sample_start", 0) for item in meta.get(key, [])]
        if starts != sorted(starts):
            raise ValueError(f"{key} are not sorted by core:sample_start")
    if used - declared:
        raise ValueError(f"undeclared extension namespaces: {sorted(used - declared)}")


def paths_for(base: str | Path) -> tuple[Path, Path]:
    base = Path(base)
    return base.with_name(base.name + ".sigmf-data"), base.with_name(base.name + ".sigmf-meta")


class RecordingWriter:
    """Stream samples into a SigMF recording; call :meth:`finish` with the metadata."""

    def __init__(self, base: str | Path, datatype: str, force: bool = False):
        if datatype not in DATATYPES:
            raise RecordingError(f"datatype {datatype!r}: accepted: {', '.join(DATATYPES)}")
        self.data_path, self.meta_path = paths_for(base)
        refuse_existing([self.data_path, self.meta_path], force)
        self.force = force
        self.datatype = datatype
        self._dtype, self._ncomp = DATATYPES[datatype]
        self.data_path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{self.data_path.name}.", suffix=".tmp",
                                   dir=self.data_path.parent)
        self._tmp = Path(tmp)
        self._fh = os.fdopen(fd, "wb")
        self._sha = hashlib.sha512()
        self.samples_written = 0

    def write(self, block: np.ndarray) -> None:
        """Append samples: interleaved integers for ``ci*``, complex for ``cf32_le``."""
        if self.datatype == "cf32_le":
            raw = np.ascontiguousarray(block, dtype=np.complex64).view(np.float32).astype("<f4")
        else:
            raw = np.ascontiguousarray(block).astype(self._dtype)
        b = raw.tobytes()
        self._fh.write(b)
        self._sha.update(b)
        self.samples_written += raw.size // self._ncomp

    def finish(self, global_fields: dict, captures: list, annotations: list) -> Path:
        self._fh.close()
        meta = {
            "global": {
                "core:datatype": self.datatype,
                "core:version": SIGMF_VERSION,
                "core:sha512": self._sha.hexdigest(),
                "core:num_channels": 1,
                **global_fields,
            },
            "captures": captures,
            "annotations": annotations,
        }
        try:
            validate_meta(meta)
        except (ValueError, jsonschema.exceptions.ValidationError) as e:  # a programming error
            self.abort()
            raise RecordingError(f"{self.meta_path}: metadata fails the SigMF schema: {e}") from e
        os.chmod(self._tmp, 0o666 & ~_UMASK)
        os.replace(self._tmp, self.data_path)
        write_text_atomic(self.meta_path, jsontext.dumps(meta), force=self.force)
        return self.meta_path

    def abort(self) -> None:
        """Discard the partial data file."""
        if not self._fh.closed:
            self._fh.close()
        self._tmp.unlink(missing_ok=True)


@dataclass
class Recording:
    """An opened recording: validated metadata and memory-mapped samples."""

    meta_path: Path
    data_path: Path
    meta: dict
    start: np.datetime64

    @property
    def glob(self) -> dict:
        return self.meta["global"]

    @property
    def datatype(self) -> str:
        return self.glob["core:datatype"]

    @property
    def sample_rate_hz(self) -> float:
        return float(self.glob["core:sample_rate"])

    def close(self) -> None:
        """Close the data file if :meth:`read` opened it (a later read reopens it)."""
        fh = self.__dict__.pop("_fh", None)
        if fh is not None:
            fh.close()

    def __del__(self):
        self.close()

    @functools.cached_property
    def n_samples(self) -> int:
        dt, nc = DATATYPES[self.datatype]
        return os.path.getsize(self.data_path) // (dt.itemsize * nc)

    def read(self, start: int, count: int, out: np.ndarray | None = None) -> np.ndarray:
        """The interleaved components of samples ``start .. start+count-1`` (no scaling),
        read from the file (not memory-mapped: pages read stay out of the process's
        resident set, so memory does not grow with what has been read).  ``out``: a
        contiguous buffer of the file's component type to read into (its first
        components are returned), to save allocating one per read."""
        dt, nc = DATATYPES[self.datatype]
        start = max(0, int(start))
        count = max(0, min(int(count), self.n_samples - start))
        fh = self.__dict__.get("_fh")
        if fh is None:
            fh = self.__dict__["_fh"] = open(self.data_path, "rb")  # noqa: SIM115
        fh.seek(start * nc * dt.itemsize)
        if out is None or out.dtype != dt or out.size < nc * count:
            return np.fromfile(fh, dtype=dt, count=nc * count)
        view = out[: nc * count]
        got = fh.readinto(memoryview(view).cast("B"))
        return view[: got // dt.itemsize]

    @functools.cached_property
    def _segments(self) -> list[tuple[int, int, int]]:
        return self._read_segments()

    def segments(self) -> list[tuple[int, int, int]]:
        """:meth:`_read_segments`, parsed once."""
        return self._segments

    def _read_segments(self) -> list[tuple[int, int, int]]:
        """Contiguous runs of the recording as ``(sample_start, global_index, count)``.

        Each SigMF capture starts a run: ``core:sample_start`` is its first sample in the
        data file, ``core:global_index`` that sample's index in the payload's uninterrupted
        sample stream (default: equal to ``sample_start``).  A jump of ``global_index``
        beyond the previous run's end is data the payload lost (frames dropped)."""
        caps = self.meta.get("captures") or [{}]
        n = self.n_samples
        out = []
        for i, c in enumerate(caps):
            s0 = int(c.get("core:sample_start", 0))
            g0 = int(c.get("core:global_index", s0))
            s1 = int(caps[i + 1].get("core:sample_start", n)) if i + 1 < len(caps) else n
            if s1 > s0:
                out.append((s0, g0, s1 - s0))
        return out

    def samples(self, start: int, count: int) -> np.ndarray:
        """``count`` complex samples from ``start`` (complex128, in recorded units)."""
        r = self.read(start, count).astype(np.float64)
        return r[0::2] + 1j * r[1::2]


def load_meta(meta_path: Path) -> dict:
    """Parse a ``.sigmf-meta`` file; a missing, unreadable or non-SigMF file is one line."""
    try:
        meta = json.loads(Path(meta_path).read_text(encoding="utf-8"))
    except FileNotFoundError as e:
        raise RecordingError(f"{meta_path}: no such file") from e
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise RecordingError(f"{meta_path}: not readable JSON metadata: {e}") from e
    if not isinstance(meta, dict) or not isinstance(meta.get("global"), dict):
        raise RecordingError(f"{meta_path}: no 'global' object; not SigMF metadata")
    return meta


def check_schema(meta: dict, meta_path: Path) -> None:
    """:func:`validate_meta`, its failure as one line naming the JSON path."""
    try:
        validate_meta(meta)
    except (ValueError, jsonschema.exceptions.ValidationError) as e:
        where = getattr(e, "json_path", "")
        msg = getattr(e, "message", str(e)).splitlines()[0]
        if len(msg) > 160:
            msg = msg[:157] + "..."
        at = f" at {where}" if where else ""
        raise RecordingError(f"{meta_path}: fails the SigMF schema{at}: {msg}") from e


def open_recording(meta_path: str | Path, verify_hash: bool = True) -> Recording:
    """Open and validate one recording; every problem is a one-line :class:`RecordingError`."""
    meta_path = Path(meta_path)
    if not meta_path.name.endswith(".sigmf-meta"):
        raise RecordingError(f"{meta_path}: not a .sigmf-meta file")
    meta = load_meta(meta_path)
    glob = meta["global"]
    exts = glob.get("core:extensions", [])
    decl = [x.get("name") for x in exts if isinstance(x, dict)] if isinstance(exts, list) else []
    if extension.NAME not in decl:
        raise RecordingError(f"{meta_path}: the 'rings' extension is not declared in "
                             "core:extensions; this is not a RINGS recording")
    check_schema(meta, meta_path)
    if glob.get("core:datatype") not in DATATYPES:
        raise RecordingError(
            f"{meta_path}: core:datatype = {glob.get('core:datatype')!r}; accepted: "
            + ", ".join(DATATYPES))
    if "core:sample_rate" not in glob:
        raise RecordingError(f"{meta_path}: core:sample_rate missing")
    problems = extension.check_global(glob, str(meta_path))
    if problems:
        raise RecordingError(problems[0])
    caps = meta.get("captures") or []
    if not caps or "core:datetime" not in caps[0]:
        raise RecordingError(f"{meta_path}: the first capture has no core:datetime")
    try:
        start = parse_utc(caps[0]["core:datetime"], f"{meta_path}: captures[0].core:datetime")
    except ScenarioError as e:
        raise RecordingError(str(e)) from e
    data_path = meta_path.with_name(meta_path.name[: -len(".sigmf-meta")] + ".sigmf-data")
    if not data_path.exists():
        raise RecordingError(f"{data_path}: data file missing (named by {meta_path.name})")
    dt, nc = DATATYPES[glob["core:datatype"]]
    size = os.path.getsize(data_path)
    if size % (dt.itemsize * nc):
        raise RecordingError(f"{data_path}: size {size} B is not a whole number of "
                             f"{glob['core:datatype']} samples ({dt.itemsize * nc} B each)")
    if verify_hash and "core:sha512" in glob:
        verify_sha512(data_path, glob["core:sha512"], meta_path)
    return Recording(meta_path, data_path, meta, start)


_VERIFIED: set[tuple] = set()  # (path, size, mtime_ns, sha512) this process has checked


def verify_sha512(data_path: Path, expected: str, meta_path: Path, cache: bool = True) -> None:
    """Check a data file against its ``core:sha512``.  A file this process has already
    verified and that is unchanged since (same size and modification time) is not read
    again (``cache=False`` reads it anyway)."""
    st = os.stat(data_path)
    key = (str(Path(data_path).resolve()), st.st_size, st.st_mtime_ns, expected)
    if cache and key in _VERIFIED:
        return
    h = hashlib.sha512()
    with open(data_path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 22), b""):
            h.update(chunk)
    if h.hexdigest() != expected:
        raise RecordingError(f"{data_path}: SHA-512 does not match core:sha512 in "
                             f"{Path(meta_path).name}; the data file is corrupt or was replaced")
    _VERIFIED.add(key)


ARCHIVE_MEMBER_SUFFIXES = (".sigmf-meta", ".sigmf-data", ".sigmf-collection")


def extract_archive(path: str | Path) -> list[Path]:
    """Unpack a SigMF archive (``.sigmf``: a tar of recordings) into a private temporary
    directory and return its ``.sigmf-meta`` files.  Every member is checked first: an
    absolute name, a ``..`` component, a link or device, or a file that is not SigMF is
    refused with one line naming the archive and the member; nothing is extracted then."""
    import atexit
    import shutil
    import tarfile
    from pathlib import PurePosixPath

    path = Path(path)
    try:
        tf = tarfile.open(path, "r:*")
    except FileNotFoundError as e:
        raise RecordingError(f"{path}: no such archive") from e
    except (tarfile.TarError, OSError) as e:
        why = str(e).splitlines()[0].rstrip(":")
        raise RecordingError(f"{path}: not a SigMF archive (tar): {why}; accepted: a tar of "
                             ".sigmf-meta/.sigmf-data files") from e
    with tf:
        members = tf.getmembers()
        for m in members:
            name = PurePosixPath(m.name)
            if name.is_absolute() or ".." in name.parts:
                raise RecordingError(f"{path}: archive member {m.name!r} escapes the archive "
                                     "('..' or an absolute path); accepted: relative names "
                                     "inside it")
            if m.isdir():
                continue
            if not m.isfile():
                raise RecordingError(f"{path}: archive member {m.name!r} is a link or special "
                                     "file; accepted: regular files")
            if not m.name.endswith(ARCHIVE_MEMBER_SUFFIXES):
                raise RecordingError(f"{path}: archive member {m.name!r}; accepted: "
                                     + ", ".join(ARCHIVE_MEMBER_SUFFIXES))
        out = Path(tempfile.mkdtemp(prefix="rings-archive-"))
        atexit.register(shutil.rmtree, out, True)
        for m in members:
            if m.isfile():
                dest = out / m.name
                dest.parent.mkdir(parents=True, exist_ok=True)
                src = tf.extractfile(m)
                with open(dest, "wb") as fh:
                    shutil.copyfileobj(src, fh)
    metas = sorted(out.rglob("*.sigmf-meta"))
    if not metas:
        raise RecordingError(f"{path}: the archive holds no .sigmf-meta file")
    return metas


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
