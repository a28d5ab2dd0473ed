"""SigMF archives (``.sigmf`` tar files): extracted to a temporary folder to be read."""

from __future__ import annotations

import tempfile
from pathlib import Path

from rings_payload.errors import RecordingError

ARCHIVE_MEMBER_SUFFIXES = (".sigmf-meta", ".sigmf-data", ".sigmf-collection")


def extract_archive(path: str | Path) -> list[Path]:
    """Unpack a SigMF archive (``.sigmf``: a tar of recordings) to a temporary folder.

    Parameters
    ----------
    path : str or Path
        The archive (any compression ``tarfile`` reads).

    Returns
    -------
    list of Path
        Its ``.sigmf-meta`` files, sorted, in a private temporary folder removed when the
        process exits.

    Raises
    ------
    RecordingError
        The archive is missing or is not a tar; a member has an absolute name or a ``..``
        component, is a link or device, or is not a ``.sigmf-meta``, ``.sigmf-data`` or
        ``.sigmf-collection`` file (one line naming the archive and the member; every
        member is checked before anything is extracted); or it holds no ``.sigmf-meta``.
    """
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
