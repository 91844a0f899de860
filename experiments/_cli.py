"""Shared command-line helpers for every ``python -m experiments.X`` command.

Two pieces:

* argparse ``type=`` functions (:func:`positive_int`, :func:`non_negative_int`,
  :func:`positive_float`, :func:`non_negative_float`, :func:`unit_float`, :func:`existing_file`)
  that raise ``argparse.ArgumentTypeError`` naming the value and what is expected, so argparse
  prints ``prog: error: argument --dt: expected a positive number, got '0'`` and exits with 2;
* :func:`run_main`, which runs a command's ``main(argv)`` and turns user mistakes found after
  parsing (:class:`UserError` and the classes in :data:`USER_ERRORS`) into one line
  ``"<prog>: error: <message>"`` on stderr with exit code 2, never a traceback.
  ``KeyboardInterrupt`` exits with 130 and a one-line message; SIGTERM is handled the same way
  (raised as :class:`Terminated`, a ``KeyboardInterrupt``, so every clean-up path that runs on
  Ctrl-C runs on SIGTERM too) and exits with 143. Any other exception is a bug and keeps its
  traceback.

This module imports nothing heavy at import time: the project's error classes
(``DatasetError``, ``ConfigError``, ``CheckpointError``, ``ModelError``,
``ExcitationDocumentError``, ``NoFeasibleDesign``) are looked up only when
an exception is being handled, and only in modules already imported (an exception of a class
whose module was never imported cannot have been raised).
"""

from __future__ import annotations

import argparse
import errno
import importlib
import math
import signal
import sys
import threading
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

__all__ = [
    "ArgumentParser",
    "Terminated",
    "UserError",
    "USER_ERRORS",  # noqa: F822 (served lazily by __getattr__)
    "positive_int",
    "non_negative_int",
    "positive_float",
    "non_negative_float",
    "unit_float",
    "existing_file",
    "disk_full_error",
    "format_user_error",
    "run_main",
]


class UserError(Exception):
    """A user mistake found after argument parsing (bad combination of flags, bad file...).

    The message is printed as ``"<prog>: error: <message>"`` by :func:`run_main` (exit code 2).
    """


class Terminated(KeyboardInterrupt):
    """The process received SIGTERM; handled like Ctrl-C (clean shutdown, outputs written)."""


def _raise_terminated(signum: int, _frame: object) -> None:
    raise Terminated(f"received signal {signum}")


#: Standard-library exceptions that are user mistakes when they escape a command
#: (a path that does not exist, is a directory, or may not be read or written).
_BUILTIN_USER_ERRORS: tuple[type[BaseException], ...] = (
    UserError,
    FileNotFoundError,
    IsADirectoryError,
    NotADirectoryError,
    PermissionError,
)

#: Project exceptions that are user mistakes: (module, class name). Imported lazily.
_PROJECT_USER_ERRORS: tuple[tuple[str, str], ...] = (
    ("problems.quadrotor.physics", "DatasetError"),
    ("evo.config", "ConfigError"),
    ("evo.checkpoint", "CheckpointError"),
    ("evo.backends.ray", "ClusterUnreachable"),
    ("problems.quadrotor.fuzzy", "ModelError"),
    ("problems.excitation.document", "ExcitationDocumentError"),
    ("problems.excitation.choice", "NoFeasibleDesign"),
)


def _project_user_errors(import_missing: bool) -> tuple[type[BaseException], ...]:
    classes = []
    for module_name, class_name in _PROJECT_USER_ERRORS:
        module = sys.modules.get(module_name)
        if module is None and import_missing:
            try:
                module = importlib.import_module(module_name)
            except ImportError:  # the module is optional for this command
                module = None
        cls = getattr(module, class_name, None) if module is not None else None
        if isinstance(cls, type) and issubclass(cls, BaseException):
            classes.append(cls)
    return tuple(classes)


