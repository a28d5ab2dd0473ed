"""JSON text for files people read (SigMF metadata, collections, reports): objects one key
per line, indented; arrays of plain values on one line.

``json.dumps(obj, indent=...)`` runs Python's pure-Python encoder over every element (a
SigMF file of a long session holds tens of thousands of latch words and FTWs, ~30 ms);
here only the object structure is walked in Python and each array of scalars goes through
the C encoder in one call.  The result parses to the same object as ``json.dumps(obj)``.
"""

from __future__ import annotations

import json

_SCALARS = (str, int, float, bool, type(None))


def dumps(obj, indent: int = 1, default=None, _level: int = 0) -> str:
    """``obj`` as JSON text (see module docstring); ``default`` as for :func:`json.dumps`.

    Parameters
    ----------
    obj : object
        Dicts, lists and tuples are laid out here; anything else goes to ``json.dumps``.
    indent : int, optional
        Spaces per nesting level.
    default : callable, optional
        Converter for objects JSON cannot encode (as :func:`json.dumps`).
    _level : int, optional
        Nesting depth (internal, for the recursion).

    Returns
    -------
    str
        The text: one key per line; a list or tuple of plain scalars (``str``, ``int``,
        ``float``, ``bool``, None) on one line; other lists one element per line.

    Notes
    -----
    Keys are written as ``json.dumps(str(k))``, so non-string keys differ from
    ``json.dumps``: ``True`` and ``None`` become ``"True"`` and ``"None"`` (``json``
    writes ``"true"``, ``"null"``); integer and finite float keys agree.

    Examples
    --------
    >>> print(dumps({"f": [1.0, 2.0], "g": {"h": "x"}}))
    {
     "f": [1.0, 2.0],
     "g": {
      "h": "x"
     }
    }
    """
    pad = " " * (indent * (_level + 1))
    end = " " * (indent * _level)
    if isinstance(obj, dict):
        if not obj:
            return "{}"
        items = [f"{pad}{json.dumps(str(k))}: {dumps(v, indent, default, _level + 1)}"
                 for k, v in obj.items()]
        return "{\n" + ",\n".join(items) + "\n" + end + "}"
    if isinstance(obj, (list, tuple)):
        if all(isinstance(v, _SCALARS) for v in obj):
            return json.dumps(list(obj), default=default)
        items = [pad + dumps(v, indent, default, _level + 1) for v in obj]
        return "[\n" + ",\n".join(items) + "\n" + end + "]"
    return json.dumps(obj, default=default)
