"""The ``wavetol`` command line: thin wrappers around the Python API, one module per command group.

- :mod:`.simulation`: ``simulate``, ``campaign``, ``train``, ``predict`` (the surrogate package);
- :mod:`.allocation`: ``config``, ``allocate``, ``verify``, ``sweep``;
- :mod:`.shopfloor`: ``check``, ``processes``.

Exit status: 0 success; 1 a numerical failure, a failed verification or a rejected part; 2 bad input (one line
on stderr naming the flag or key, its value and what is allowed); 130 interrupted. Never a traceback.
"""

from __future__ import annotations

import sys

from surrogate.errors import InvalidInputError, SolverError, WavetolError

from . import allocation, capability, rotor, shopfloor, simulation
from ._common import (EXIT_FAILURE, EXIT_INTERRUPTED, EXIT_USAGE, Parser, in_flag_words, refuse_flags_without_effect,
                      refuse_outputs_over_inputs)

__all__ = ["main", "build_parser"]


def build_parser() -> Parser:
    from .. import __version__

    parser = Parser(prog="wavetol", description="Order-resolved waviness tolerances for ball-bearing raceways.",
                    epilog="exit status: 0 success, 1 numerical failure / failed check, 2 bad input, "
                           "130 interrupted")
    parser.add_argument("--version", action="version", version=f"wavetol {__version__}")
    parser.add_argument("--debug", action="store_true",
                        help="on an internal error (a bug), show its traceback (also WAVETOL_DEBUG=1)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    allocation.add_config_parser(sub)
    simulation.add_parsers(sub)
    allocation.add_parsers(sub)
    shopfloor.add_parsers(sub)
    capability.add_parsers(sub)
    rotor.add_parsers(sub)
    for name, command in parser.commands.items():
        command.epilog = f"exit status: {EXIT_STATUS.get(name, EXIT_STATUS[None])}"
    return parser


EXIT_STATUS = {
    None: "0 success, 1 numerical failure, 2 bad input (one line on stderr), 130 interrupted",
    "config": "0 printed",
    "verify": "0 the spec passed, 1 it failed or a run did not converge, 2 bad input, 130 interrupted",
    "check": "0 every part accepted, 1 some part rejected, 2 bad input, 130 interrupted",
}
"""What the exit status of each command means (shown at the end of its --help)."""


SINGLE_THREADED_BLAS = {"OPENBLAS_NUM_THREADS": "1"}
"""Set (unless the user set them) before numpy is imported: the command line's linear algebra is a few small
matrices, and OpenBLAS threads, one per core in every process a job starts, only compete with the job's own
processes (start-up CPU in each, and oversubscription under ``--workers``)."""


def main(argv: list[str] | None = None) -> int:
    if "numpy" not in sys.modules:
        import os

        for key, value in SINGLE_THREADED_BLAS.items():
            os.environ.setdefault(key, value)
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    prog = f"wavetol {args.command}"
    if getattr(args, "out", None) is not None and not str(args.out).strip():
        print(f"{prog}: error: --out = {args.out!r} is not allowed: must name a file or directory", file=sys.stderr)
        return EXIT_USAGE
    import warnings

    def one_line(message, category, filename, lineno, file=None, line=None):  # a warning as a user reads it
        print(f"{prog}: warning: {message}", file=sys.stderr)

    try:
        with warnings.catch_warnings():
            warnings.showwarning = one_line
            refuse_outputs_over_inputs(args.command, args)
            refuse_flags_without_effect(args.command, args)
            return int(args.func(args) or 0)
    except InvalidInputError as exc:
        print(f"{prog}: error: {in_flag_words(exc, argv)}", file=sys.stderr)
        return EXIT_USAGE
    except (SolverError, WavetolError) as exc:
        print(f"{prog}: failed: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # the reader went away (`wavetol ... | head`): not an error of ours
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as exc:  # last resort, for bugs only: one line, the traceback on request
        import os

        if args.debug or os.environ.get("WAVETOL_DEBUG", "") not in ("", "0"):
            import traceback

            traceback.print_exc()
        print(f"{prog}: internal error: {type(exc).__name__}: {exc} (a bug: please report it with the output of "
              "--debug)", file=sys.stderr)
        return EXIT_FAILURE
