"""Bodies: a right or left myo-sim arm, scaled to a person's size and strength.

A body is a ``BodySpec(arm, scale, strength, muscle_strength)``. ``arm_spec(body)`` builds its editable
``mujoco.MjSpec`` by edits of myo-sim's own models at build time (no files copied):

- Right arm: ``myo_sim.load_spec("myoarm")`` (muscles ``DELT1`` ..., joints ``elv_angle_r``
  ...). Left arm: ``myo_sim.load_spec("myoarms")``, the torso with both arms, with the
  right arm (its actuators, tendons, equalities, contact pairs and bodies) deleted; the
  left arm is myo-sim's exact mirror of the right in x (muscles ``DELT1_l`` ..., joints
  ``elv_angle_l`` ...; the same joint values put every body at the x-mirrored place,
  ``tests/test_body.py`` checks it). Either way the hand's actuators, their tendons and
  the finger joints are deleted, which leaves 7 free joints and 32 muscles.
- Size: every length of the arm's subtree, from the clavicle down (the shoulder girdle,
  upper arm, forearm and hand: body, inertial, joint, geom, site and camera positions,
  geom sizes and ``fromto``, mesh scales, tendon spring lengths), is multiplied by
  ``scale``; explicit masses by s^3 and inertias by s^5 (bodies whose inertia comes from
  their geoms get both from the scaled geoms); the arm's root stays where it is attached
  to the torso. The torso, head and eyes are not scaled.
- Strength: the 32 muscles' maximum isometric forces by s^2 times ``strength``, times each
  muscle's own multiplier in ``muscle_strength`` when it is given (``studio.sim.strength``:
  a woman's muscle groups).
- Left as myo-sim builds them: joint ranges, damping and armature (no single scaling law
  holds for them; a simplification), the muscles' activation time constants and their
  normalized force-length-velocity curves.
- Muscle length ranges: myo-sim ships fixed ``lengthrange`` values that MuJoCo's own
  length-range computation does not reproduce (with its default options it does not
  converge on this arm; with loosened tolerances it takes seconds and moves some ranges a
  long way on the unscaled arm, a one-off look that no figures section repeats). A scaled arm gets them recomputed from its own
  geometry: each muscle's length in the scaled arm is fitted, over ``LR_POSTURES`` seeded
  postures of the 7 free joints within their ranges, as an affine function of its length
  in the unscaled arm (``a * l + b``), and the shipped range is mapped through that
  function. A muscle whose whole path scales gets exactly ``s`` times its range; one
  that starts on the (unscaled) torso gets the range its new geometry gives.

``shoulder_grip_length(sex, percentile)`` is the person's shoulder-to-grip length
(acromion to the centre of a gripped object, arm straight) from Pheasant's *Bodyspace*
(British adults 19-65): men 5th / 50th / 95th percentile 610 / 665 / 715 mm, women
555 / 600 / 645 mm. Other percentiles: a normal distribution through those three points
on either side of the median (a split normal: men SD 33.4 mm below the median and
30.4 mm above, the table's SD 32 on average; women 27.4 mm on both sides), so the table's
own percentiles are reproduced exactly.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from functools import lru_cache
from statistics import NormalDist

import mujoco
import numpy as np

ARMS = ("right", "left")
FREE_JOINTS = ("elv_angle", "shoulder_elv", "shoulder_rot", "elbow_flexion",
               "pro_sup", "deviation", "flexion")
MUSCLES = ("DELT1", "DELT2", "DELT3", "SUPSP", "INFSP", "SUBSC", "TMIN", "TMAJ",
           "PECM1", "PECM2", "PECM3", "LAT1", "LAT2", "LAT3", "CORB",
           "TRIlong", "TRIlat", "TRImed", "ANC", "SUP", "BIClong", "BICshort", "BRA", "BRD",
           "ECRL", "ECRB", "ECU", "FCR", "FCU", "PL", "PT", "PQ")
#: Pheasant's shoulder-grip length (mm), 5th / 50th / 95th percentile, by sex.
SHOULDER_GRIP_MM = {"male": (610.0, 665.0, 715.0), "female": (555.0, 600.0, 645.0)}
LR_POSTURES = 512          # postures over which a scaled arm's muscle lengths are fitted
LR_SEED = 0                # their generator's seed
_MYO_MODEL = {"right": "myoarm", "left": "myoarms"}
_SUFFIX = {"right": "_r", "left": "_l"}


@dataclass(frozen=True)
class BodySpec:
    """The simulated body. arm: 'right' or 'left'. scale: the arm's lengths over the model's
    (dimensionless, 1 = myo-sim as built). strength: multiplier on every muscle's maximum
    force on top of the s^2 that size gives (1 = as built). muscle_strength: one more
    multiplier per muscle, in MUSCLES order, on top of scale^2 * strength (empty: all 1;
    ``studio.sim.strength.sex_strength`` gives a woman's)."""

    arm: str = "right"
    scale: float = 1.0
    strength: float = 1.0
    muscle_strength: tuple[float, ...] = ()

    def __post_init__(self):
        if self.arm not in ARMS:
            raise ValueError(f"arm {self.arm!r} is not one of {', '.join(ARMS)}")
        for key in ("scale", "strength"):
            value = getattr(self, key)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise ValueError(f"body {key} {value!r} is not a positive number")
        values = self.muscle_strength
        if isinstance(values, (str, bytes)) or not hasattr(values, "__len__"):
            raise ValueError(f"body muscle_strength {values!r} is not a sequence of "
                             f"{len(MUSCLES)} numbers")
        if len(values) not in (0, len(MUSCLES)):
            raise ValueError(f"body muscle_strength has {len(values)} values; expected "
                             f"{len(MUSCLES)} (one per muscle, in MUSCLES order) or none")
        for name, value in zip(MUSCLES, values):
            if not (isinstance(value, (int, float, np.integer, np.floating))
                    and not isinstance(value, (bool, np.bool_))
                    and np.isfinite(value) and value > 0):
                raise ValueError(f"body muscle_strength of {name} {value!r} is not a "
                                 "positive number")
        object.__setattr__(self, "muscle_strength", tuple(float(v) for v in values))

    @property
    def is_default(self) -> bool:
        """myo-sim's right arm exactly as built."""
        return self == BodySpec()

    @property
    def force_scale(self) -> float:
        """Factor on every muscle's maximum force: scale^2 * strength."""
        return self.scale ** 2 * self.strength

    @property
    def muscle_force_scales(self) -> tuple[float, ...]:
        """Each muscle's factor on its maximum force (MUSCLES order): force_scale times its
        muscle_strength (force_scale itself when muscle_strength is empty)."""
        own = self.muscle_strength or (1.0,) * len(MUSCLES)
        return tuple(self.force_scale * k for k in own)

    def joint(self, name: str) -> str:
        """This arm's name of a free joint ('elv_angle' -> 'elv_angle_r' / 'elv_angle_l')."""
        return name + _SUFFIX[self.arm]

    def part(self, name: str) -> str:
        """This arm's name of a body or site ('thirdmc' -> 'thirdmc_r' / 'thirdmc_l')."""
        return name + _SUFFIX[self.arm]

    def muscle(self, name: str) -> str:
        """This arm's name of a muscle (myo-sim's right arm has no suffix, the left '_l')."""
        return name if self.arm == "right" else name + "_l"

    @property
    def muscles(self) -> tuple[str, ...]:
        return tuple(self.muscle(n) for n in MUSCLES)

    @property
    def root(self) -> str:
        """The arm's root body, attached to the torso (it is not scaled)."""
        return f"myoarm{_SUFFIX[self.arm]}_root"


# -- anthropometry ---------------------------------------------------------------------------

def shoulder_grip_length(sex: str, percentile: float) -> float:
    """Pheasant's shoulder-to-grip length (metres) of ``sex`` ('female' or 'male') at
    ``percentile`` (1-99): the table's 5th / 50th / 95th exactly, a split normal between
    and beyond them."""
    if sex not in SHOULDER_GRIP_MM:
        raise ValueError(f"sex {sex!r} is not one of {', '.join(SHOULDER_GRIP_MM)}")
    if not 0 < percentile < 100:
        raise ValueError(f"percentile {percentile!r} is not between 0 and 100")
    p5, p50, p95 = SHOULDER_GRIP_MM[sex]
    z = NormalDist().inv_cdf(percentile / 100.0)
    z95 = NormalDist().inv_cdf(0.95)
    sd = (p50 - p5) / z95 if z < 0 else (p95 - p50) / z95
    return (p50 + z * sd) / 1000.0


# -- building --------------------------------------------------------------------------------

class quiet_attach:
    """Silence myo-sim's harmless 'empty prefix' attach warning (Python and C level)."""

    def __enter__(self):
        self._warnings = warnings.catch_warnings()
        self._warnings.__enter__()
        warnings.filterwarnings("ignore", message="Attaching a spec with an empty prefix")
        self._previous = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(self._filter)
        return self

    def _filter(self, message: str) -> None:
        if "empty prefix" not in message:
            (self._previous or (lambda m: warnings.warn(m)))(message)

    def __exit__(self, *exc):
        mujoco.set_mju_user_warning(self._previous)
        self._warnings.__exit__(*exc)


def compile_spec(spec: mujoco.MjSpec) -> mujoco.MjModel:
    with quiet_attach():
        return spec.compile()


def load_myo_spec(arm: str) -> mujoco.MjSpec:
    """myo-sim's unedited model that carries ``arm`` (myoarm for the right, myoarms for the left)."""
    import myo_sim

    with quiet_attach():
        return myo_sim.load_spec(_MYO_MODEL[arm])


def is_below(body, ancestor) -> bool:
    """True when ``body`` sits in the kinematic subtree under ``ancestor``."""
    if ancestor is None:
        return False
    node = body.parent
    while node is not None and node.name != "world":
        if node is ancestor:
            return True
        node = node.parent
    return False


def _subtree(spec: mujoco.MjSpec, root: str) -> list:
    """The bodies strictly below ``root``."""
    return list(spec.body(root).find_all(mujoco.mjtObj.mjOBJ_BODY))


def _delete_other_arm(spec: mujoco.MjSpec, body: BodySpec) -> None:
    """In myoarms, delete the arm that ``body`` does not use and everything that refers to it."""
    other = BodySpec("right" if body.arm == "left" else "left")
    root = spec.body(other.root)
    bodies = [root, *_subtree(spec, other.root)]
    body_names = {b.name for b in bodies}
    geom_names = {g.name for b in bodies for g in b.geoms}
    site_names = {s.name for b in bodies for s in b.sites}
    joint_names = {j.name for b in bodies for j in b.joints}
    for tendon in list(spec.tendons):
        if any(w.target is not None and w.target.name in site_names | geom_names
               for w in tendon.path):
            spec.delete(tendon)
    for eq in list(spec.equalities):
        if eq.name1 in joint_names or eq.name2 in joint_names:
            spec.delete(eq)
    for pair in list(spec.pairs):
        if pair.geomname1 in geom_names or pair.geomname2 in geom_names:
            spec.delete(pair)
    for ex in list(spec.excludes):
        if ex.bodyname1 in body_names or ex.bodyname2 in body_names:
            spec.delete(ex)
    spec.delete(root)


def _prune(spec: mujoco.MjSpec, body: BodySpec) -> None:
    """Keep the arm's 32 muscles: delete the other actuators (the other arm's, the hand's) with
    their tendons, then the other arm (myoarms), then the finger joints."""
    keep = set(body.muscles)
    for act in list(spec.actuators):
        if act.name not in keep:
            tendon = spec.tendon(act.target)
            spec.delete(act)
            if tendon is not None:
                spec.delete(tendon)
    if body.arm == "left":
        _delete_other_arm(spec, body)
    wrist = spec.joint(body.joint("flexion")).parent   # the last arm body; below it is the hand
    for joint in list(spec.joints):
        if joint.parent is not wrist and is_below(joint.parent, wrist):
            spec.delete(joint)


def _scale(spec: mujoco.MjSpec, body: BodySpec) -> None:
    """Lengths of the arm's subtree by s, masses by s^3, inertias by s^5, forces by
    s^2 * strength * muscle_strength."""
    s = float(body.scale)
    if s != 1.0:
        bodies = _subtree(spec, body.root)
        inside = {id(b) for b in bodies}
        meshes = set()
        for b in bodies:
            b.pos = np.asarray(b.pos) * s
            if b.explicitinertial:
                b.ipos = np.asarray(b.ipos) * s
                b.mass = b.mass * s ** 3
                b.inertia = np.asarray(b.inertia) * s ** 5
                if not np.isnan(b.fullinertia[0]):
                    b.fullinertia = np.asarray(b.fullinertia) * s ** 5
            for j in b.joints:
                j.pos = np.asarray(j.pos) * s
            for g in b.geoms:
                g.pos = np.asarray(g.pos) * s
                g.size = np.asarray(g.size) * s
                if not np.isnan(g.fromto[0]):
                    g.fromto = np.asarray(g.fromto) * s
                if not np.isnan(g.mass):
                    g.mass = g.mass * s ** 3
                if g.type == mujoco.mjtGeom.mjGEOM_MESH:
                    meshes.add(g.meshname)
            for site in b.sites:
                site.pos = np.asarray(site.pos) * s
                site.size = np.asarray(site.size) * s
            for cam in b.cameras:
                cam.pos = np.asarray(cam.pos) * s
        for g in spec.geoms:        # a mesh the torso shares would be scaled with the arm
            if g.type == mujoco.mjtGeom.mjGEOM_MESH and g.meshname in meshes \
                    and id(g.parent) not in inside:
                raise RuntimeError(f"mesh {g.meshname!r} is shared by the arm and {g.parent.name!r}")
        for mesh in spec.meshes:
            if mesh.name in meshes:
                mesh.scale = np.asarray(mesh.scale) * s
        for tendon in spec.tendons:
            if tendon.springlength[0] > 0:
                tendon.springlength = np.asarray(tendon.springlength) * s
    if body.force_scale != 1.0 or body.muscle_strength:
        for name, factor in zip(body.muscles, body.muscle_force_scales):
            act = spec.actuator(name)
            gain, bias = np.array(act.gainprm), np.array(act.biasprm)
            gain[2] *= factor                 # maximum isometric force (newtons)
            bias[2] *= factor                 # the passive force curve reads the same F0
            act.gainprm, act.biasprm = gain, bias


def arm_spec(body: BodySpec = BodySpec()) -> mujoco.MjSpec:
    """The editable spec of the torso with ``body``'s pruned arm, scaled, its muscles' length
    ranges recomputed when it is scaled (``fitted_lengthranges``)."""
    spec = _unfitted_arm_spec(body)
    if body.scale != 1.0:
        ranges = fitted_lengthranges(body.arm, body.scale)
        for name, lr in zip(body.muscles, ranges):
            spec.actuator(name).lengthrange = lr
    return spec


def _unfitted_arm_spec(body: BodySpec) -> mujoco.MjSpec:
    spec = load_myo_spec(body.arm)
    _prune(spec, body)
    _scale(spec, body)
    return spec


# -- kinematics shared by the scene and the length-range fit ---------------------------------

def coupling_matrix(model: mujoco.MjModel, free_joint_ids: np.ndarray) -> np.ndarray:
    """P (nq x 7) with qpos = P @ z for the 7 free joints z (the coupled joints are linear)."""
    m = model
    free_qpos = m.jnt_qposadr[free_joint_ids]
    P = np.zeros((m.nq, len(free_joint_ids)))
    for k, adr in enumerate(free_qpos):
        P[adr, k] = 1.0
    col_of = {int(a): k for k, a in enumerate(free_qpos)}
    for e in range(m.neq):
        if m.eq_type[e] != mujoco.mjtEq.mjEQ_JOINT:
            continue
        dep = m.jnt_qposadr[m.eq_obj1id[e]]
        ind = m.jnt_qposadr[m.eq_obj2id[e]]
        coef = m.eq_data[e, :5]
        if not (abs(coef[0]) < 1e-12 and np.allclose(coef[2:], 0)):
            raise RuntimeError(f"equality {m.eq(e).name} is not linear: {coef}")
        P[dep, col_of[int(ind)]] = coef[1]
    if np.any(m.qpos0 != 0):
        raise RuntimeError("coupling assumes qpos0 == 0")
    return P


def muscle_lengths(model: mujoco.MjModel, body: BodySpec, postures: np.ndarray) -> np.ndarray:
    """Length (metres) of the 32 muscles at each posture of the 7 free joints, (n, 32)."""
    free = np.array([model.joint(body.joint(j)).id for j in FREE_JOINTS])
    ids = np.array([model.actuator(n).id for n in body.muscles])
    P = coupling_matrix(model, free)
    d = mujoco.MjData(model)
    out = np.empty((len(postures), len(ids)))
    for i, z in enumerate(postures):
        d.qpos[:] = P @ z
        mujoco.mj_kinematics(model, d)
        mujoco.mj_comPos(model, d)
        mujoco.mj_tendon(model, d)
        mujoco.mj_transmission(model, d)
        out[i] = d.actuator_length[ids]
    return out


def lengthrange_postures(model: mujoco.MjModel, body: BodySpec) -> np.ndarray:
    """``LR_POSTURES`` seeded postures (radians), uniform within the free joints' ranges."""
    free = np.array([model.joint(body.joint(j)).id for j in FREE_JOINTS])
    lo, hi = model.jnt_range[free, 0], model.jnt_range[free, 1]
    return np.random.default_rng(LR_SEED).uniform(lo, hi, size=(LR_POSTURES, len(free)))


@lru_cache(maxsize=None)
def _reference_lengths(arm: str) -> np.ndarray:
    body = BodySpec(arm)
    model = compile_spec(_unfitted_arm_spec(body))
    return muscle_lengths(model, body, lengthrange_postures(model, body))


@lru_cache(maxsize=None)
def lengthrange_fit(arm: str, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """(a, b) per muscle with length_scaled ~= a * length_unscaled + b over the postures, and
    the fit's largest residual (metres), as arrays (32, 2) and (32,)."""
    body = BodySpec(arm, scale)
    model = compile_spec(_unfitted_arm_spec(body))
    scaled = muscle_lengths(model, body, lengthrange_postures(model, body))
    ref = _reference_lengths(arm)
    coef = np.empty((ref.shape[1], 2))
    residual = np.empty(ref.shape[1])
    for k in range(ref.shape[1]):
        A = np.column_stack([ref[:, k], np.ones(len(ref))])
        coef[k] = np.linalg.lstsq(A, scaled[:, k], rcond=None)[0]
        residual[k] = np.abs(A @ coef[k] - scaled[:, k]).max()
    return coef, residual


@lru_cache(maxsize=None)
def shipped_lengthranges(arm: str) -> np.ndarray:
    """myo-sim's own length ranges of the arm's 32 muscles (metres), (32, 2)."""
    spec = load_myo_spec(arm)
    return np.array([spec.actuator(n).lengthrange for n in BodySpec(arm).muscles])


def fitted_lengthranges(arm: str, scale: float) -> np.ndarray:
    """The 32 muscles' length ranges (metres, (32, 2)) of ``arm`` scaled by ``scale``, rounded
    to 0.1 nm so that another machine's least squares (last-bit differences) gives the same
    model, and the same scene hash."""
    coef, _ = lengthrange_fit(arm, float(scale))
    lr = shipped_lengthranges(arm)
    return np.round(coef[:, :1] * lr + coef[:, 1:], 10)


# -- the unedited arm's hand and head (where the controller and the eye go) ------------------

@lru_cache(maxsize=None)
def arm_geometry(arm: str) -> dict:
    """Hand axis, grip and head of the unedited, unscaled model at qpos0 (computed once).

    axis_local: unit vector in the third metacarpal's frame from the lunate to the middle
    fingertip. grip_local: the controller's grip point in that frame (metres), halfway
    from the third metacarpal's origin to the palm's centre (the middle of lunate and
    fingertip). head, head_rot: the head body's position (metres) and orientation.
    """
    b = BodySpec(arm)
    model = compile_spec(load_myo_spec(arm))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    hand = data.body(b.part("thirdmc"))
    rot = hand.xmat.reshape(3, 3)
    lunate, tip = data.body(b.part("lunate")).xpos, data.site(b.part("MFtip")).xpos
    axis_world = (tip - lunate) / np.linalg.norm(tip - lunate)
    palm_world = 0.5 * (lunate + tip)
    return dict(axis_local=rot.T @ axis_world,
                grip_local=rot.T @ (palm_world - hand.xpos) * 0.5,
                head=data.body("head").xpos.copy(),
                head_rot=data.body("head").xmat.reshape(3, 3).copy())
