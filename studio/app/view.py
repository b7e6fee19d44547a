"""The 3D scene in viser: skeleton, controller, head, canvas with its grid, buttons, muscles.

Scene names are stable and hierarchical (all under ``/studio``):

- ``/studio/lights/{sky,key}``            hemisphere and directional light
- ``/studio/floor``                       floor grid
- ``/studio/skeleton/<body>/bone``       bone meshes of one MuJoCo body (head: ``head``)
- ``/studio/controller/{grip,nose,tip}`` the VR controller welded to the hand
- ``/studio/eye``                         the eye point the canvas is placed from
- ``/studio/canvas``                      the design's canvas: placed and tilted as the
                                           scene's (local x: the user's left, y: towards
                                           the user, z: the canvas's up)
- ``/studio/canvas/{panel,grid}``         the canvas plane and its rows x cols grid
- ``/studio/canvas/cells/cell_<c>``       the number of cell c, small, at its top-left corner
- ``/studio/canvas/forbidden/cell_<c>``   a shaded tile on each forbidden cell
- ``/studio/canvas/button_<k>``           button k (1-based, layout order) at its size,
                                           ``.../label`` (its name), ``.../size`` (its size,
                                           and "pinned" for a pinned button)
- ``/studio/canvas/costmap/cell_<c>``     the cost-map overlay, one tile per cell (dark,
                                           "out of reach": the person cannot press there),
                                           ``.../value`` in the cell's top-right corner
- ``/studio/muscles``                     tendon paths coloured by the chosen quantity

Every node under ``/studio/skeleton`` and ``/studio/controller`` is posed from the
simulation (body positions and orientations after ``mj_kinematics``). A new design
redraws ``/studio/canvas`` only (``set_design``); another person redraws the arm only
(``set_body``: their side and size; the canvas is placed from the eyes, which no body
moves). ``drawing.scene`` is the drawn person's scene, ``scene`` the design's canvas.
A pinned button is drawn locked (its own colour): a drag on it leaves it (and the camera)
where it is, and the drag callback is told (its uv is None).
"""

from __future__ import annotations

from typing import Callable

import mujoco
import numpy as np

from studio.app.arm import ArmDrawing, Pose
from studio.app.editing import ray_canvas_uv
from studio.app.trial_replay import colormap
from studio.design.design import Design
from studio.design.geometry import CANVAS as METHOD_CANVAS
from studio.design.geometry import Layout
from studio.evaluate.evaluation import CellCost
from studio.sim.scene import FORWARD, RIGHT, UP, Scene

ROOT = "/studio"
BUTTON_DEPTH = 0.012
# idle: editing, or not yet reached in the replay; active: being reached; pressed: done;
# locked: a pinned button while editing.
BUTTON_COLORS = {"idle": (52, 120, 220), "active": (240, 140, 30), "pressed": (60, 170, 90),
                 "drag": (150, 150, 160), "locked": (88, 96, 128)}
FORBIDDEN_COLOR = (70, 70, 80)
FORBIDDEN_OPACITY = 0.55
CELL_LABEL_SCALE = 0.55       # screen scale of the cell numbers
NAME_LABEL_SCALE = 1.4        # screen scale of the name of a 0.10 m button
SIZE_LABEL_SCALE = 0.7        # screen scale of a button's size under its name
MUSCLE_IDLE = (190, 70, 70)
UNREACHABLE_COLOR = (60, 60, 66)   # a cost-map cell the person cannot reach

# Camera presets: (position, look_at) in world metres, for the method's canvas (a design's
# canvas elsewhere moves both by as much: ``view_of``). The body faces -y, right is -x.
# "User's eyes" is not a fixed pose: the camera sits at the person's eye point and looks
# at the canvas centre (``eyes_view``), so the canvas is seen as the user sees it.
EYES = "User's eyes"
VIEWS = {
    EYES: ((0.0, 0.029, 1.6612), (0.0, -0.551, 1.6612)),    # the method's eye and canvas
    "Over the shoulder": ((-0.40, 0.58, 1.87), (-0.13, -0.46, 1.50)),
    "Side": ((-1.55, -0.30, 1.65), (-0.05, -0.25, 1.45)),
    "Front": ((0.25, -1.75, 1.75), (-0.05, -0.25, 1.45)),
}
DEFAULT_VIEW = "Over the shoulder"


