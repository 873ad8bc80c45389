"""The ``evkat`` command line: a thin dispatcher over the command modules.

Each module in :mod:`evkat.commands` defines ``register(subparsers)``, which adds its parser and
sets ``func`` to a ``run(args)`` callable. Modules import their heavy dependencies (astropy,
matplotlib, the renderer) inside ``run`` so that ``evkat --help`` and quick commands start fast.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import re
import signal
import sys
import threading
import warnings

from . import SOFTWARE
from .commands.common import cli_message, flags_of
from .errors import EvkatError, EvkatWarning
from .files import STOP_SIGNALS
from .limits import default_model

#: Command modules, in the order ``evkat --help`` lists them.
COMMANDS = ("tonight", "sun", "sites", "render", "plot", "timelapse", "gps", "sqm", "serve")


#: Values that start with "-" but are not options: negative numbers in any notation argparse
#: does not know ("-1e3", "-inf", "-nan") and negative quantities ("-1min", "-30s").
_NEGATIVE_VALUE = re.compile(r"-(?:\d|\.\d|inf|nan)", re.IGNORECASE)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage dump) and exit status 2, and negative values
    taken as values: ``--lon -inf`` and ``--step -1min`` reach the option's own check, which
    says what is allowed, instead of argparse's "expected one argument"."""

    def error(self, message):  # noqa: D401 - argparse API
        self.exit(2, f"{self.prog}: error: {message}\n")

    def _parse_optional(self, arg_string):
        # argparse decides here whether a word is an option; it only knows "-5" and "-.5" as
        # negative numbers. No Evkat option starts with a digit, "inf" or "nan".
        if _NEGATIVE_VALUE.match(arg_string) and arg_string not in self._option_string_actions:
            return None
        return super()._parse_optional(arg_string)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="evkat",
        description="What will the sky look like, and how bright will it be, from here, tonight?",
    )
    parser.add_argument("--version", action="version", version=SOFTWARE)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"evkat.commands.{name}")
        except ModuleNotFoundError as exc:
            # Lets a partial checkout run the commands it has; tests/test_cli.py checks that
            # every listed command is there.
            if exc.name != f"evkat.commands.{name}":
                raise
            continue
        module.register(sub)
        if name in sub.choices:
            sub.choices[name].set_defaults(_flags=flags_of(sub.choices[name]))
    return parser


def _one_line_warnings(args, previous):
    """A ``warnings.showwarning`` that prints a library note about accepted input
    (:class:`EvkatWarning`) as one line, like the errors, flags in place of parameters; any
    other warning goes to ``previous``."""

    def show(message, category, *rest):
        if issubclass(category, EvkatWarning):
            print(f"evkat {args.command}: warning: {cli_message(message, args)}", file=sys.stderr)
        else:
            previous(message, category, *rest)

    return show


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised where the program is, so that the clean-up that Ctrl-C runs
    (``finally`` blocks, temporary files and folders removed) runs for them too."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _stop(signum, _frame):
    # Once: a second signal during the clean-up must not cut the clean-up short.
    for s in STOP_SIGNALS:
        signal.signal(s, signal.SIG_IGN)
    raise Terminated(signum)


@contextlib.contextmanager
def _stop_signals():
    """SIGTERM and SIGHUP raise :class:`Terminated` for the block (main thread only). A signal
    already ignored stays ignored: ``nohup evkat ...`` keeps running after a hang-up."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    before = {s: signal.getsignal(s) for s in STOP_SIGNALS}
    for s, handler in before.items():
        if handler == signal.SIG_DFL:
            signal.signal(s, _stop)
    try:
        yield
    finally:
        for s, handler in before.items():
            signal.signal(s, handler)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    if getattr(args, "model", "") is None:  # --model not given: one rule for every command
        args.model = default_model(getattr(args, "mars", False))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always", EvkatWarning)
            warnings.showwarning = _one_line_warnings(args, warnings.showwarning)
            with _stop_signals():
                status = int(args.func(args) or 0)
        sys.stdout.flush()  # a closed pipe (`evkat tonight | head -1`) shows here, not at exit
        return status
    except BrokenPipeError:
        # The reader went away: nothing more can be said to it. Point stdout at devnull so the
        # interpreter's final flush does not raise again, and exit as a piped Unix tool does.
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except EvkatError as exc:
        print(f"evkat {args.command}: error: {cli_message(exc, args)}", file=sys.stderr)
        return 2
    except Terminated as exc:
        print(f"evkat {args.command}: stopped by {exc}", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:
        print(f"evkat {args.command}: interrupted", file=sys.stderr)
        return 130


def console() -> int:
    """The ``evkat`` command itself (pyproject's ``[project.scripts]`` and ``python -m evkat``):
    :func:`main` on ``sys.argv``, then the process's objects frozen out of the collector.

    Frozen, the objects numba, LLVM and matplotlib made (some 300,000) are skipped by the
    interpreter's last garbage collections at exit, which otherwise walk them all: 0.1-0.2 s
    of a later ``evkat tonight``. Everything is still torn down (modules, atexit handlers,
    files). Not in :func:`main`, which a caller in the same process (a test) goes on after.
    """
    import gc

    status = main()
    gc.freeze()
    return status


if __name__ == "__main__":  # pragma: no cover
    sys.exit(console())
