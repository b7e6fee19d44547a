"""What the studio draws of the MuJoCo scene, and how to pose it from a qpos.

Bone meshes (visual mesh geoms, group 0) are merged per body into one mesh in that
body's frame, so posing the skeleton is one (position, quaternion) per body read from
``mj_kinematics``. The controller's capsules become one mesh on the controller body.
Muscles are drawn along their tendon paths (``wrap_xpos`` after ``mj_tendon``).
The bone meshes are simplified by vertex clustering (``DETAIL_M``, 2 mm cells:
158k triangles become about 46k), which keeps software-rendered browsers responsive.
Pure numpy + MuJoCo: no viser here, so the bench and tests use it directly.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from studio.sim.scene import MUSCLES, Scene

BONE_COLOR = (232, 226, 210)
CONTROLLER_COLOR = (40, 40, 48)
CONTROLLER_NOSE_COLOR = (230, 128, 25)
DETAIL_M = 0.002


def simplify(vertices: np.ndarray, faces: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertex clustering: merge the vertices in each ``cell``-sized cube, drop flat faces."""
    q = np.floor(vertices / cell).astype(np.int64)
    _, inv, counts = np.unique(q, axis=0, return_inverse=True, return_counts=True)
    inv = inv.reshape(-1)
    merged = np.zeros((len(counts), 3))
    np.add.at(merged, inv, vertices)
    merged /= counts[:, None]
    f = inv[faces]
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]
    _, first = np.unique(np.sort(f, axis=1), axis=0, return_index=True)
    return merged, f[np.sort(first)]


@dataclass(frozen=True)
class BodyMesh:
    """One drawn body: a mesh in the body's frame (metres)."""

    body_id: int
    name: str
    vertices: np.ndarray   # (V, 3) float32
    faces: np.ndarray      # (F, 3) uint32
    color: tuple[int, int, int]


def _quat_mat(q: np.ndarray) -> np.ndarray:
    m = np.empty(9)
    mujoco.mju_quat2Mat(m, np.asarray(q, dtype=float))
    return m.reshape(3, 3)