def eye_point(scene: Scene) -> np.ndarray:
    """The person's eye point (world metres): the scene's ``eye`` site, the arm at rest."""
    data = scene.make_data()
    scene.set_posture(data, scene.rest_z)
    return scene.eye(data)


def export_pose(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """(wxyz, position) of an exported layout's frame in the world (``studio.design.
    export_glb``: origin at the eye point, +X the user's right, +Y up, -Z ahead), so the
    exported file drawn with them lies on ``scene``'s canvas."""
    import viser.transforms as tf

    rotation = np.column_stack([RIGHT, UP, -FORWARD])
    return tf.SO3.from_matrix(rotation).wxyz, eye_point(scene)


DEFAULT_FOV = np.radians(75.0)    # viser's vertical field of view
EYES_MARGIN_PX = 12               # the canvas's edges stay this far inside the view
#: viser's control panel, folded to its title bar (``main_panel.minimize``) in the user's
#: view: a bar this wide (``control_width="large"``: 24 em of 16 px), its right edge and
#: top this far from the page's (``PANEL_PAD_PX``), and this tall (measured in chromium);
#: the canvas is framed clear of it.
PANEL_WIDTH_PX, PANEL_PAD_PX, PANEL_BAR_PX = 24 * 16, 15, 41
WORLD_UP = np.array([0.0, 0.0, 1.0])


def _screen(eye, look, points, focal, width, height) -> np.ndarray:
    """Pixel positions (x right, y down) of world points for a camera at ``eye`` looking at
    ``look`` with the world's up, ``focal`` pixels, as viser draws them."""
    f = (look - eye) / np.linalg.norm(look - eye)
    x = np.cross(f, WORLD_UP)
    x /= np.linalg.norm(x)
    y = np.cross(f, x)
    rel = np.asarray(points) - eye
    zc = rel @ f
    return np.column_stack([width / 2 + focal * (rel @ x) / zc,
                            height / 2 + focal * (rel @ y) / zc])


def eyes_view(scene: Scene, eye_scene: Scene | None = None,
              camera=None) -> tuple[np.ndarray, np.ndarray, float]:
    """(position, look_at, vertical field of view) of the user's view: the eye point of
    ``eye_scene`` (the drawn person's; default ``scene``) looking at the centre of
    ``scene``'s canvas. The field of view is viser's, widened if it must be (a large or
    near canvas, a narrow window: ``camera``'s image size) until every corner of the
    canvas is in view and its top edge clears the bar of viser's folded control panel
    (``PANEL_BAR_PX``: the studio folds the panel in this view, ``StudioApp.set_view``)."""
    eye = eye_point(eye_scene or scene)
    centre = np.asarray(scene.canvas_centre, dtype=float)
    width = float(getattr(camera, "image_width", 0) or 0)
    height = float(getattr(camera, "image_height", 0) or 0)
    if camera is None or width <= 0 or height <= 0:
        return eye, centre, float(DEFAULT_FOV)
    c = scene.canvas
    corners = scene.uv_to_world([(su * c.width / 2, sv * c.height / 2)
                                 for su in (-1, 1) for sv in (-1, 1)])

    bar_left = width - PANEL_PAD_PX - PANEL_WIDTH_PX - EYES_MARGIN_PX
    bar_bottom = PANEL_PAD_PX + PANEL_BAR_PX + EYES_MARGIN_PX

    def fits(fov: float) -> bool:
        px = _screen(eye, centre, corners, height / 2 / np.tan(fov / 2), width, height)
        m = EYES_MARGIN_PX
        # The canvas's top edge, a straight line between its top corners on the screen,
        # passes below the folded panel's bar wherever it runs under it.
        (xa, ya), (xb, yb) = sorted(px[[1, 3]].tolist())    # (-1, +1) and (+1, +1): top
        x = min(max(bar_left, xa), xb)
        at_x = ya + (yb - ya) * (x - xa) / (xb - xa) if xb > xa else ya
        top_under_bar = min(at_x, yb)            # a straight line: lowest at an end
        return bool(px[:, 0].min() >= m and px[:, 0].max() <= width - m
                    and px[:, 1].min() >= m and px[:, 1].max() <= height - m
                    and (xb < bar_left or top_under_bar >= bar_bottom))

    lo, hi = float(DEFAULT_FOV), float(np.radians(150.0))
    if fits(lo):
        return eye, centre, lo
    for _ in range(40):                      # the narrowest field of view that fits
        mid = (lo + hi) / 2
        lo, hi = (lo, mid) if fits(mid) else (mid, hi)
    return eye, centre, hi


def view_of(name: str, scene: Scene | None, eye_scene: Scene | None = None,
            camera=None) -> tuple[np.ndarray, np.ndarray]:
    """A camera preset (position, look_at) for the scene's canvas: the user's eyes
    (``eyes_view``), or looking as far off as its centre lies from the method's canvas
    centre (``scene.reference_point``), from as much farther as the canvas is larger
    than the method's."""
    pos, look = (np.asarray(v, dtype=float) for v in VIEWS[name])
    if scene is None:
        return pos, look
    if name == EYES:
        return eyes_view(scene, eye_scene, camera)[:2]
    c = scene.canvas
    scale = max(1.0, c.width / METHOD_CANVAS.width, c.height / METHOD_CANVAS.height)
    moved = look + np.asarray(scene.canvas_centre) - np.asarray(scene.reference_point)
    return moved + (pos - look) * scale, moved


def button_node(k: int) -> str:
    """Scene name of button k (0-based layout index; shown 1-based)."""
    return f"{ROOT}/canvas/button_{k + 1}"


def project(camera, point: np.ndarray) -> tuple[float, float] | None:
    """Screen position (0-1, x right, y down) of a world point for a viser camera.

    viser reports the camera pose in the OpenCV convention (x right, y down, z
    forward) and a vertical field of view; None when the point is behind the camera.
    """
    w, x, y, z = np.asarray(camera.wxyz, dtype=float)
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    pc = R.T @ (np.asarray(point, dtype=float) - np.asarray(camera.position, dtype=float))
    if pc[2] <= 1e-6:
        return None
    t = np.tan(camera.fov / 2)
    return 0.5 + 0.5 * pc[0] / pc[2] / (t * camera.aspect), 0.5 + 0.5 * pc[1] / pc[2] / t


def setup_lighting(server) -> None:
    """Plain lights, no environment map and no shadows.

    The default HDRI's prefiltering and the shadow shaders stall a software-rendered
    browser (no GPU) for several seconds at load; these lights look the same on bones.
    """
    s = server.scene
    s.configure_environment_map(None)
    s.configure_default_lights(True, cast_shadow=False)
    s.add_light_hemisphere(f"{ROOT}/lights/sky", sky_color=(255, 255, 255),
                           ground_color=(120, 110, 100), intensity=1.6)
    s.add_light_directional(f"{ROOT}/lights/key", color=(255, 255, 255), intensity=1.2,
                            position=(-1.0, 2.0, 3.0), cast_shadow=False)


def canvas_wxyz(scene: Scene) -> tuple[float, float, float, float]:
    """The canvas frame's orientation: local x the user's left, y towards the user, z up
    along the (tilted) canvas."""
    m = np.column_stack([-scene.canvas_right, scene.canvas_normal, scene.canvas_up])
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, m.ravel())
    return tuple(float(x) for x in q)


