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
    """``obj`` as JSON text (see module docstring); ``default`` as for :func:`json.dumps`."""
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
