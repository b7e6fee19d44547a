"""A layout as glTF 2.0 binary (``.glb``) for Unity, Unreal, Blender and WebXR (trimesh, no MuJoCo).

The frame (glTF's own convention, as a WebXR or three.js camera sees it): origin at the
user's **eye point**, **+X to the user's right, +Y up, -Z straight ahead** (the direction
the user faces); units **metres**. The node tree:

- ``eye_point``: an empty node at the origin (identity), the parent of everything;
- ``canvas``: the panel, translated to the canvas centre ``(right, up, -distance)`` of
  the design's ``[canvas]`` and rotated about +X by ``-tilt`` (the top edge leans away
  from the user); its local axes are the canvas's: +X right, +Y up the canvas, +Z
  towards the user. Its mesh is a ``width x height x 4 mm`` box whose front face lies on
  the canvas plane (local z = 0);
- one node per button, named as in the design (``ok``, ``cancel``, ...), a child of
  ``canvas`` at its cell's centre on the plane (local ``(u, v, 0)``, u right and v up from
  the canvas centre, as ``Canvas.cell_uv``); its mesh is a ``size x size x 8 mm`` box in
  front of the plane (local z from 0 to +8 mm, towards the user).

Mesh names equal node names (a button named ``canvas`` or ``eye_point`` is written as
``button canvas`` / ``button eye_point``, ``node_name``). The scene's ``extras`` carry the design's name and hash, the
cells in button order and this frame in words. ``layout_glb`` returns the file's bytes;
the command line (``python -m studio export``) and the studio's Sessions tab write them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from studio.design.design import Design
from studio.design.space import LayoutSpace

FRAME = ("origin at the user's eye point; +X to the user's right, +Y up, -Z straight ahead "
         "(the user faces -Z); metres")
CANVAS_THICKNESS_M = 0.004    # the panel lies behind the canvas plane
BUTTON_THICKNESS_M = 0.008    # each button stands in front of it, towards the user
CANVAS_NODE = "canvas"
EYE_NODE = "eye_point"
CANVAS_RGBA = (0.85, 0.88, 0.92, 1.0)
BUTTON_RGBA = (0.20, 0.50, 0.90, 1.0)


@dataclass(frozen=True)
class ButtonPose:
    """One button in the export: name, cell, side (m), centre relative to the eye point
    (m, in the frame above) and in canvas coordinates (u right, v up; m)."""

    name: str
    cell: int
    size: float
    position: tuple[float, float, float]
    uv: tuple[float, float]


@dataclass(frozen=True)
class PanelPose:
    """The canvas and its buttons relative to the eye point (metres; see the module frame).

    canvas_transform: the canvas node's 4 x 4 matrix from the eye point (rotation about +X
    by -tilt, then the translation to the centre). canvas_centre: its translation.
    """

    width: float
    height: float
    canvas_centre: tuple[float, float, float]
    canvas_transform: tuple[tuple[float, ...], ...]
    buttons: tuple[ButtonPose, ...]


def node_name(button: str) -> str:
    """The node (and mesh) name of a button: its design name, unless that is reserved."""
    return f"button {button}" if button in (CANVAS_NODE, EYE_NODE) else button


def canvas_matrix(design: Design) -> np.ndarray:
    """The canvas node's 4 x 4 transform from the eye point (frame of the module docstring)."""
    c = design.canvas
    t = math.radians(c.tilt)
    m = np.eye(4)
    # Rotation about +X by -tilt: the canvas's up (+Y) goes to (0, cos t, -sin t), leaning
    # its top edge away from the user (towards -Z); its normal (+Z) to (0, sin t, cos t).
    m[1, 1], m[1, 2] = math.cos(t), math.sin(t)
    m[2, 1], m[2, 2] = -math.sin(t), math.cos(t)
    m[:3, 3] = (c.right, c.up, -c.distance)
    return m


def panel_pose(cells, design: Design) -> PanelPose:
    """Where the canvas and each button of a layout sit, relative to the eye point.

    ``cells``: one cell per button in the design's order, feasible for its constraints
    (``LayoutSpace.check``: a LayoutError naming the value otherwise)."""
    cells = LayoutSpace(design).check(tuple(cells))
    c = design.canvas
    m = canvas_matrix(design)
    buttons = []
    for b, cell in zip(design.buttons, cells):
        u, v = c.cell_uv(cell)
        p = m @ np.array([u, v, 0.0, 1.0])
        buttons.append(ButtonPose(b.name, cell, b.size, tuple(float(x) for x in p[:3]),
                                  (float(u), float(v))))
    return PanelPose(c.width, c.height, tuple(float(x) for x in m[:3, 3]),
                     tuple(tuple(float(x) for x in row) for row in m), tuple(buttons))


def _box(extents, z_min: float, rgba, name: str):
    import trimesh
    from trimesh.visual.material import PBRMaterial

    mesh = trimesh.creation.box(extents=extents)
    mesh.apply_translation([0.0, 0.0, z_min + extents[2] / 2])
    mesh.visual = trimesh.visual.TextureVisuals(material=PBRMaterial(
        name=name, baseColorFactor=[int(round(255 * x)) for x in rgba],
        metallicFactor=0.0, roughnessFactor=0.8))
    return mesh


def layout_scene(cells, design: Design, name: str = "layout"):
    """The trimesh.Scene of a layout: ``eye_point`` > ``canvas`` > one node per button."""
    import trimesh

    pose = panel_pose(cells, design)
    scene = trimesh.Scene()
    scene.metadata.update({"format": "fatigue-studio-panel", "name": name, "frame": FRAME,
                           "design": design.name, "design_hash": design.hash,
                           "cells": [b.cell for b in pose.buttons],
                           "buttons": [b.name for b in pose.buttons]})
    scene.graph.update(frame_to=EYE_NODE, frame_from=scene.graph.base_frame)
    scene.add_geometry(_box([pose.width, pose.height, CANVAS_THICKNESS_M], -CANVAS_THICKNESS_M,
                            CANVAS_RGBA, "canvas"),
                       node_name=CANVAS_NODE, geom_name=CANVAS_NODE,
                       transform=np.asarray(pose.canvas_transform), parent_node_name=EYE_NODE)
    for b in pose.buttons:
        t = np.eye(4)
        t[:2, 3] = b.uv
        scene.add_geometry(_box([b.size, b.size, BUTTON_THICKNESS_M], 0.0, BUTTON_RGBA, "button"),
                           node_name=node_name(b.name), geom_name=node_name(b.name), transform=t,
                           parent_node_name=CANVAS_NODE)
    return scene


def layout_glb(cells, design: Design, name: str = "layout") -> bytes:
    """The layout as a glTF 2.0 binary file (bytes), in the frame of the module docstring."""
    return layout_scene(cells, design, name).export(file_type="glb")
