"""drake-synergy: synergy-based control of robot hands in Drake.

Subcommands:
  list      the named scenarios
  run       simulate a scenario; write its replay, plots and metrics
  models    print the shipped hand models and write an HTML replay of them
  synergies regenerate the shipped synergy data (bit-for-bit)
  table2    reproduce Ficuciello et al.'s Table II on the S5FH
  bench     benchmarks: per-step costs, overhead, real-time factor
  trials    randomized trials of a scenario (local processes or Dask)
  robustness  paper 1's thesis: s-IPC vs joint mapping under perturbations
  import-hand  import a third-party hand model (URDF, SDF, MJCF) as a description
"""

from __future__ import annotations

import os
import signal
import sys


def _interrupted_while_starting(signum, frame) -> None:
    # Nothing can have been written yet.
    del signum, frame
    os.write(2, b"drake-synergy: interrupted; nothing written\n")
    os._exit(130)


# The installed script: a Ctrl-C while this module's own imports load says
# one line too (main installs the full handler).
if os.path.basename(sys.argv[0]) == "drake-synergy":
    signal.signal(signal.SIGINT, _interrupted_while_starting)

import argparse  # noqa: E402
import importlib  # noqa: E402

# Light (no pydrake): main installs its Ctrl-C handler before anything heavy
# is imported.
from drake_synergy import outputs  # noqa: E402

# The shell's code for a command ended by Ctrl-C (128 + SIGINT).
EXIT_INTERRUPTED = 130

# name: (module of drake_synergy.apps, its add_arguments and run, help). A
# command's module (and whatever heavy it imports) is imported only when
# that command runs: --help and a typo answer at once.
_COMMANDS = {
    "list": (
        "run_app",
        "add_list_arguments",
        "run_list",
        "list the named scenarios",
    ),
    "run": (
        "run_app",
        "add_arguments",
        "run",
        "simulate a scenario (default: the grasp-then-manipulate run)",
    ),
    "models": (
        "models_app",
        "add_arguments",
        "run",
        "print the hand models; --html writes a replay",
    ),
    "synergies": (
        "synergies_app",
        "add_arguments",
        "run",
        "regenerate the shipped synergy data",
    ),
    "table2": (
        "table2_app",
        "add_arguments",
        "run",
        "the S5FH grasps of Ficuciello et al.'s Table II",
    ),
    "bench": (
        "bench_app",
        "add_arguments",
        "run",
        "benchmarks (per-step cost, overhead, real-time factor)",
    ),
    "trials": (
        "trials_app",
        "add_arguments",
        "run",
        "randomized trials of a scenario",
    ),
    "robustness": (
        "robustness_app",
        "add_arguments",
        "run",
        "paper 1's thesis: s-IPC vs joint mapping under perturbations",
    ),
    "import-hand": (
        "import_hand_app",
        "add_arguments",
        "run",
        "import a third-party hand model (URDF, SDF, MJCF) as a hand description",
    ),
}


def _module(name: str):
    return importlib.import_module(f"drake_synergy.apps.{_COMMANDS[name][0]}")


def _run_function(name: str):
    return getattr(_module(name), _COMMANDS[name][2])


def _command_in(argv: list[str]) -> str | None:
    """The command that ``argv`` names (its first word), if any."""
    for word in argv:
        if not word.startswith("-"):
            return word if word in _COMMANDS else None
    return None


def make_parser(command: str | None = "*") -> argparse.ArgumentParser:
    """The parser with every command's options ("*"), or those of
    ``command`` only (None: none), importing only the modules it needs."""
    parser = argparse.ArgumentParser(
        prog="drake-synergy",
        description=__doc__.splitlines()[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (_, add_name, _, help_text) in _COMMANDS.items():
        if command in ("*", name):
            module = _module(name)
            sub = commands.add_parser(name, help=help_text, description=module.__doc__)
            getattr(module, add_name)(sub)
        else:
            commands.add_parser(name, help=help_text, add_help=False)
    return parser


def main(argv: list[str] | None = None) -> int:
    """The command line. Called with ``argv`` (tests, scripts) it puts the
    Ctrl-C handler back when done; as the installed script (no ``argv``) a
    Ctrl-C after the end is ignored: everything is written and said."""
    previous = outputs.install_handler()
    try:
        return _main(sys.argv[1:] if argv is None else list(argv))
    finally:
        if argv is None:
            outputs.ignore_from_now()
        else:
            outputs.stop()
            outputs.restore_handler(previous)


def _main(argv: list[str]) -> int:
    command = None
    with outputs.collecting():
        try:
            parser = make_parser(_command_in(argv))
            args = parser.parse_args(argv)
            command = args.command
            if command is None:
                parser.print_help()
                return 0
            code = _run_function(command)(args)
            outputs.commit()
            return code
        except BaseException as error:
            # Whatever the interrupt turned into (an ImportError of a module
            # cut short, an error of Drake's), it is the interrupt.
            was_interrupted = outputs.interrupted() or isinstance(
                error, KeyboardInterrupt
            )
            outputs.stop()
            if was_interrupted:
                _say_interrupted(command or _command_in(argv))
                return EXIT_INTERRUPTED
            if isinstance(error, ValueError):
                print(f"drake-synergy {command}: error: {error}", file=sys.stderr)
                return 2
            raise


def _say_interrupted(command: str | None) -> None:
    """One line on stderr: what the interrupted command leaves on disk."""
    prefix = f"drake-synergy {command}" if command else "drake-synergy"
    print(f"{prefix}: interrupted; {outputs.report()}", file=sys.stderr, flush=True)


if __name__ == "__main__":
    sys.exit(main())
