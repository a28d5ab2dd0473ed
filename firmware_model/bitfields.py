"""Bit fields of fixed-size frame headers made of little-endian 32-bit words, as data.

VLBI frame headers (VDIF, Mark 5B, and the RINGS downlink frame modelled on VDIF) are a few
32-bit words, each cut into unsigned integer fields.  Here a header format is a *table*: one
:class:`BitField` row per field, (word index, first bit, bit count, name, :class:`FieldInfo`
with meaning, source document and default), copied from the format's specification.  One
:class:`BitLayout` checks a table when it is built (words in range, fields inside their word,
no two fields sharing a bit, defaults that fit) and is the one packer and unpacker for every
format: vectorised with numpy, so that one call packs a single header (the framer, frame by
frame) or an array of them (the VDIF exporter, a chunk of frames for every thread).

The idea follows the header parser of the baseband library (mhvk/baseband,
``baseband.base.header.HeaderParser``: keyword -> (word index, bit index, bit length,
default)), which reads VDIF, Mark 5B and Mark 4 with one mechanism.

Bit numbering (VDIF specification 1.1.1, 2014, vlbi.org): word ``w`` is bytes ``4w .. 4w+3``
of the header, read as a little-endian unsigned 32-bit integer; bit 0 is its least
significant bit, bit 31 its most significant.  A field of ``n_bits`` bits starting at
``first_bit`` holds ``(word >> first_bit) & (2**n_bits - 1)``.  Fields are unsigned.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np

#: bits in one header word
WORD_BITS = 32


class FieldInfo(NamedTuple):
    """What a field means and where its definition comes from.

    Attributes
    ----------
    meaning : str
        The field's meaning and unit, one line.
    source : str
        The document (and its table or section) that defines the field's position.
    default : int
        The value packed when the field is not given.
    """

    meaning: str
    source: str
    default: int = 0


class BitField(NamedTuple):
    """One row of a header table: an unsigned field of one 32-bit word.

    Attributes
    ----------
    word : int
        Index of the word in the header, from 0.
    first_bit : int
        Bit index of the field's least significant bit in that word (bit 0 = LSB).
    n_bits : int
        Width of the field in bits, 1 to 32.
    name : str
        The field's name (the key of :meth:`BitLayout.pack` and :meth:`BitLayout.unpack`).
    info : FieldInfo
        Meaning, source document and default.
    """

    word: int
    first_bit: int
    n_bits: int
    name: str
    info: FieldInfo

    @property
    def max_value(self) -> int:
        """The largest value the field holds, ``2**n_bits - 1``."""
        return (1 << self.n_bits) - 1

    @property
    def word_mask(self) -> int:
        """The field's bits within its word, as a 32-bit mask."""
        return self.max_value << self.first_bit


class BitFieldError(ValueError):
    """A header value that the table cannot hold (one line: format, field, value, range)."""