def _capsule(p0: np.ndarray, p1: np.ndarray, radius: float, sections: int = 12,
             rings: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """A capsule from p0 to p1 as (vertices, faces), built with numpy."""
    axis = p1 - p0
    length = float(np.linalg.norm(axis))
    z = axis / length if length > 0 else np.array([0.0, 0.0, 1.0])
    x = np.cross(z, [1.0, 0.0, 0.0])
    if np.linalg.norm(x) < 1e-6:
        x = np.cross(z, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    # Profile: hemisphere at p0, cylinder, hemisphere at p1 (polar angle from -z to +z).
    phis = np.concatenate([np.linspace(-np.pi / 2, 0, rings + 1), np.linspace(0, np.pi / 2, rings + 1)])
    offsets = np.concatenate([np.zeros(rings + 1), np.full(rings + 1, length)])
    th = np.linspace(0, 2 * np.pi, sections, endpoint=False)
    verts = []
    for phi, off in zip(phis, offsets):
        r = radius * np.cos(phi)
        h = radius * np.sin(phi) + off
        ring = p0 + np.outer(np.cos(th) * r, x) + np.outer(np.sin(th) * r, y) + h * z
        verts.append(ring)
    v = np.concatenate(verts)
    faces = []
    n_rings = len(phis)
    for i in range(n_rings - 1):
        for j in range(sections):
            a = i * sections + j
            b = i * sections + (j + 1) % sections
            c = a + sections
            d = b + sections
            faces += [(a, b, d), (a, d, c)]
    return v, np.asarray(faces)


class ArmDrawing:
    """Meshes per body and tendon paths for one Scene."""

    def __init__(self, scene: Scene, detail_m: float | None = DETAIL_M):
        self.scene = scene
        m = scene.model
        per_body: dict[int, tuple[list, list]] = {}
        for g in range(m.ngeom):
            if m.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH or m.geom_group[g] != 0:
                continue
            b = int(m.geom_bodyid[g])
            if b == 0:
                continue
            mid = int(m.geom_dataid[g])
            va, vn = m.mesh_vertadr[mid], m.mesh_vertnum[mid]
            fa, fn = m.mesh_faceadr[mid], m.mesh_facenum[mid]
            v = m.mesh_vert[va:va + vn].astype(float)
            f = m.mesh_face[fa:fa + fn].astype(np.int64)
            v = v @ _quat_mat(m.geom_quat[g]).T + m.geom_pos[g]
            vs, fs = per_body.setdefault(b, ([], []))
            base = sum(len(x) for x in vs)
            vs.append(v)
            fs.append(f + base)
        self.bodies: list[BodyMesh] = []
        for b, (vs, fs) in sorted(per_body.items()):
            v, f = np.concatenate(vs), np.concatenate(fs)
            if detail_m:
                v, f = simplify(v, f, detail_m)
            self.bodies.append(BodyMesh(b, m.body(b).name, v.astype(np.float32),
                                        f.astype(np.uint32), BONE_COLOR))
        # The controller (capsules in its body frame).
        ctrl = m.body("controller").id
        parts = []
        for name, color in (("controller_grip", CONTROLLER_COLOR),
                            ("controller_nose", CONTROLLER_NOSE_COLOR)):
            g = m.geom(name).id
            half = m.geom_size[g, 1]
            rot = _quat_mat(m.geom_quat[g])
            p0 = m.geom_pos[g] - rot[:, 2] * half
            p1 = m.geom_pos[g] + rot[:, 2] * half
            v, f = _capsule(p0, p1, float(m.geom_size[g, 0]))
            parts.append((name, v.astype(np.float32), f.astype(np.uint32), color))
        self.controller_body = ctrl
        self.controller_parts = parts
        self.tip_local = m.site_pos[m.site("tip").id].copy()
        # Posed bodies: every drawn body plus the controller.
        self.posed_ids = np.array([bm.body_id for bm in self.bodies] + [ctrl])
        # Muscle tendons (the actuators' transmission targets).
        self.muscle_tendons = np.array([m.actuator_trnid[scene.muscle_ids[k], 0]
                                        for k in range(len(MUSCLES))])
        self._data = mujoco.MjData(m)

    @property
    def n_vertices(self) -> int:
        return int(sum(len(b.vertices) for b in self.bodies))

    def pose(self, qpos: np.ndarray, data: mujoco.MjData | None = None) -> "Pose":
        """Body poses and tendon paths at joint angles ``qpos`` (kinematics only)."""
        m = self.scene.model
        d = self._data if data is None else data
        d.qpos[:] = qpos
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_tendon(m, d)
        return Pose(d.xpos[self.posed_ids].copy(), d.xquat[self.posed_ids].copy(),
                    *self.muscle_segments(d))

    def muscle_segments(self, d: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Tendon path segments (S, 2, 3) and the muscle index of each segment (S,)."""
        segs, owner = [], []
        for k, t in enumerate(self.muscle_tendons):
            adr, num = int(d.ten_wrapadr[t]), int(d.ten_wrapnum[t])
            pts = d.wrap_xpos.reshape(-1, 3)[adr:adr + num]
            obj = d.wrap_obj.reshape(-1)[adr:adr + num]
            for j in range(num - 1):
                if obj[j] != -2 and obj[j + 1] != -2:
                    segs.append((pts[j], pts[j + 1]))
                    owner.append(k)
        return np.asarray(segs, dtype=float).reshape(-1, 2, 3), np.asarray(owner, dtype=int)


@dataclass
class Pose:
    """The drawn state of one frame."""

    positions: np.ndarray      # (B, 3) body origins, ArmDrawing.posed_ids order
    quats: np.ndarray          # (B, 4) wxyz
    segments: np.ndarray       # (S, 2, 3) tendon path segments
    segment_muscle: np.ndarray  # (S,) muscle index per segment


_DRAWINGS: dict[str, ArmDrawing] = {}


def get_drawing(scene: Scene) -> ArmDrawing:
    """The drawing of a scene's body (one per body: every canvas shares it)."""
    if scene.body_hash not in _DRAWINGS:
        _DRAWINGS[scene.body_hash] = ArmDrawing(scene)
    return _DRAWINGS[scene.body_hash]
