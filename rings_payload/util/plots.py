"""The one place figures are written: tight layout, PNG at 110 dpi, atomically."""

from __future__ import annotations

from pathlib import Path

from rings_payload.util.atomic import atomic_path


def save_png(fig, path: str | Path, force: bool = False) -> Path:
    """Write ``fig`` to ``path`` (temporary file, then rename) and close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure (``tight_layout`` is applied first).
    path : str or pathlib.Path
        The PNG file.
    force : bool, optional
        Allow replacing an existing file.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    OutputExistsError
        ``path`` exists and ``force`` is false; the figure is then left open.
    """
    import matplotlib.pyplot as plt

    fig.tight_layout()
    with atomic_path(path, force) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return Path(path)
