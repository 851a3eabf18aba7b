"""The command-line toolkit every teleop command uses: scenario options, exit statuses, errors.

Three pieces, each defined once here (the lowest package that needs them):

* :func:`add_scenario_arguments` adds the scenario options ``--config``, ``--case``,
  ``--controller``, ``--duration``, ``--set`` and ``--max-steps`` (or a subset) to a parser;
  :func:`scenario_from_args` loads the scenario they select. ``--set`` is parsed by
  :func:`teleop_scenario.config.parse_set`, the one parser of an override, as soon as
  argparse sees it: a malformed item is a usage error (exit 2) naming the item.
* :class:`Exit`, the exit statuses of every command and node.
* :func:`command` (a decorator) or :func:`run_command` runs a command's ``main`` and turns a
  known error into one line on stderr, ``prog: error: <message>``, and its status:
  :class:`CommandError` (and its subclasses :class:`BadInput`, :class:`RunFailed`),
  :class:`~teleop_scenario.config.ConfigError` (2), an ``OSError`` (2 when the path is
  wrong: missing, not a directory, read-only, permission, exists; 1 when the machine failed:
  a full disk, an I/O error), Ctrl-C (130, "interrupted") and SIGTERM (143, "terminated").
  Anything else is a bug and keeps its traceback.

Adopting it in a new command (teleop-report, a new teleop-bag verb, ...)::

    from teleop_scenario.cli import ArgumentParser, BadInput, Exit, \\
        add_scenario_arguments, command, scenario_from_args

    PROG = "teleop-thing"

    def build_parser() -> ArgumentParser:
        p = ArgumentParser(prog=PROG, description="...")   # usage errors in one line
        add_scenario_arguments(p)                   # or options=("config", "set")
        p.add_argument("--out", metavar="DIR")
        return p

    @command(PROG)
    def main(argv: list[str] | None = None) -> int:
        args = build_parser().parse_args(argv)
        scenario = scenario_from_args(args)         # ConfigError -> exit 2, one line
        if args.out is None:
            raise BadInput("--out is required here")   # -> "teleop-thing: error: ...", 2
        ...
        return Exit.OK

The console script calls ``main()`` and exits with what it returns. An error class of a
higher package becomes a known error by subclassing :class:`BadInput` or :class:`RunFailed`,
or, if it belongs to its own package, by :func:`register_error` (``BagError`` of the bag
readers is registered so).
"""
from __future__ import annotations

import argparse
import errno
import functools
import os
import signal
import sys
import threading
from enum import IntEnum
from pathlib import Path
from typing import Any
from collections.abc import Callable, Iterable

from .config import MAX_STEPS, ConfigError, Scenario, load_scenario, parse_set
from .schema import controller_names


class Exit(IntEnum):
    """The exit status of every teleop command and node."""

    OK = 0              # done; for teleop-stability: the check ran, whatever its verdict
    FAILED = 1          # something went wrong during the run (a diverged run, a lost
                        # message, a full disk, a node that died, ...)
    BAD_INPUT = 2       # refused before anything ran: a bad option, scenario, path or bag
    STALLED = 3         # a node: no progress for its stall_timeout
    DIVERGED = 4        # a station node: its state diverged (the launcher then exits 1)
    INTERRUPTED = 130   # Ctrl-C (SIGINT): 128 + 2
    TERMINATED = 143    # SIGTERM: 128 + 15


# ---- errors -------------------------------------------------------------------------------
class CommandError(Exception):
    """An error a command reports as one line (its message) and exits with ``status``."""

    status: Exit = Exit.FAILED

    def __init__(self, message: str, status: int | None = None):
        super().__init__(message)
        if status is not None:
            self.status = Exit(status)


class BadInput(CommandError):
    """Refused input: an option, a file, a path (exit 2)."""

    status = Exit.BAD_INPUT


class RunFailed(CommandError):
    """A failure during the run (exit 1)."""

    status = Exit.FAILED


class Terminated(BaseException):
    """Raised in the main thread by SIGTERM while :func:`run_command` runs a command."""


_REGISTERED: list[tuple[type[BaseException], Exit]] = []


def register_error(cls: type[BaseException], status: int) -> None:
    """Make ``cls`` a known error of every command: one line, exit ``status``."""
    _REGISTERED.append((cls, Exit(status)))


