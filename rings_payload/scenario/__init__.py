"""Scenarios: a TOML file, validated against a field table, in SI units with units in keys.

* :mod:`.fields` -- the field table (:data:`FIELDS`): every key, its kind, default, range and
  meaning; the validator, ``rings scenario check`` and docs/scenario.md all read it.
* :mod:`.sections` -- typed frozen sections made from the table (``scn.receiver.adc_bits``).
* :mod:`.model` -- :class:`Scenario` and :func:`from_dict` (the cross-field rules).
* :mod:`.receiver` -- ``[receiver]`` -> the firmware configuration.
* :mod:`.load` -- TOML text, files, the embedded default (the paper's case).
"""

from rings_payload.scenario.fields import FIELDS
from rings_payload.scenario.load import (
    PRESETS,
    default,
    default_text,
    dumps,
    load,
    loads,
    preset,
    preset_text,
)
from rings_payload.scenario.model import TABLE_SECTIONS, Scenario, from_dict
from rings_payload.scenario.receiver import firmware_config
from rings_payload.scenario.sections import (
    SECTION_CLASSES,
    Clock,
    FaultTable,
    Link,
    Noise,
    Propagation,
    Receiver,
    Session,
    Station,
    Target,
    Tone,
)
from rings_payload.util.fieldtable import REQUIRED, Field, check_table, check_value

__all__ = [
    "FIELDS", "PRESETS", "REQUIRED", "SECTION_CLASSES", "TABLE_SECTIONS", "Clock", "FaultTable",
    "Field", "Link", "Noise", "Propagation", "Receiver", "Scenario", "Session", "Station",
    "Target", "Tone",
    "check_table", "check_value", "default", "default_text", "dumps", "firmware_config",
    "from_dict", "load", "loads", "preset", "preset_text",
]
