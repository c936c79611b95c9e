"""The ``flexarm`` command's entry point and error boundary.

:func:`main` parses the arguments (:mod:`flexarm.cli.parser`), checks every
number and text argument once (:func:`check_arguments`: finite, at most 1e12,
not empty), runs the subcommand's handler and turns every error a user can
cause into one line ``flexarm: error: ...`` and exit status 2. A user's own law
that raises is one line too, naming the law and its exception
(:class:`~flexarm.exceptions.ControllerError`); ``--debug`` (anywhere on the
line, or ``FLEXARM_DEBUG=1``) prints the traceback after the line.
"""

from __future__ import annotations

import os
import sys

from flexarm.cli.parser import build_parser
from flexarm.exceptions import FlexarmError

__all__ = ["DEBUG_FLAG", "build_parser", "check_arguments", "main"]

#: The flag that adds the traceback to an error's one line.
DEBUG_FLAG = "--debug"
#: Arguments that name a file or folder: empty text is refused, not taken as "not given".
PATH_ARGUMENTS = ("out", "json", "output", "spec", "config", "urdf", "run_dir")


def _names(parser, command: str) -> dict[str, str]:
    """Each argument's ``dest`` of subcommand ``command`` as the user writes it (``--mu``, ``CONFIG``)."""
    sub = next(a for a in parser._actions if a.dest == "command")  # the subparsers action
    names = {}
    for action in sub.choices[command]._actions:
        written = action.option_strings[-1] if action.option_strings else None
        names[action.dest] = written or action.metavar or action.dest.upper()
    return names


def check_arguments(parser, args) -> None:
    """Every number argument finite and at most 1e12, no empty text, before a handler sees them.

    argparse's ``type=float`` takes ``nan``, ``inf`` and ``1e400`` (inf); an
    empty ``--json ''`` or ``--out ''`` was taken as "not given".
    """
    from flexarm.exceptions import InvalidInputError
    from flexarm.input_numbers import checked_number

    names = _names(parser, args.command)
    for dest, value in vars(args).items():
        name = names.get(dest, dest)
        if isinstance(value, float):
            checked_number(name, value)
        elif dest in PATH_ARGUMENTS and isinstance(value, str) and not value.strip():
            raise InvalidInputError(name, value, "a path (not empty)")


def _check_size_options(args) -> None:
    """``--segments`` in range, and the ADAM model it asks for within the machine's memory."""
    from flexarm.input_checks import check_integer
    from flexarm.sizes import MAX_SEGMENTS, check_pair_size

    if getattr(args, "segments", None) is None:
        return
    check_integer("--segments", args.segments, 1, MAX_SEGMENTS)
    if args.command in ("info", "reproduce", "modes", "sweep") and args.model:
        arm = args.command == "info"
        check_pair_size("--segments", args.model, args.segments, 2 if arm else 4, 3 if arm else 6)


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _user_error(exc: BaseException) -> str | None:
    """The one-line message of an error the user caused, ``None`` for flexarm's own bugs."""
    if isinstance(exc, FlexarmError):
        return str(exc)
    if isinstance(exc, UnicodeError):
        return f"a file is not UTF-8 text: {exc}"
    if isinstance(exc, OSError):
        where = f" {exc.filename!r}" if exc.filename else ""
        return f"cannot access{where}: {exc.strerror or exc}"
    if isinstance(exc, MemoryError):
        return "out of memory (the model, run or grid is too large for this machine)"
    return None


def _show_warning(message, category, filename, lineno, file=None, line=None):
    name = "warning" if issubclass(category, UserWarning) else category.__name__
    print(f"flexarm: {name}: {_one_line(message)}", file=sys.stderr)


def main(argv=None) -> int:
    """Entry point of the ``flexarm`` command.

    Every error a user can cause (a :class:`~flexarm.exceptions.FlexarmError`,
    a file-system or decoding error, running out of memory) ends as one line
    ``flexarm: error: ...`` on stderr and exit status 2 (with ``--debug``, its
    traceback after it); warnings are one line each. A traceback without
    ``--debug`` means a bug of flexarm.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = DEBUG_FLAG in argv or os.environ.get("FLEXARM_DEBUG", "") not in ("", "0")
    parser = build_parser()
    parser.add_argument(
        DEBUG_FLAG,
        action="store_true",
        help="after an error's one line, print its traceback (also anywhere after the "
        "command, or FLEXARM_DEBUG=1)",
    )
    args = parser.parse_args([a for a in argv if a != DEBUG_FLAG])
    import warnings

    shown = warnings.showwarning
    warnings.showwarning = _show_warning
    try:
        check_arguments(parser, args)
        _check_size_options(args)
        return args.func(args)
    except KeyboardInterrupt:
        print("flexarm: interrupted", file=sys.stderr)
        return 130
    except (FlexarmError, OSError, UnicodeError, MemoryError) as exc:
        message = _user_error(exc)
        print(f"flexarm: error: {_one_line(message)}", file=sys.stderr)
        if debug:
            import traceback

            traceback.print_exception(exc, file=sys.stderr)
        return 2
    finally:
        warnings.showwarning = shown


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