# errno values that mean "the path the user gave is wrong" (exit 2); any other OSError is
# the machine failing during the run (exit 1): ENOSPC, EDQUOT, EIO, ...
PATH_ERRNOS = frozenset({errno.ENOENT, errno.ENOTDIR, errno.EISDIR, errno.EEXIST,
                         errno.EACCES, errno.EPERM, errno.EROFS, errno.ENAMETOOLONG,
                         errno.ELOOP, errno.EINVAL, errno.ENOTEMPTY})


def one_line(text: object) -> str:
    """``text`` with every run of whitespace (newlines included) as one space."""
    return " ".join(str(text).split())


def describe_os_error(err: OSError, what: str | None = None) -> str:
    """``what 'path': strerror`` for an OSError (``what`` e.g. "--csv"), in one line."""
    name = err.filename if err.filename is not None else None
    where = (f"{what} {str(name)!r}: " if what else f"{name}: ") if name is not None else (
        f"{what}: " if what else "")
    reason = err.strerror or one_line(err) or type(err).__name__
    if err.errno is not None and err.errno in errno.errorcode:
        reason += f" ({errno.errorcode[err.errno]})"
    return where + reason


def os_error_status(err: OSError) -> Exit:
    return Exit.BAD_INPUT if err.errno in PATH_ERRNOS else Exit.FAILED


def known_error(err: BaseException) -> tuple[Exit, str] | None:
    """(status, one-line message) for a known error, None for anything else."""
    if isinstance(err, CommandError):
        return err.status, one_line(err)
    if isinstance(err, ConfigError):
        return Exit.BAD_INPUT, one_line(err)
    for cls, status in _REGISTERED:
        if isinstance(err, cls):
            return status, one_line(err)
    if isinstance(err, OSError):
        return os_error_status(err), describe_os_error(err)
    return None


def check_output_path(option: str, path: str | os.PathLike, *, make_folder: bool = False,
                      may_exist: bool = True) -> Path:
    """``path`` as a :class:`Path` once a file can be created there, else :class:`BadInput`
    naming ``option`` (e.g. "--csv") and why: its folder is missing (unless ``make_folder``:
    then it is created, and a failure to is the reason), is a file, is read-only or not
    writable; the path is a directory; it exists and ``may_exist`` is False. Called before
    a run, so that a bad destination is refused before anything runs."""
    import tempfile
    p = Path(path)
    folder = p.parent
    if p.is_dir():
        raise BadInput(f"{option} {str(p)!r}: is a directory")
    if not may_exist and (p.exists() or p.is_symlink()):
        raise BadInput(f"{option} {str(p)!r}: exists")
    if make_folder and not folder.exists():
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise BadInput(f"{option} {str(p)!r}: cannot create its folder "
                           f"({describe_os_error(err)})") from None
    if not folder.is_dir():
        why = "does not exist" if not folder.exists() else "is not a directory"
        raise BadInput(f"{option} {str(p)!r}: its folder {str(folder)!r} {why}")
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".teleop-probe-"):
            pass
    except OSError as err:
        raise BadInput(f"{option} {str(p)!r}: cannot create a file in {str(folder)!r} "
                       f"({err.strerror or err})") from None
    return p


def _raise_terminated(signum, frame) -> None:
    raise Terminated


def run_command(prog: str, main: Callable[..., int | None], *args: Any, **kwargs: Any) -> int:
    """``main(*args, **kwargs)`` with known errors, Ctrl-C and SIGTERM as one line and a status.

    While it runs (in the main thread) SIGTERM raises :class:`Terminated`; a command that
    needs its own handling of signals (teleop-launch) installs its handler meanwhile and
    restores this one."""
    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _raise_terminated) if in_main else None
    try:
        status = main(*args, **kwargs)
        return int(Exit.OK if status is None else status)
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr, flush=True)
        return int(Exit.INTERRUPTED)
    except Terminated:
        print(f"{prog}: terminated", file=sys.stderr, flush=True)
        return int(Exit.TERMINATED)
    except Exception as err:
        found = known_error(err)
        if found is None or os.environ.get("TELEOP_DEBUG"):
            raise
        status, message = found
        print(f"{prog}: error: {message}", file=sys.stderr, flush=True)
        return int(status)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def command(prog: str) -> Callable[[Callable[..., int | None]], Callable[..., int]]:
    """Decorator: ``main`` runs through :func:`run_command` under the name ``prog``."""
    def wrap(main: Callable[..., int | None]) -> Callable[..., int]:
        @functools.wraps(main)
        def wrapped(*args: Any, **kwargs: Any) -> int:
            return run_command(prog, main, *args, **kwargs)
        wrapped.__wrapped_main__ = main    # the undecorated main (tests, composition)
        return wrapped
    return wrap


