"""SigMF core as this project uses it (specification v1.2.x): the datatypes it reads and
writes, metadata validation against sigmf-python's schema, and the file names of a recording."""

from __future__ import annotations

import functools
from pathlib import Path

import jsonschema
import numpy as np
from sigmf import schema as sigmf_schema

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
