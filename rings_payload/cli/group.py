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
        """Run the command; a :class:`~rings_payload.errors.RingsError` or an ``OSError``
        becomes ``rings: error: ...`` on stderr and exit status 2 (no traceback).

        Parameters
        ----------
        ctx : click.Context
            The group's context.
        """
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
    """A progress bar on stderr when it is a terminal; a silent stand-in otherwise.

    Parameters
    ----------
    total : int
        The count the bar runs to.
    label : str
        Its label.
    quiet : bool
        No bar even on a terminal.

    Returns
    -------
    context manager
        Entered with ``with``, it gives an object whose ``update(n)`` advances the bar by
        ``n`` (showing the rate, :class:`_RateBar`); when quiet or not on a terminal,
        ``update`` does nothing.
    """
    if quiet or not sys.stderr.isatty():
        class _Null:
            """The bar when there is none: ``update`` does nothing."""

            def __enter__(self):
                return self

            def __exit__(self, *a):
                return False

            def update(self, n):
                """Ignore ``n``."""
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
        """Advance the bar by ``n`` items and show the mean rate since it started."""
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
    """The scenario of a command: a file or the embedded default, seed optionally replaced.

    Parameters
    ----------
    path : str or Path or None
        The scenario file (None: the embedded default, the paper's case).
    seed : int or None
        ``--seed``: replaces ``[session].seed`` where given.

    Returns
    -------
    Scenario

    Raises
    ------
    RingsError
        ``seed`` is negative.
    ScenarioError
        The file is missing or invalid.
    """
    sc = scenario_mod.load(path) if path is not None else scenario_mod.default()
    if seed is not None:
        if seed < 0:
            raise RingsError(f"--seed = {seed}: accepted: a non-negative integer")
        sc = sc.replace(session={"seed": seed})
    return sc
