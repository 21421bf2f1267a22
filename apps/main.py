"""drake-synergy: synergy-based control of robot hands in Drake.

Subcommands:
  list      the named scenarios
  run       simulate a scenario; write its replay, plots and metrics
  models    print the shipped hand models and write an HTML replay of them
  synergies regenerate the shipped synergy data (bit-for-bit)
  table2    reproduce Ficuciello et al.'s Table II on the S5FH
  bench     benchmarks: per-step costs, overhead, real-time factor
  trials    randomized trials of a scenario (local processes or Dask)
  import-hand  import a third-party hand model (URDF, SDF, MJCF) as a description
"""

from __future__ import annotations

import argparse
import sys

from drake_synergy.apps import (
    bench_app,
    import_hand_app,
    models_app,
    run_app,
    synergies_app,
    table2_app,
    trials_app,
)

# The shell's code for a command ended by Ctrl-C (128 + SIGINT).
EXIT_INTERRUPTED = 130


class _ListCommand:
    """Lists the named scenarios."""

    add_arguments = staticmethod(run_app.add_list_arguments)
    run = staticmethod(run_app.run_list)


_COMMANDS = {
    "list": (_ListCommand, "list the named scenarios"),
    "run": (run_app, "simulate a scenario (default: the grasp-then-manipulate run)"),
    "models": (models_app, "print the hand models; --html writes a replay"),
    "synergies": (synergies_app, "regenerate the shipped synergy data"),
    "table2": (table2_app, "the S5FH grasps of Ficuciello et al.'s Table II"),
    "bench": (bench_app, "benchmarks (per-step cost, overhead, real-time factor)"),
    "trials": (trials_app, "randomized trials of a scenario"),
    "import-hand": (
        import_hand_app,
        "import a third-party hand model (URDF, SDF, MJCF) as a hand description",
    ),
}


def make_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="drake-synergy",
        description=__doc__.splitlines()[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, help_text) in _COMMANDS.items():
        sub = commands.add_parser(name, help=help_text, description=module.__doc__)
        module.add_arguments(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = make_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    module = _COMMANDS[args.command][0]
    try:
        return module.run(args)
    except ValueError as error:
        print(f"drake-synergy {args.command}: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        # Outputs are written whole (temp file + rename) after the work, so
        # an interrupted command leaves none behind.
        print(
            f"drake-synergy {args.command}: interrupted; nothing written",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
