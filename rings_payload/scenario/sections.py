"""Typed, frozen sections of a scenario, made from the field table (one source of truth).

Every section of :data:`~.fields.FIELDS` becomes a frozen dataclass whose attributes are its
keys, in table order, with the Python type of each field's kind (``float``, ``int``,
``str``, ``bool``; a choice or a name is a ``str``): ``scn.receiver.nco_acc_bits``, not
``scn.receiver["nco_acc_bits"]``.  Instances are made only from checked tables
(:func:`~.fields.check_table`), so their values are always in range.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from rings_payload.scenario.fields import FIELDS
from rings_payload.util.fieldtable import Field

_TYPES = {"float": float, "int": int, "str": str, "bool": bool, "choice": str, "name": str}


class Section:
    """Behaviour shared by every section class."""

    def as_dict(self, drop_nan: bool = False) -> dict[str, Any]:
        """The section as a plain mapping, in table order (``drop_nan``: leave out the
        optional floats that are not set, as a TOML file would)."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        if drop_nan:
            d = {k: v for k, v in d.items() if not (isinstance(v, float) and math.isnan(v))}
        return d


def _section_class(name: str, fields: tuple[Field, ...]) -> type:
    """The frozen, keyword-only dataclass of section ``name``, its docstring listing the
    fields."""
    doc = f"The ``[{name}]`` section of a scenario (field table: ``FIELDS[{name!r}]``).\n\n"
    doc += "\n".join(f"* ``{f.key}`` ({f.kind}): {f.doc}" for f in fields)
    cls = dataclasses.make_dataclass(
        name.title().replace("_", ""),
        [(f.key, _TYPES[f.kind]) for f in fields],
        bases=(Section,), frozen=True, kw_only=True,
        namespace={"__doc__": doc, "__module__": __name__})
    return cls


Session = _section_class("session", FIELDS["session"])
Station = _section_class("station", FIELDS["stations[]"])
Target = _section_class("target", FIELDS["target"])
Link = _section_class("link", FIELDS["link"])
Tone = _section_class("tone", FIELDS["tones[]"])
Receiver = _section_class("receiver", FIELDS["receiver"])
Noise = _section_class("noise", FIELDS["noise"])
Clock = _section_class("clock", FIELDS["clock"])
Propagation = _section_class("propagation", FIELDS["propagation"])
FaultTable = _section_class("faults", FIELDS["faults"])
FaultTable.__name__ = FaultTable.__qualname__ = "FaultTable"

#: section name in the TOML file -> its class (arrays of tables: the class of one entry)
SECTION_CLASSES = {"session": Session, "stations": Station, "target": Target, "link": Link,
                   "tones": Tone, "receiver": Receiver, "noise": Noise, "clock": Clock,
                   "propagation": Propagation, "faults": FaultTable}