# ---- the parser and the scenario options ----------------------------------------------------
class ArgumentParser(argparse.ArgumentParser):
    """argparse's parser with a usage error in one line, ``prog: error: message (see prog
    --help)``, exit 2 (its subcommands' parsers too)."""

    def error(self, message: str):
        self.exit(int(Exit.BAD_INPUT), f"{self.prog}: error: {one_line(message)} "
                                       f"(see {self.prog} --help)\n")


SCENARIO_OPTIONS = ("config", "case", "controller", "duration", "set", "max_steps")


def set_item(text: str) -> str:
    """argparse ``type`` of ``--set``: the item checked by parse_set, kept as written."""
    try:
        parse_set(text)
    except ConfigError as err:
        message = str(err)
        raise argparse.ArgumentTypeError(message.removeprefix("--set ")) from None
    return text


def _steps_limit(text: str) -> int:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a number of steps") from None
    if not value >= 1 or value != value or value == float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r}: must be a finite number >= 1")
    return int(value)


def add_scenario_arguments(parser: argparse.ArgumentParser, *,
                           options: Iterable[str] = SCENARIO_OPTIONS,
                           of_run: bool = False) -> None:
    """Add the scenario options (all of :data:`SCENARIO_OPTIONS`, or ``options``).

    ``of_run``: the help says the options describe a recorded run (teleop-bag) rather than
    a run to make. ``--set`` takes one or more ``SECTION.KEY=VALUE`` items and may be
    repeated; the items are kept in ``args.overrides`` in the order given."""
    options = tuple(options)
    unknown = set(options) - set(SCENARIO_OPTIONS)
    if unknown:
        raise ValueError(f"unknown scenario options {sorted(unknown)}")
    run = "of the run" if of_run else ""
    if "config" in options:
        parser.add_argument("--config", metavar="FILE",
                            help=f"scenario file {'the run used ' if of_run else ''}"
                                 "(default: config/paper.yaml)")
    if "case" in options:
        parser.add_argument("--case", help=f"Table 2 case {run}: nominal, over or under "
                                           "(default: the file's `case`)")
    if "controller" in options:
        # the registry's names (teleop_control.registry, through schema.controller_names)
        parser.add_argument("--controller", choices=controller_names(),
                            help=f"controller {run} (default: the file's)")
    if "duration" in options:
        parser.add_argument("--duration", type=float, metavar="S",
                            help=f"simulated seconds {run} (default: the file's)")
    if "set" in options:
        parser.add_argument("--set", dest="overrides", action="extend", nargs="+",
                            default=[], type=set_item, metavar="SECTION.KEY=VALUE",
                            help=f"override scenario values{' the run used' if of_run else ''}"
                                 ", e.g. channel.T1=0.1 (repeatable; values are YAML)")
    if "max_steps" in options:
        parser.add_argument("--max-steps", type=_steps_limit, default=MAX_STEPS, metavar="N",
                            help=f"refuse a scenario of more than N steps (duration / dt; "
                                 f"default {MAX_STEPS:,}, about {MAX_STEPS / 3.6e6:.1f} h "
                                 f"at 1 kHz)")


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """The scenario the options of :func:`add_scenario_arguments` select (ConfigError if it
    must not run; :func:`command` reports it as one line, exit 2)."""
    return load_scenario(getattr(args, "config", None), case=getattr(args, "case", None),
                         controller=getattr(args, "controller", None),
                         duration=getattr(args, "duration", None),
                         overrides=getattr(args, "overrides", ()),
                         max_steps=getattr(args, "max_steps", MAX_STEPS))


__all__ = ["ArgumentParser", "BadInput", "CommandError", "check_output_path", "Exit",
           "MAX_STEPS", "RunFailed", "SCENARIO_OPTIONS",
           "Terminated", "add_scenario_arguments", "command", "controller_names",
           "describe_os_error", "known_error", "one_line", "os_error_status",
           "register_error", "run_command", "scenario_from_args", "set_item"]
