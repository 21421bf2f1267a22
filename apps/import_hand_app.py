"""Imports a third-party robot-hand model (URDF, SDF or MJCF .xml) as a hand
description: writes DIR/NAME.yaml (the description, every step and guess as
comments) and DIR/NAME/ (the model converted for Drake, meshes as OBJ).
Without --palm or --fingertips they are guessed; each guess is printed."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", help="the model file (.urdf, .sdf or MJCF .xml)")
    parser.add_argument(
        "--out", required=True, metavar="DIR", help="the folder to write into"
    )
    parser.add_argument(
        "--name", help="the hand's name (default: the model file's name)"
    )
    parser.add_argument(
        "--palm", metavar="FRAME", help="the body or frame welded to the world"
    )
    parser.add_argument(
        "--fingertips",
        metavar="B1,B2,...",
        help="the bodies carrying the fingertips (3 or more, comma-separated)",
    )
    parser.add_argument(
        "--force", action="store_true", help="overwrite DIR/NAME.yaml and DIR/NAME/"
    )


def run(args: argparse.Namespace) -> int:
    # Here, not at the top: --help and a mistyped option answer at once.
    from drake_synergy.hands.importer import import_hand

    fingertips = None
    if args.fingertips is not None:
        fingertips = [t.strip() for t in args.fingertips.split(",") if t.strip()]
    import_hand(
        args.model,
        args.out,
        name=args.name,
        palm=args.palm,
        fingertips=fingertips,
        force=args.force,
    )
    return 0
