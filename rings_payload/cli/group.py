"""The ``rings`` command group and what every command shares: the one-line error handling,
progress bars, loading a scenario.

Errors caused by input (:class:`~rings_payload.errors.RingsError`) or by the file system
print one line ``rings: error: ...`` on stderr and exit with status 2, without a traceback.
"""

from __future__ import annotations

import sys

import click

from rings_payload import __version__
from rings_payload import scenario as scenario_mod
from rings_payload.errors import RingsError


class RingsGroup(click.Group):
    """The command group: input errors become one line and exit status 2."""

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except RingsError as e:
            click.echo(f"rings: error: {e}", err=True)
            ctx.exit(2)
        except OSError as e:  # unwritable or unreadable paths: one line, not a traceback
            where = e.filename or ""
            click.echo(f"rings: error: {where}: {e.strerror or e}", err=True)
            ctx.exit(2)


def progress(total: int, label: str, quiet: bool):
    """A click progress bar on a terminal; nothing when quiet or not on a terminal."""
    if quiet or not sys.stderr.isatty():
        class _Null:
            def __enter__(self):
                return self

            def __exit__(self, *a):
                return False

            def update(self, n):
                pass
        return _Null()
    return _RateBar(click.progressbar(length=total, label=label, file=sys.stderr,
                                      show_eta=True, show_pos=True,
                                      item_show_func=lambda r: r))


class _RateBar:
    """A click progress bar that also shows the rate (items per second)."""

    def __init__(self, bar):
        import time

        self.bar, self.done, self._clock = bar, 0, time.monotonic
        self.t0 = self._clock()

    def __enter__(self):
        self.bar.__enter__()
        return self

    def __exit__(self, *a):
        return self.bar.__exit__(*a)

    def update(self, n):
        self.done += n
        dt = max(self._clock() - self.t0, 1e-9)
        rate = self.done / dt
        txt = f"{rate / 1e6:.2f} M/s" if rate >= 1e5 else f"{rate:,.1f}/s"
        self.bar.update(n, txt)


@click.group(cls=RingsGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="rings")
def main():
    """RINGS: GEO-based VLBI payload emulator and ground correlator."""


def load_scenario(path, seed):
    """The scenario at ``path`` (None: the embedded default), its seed replaced by ``seed``
    where given."""
    sc = scenario_mod.load(path) if path is not None else scenario_mod.default()
    if seed is not None:
        if seed < 0:
            raise RingsError(f"--seed = {seed}: accepted: a non-negative integer")
        sc = sc.replace(session={"seed": seed})
    return sc