def __getattr__(name: str) -> object:
    """PEP 562: ``USER_ERRORS`` is built on first access, so importing this module stays light.

    ``USER_ERRORS`` is the tuple of every exception class :func:`run_main` reports as a
    one-line user error: :class:`UserError`, ``FileNotFoundError``, ``IsADirectoryError``,
    ``NotADirectoryError``, ``PermissionError``, ``problems.quadrotor.physics.DatasetError``,
    ``evo.config.ConfigError``, ``evo.checkpoint.CheckpointError``,
    ``evo.backends.ray.ClusterUnreachable``,
    ``problems.quadrotor.fuzzy.ModelError``,
    ``problems.excitation.document.ExcitationDocumentError`` and
    ``problems.excitation.choice.NoFeasibleDesign``.
    """
    if name == "USER_ERRORS":
        return _BUILTIN_USER_ERRORS + _project_user_errors(import_missing=True)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# --------------------------------------------------------------------------------------------
# argparse types
# --------------------------------------------------------------------------------------------


def _parse_int(text: str, expected: str) -> int:
    try:
        return int(str(text).strip(), 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None


def _parse_float(text: str, expected: str) -> float:
    try:
        value = float(str(text).strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
    return value


def positive_int(text: str) -> int:
    """An integer >= 1."""
    value = _parse_int(text, "a positive integer")
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def non_negative_int(text: str) -> int:
    """An integer >= 0."""
    value = _parse_int(text, "a non-negative integer")
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}")
    return value


def positive_float(text: str) -> float:
    """A finite number > 0."""
    value = _parse_float(text, "a positive finite number")
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive finite number, got {text!r}")
    return value


def non_negative_float(text: str) -> float:
    """A finite number >= 0."""
    value = _parse_float(text, "a non-negative finite number")
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative finite number, got {text!r}")
    return value


def unit_float(text: str) -> float:
    """A number in the closed interval [0, 1]."""
    value = _parse_float(text, "a number in [0, 1]")
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1], got {text!r}")
    return value


def existing_file(text: str) -> Path:
    """A path to an existing regular file, returned as a ``Path``."""
    path = Path(text)
    if not path.exists():
        raise argparse.ArgumentTypeError(f"expected an existing file, got {text!r} (no such file)")
    if not path.is_file():
        raise argparse.ArgumentTypeError(f"expected an existing file, got {text!r} (not a file)")
    return path


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Appends ``(default: X)`` to an option's help, except where there is nothing to show: a
    default of None (the help says what happens then) or a flag that is off by default."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.default is None or action.default is False:
            return action.help
        return super()._get_help_string(action)


def package_version() -> str:
    """The installed ``fuzzygenetic`` distribution's version (``"unknown"`` when not installed)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("fuzzygenetic")
    except PackageNotFoundError:
        return "unknown"


class ArgumentParser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` whose errors are one line on stderr (no usage block).

    ``prog: error: argument --dt: expected a positive finite number, got '0' (see --help)``,
    exit code 2, as argparse itself uses for usage errors. Help shows defaults
    (:class:`HelpFormatter`) unless another ``formatter_class`` is given.
    """

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)
        self.add_argument(
            "--version",
            action="version",
            version=f"%(prog)s (fuzzygenetic {package_version()})",
            help="print the version of the installed package and exit",
        )

    def error(self, message: str) -> NoReturn:
        """Print ``"<prog>: error: <message> (see --help)"`` to stderr and exit with 2."""
        self.exit(2, f"{self.prog}: error: {' '.join(message.split())} (see --help)\n")


# --------------------------------------------------------------------------------------------
# running a command
# --------------------------------------------------------------------------------------------


def format_user_error(exc: BaseException) -> str:
    """One line describing a user error (OS errors as ``"<reason>: <file>"``)."""
    if isinstance(exc, OSError) and exc.strerror:
        message = exc.strerror + (f": {exc.filename}" if exc.filename is not None else "")
    else:
        message = str(exc) or type(exc).__name__
    return " ".join(message.split())