class BitLayout:
    """A header format: a checked table of bit fields, with its packer and unpacker.

    Parameters
    ----------
    format_name : str
        Name of the format in error messages (``"VDIF"``, ``"RINGS frame"``).
    n_words : int
        Number of 32-bit words in the header.
    fields : sequence of BitField
        The table.  Bits that no field covers are packed as 0 and ignored when unpacking.

    Raises
    ------
    ValueError
        For a table that is not a layout: a repeated name, a word outside ``0 .. n_words-1``,
        a field not inside its 32-bit word, two fields sharing a bit, or a default that does
        not fit its field.

    Notes
    -----
    Word ``w`` is a little-endian unsigned 32-bit integer and bit 0 its least significant
    bit (the VDIF convention); see the module docstring.
    """

    def __init__(self, format_name: str, n_words: int, fields: Sequence[BitField]):
        self.format_name = format_name
        self.n_words = int(n_words)
        self.fields: tuple[BitField, ...] = tuple(fields)
        self._by_name: dict[str, BitField] = {}
        used = [0] * self.n_words
        for f in self.fields:
            where = f"{format_name} header table: field {f.name}"
            if f.name in self._by_name:
                raise ValueError(f"{where}: defined twice; accepted: unique names")
            if not 0 <= f.word < self.n_words:
                raise ValueError(f"{where}: word {f.word}; accepted: 0 to {self.n_words - 1}")
            if not (f.first_bit >= 0 and f.n_bits >= 1 and f.first_bit + f.n_bits <= WORD_BITS):
                raise ValueError(f"{where}: bits {f.first_bit} + {f.n_bits}; accepted: inside "
                                 f"a {WORD_BITS}-bit word")
            if used[f.word] & f.word_mask:
                raise ValueError(f"{where}: bits {f.first_bit}..{f.first_bit + f.n_bits - 1} "
                                 f"of word {f.word} overlap another field; accepted: disjoint")
            if not 0 <= f.info.default <= f.max_value:
                raise ValueError(f"{where}: default {f.info.default}; accepted: 0 to "
                                 f"{f.max_value}")
            used[f.word] |= f.word_mask
            self._by_name[f.name] = f

    @property
    def n_bytes(self) -> int:
        """Header length in bytes, ``4 * n_words``."""
        return 4 * self.n_words

    @property
    def names(self) -> tuple[str, ...]:
        """Field names in table order."""
        return tuple(f.name for f in self.fields)

    def __getitem__(self, name: str) -> BitField:
        """The row of field ``name`` (``KeyError`` naming the format if there is none)."""
        try:
            return self._by_name[name]
        except KeyError:
            raise KeyError(f"{self.format_name} header has no field {name!r}") from None

    def checked(self, name: str, value) -> np.ndarray:
        """``value`` as an unsigned array after checking that field ``name`` holds it.

        Parameters
        ----------
        name : str
            A field of the table.
        value : int, bool or array_like of int
            The value(s) to store.

        Returns
        -------
        numpy.ndarray
            ``uint64`` array of the value(s), same shape.

        Raises
        ------
        BitFieldError
            Unknown field, a value that is not an integer, or one outside
            ``0 .. 2**n_bits - 1``; the message names the format, the field, the (first
            offending) value and the accepted range.
        """
        if name not in self._by_name:
            raise BitFieldError(f"{self.format_name} header field {name!r}: unknown; "
                                f"accepted: {', '.join(self.names)}")
        f = self._by_name[name]
        a = np.asarray(value)
        if a.dtype.kind == "b":
            a = a.astype(np.uint8)
        if a.dtype.kind not in "iuO" or (a.dtype.kind == "O" and not all(
                isinstance(v, int | np.integer) for v in a.flat)):
            raise BitFieldError(f"{self.format_name} header field {name} = {value!r}; "
                                "accepted: integers")
        bad = (a < 0) | (a > f.max_value)
        if np.any(bad):
            raise BitFieldError(f"{self.format_name} header field {name} = {a[bad].flat[0]}; "
                                f"accepted: 0 to {f.max_value} ({f.n_bits} bits)")
        return a.astype(np.uint64)

    def pack(self, values: Mapping[str, object]) -> np.ndarray:
        """Pack field values into header words.

        Parameters
        ----------
        values : mapping
            Field name -> integer or integer array; the arrays broadcast together (one header
            per element of the broadcast shape).  Fields not given take their table default.

        Returns
        -------
        numpy.ndarray
            ``<u4`` (little-endian ``uint32``) words of shape ``broadcast shape +
            (n_words,)``; ``.tobytes()`` is the header as transmitted.

        Raises
        ------
        BitFieldError
            See :meth:`checked`.

        Notes
        -----
        Field ``f`` contributes ``value << f.first_bit`` to word ``f.word`` (bit 0 = LSB of
        the little-endian word).
        """
        arrays = {name: self.checked(name, v) for name, v in values.items()}
        shape = np.broadcast_shapes(*(a.shape for a in arrays.values()))
        words = np.zeros(shape + (self.n_words,), dtype=np.uint64)
        for f in self.fields:
            a = arrays.get(f.name)
            if a is None:
                if not f.info.default:
                    continue
                a = np.uint64(f.info.default)
            words[..., f.word] |= a << np.uint64(f.first_bit)
        return words.astype("<u4")

    def pack_one(self, values: Mapping[str, int]) -> bytes:
        """One header, as :meth:`pack` makes it, in plain integers (no numpy: a frame at a
        time is the framer's case, where array set-up would cost more than the packing).

        Parameters
        ----------
        values : mapping
            Field name -> int (or bool); fields not given take their table default.

        Returns
        -------
        bytes
            ``n_bytes`` bytes: the words, little-endian; equal to
            ``pack(values).tobytes()``.

        Raises
        ------
        BitFieldError
            As :meth:`checked`.
        """
        words = [0] * self.n_words
        for f in self.fields:
            v = values.get(f.name, f.info.default)
            if isinstance(v, bool):
                v = int(v)
            if not isinstance(v, int | np.integer) or not 0 <= v <= f.max_value:
                self.checked(f.name, v)  # raises the one-line error
            words[f.word] |= int(v) << f.first_bit
        for name in values:
            if name not in self._by_name:
                self.checked(name, values[name])  # unknown field: raises
        return b"".join(w.to_bytes(4, "little") for w in words)

    def unpack_one(self, buf: bytes) -> dict[str, int]:
        """One header from its first ``n_bytes`` bytes, as :meth:`unpack` gives it, in plain
        integers.

        Parameters
        ----------
        buf : bytes
            At least ``n_bytes`` bytes.

        Returns
        -------
        dict
            Field name -> int, in table order.

        Raises
        ------
        BitFieldError
            When ``buf`` is shorter than a header.
        """
        if len(buf) < self.n_bytes:
            raise BitFieldError(f"{self.format_name} header of {len(buf)} bytes; accepted: "
                                f"{self.n_bytes} bytes")
        words = [int.from_bytes(buf[4 * i: 4 * i + 4], "little") for i in range(self.n_words)]
        return {f.name: (words[f.word] >> f.first_bit) & f.max_value for f in self.fields}

    def unpack(self, words) -> dict[str, np.ndarray]:
        """The inverse of :meth:`pack`: every field of the table from header words.

        Parameters
        ----------
        words : array_like of int
            Header words, shape ``(..., n_words)`` (e.g. ``numpy.frombuffer(header, "<u4")``).

        Returns
        -------
        dict
            Field name -> ``int64`` array of shape ``words.shape[:-1]``, in table order.

        Raises
        ------
        BitFieldError
            When the last axis is not ``n_words`` long.

        Notes
        -----
        Field ``f`` is ``(words[..., f.word] >> f.first_bit) & (2**f.n_bits - 1)``.
        """
        w = np.asarray(words, dtype=np.uint64)
        if w.shape[-1:] != (self.n_words,):
            raise BitFieldError(f"{self.format_name} header of {w.shape[-1:] or 'no'} words; "
                                f"accepted: {self.n_words} words ({self.n_bytes} bytes)")
        return {f.name: ((w[..., f.word] >> np.uint64(f.first_bit))
                         & np.uint64(f.max_value)).astype(np.int64) for f in self.fields}
