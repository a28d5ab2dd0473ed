"""The receiver's configuration parameters, declared once: name, type, default, legal values,
unit, meaning and the scenario key each is set from.

Every stage configuration (:class:`~firmware_model.adc.AdcConfig`,
:class:`~firmware_model.nco.NcoConfig`, :class:`~firmware_model.cic.CicConfig`,
:class:`~firmware_model.fir.FirConfig`, :class:`~firmware_model.timestamp.TimestampConfig`
and :class:`~firmware_model.receiver.FirmwareConfig`, which holds them) is a frozen
dataclass whose fields are made by :func:`param`: a ``dataclasses.field`` carrying a
:class:`Param` in its metadata.  From those declarations come

* the range checks of every configuration's ``__post_init__`` (:func:`check`: one-line
  errors naming the parameter, the value and what it accepts),
* the scenario's ``[receiver]`` keys that set them (``rings_payload.scenario.fields``) and
  the bridge from a scenario to a :class:`~firmware_model.receiver.FirmwareConfig`
  (:func:`configure`),
* the parameter table of ``firmware_model/README.md`` (:mod:`firmware_model.datasheet`,
  which also rewrites it: ``python -m firmware_model.datasheet``).

Checks that relate two parameters (a 2-bit ``vlbi2`` ADC, register widths) stay in the
configuration that owns them, after :func:`check`.  This module imports nothing from
``rings_payload``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any

INF = math.inf
META_KEY = "firmware_model.param"  #: the metadata key of a declared dataclass field


@dataclass(frozen=True)
class Param:
    """One configuration parameter as declared (see :func:`param`).

    ``name`` and ``stage`` are filled in when read through :func:`params` (the dataclass
    field's name and its configuration's ``STAGE``); ``kind`` is the Python type of the
    default (``int``, ``float`` or ``str``).
    """

    default: Any
    kind: type
    doc: str
    unit: str = ""
    lo: float = -INF
    hi: float = INF
    lo_open: bool = False
    choices: tuple = ()
    odd: bool = False
    key: str | None = None
    scenario_doc: str | None = None
    key_map: Mapping | None = None
    name: str = ""
    stage: str = ""

    @property
    def label(self) -> str:
        """How errors name the parameter: ``"<stage> <name>"``, e.g. ``"adc bits"``."""
        return f"{self.stage} {self.name}".strip()

    def accepted(self) -> str:
        """The legal values in words, as the errors and the table print them."""
        if self.choices:
            return ", ".join(str(c) for c in self.choices)
        lo, hi = number_text(self.lo), number_text(self.hi)
        odd = "odd, " if self.odd else ""
        if self.hi == INF:
            return f"{odd}{'>' if self.lo_open else '>='} {lo}"
        if self.lo == -INF:
            return f"{odd}<= {hi}"
        return f"{odd}{lo}{' (excluded)' if self.lo_open else ''} to {hi}"

    def problem(self, value: Any) -> str | None:
        """Why ``value`` is not legal (None when it is)."""
        if self.kind is int:
            ok_type = isinstance(value, Integral) and not isinstance(value, bool)
        elif self.kind is float:
            ok_type = isinstance(value, Real) and not isinstance(value, bool)
        else:
            ok_type = isinstance(value, self.kind)
        if not ok_type:
            return f"not {'an' if self.kind is int else 'a'} {self.kind.__name__}"
        if self.choices:
            return None if value in self.choices else "unknown value"
        if value != value or not (self.lo <= value <= self.hi):  # NaN is never in range
            return "out of range"
        if self.lo_open and value == self.lo:
            return "out of range"
        if self.odd and value % 2 == 0:
            return "even"
        return None

    def error(self, value: Any) -> str:
        """The one-line error for an illegal ``value``."""
        return f"{self.label} = {value!r}; accepted: {self.accepted()}"

    def from_scenario(self, value: Any) -> Any:
        """The parameter's value for the scenario's value of :attr:`key` (through
        :attr:`key_map` where the scenario names it differently; a value that map does
        not list leaves the default)."""
        if self.key_map is None:
            return value
        return self.key_map.get(value, self.default)


def number_text(x: float) -> str:
    """A bound as printed: ``2^k`` and ``2^k - 1`` for the large powers of two."""
    if isinstance(x, int) and abs(x) >= 1 << 20:
        for k in range(20, 128):
            if abs(x) in (1 << k, (1 << k) - 1):
                return ("-" if x < 0 else "") + f"2^{k}" + (" - 1" if abs(x) & 1 else "")
    return str(x) if isinstance(x, int) else f"{x:g}"


def param(default: Any, *, doc: str, unit: str = "", lo: float = -INF, hi: float = INF,
          lo_open: bool = False, choices: tuple = (), odd: bool = False,
          key: str | None = None, scenario_doc: str | None = None,
          key_map: Mapping | None = None) -> Any:
    """A dataclass field declaring one configuration parameter.

    Parameters
    ----------
    default : int, float or str
        The default value; its type is the parameter's type.
    doc : str
        What the parameter means (one line).
    unit : str
        Its unit or number format.
    lo, hi : float
        Legal range, inclusive (``lo_open``: ``lo`` itself excluded).
    lo_open : bool
        ``lo`` itself is not legal (a range ``(lo, hi]``).
    choices : tuple
        The legal values, instead of a range.
    odd : bool
        Only odd integers are legal.
    key : str, optional
        The scenario ``[receiver]`` key that sets it (None: not set from a scenario).
    scenario_doc : str, optional
        The scenario key's description, where it is not ``"firmware: " + doc``.
    key_map : Mapping, optional
        Scenario value -> parameter value, where the scenario key is not the value itself.

    Returns
    -------
    dataclasses.Field
        The field, with the :class:`Param` in ``metadata[META_KEY]``.
    """
    kind = type(default)
    if kind not in (int, float, str):
        raise TypeError(f"parameter default {default!r}: accepted: an int, float or str")
    p = Param(default, kind, doc, unit, lo, hi, lo_open, tuple(choices), odd, key,
              scenario_doc, None if key_map is None else dict(key_map))
    if not choices and kind is not str and math.isinf(lo) and math.isinf(hi):
        raise ValueError(f"parameter {doc!r}: declare its legal range or choices")
    if p.problem(default) is not None:
        raise ValueError(f"parameter {doc!r}: default {p.error(default)}")
    return dataclasses.field(default=default, metadata={META_KEY: p})


def params(config: Any) -> tuple[Param, ...]:
    """The declared parameters of a configuration class or instance, in field order (its
    nested configurations not included; see :func:`walk`)."""
    cls = config if isinstance(config, type) else type(config)
    stage = getattr(cls, "STAGE", "")
    return tuple(dataclasses.replace(f.metadata[META_KEY], name=f.name, stage=stage)
                 for f in dataclasses.fields(cls) if META_KEY in f.metadata)


def _nested(f: dataclasses.Field) -> type | None:
    """The configuration class a field holds (made by ``default_factory``), or None."""
    cls = f.default_factory
    if isinstance(cls, type) and dataclasses.is_dataclass(cls):
        return cls
    return None


def walk(config: type, path: str = "") -> Iterator[tuple[str, Param]]:
    """``(dotted path, Param)`` of every parameter of ``config`` and of the configurations
    it holds, depth first in field order: ``("adc.bits", ...)``, ..., ``("output_bits",
    ...)``.

    Parameters
    ----------
    config : type
        A configuration class (a dataclass whose fields are made by :func:`param`, or hold
        nested configurations through ``default_factory``).
    path : str, default ""
        Prefix of the dotted paths (the nested configuration's field name and a dot).

    Yields
    ------
    tuple of (str, Param)
        The dotted path and the declaration, ``name`` and ``stage`` filled in.
    """
    for f in dataclasses.fields(config):
        if META_KEY in f.metadata:
            yield path + f.name, next(p for p in params(config) if p.name == f.name)
        elif (sub := _nested(f)) is not None:
            yield from walk(sub, f"{path}{f.name}.")


def check(config: Any) -> None:
    """Check every declared parameter of a configuration instance (called first in each
    ``__post_init__``).

    Raises
    ------
    ValueError
        One line naming the first illegal parameter, its value and what it accepts, e.g.
        ``"nco acc_bits = 70; accepted: 16 to 62"``.
    """
    for p in params(config):
        value = getattr(config, p.name)
        if p.problem(value) is not None:
            raise ValueError(p.error(value))


def configure(config: type, lookup: Callable[[str], Any]) -> Any:
    """An instance of ``config`` with every parameter that has a scenario key set from
    ``lookup(key)`` (nested configurations likewise; the others keep their defaults).

    Parameters
    ----------
    config : type
        A configuration class, e.g. :class:`~firmware_model.receiver.FirmwareConfig`.
    lookup : callable
        ``lookup(key)``: the scenario's value of a ``[receiver]`` key; passed through
        :meth:`Param.from_scenario` (its ``key_map``, if any).

    Returns
    -------
    object
        The configuration instance.

    Raises
    ------
    ValueError
        From the configurations' checks, for an illegal value.
    """
    kw = {}
    for f in dataclasses.fields(config):
        if META_KEY in f.metadata:
            p = f.metadata[META_KEY]
            if p.key is not None:
                kw[f.name] = p.from_scenario(lookup(p.key))
        elif (sub := _nested(f)) is not None:
            kw[f.name] = configure(sub, lookup)
    return config(**kw)