#: ``errno`` values of a write that found no room: a full disk, a file size limit
#: (``ulimit -f``), a quota.
DISK_FULL_ERRNOS = frozenset({errno.ENOSPC, errno.EFBIG, errno.EDQUOT})


def disk_full_error(exc: BaseException) -> str | None:
    """One line for an exception caused (anywhere in its chain) by a write that found no room,
    or None. Files already written completely stay (every output is written atomically)."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        if isinstance(exc, OSError) and exc.errno in DISK_FULL_ERRNOS:
            where = f" writing {exc.filename}" if exc.filename is not None else ""
            return (
                f"{exc.strerror or exc}{where}: no room to write (a full disk, a file size "
                "limit or a quota); outputs written before are kept: free space and run again"
            )
        exc = exc.__cause__ or exc.__context__
    return None


def _default_prog(main: Callable[..., object]) -> str:
    module = getattr(main, "__module__", None) or "__main__"
    if module == "__main__":
        spec = getattr(sys.modules.get("__main__"), "__spec__", None)
        if spec is not None and spec.name:
            module = spec.name.removesuffix(".__main__")
        else:
            return Path(sys.argv[0]).name if sys.argv and sys.argv[0] else "python"
    return f"python -m {module}"


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning as one line ``warning: <message>`` on stderr: no file, line or source (the
    project's own ``RuntimeWarning``s are for the user); another library's category is named
    (``warning: SAWarning: ...``)."""
    text = " ".join(str(message).split())
    if not issubclass(category, RuntimeWarning | UserWarning) or not _from_project(filename):
        text = f"{category.__name__}: {text}"
    print(f"warning: {text}", file=sys.stderr if file is None else file, flush=True)


def _from_project(filename: str) -> bool:
    root = Path(__file__).resolve().parents[1]
    try:
        Path(filename).resolve().relative_to(root)
    except ValueError:
        return False
    return True


def run_main(
    main: Callable[[list[str] | None], int | None],
    argv: list[str] | None = None,
    *,
    prog: str | None = None,
) -> NoReturn:
    """Run ``main(argv)`` and exit with its return code (``None`` means 0).

    Args:
        main: the command; parses ``argv`` (``None`` = ``sys.argv[1:]``) and returns an exit code.
        argv: passed to ``main``.
        prog: the name in error messages; default ``"python -m <main's module>"``, the same as
            the experiments' ``ArgumentParser(prog=...)``.

    Exits with 2 and one line ``"<prog>: error: <message>"`` on stderr for a :class:`UserError`
    or any class in :data:`USER_ERRORS`; with 130 and ``"<prog>: interrupted"`` on
    ``KeyboardInterrupt``; with 143 and ``"<prog>: terminated"`` on SIGTERM. ``SystemExit`` (argparse errors, ``--help``) passes through.
    Warnings are shown as one line each, ``warning: <message>`` (:func:`_show_warning`), never
    as Python's two lines with a file path and a source line.
    """
    name = prog or _default_prog(main)
    shown_before, warnings.showwarning = warnings.showwarning, _show_warning
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _raise_terminated) if in_main_thread else None
    try:
        code = main(argv)
    except KeyboardInterrupt as exc:
        terminated = isinstance(exc, Terminated)
        print(
            f"{name}: {'terminated' if terminated else 'interrupted'}", file=sys.stderr, flush=True
        )
        sys.exit(128 + signal.SIGTERM if terminated else 130)
    except Exception as exc:
        if isinstance(exc, _BUILTIN_USER_ERRORS + _project_user_errors(import_missing=False)):
            print(f"{name}: error: {format_user_error(exc)}", file=sys.stderr, flush=True)
            sys.exit(2)
        full = disk_full_error(exc)
        if full is not None:
            print(f"{name}: error: {full}", file=sys.stderr, flush=True)
            sys.exit(2)
        raise
    finally:
        warnings.showwarning = shown_before
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    sys.exit(0 if code is None else int(code))