def label_scale(size: float) -> float:
    """Screen scale of a button's name: 1.4 on a 0.10 m button, smaller on smaller ones."""
    return max(0.7, NAME_LABEL_SCALE * min(1.0, size / 0.10))


def size_text(size: float) -> str:
    """A button's side for its label: '6 cm', '4.5 cm'."""
    return f"{size * 100:.3g} cm"


class SceneView:
    """Owns the viser scene nodes of the studio (shared by every tab)."""

    def __init__(self, server, scene: Scene, drawing: ArmDrawing, design: Design):
        self.server = server
        self.scene = scene
        self.drawing = drawing
        self.design = design
        self.canvas = scene.canvas
        self._frames: list = []
        self._arm_nodes: list = []             # skeleton, controller, eye, muscles
        self._canvas_nodes: list = []          # everything under /studio/canvas
        self._buttons: list = []
        self._labels: list = []
        self._size_labels: list = []
        self._tiles: list = []
        self._tile_labels: list = []
        self._cell_labels: list = []
        self._forbidden: dict[int, object] = {}
        self._pinned: set[int] = set()
        self._max_segments = 1
        self.muscles = None
        self._drag_cb: Callable[[int, str, tuple[float, float] | None], None] | None = None
        self._placement_marks: list = []       # the placement map overlay (spheres, labels)

    # -- building ----------------------------------------------------------------------
    def build(self) -> None:
        s = self.server.scene
        s.add_grid(f"{ROOT}/floor", width=4.0, height=4.0, cell_size=0.25, section_size=1.0,
                   position=(0.0, 0.0, 0.0), shadow_opacity=0.0)
        self._build_arm()
        with self.server.atomic():
            self._build_canvas()

    def _build_arm(self) -> None:
        """The skeleton, controller, eye and muscles of the drawing's body, at rest."""
        s, sc = self.server.scene, self.drawing.scene
        self._arm_nodes = []
        self._frames = []
        for bm in self.drawing.bodies:
            frame = s.add_frame(f"{ROOT}/skeleton/{bm.name}", show_axes=False)
            s.add_mesh_simple(f"{ROOT}/skeleton/{bm.name}/bone", bm.vertices, bm.faces,
                              color=bm.color, flat_shading=False, cast_shadow=False,
                              receive_shadow=False)
            self._frames.append(frame)
            self._arm_nodes.append(frame)
        ctrl = s.add_frame(f"{ROOT}/controller", show_axes=False)
        for name, v, f, color in self.drawing.controller_parts:
            part = name.replace("controller_", "")
            s.add_mesh_simple(f"{ROOT}/controller/{part}", v, f, color=color, cast_shadow=False,
                              receive_shadow=False)
        s.add_icosphere(f"{ROOT}/controller/tip", radius=0.008, color=(230, 50, 30),
                        position=tuple(self.drawing.tip_local), cast_shadow=False)
        self._frames.append(ctrl)
        self._arm_nodes.append(ctrl)
        data = sc.make_data()
        sc.set_posture(data, sc.rest_z)
        self._arm_nodes.append(s.add_icosphere(f"{ROOT}/eye", radius=0.012, color=(30, 150, 255),
                                               position=tuple(sc.eye(data)), cast_shadow=False))
        tendons = self.drawing.muscle_tendons
        m = sc.model
        self._max_segments = int(sum(2 * m.tendon_num[t] for t in tendons))
        pose = self.drawing.pose(sc.P @ sc.rest_z)
        pts, cols = self._segments(pose, np.tile(np.array(MUSCLE_IDLE, np.uint8), (32, 1)))
        self.muscles = s.add_line_segments(f"{ROOT}/muscles", pts, cols, thickness=0.0045)
        self._arm_nodes.append(self.muscles)
        self.pose(pose, None)

    def set_body(self, drawing: ArmDrawing) -> None:
        """Draw another person's arm (its drawing: ``get_drawing`` of their scene), at rest.
        The nodes keep their names; a left arm's bodies are myo-sim's ``*_l`` bodies."""
        if drawing is self.drawing:
            return
        with self.server.atomic():
            for node in reversed(self._arm_nodes):
                node.remove()
            self.drawing = drawing
            self._build_arm()

    def rest_pose(self) -> Pose:
        """The drawn body's rest posture."""
        sc = self.drawing.scene
        return self.drawing.pose(sc.P @ sc.rest_z)

    def set_design(self, scene: Scene, design: Design) -> None:
        """Redraw the canvas, its grid, constraints and buttons for another design (its
        scene: ``scene_for`` the design's task)."""
        with self.server.atomic():
            for node in reversed(self._canvas_nodes):
                node.remove()
            self._canvas_nodes.clear()
            self.scene, self.design, self.canvas = scene, design, scene.canvas
            self._build_canvas()

    def show_canvas(self, visible: bool) -> None:
        """Show or hide the studio's canvas, its grid and buttons (``/studio/canvas``), e.g.
        while an exported file is drawn in its place."""
        if self._canvas_nodes:
            self._canvas_nodes[0].visible = visible

    def _add(self, node):
        self._canvas_nodes.append(node)
        return node

    def _build_canvas(self) -> None:
        s, sc, c, d = self.server.scene, self.scene, self.canvas, self.design
        for name in ("_buttons", "_labels", "_size_labels", "_tiles", "_tile_labels",
                     "_cell_labels"):
            setattr(self, name, [])
        self._forbidden = {}
        self._pinned = {b for b, _ in d.constraints.pinned}
        self._add(s.add_frame(f"{ROOT}/canvas", show_axes=False, position=tuple(sc.canvas_centre),
                              wxyz=canvas_wxyz(sc)))
        self._add(s.add_box(f"{ROOT}/canvas/panel", color=(214, 222, 232),
                            dimensions=(c.width, 0.004, c.height), opacity=0.55,
                            cast_shadow=False, receive_shadow=False))
        # Grid lines on the user's side of the panel (local coordinates: x = -u, z = v).
        y = 0.0025
        segs = []
        for k in range(c.cols + 1):
            x = -c.width / 2 + k * c.cell_width
            segs.append(((x, y, -c.height / 2), (x, y, c.height / 2)))
        for r in range(c.rows + 1):
            z = -c.height / 2 + r * c.cell_height
            segs.append(((-c.width / 2, y, z), (c.width / 2, y, z)))
        self._add(s.add_line_segments(f"{ROOT}/canvas/grid", np.asarray(segs), (90, 100, 120),
                                      thickness=0.0025))
        for cell in range(c.n_cells):
            self._cell_labels.append(self._add(s.add_label(
                f"{ROOT}/canvas/cells/cell_{cell}", str(cell), anchor="top-left",
                position=self._corner(cell, 0.004), font_screen_scale=CELL_LABEL_SCALE)))
        for cell in d.constraints.forbidden:
            self._forbidden[cell] = self._add(s.add_box(
                f"{ROOT}/canvas/forbidden/cell_{cell}", color=FORBIDDEN_COLOR,
                dimensions=(c.cell_width * 0.98, 0.002, c.cell_height * 0.98),
                position=self._local(cell, 0.0045), opacity=FORBIDDEN_OPACITY,
                cast_shadow=False, receive_shadow=False))
        for cell in range(c.n_cells):
            tile = self._add(s.add_box(
                f"{ROOT}/canvas/costmap/cell_{cell}", color=(128, 128, 128),
                dimensions=(c.cell_width * 0.96, 0.002, c.cell_height * 0.96),
                position=self._local(cell, 0.004), opacity=0.7, visible=False,
                cast_shadow=False, receive_shadow=False))
            # The value in the cell's top-right corner (its number is in the top-left): a
            # button's name and size labels sit at its centre and below it.
            label = self._add(s.add_label(
                f"{ROOT}/canvas/costmap/cell_{cell}/value", "",
                position=(-(c.cell_width / 2 - 0.004), 0.004, c.cell_height / 2 - 0.004),
                anchor="top-right", visible=False, font_screen_scale=0.8))
            self._tiles.append(tile)
            self._tile_labels.append(label)
        for k, button in enumerate(d.buttons):
            pinned = k in self._pinned
            b = self._add(s.add_box(
                button_node(k), color=BUTTON_COLORS["locked" if pinned else "idle"],
                dimensions=(button.size, BUTTON_DEPTH, button.size),
                position=self._local(0, BUTTON_DEPTH / 2 + 0.003), visible=False,
                cast_shadow=False, receive_shadow=False))
            lab = self._add(s.add_label(f"{button_node(k)}/label", button.name,
                                        position=(0.0, BUTTON_DEPTH / 2 + 0.002, 0.0),
                                        anchor="center-center",
                                        font_screen_scale=label_scale(button.size)))
            size = self._add(s.add_label(
                f"{button_node(k)}/size", size_text(button.size) + (" · pinned" if pinned else ""),
                position=(0.0, BUTTON_DEPTH / 2 + 0.002, -button.size * 0.32),
                anchor="center-center", font_screen_scale=SIZE_LABEL_SCALE))
            self._buttons.append(b)
            self._labels.append(lab)
            self._size_labels.append(size)
            # A pinned button is locked: a drag on it does not move it (nor orbit the
            # camera); the callback says where it is pinned.
            self._register_drag(k, b, locked=pinned)

    def _local(self, cell: int, depth: float) -> tuple[float, float, float]:
        """A cell centre in the canvas frame, ``depth`` towards the user."""
        u, v = self.canvas.cell_uv(cell)
        return self._uv_local((u, v), depth)

    def _corner(self, cell: int, depth: float) -> tuple[float, float, float]:
        """Just inside the top-left corner of a cell (the user's left), ``depth`` towards the user."""
        u, v = self.canvas.cell_uv(cell)
        inset = 0.004
        return self._uv_local((u - self.canvas.cell_width / 2 + inset,
                               v + self.canvas.cell_height / 2 - inset), depth)

    @staticmethod
    def _uv_local(uv, depth: float) -> tuple[float, float, float]:
        """Canvas coordinates (u right, v up) in the canvas frame (x = -u, y = depth, z = v)."""
        return (-float(uv[0]), float(depth), float(uv[1]))

    def to_world(self, local) -> np.ndarray:
        """A point of the canvas frame in world coordinates (metres)."""
        sc = self.scene
        x, y, z = (float(t) for t in local)
        return sc.canvas_centre - x * sc.canvas_right + y * sc.canvas_normal + z * sc.canvas_up

    def local_uv(self, k: int) -> tuple[float, float]:
        """Button k's centre as drawn now, in canvas coordinates (u, v), metres."""
        x, _, z = self._buttons[k].position
        return -float(x), float(z)

    # -- dragging ----------------------------------------------------------------------
    def on_drag(self, callback: Callable[[int, str, tuple[float, float] | None], None]) -> None:
        """callback(button, phase, uv): phase start/update/end; uv on the canvas or None."""
        self._drag_cb = callback

    def _register_drag(self, k: int, handle, locked: bool = False) -> None:
        @handle.on_drag
        async def _(event) -> None:   # async: phases arrive in order
            if locked:                # stays put; the callback says why
                if self._drag_cb is not None:
                    self._drag_cb(k, event.phase, None)
                return
            sc = self.scene
            origin = np.asarray(event.client.camera.position, dtype=float)
            uv = ray_canvas_uv(origin, np.asarray(event.end_position, dtype=float),
                               sc.canvas_centre + sc.canvas_normal * 0.006, sc.canvas_right,
                               sc.canvas_up, sc.canvas_normal)
            if event.phase in ("start", "update") and uv is not None:
                handle.position = self._uv_local(uv, BUTTON_DEPTH / 2 + 0.02)
                handle.color = BUTTON_COLORS["drag"]
            if self._drag_cb is not None:
                self._drag_cb(k, event.phase, uv)

    # -- updating ----------------------------------------------------------------------
    def _colour(self, k: int, state: str) -> tuple[int, int, int]:
        return BUTTON_COLORS["locked" if state == "idle" and k in self._pinned else state]

    def set_layout(self, layout: Layout, colors: list[str] | None = None) -> None:
        with self.server.atomic():
            for k, b in enumerate(self._buttons):
                if k < len(layout):
                    b.position = self._local(layout.cells[k], BUTTON_DEPTH / 2 + 0.003)
                    b.color = self._colour(k, colors[k] if colors else "idle")
                    b.visible = True
                else:
                    b.visible = False

    def set_button_states(self, states: list[str]) -> None:
        for k, (b, st) in enumerate(zip(self._buttons, states)):
            b.color = self._colour(k, st)

    def set_costmap(self, cells: list[CellCost] | None, visible: bool) -> tuple[float, float] | None:
        """Colour the overlay tiles by effort; returns the (min, max) effort shown."""
        vals = [c.effort_mean for c in cells or [] if c.effort_mean is not None]
        lo, hi = (min(vals), max(vals)) if vals else (0.0, 1.0)
        with self.server.atomic():
            for cell, (tile, label) in enumerate(zip(self._tiles, self._tile_labels)):
                show = visible and cells is not None
                if show:
                    cc = cells[cell]
                    if cc.effort_mean is None:
                        tile.color, label.text = UNREACHABLE_COLOR, "out of reach"
                    else:
                        x = (cc.effort_mean - lo) / (hi - lo) if hi > lo else 0.5
                        tile.color = tuple(int(v) for v in colormap(x))
                        label.text = f"{cc.effort_mean:.2f}"
                tile.visible = show
                label.visible = show
        return (lo, hi) if vals else None

    def set_placement_marks(self, marks: list[tuple[np.ndarray, float | None]] | None) -> None:
        """The placement map overlay: a sphere at each candidate canvas centre (world
        metres) coloured by its F (viridis, low to high over the marks) and labelled with
        it; None F: a press failed there (grey, "failed"). None: no overlay."""
        s = self.server.scene
        with self.server.atomic():
            for node in self._placement_marks[0::2]:    # a sphere takes its label with it
                node.remove()
            self._placement_marks = []
            vals = [f for _, f in marks or [] if f is not None]
            lo, hi = (min(vals), max(vals)) if vals else (0.0, 1.0)
            for k, (centre, f) in enumerate(marks or []):
                x = (f - lo) / (hi - lo) if f is not None and hi > lo else 0.5
                color = UNREACHABLE_COLOR if f is None else tuple(int(v) for v in colormap(x))
                pos = tuple(float(v) for v in centre)
                self._placement_marks += [
                    s.add_icosphere(f"{ROOT}/placements/{k}", radius=0.012, color=color,
                                    position=pos),
                    s.add_label(f"{ROOT}/placements/{k}/label",
                                "failed" if f is None else f"{f:.2f}",
                                position=(0.0, 0.0, 0.02), anchor="bottom-center",
                                font_screen_scale=0.8)]

    def _segments(self, pose: Pose, muscle_colors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        segs = pose.segments[: self._max_segments]
        cols = np.repeat(muscle_colors[pose.segment_muscle[: self._max_segments]][:, None, :], 2, axis=1)
        pad = self._max_segments - len(segs)
        if pad > 0 and len(segs):
            segs = np.concatenate([segs, np.repeat(segs[-1:], pad, axis=0)])
            cols = np.concatenate([cols, np.repeat(cols[-1:], pad, axis=0)])
        return segs.astype(np.float32), cols.astype(np.uint8)

    def pose(self, pose: Pose, muscle_colors: np.ndarray | None) -> None:
        """Move the skeleton and controller, redraw the muscles."""
        if muscle_colors is None:
            muscle_colors = np.tile(np.array(MUSCLE_IDLE, np.uint8), (32, 1))
        pts, cols = self._segments(pose, muscle_colors)
        with self.server.atomic():
            for frame, p, q in zip(self._frames, pose.positions, pose.quats):
                frame.position = p
                frame.wxyz = q
            if self.muscles is not None:
                self.muscles.points = pts
                self.muscles.colors = cols

    def button_world(self, k: int) -> np.ndarray:
        """World position of button k's front face centre (as drawn now)."""
        x, y, z = self._buttons[k].position
        return self.to_world((x, y + BUTTON_DEPTH / 2, z))

    def cell_world(self, cell: int) -> np.ndarray:
        """World position of a cell's centre on the canvas drawn now (metres)."""
        return self.to_world(self._local(cell, 0.0))
