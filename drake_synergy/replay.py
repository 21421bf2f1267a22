"""Meshcat recording and standalone HTML replays (Drake's own Meshcat)."""

from __future__ import annotations

import logging
import os
import warnings
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams

# Output files are written whole (and, inside a command, renamed together at
# its end): drake_synergy.outputs.
from drake_synergy.outputs import check_writable, write_atomically  # noqa: F401


def make_meshcat(
    host: str = "localhost", port: int | None = None, *, announce: bool = False
) -> Meshcat:
    """A fresh Meshcat bound to ``host`` (localhost unless asked otherwise).

    Drake's default binds every interface; a replay server has no reason to.
    ``announce``: let Drake log "Meshcat listening for connections at ..."
    (INFO); without it that line is held back, since a replay written to a
    file serves no one.
    """
    if host not in ("localhost", "127.0.0.1", "::1"):
        warnings.warn(
            f"Meshcat binds to {host}: anyone who reaches this machine can open "
            "the scene",
            stacklevel=2,
        )
    params = MeshcatParams(host=host)
    if port is not None:
        params.port = port
    if announce:
        return Meshcat(params)
    # pydrake sends Drake's log through Python's logger "drake".
    logger = logging.getLogger("drake")
    level = logger.level
    logger.setLevel(max(level, logging.WARNING))
    try:
        return Meshcat(params)
    finally:
        logger.setLevel(level)


def set_camera_to_fit(
    meshcat: Meshcat, points: np.ndarray, direction=(1.0, -1.0, 0.8)
) -> None:
    """Points the camera at the bounding box of ``points`` (k, 3) from
    ``direction``, far enough that the box fills most of the view."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    center = 0.5 * (points.min(axis=0) + points.max(axis=0))
    radius = max(
        0.5 * float(np.linalg.norm(points.max(axis=0) - points.min(axis=0))), 0.05
    )
    unit = np.asarray(direction, dtype=float)
    unit /= np.linalg.norm(unit)
    # Meshcat's default vertical field of view is 75 deg.
    distance = 1.15 * radius / np.tan(np.radians(75.0) / 2)
    meshcat.SetCameraPose(center + distance * unit, center)


def export_html(meshcat: Meshcat, path: str | os.PathLike) -> Path:
    """Writes Meshcat's standalone HTML (with its published recording)."""
    return write_atomically(path, meshcat.StaticHtml())


def set_camera_for_scene(meshcat: Meshcat, built, scenario) -> None:
    """Frames both hands and the object: the robot palm, the object's start
    and the paradigmatic hand beside it, seen from the robot's palm side."""
    X_WP = built.X_WP
    offset = np.asarray(scenario.visualization.human_offset, dtype=float)
    object_start = np.asarray(scenario.object.position_in_palm, dtype=float)
    # The robot palm box and fingers, the object, the human hand beside it.
    corners = [object_start, offset, offset + [0, 0, 0.18]]
    corners += [
        np.array([x, y, z])
        for x in (-0.06, 0.06)
        for y in (-0.02, 0.12)
        for z in (-0.09, 0.17)
    ]
    points = np.array([X_WP @ c for c in corners])
    direction = X_WP.rotation() @ np.array([0.35, 1.0, 0.45])
    set_camera_to_fit(meshcat, points, direction=direction)


def add_visualization(
    builder, scene_graph, plant, meshcat, publish_period=1 / 30, translucent=()
):
    """Adds Meshcat drawing of the illustration geometry and of the
    plant's contact forces, with the world triad hidden; the bodies of
    ``translucent`` are drawn with opacity OBJECT_ALPHA. Returns the
    MeshcatVisualizer (to record)."""
    from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role
    from pydrake.multibody.meshcat import ContactVisualizer, ContactVisualizerParams

    for body in translucent:
        make_translucent(scene_graph, plant, body)
    hide_world_axes(meshcat)
    visualizer = MeshcatVisualizer.AddToBuilder(
        builder,
        scene_graph,
        meshcat,
        MeshcatVisualizerParams(role=Role.kIllustration, publish_period=publish_period),
    )
    ContactVisualizer.AddToBuilder(
        builder,
        plant,
        meshcat,
        ContactVisualizerParams(publish_period=publish_period, newtons_per_meter=100.0),
    )
    return visualizer


# Opacity of the grasped object in replays: the s-IPC's virtual object frame
# and springs, inside the object, show through it.
OBJECT_ALPHA = 0.35


def make_translucent(scene_graph, plant, body, alpha: float = OBJECT_ALPHA) -> None:
    """Gives ``body``'s illustration geometry the opacity ``alpha`` (call
    after plant.Finalize(), before the diagram's context is created)."""
    from pydrake.geometry import IllustrationProperties, Rgba, Role, RoleAssign

    if not 0.0 <= alpha <= 1.0:
        raise ValueError(f"alpha must be in [0, 1], got {alpha}")
    inspector = scene_graph.model_inspector()
    for geometry_id in plant.GetVisualGeometriesForBody(body):
        old = inspector.GetIllustrationProperties(geometry_id)
        if old is None:
            continue
        properties = IllustrationProperties(old)
        rgba = old.GetPropertyOrDefault("phong", "diffuse", Rgba(0.8, 0.8, 0.8, 1.0))
        properties.UpdateProperty(
            "phong", "diffuse", Rgba(rgba.r(), rgba.g(), rgba.b(), alpha)
        )
        # Remove and assign anew (a replaced illustration role warns that
        # the visualizer may have loaded the old one; it has not yet).
        scene_graph.RemoveRole(plant.get_source_id(), geometry_id, Role.kIllustration)
        scene_graph.AssignRole(
            plant.get_source_id(), geometry_id, properties, RoleAssign.kNew
        )


def hide_world_axes(meshcat) -> None:
    """Hides Meshcat's world triad: its long axis lines cut through a hand
    welded near the origin."""
    meshcat.SetProperty("/Axes", "visible", False)


def draw_on_top(meshcat, path: str, order: float = 10.0) -> None:
    """Draws the object at ``path`` over everything else (no depth test, in
    the transparent pass after the scene's objects): the s-IPC's frames and
    springs, which lie inside the grasped object."""
    node = f"{path}/<object>"
    meshcat.SetProperty(node, "renderOrder", order)
    meshcat.SetProperty(node, "material.depthTest", False)
    meshcat.SetProperty(node, "material.transparent", True)
