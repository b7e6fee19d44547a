"""`python -m studio export`: glTF 2.0 binary re-imported by trimesh, checked against the Scene.

Positions are compared with the MuJoCo scene's own cell centres and eye point, converted to
the export's frame (origin at the eye point, +X right, +Y up, -Z ahead; metres), to
POSITION_TOL_M. No mocks: real files, the real scene.
"""

import json
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
import trimesh

from studio.design.design import load_design
from studio.design.export_glb import CANVAS_NODE, EYE_NODE, layout_glb
from studio.design.task import get_task
from studio.sim.scene import FORWARD, RIGHT, UP, scene_for

ROOT = Path(__file__).resolve().parents[1]
PANEL = ROOT / "docs" / "designs" / "settings-panel.toml"
POSITION_TOL_M = 1e-5      # 0.01 mm: float64 node matrices, float32 vertices
LAYOUT = "21,28,22,23"


def studio(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "studio", *args], capture_output=True,
                          text=True, timeout=timeout, cwd=ROOT)


@pytest.fixture(scope="module")
def tilted(tmp_path_factory) -> Path:
    """The 4 x 8 panel moved right and tilted, so the canvas pose is not a plain translation."""
    text = PANEL.read_text().replace("up = -0.15", "up = -0.15\nright = 0.10\ntilt = 20")
    path = tmp_path_factory.mktemp("designs") / "tilted.toml"
    path.write_text(text)
    return path


def _to_export_frame(p: np.ndarray, eye: np.ndarray) -> np.ndarray:
    """A MuJoCo world point in the export's frame (eye origin, +X right, +Y up, -Z ahead)."""
    q = p - eye
    return np.array([q @ RIGHT, q @ UP, -(q @ FORWARD)])


@pytest.mark.parametrize("which", ["panel", "tilted"])
def test_export_glb_reimports_with_named_meshes_where_the_scene_puts_them(which, tilted,
                                                                           tmp_path):
    design_file = PANEL if which == "panel" else tilted
    out = tmp_path / "panel.glb"
    p = studio("export", "--layout", LAYOUT, "--design", str(design_file), "--out", str(out))
    assert p.returncode == 0, p.stderr
    assert out.read_bytes()[:4] == b"glTF"
    design = load_design(design_file)
    names = [b.name for b in design.buttons]

    glb = trimesh.load(out)
    assert isinstance(glb, trimesh.Scene)
    assert set(glb.geometry) == {CANVAS_NODE, *names}
    assert set(names) | {CANVAS_NODE, EYE_NODE} <= set(glb.graph.nodes)

    scene = scene_for(get_task(design))
    data = scene.make_data()
    mujoco.mj_forward(scene.model, data)
    eye = scene.eye(data)
    cells = [int(c) for c in LAYOUT.split(",")]
    eye_t, _ = glb.graph.get(EYE_NODE)
    np.testing.assert_allclose(eye_t, np.eye(4), atol=1e-12)
    canvas_t, geom = glb.graph.get(CANVAS_NODE)
    assert geom == CANVAS_NODE
    np.testing.assert_allclose(canvas_t[:3, 3], _to_export_frame(scene.frame.centre, eye),
                               atol=POSITION_TOL_M)
    # The canvas's local +Y is the scene's canvas up, +Z its normal towards the user.
    np.testing.assert_allclose(canvas_t[:3, 1], _to_export_frame(scene.frame.up + eye, eye),
                               atol=1e-9)
    np.testing.assert_allclose(canvas_t[:3, 2], _to_export_frame(scene.frame.normal + eye, eye),
                               atol=1e-9)
    ext = glb.geometry[CANVAS_NODE].extents
    assert ext[:2] == pytest.approx([design.canvas.width, design.canvas.height], abs=1e-6)
    for b, cell in zip(design.buttons, cells):
        t, geom = glb.graph.get(b.name)
        assert geom == b.name
        np.testing.assert_allclose(t[:3, 3], _to_export_frame(scene.cell_world(cell), eye),
                                   atol=POSITION_TOL_M, err_msg=b.name)
        assert glb.geometry[b.name].extents[:2] == pytest.approx([b.size, b.size], abs=1e-6)
        # The button's mesh stands in front of the plane (towards the user), not behind it.
        local_z = glb.geometry[b.name].bounds[:, 2]
        assert local_z[0] == pytest.approx(0.0, abs=1e-6) and local_z[1] > 0


def test_export_glb_bytes_match_the_function_the_studio_calls(tmp_path):
    design = load_design(PANEL)
    out = tmp_path / "a.glb"
    assert studio("export", "--layout", LAYOUT, "--design", str(PANEL), "--out",
                  str(out)).returncode == 0
    assert out.read_bytes() == layout_glb([21, 28, 22, 23], design)


def test_export_json_keeps_the_layout_json(tmp_path):
    out = tmp_path / "layout.json"
    p = studio("export", "--layout", "8,9,10", "--out", str(out), "--json")
    assert p.returncode == 0, p.stderr
    doc = json.loads(out.read_text())
    assert doc["format"] == "fatigue-studio-layout" and doc["cells"] == [8, 9, 10]
    summary = json.loads(p.stdout)
    assert summary["format"] == "json" and summary["layout"] == [8, 9, 10]


@pytest.mark.parametrize("args, fragment", [
    (["--layout", "8,9,10", "--out", "{tmp}/panel.obj"], "ends in .obj; expected a .glb"),
    (["--layout", "8,9,10", "--out", "{tmp}/missing/panel.glb"], "does not exist"),
    (["--layout", "8,9,10", "--out", "{tmp}"], "is a directory"),
    (["--layout", "8,9,99", "--out", "{tmp}/panel.glb"], "outside the grid"),
    (["--layout", "8,9", "--out", "{tmp}/panel.glb"], "expected 3"),
    (["--layout", "0,28,22,23", "--design", str(PANEL), "--out", "{tmp}/panel.glb"],
     "pinned to cell 21"),
])
def test_export_bad_input_is_one_line_and_exit_2(args, fragment, tmp_path):
    p = studio("export", *[a.replace("{tmp}", str(tmp_path)) for a in args])
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and fragment in lines[0], p.stderr
    assert p.stdout == "" and not list(tmp_path.glob("panel.*"))


def test_export_at_a_placement_puts_the_canvas_there_and_carries_the_frame(tmp_path):
    out = tmp_path / "p.glb"
    p = studio("export", "--design", "docs/designs/panel-placement.toml", "--layout", "8,9,10",
               "--placement", "up=-0.20,distance=0.48", "--out", str(out), "--json")
    assert p.returncode == 0, p.stderr
    glb = trimesh.load(out)
    t, _ = glb.graph.get(CANVAS_NODE)
    np.testing.assert_allclose(t[:3, 3], [0.0, -0.20, -0.48], atol=1e-9)
    assert glb.metadata["cells"] == [8, 9, 10] and "eye point" in glb.metadata["frame"]
    assert json.loads(p.stdout)["canvas"]["centre_m"] == pytest.approx([0.0, -0.20, -0.48])
