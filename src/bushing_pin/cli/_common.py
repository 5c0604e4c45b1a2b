"""Helpers shared by the subcommands (not a subcommand itself)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from bushing_pin.cli._args import input_file
from bushing_pin.model import Manipulator

if TYPE_CHECKING:
    from bushing_pin.scene import Scene
    from bushing_pin.world import World


def add_urdf_option(parser: argparse.ArgumentParser) -> None:
    """Add ``--urdf PATH`` (default: the committed URDF)."""
    parser.add_argument(
        "--urdf",
        type=input_file,
        default=None,
        help=(
            "the model: nominal or calibrated URDF "
            "(default: the packaged nominal model; `bushing-pin urdf` writes a copy)"
        ),
    )


def add_model_options(parser: argparse.ArgumentParser, *, simulates: bool) -> None:
    """``--urdf`` (the model), ``--scene`` and, for a command that simulates, ``--true-urdf`` (the world)."""
    add_urdf_option(parser)
    parser.add_argument(
        "--scene",
        type=Path,  # the scene reader tells a folder, a device and a missing file apart itself
        default=None,
        help="scene YAML (m, in its reference frame, default base_link; default: the packaged scene, which "
        "`bushing-pin info --scene` prints)",
    )
    if simulates:
        parser.add_argument(
            "--true-urdf",
            type=input_file,
            default=None,
            help="the true robot that executes the commands and is judged (URDF, e.g. from `calibrate simulate "
            "--true-urdf`; default: the model itself)",
        )


def load_manipulator(args: argparse.Namespace) -> Manipulator:
    """The manipulator named by ``--urdf`` (or the default one), in its own root frame."""
    return Manipulator.from_urdf(getattr(args, "urdf", None))


def load_belief(args: argparse.Namespace) -> tuple[Scene, Manipulator]:
    """``(scene, model)`` from ``--scene`` and ``--urdf``: the model rooted at the scene's reference frame."""
    from bushing_pin.scene import load_scene
    from bushing_pin.world import load_model

    scene = load_scene(getattr(args, "scene", None))
    return scene, load_model(getattr(args, "urdf", None), scene)


def load_world_of(args: argparse.Namespace, scene: Scene, model: Manipulator) -> World:
    """The world of ``--true-urdf`` (default: the model itself) and the scene."""
    from bushing_pin.world import load_world

    return load_world(getattr(args, "true_urdf", None), scene, model)
