"""The ``rings`` command line (click).  Commands are thin: they parse, call, and print.

* :mod:`.group` -- the ``rings`` group, one-line errors (exit status 2), progress bars;
* :mod:`.emulate` -- ``scenario``, ``generate``, ``demo``, ``receive``, ``vectors``;
* :mod:`.ground` -- ``correlate``, ``export``;
* :mod:`.navigation` -- ``export tdm``;
* :mod:`.stream` -- ``stream``;
* :mod:`.studies` -- ``clock``, ``clock-study``, ``availability``, ``campaign``, ``paper``,
  ``budget``, ``bench``;
* :mod:`.rtl` -- ``rtl report`` (the reference RTL's FPGA cost).

Importing this package registers every command on :func:`main` (the installed ``rings``).
"""

from rings_payload.cli import emulate, ground, navigation, rtl, stream, studies  # noqa: F401  (they register)
from rings_payload.cli.group import main

__all__ = ["main"]
