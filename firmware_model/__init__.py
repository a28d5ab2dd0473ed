"""Fixed-point models of the onboard receiver, one stage per module, bit-exact.

Each stage documents its number formats in Q notation next to the code that uses them.
Stages: :mod:`~firmware_model.adc`, :mod:`~firmware_model.nco`, :mod:`~firmware_model.mixer`,
:mod:`~firmware_model.cic`, :mod:`~firmware_model.fir`, :mod:`~firmware_model.requant`,
:mod:`~firmware_model.timestamp`, :mod:`~firmware_model.framer`, :mod:`~firmware_model.buffer`
(the shared arithmetic in :mod:`~firmware_model.formats`), chained by
:mod:`~firmware_model.receiver`.  The datasheet is ``firmware_model/README.md``.
"""
