"""Bodies: left and right arms of any size and strength, built from myo-sim by MjSpec edits."""

import argparse
import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from studio.design.design import Person, parse_design
from studio.design.geometry import CANVAS, Canvas, Layout
from studio.design.people import EXAMPLE_PEOPLE
from studio.design.task import FAIL_PENALTY, SINGLE, Task, get_task, single_task
from studio.evaluate.evaluation import costmap, evaluate
from studio.evaluate.mirror import mirror_agreement, mirrored_cell
from studio.sim import body as bodies
from studio.sim.body import MUSCLES, BodySpec, shoulder_grip_length
from studio.sim.kinematics import solve_ik
from studio.sim.scene import (
    SceneConfig,
    body_of,
    get_scene,
    model_shoulder_grip_length,
    person_scale,
    scene_for,
)
from studio.sim.simulate import Target, run_rollout
from studio.users import get_user
from studio.users.planner import PlannerUser

ROOT = Path(__file__).resolve().parents[1]
MIRROR = np.diag([-1.0, 1.0, 1.0])
SMALL_LEFT = Person("5th-percentile woman, left-handed", arm="left", sex="female", percentile=5)
BIG = Person("95th-percentile man", sex="male", percentile=95)


def scene_of(body: BodySpec, canvas: Canvas = CANVAS):
    return get_scene(SceneConfig(canvas=canvas, button_sizes=(0.10,), body=body))


def arm_bodies(scene) -> np.ndarray:
    """Ids of the bodies below the arm's root (the scaled ones)."""
    m = scene.model
    root = m.body(scene.body.root).id
    out = []
    for b in range(m.nbody):
        node = m.body_parentid[b]
        while node != 0 and node != root:
            node = m.body_parentid[node]
        if node == root and b != root:
            out.append(b)
    return np.array(out)


# -- the mirror ------------------------------------------------------------------------------

def _raw(name):
    import myo_sim
    with bodies.quiet_attach():
        return myo_sim.load_spec(name).compile()


def test_myoarms_left_arm_is_an_exact_mirror_of_myoarm_right_arm():
    """Same joint values: every body of the left arm at the x-mirror of the right's, the
    same muscle lengths and parameters; and myoarms' right arm is myoarm's."""
    one, two = _raw("myoarm"), _raw("myoarms")
    d1, d2 = mujoco.MjData(one), mujoco.MjData(two)
    left = lambda n: n[:-2] + "_l" if n.endswith("_r") else n + "_l"   # noqa: E731
    rng = np.random.default_rng(0)
    for _ in range(5):
        for j in range(one.njnt):
            lo, hi = one.jnt_range[j]
            v = rng.uniform(lo, hi) if one.jnt_limited[j] else rng.uniform(-1, 1)
            name = one.joint(j).name
            d1.qpos[one.jnt_qposadr[j]] = v
            d2.qpos[two.jnt_qposadr[two.joint(left(name)).id]] = v
            d2.qpos[two.jnt_qposadr[two.joint(name).id]] = v
        mujoco.mj_forward(one, d1)
        mujoco.mj_forward(two, d2)
        for b in range(one.nbody):
            name = one.body(b).name
            if name.endswith("_r") and name != "chest_r":
                np.testing.assert_allclose(d2.xpos[two.body(left(name)).id], MIRROR @ d1.xpos[b],
                                           atol=1e-9)
                np.testing.assert_array_equal(d2.xpos[two.body(name).id], d1.xpos[b])
        for k in range(one.nu):
            name = one.actuator(k).name
            assert d2.actuator_length[two.actuator(name + "_l").id] == pytest.approx(
                d1.actuator_length[k], abs=1e-9)
    for k in range(one.nu):
        name = one.actuator(k).name
        for attr in ("actuator_gainprm", "actuator_biasprm", "actuator_dynprm",
                     "actuator_lengthrange"):
            for other in (name, name + "_l"):
                np.testing.assert_array_equal(getattr(two, attr)[two.actuator(other).id],
                                              getattr(one, attr)[k])


def test_left_scene_exposes_the_same_named_quantities_mirrored():
    right, left = get_scene(), get_scene(SceneConfig(body=BodySpec("left")))
    mr, ml = right.model, left.model
    assert (ml.nu, ml.njnt, ml.neq) == (mr.nu, mr.njnt, mr.neq) == (32, 18, 11)
    assert [ml.actuator(i).name for i in range(ml.nu)] == [n + "_l" for n in MUSCLES]
    assert [ml.joint(j).name for j in left.free_joint_ids] == [
        n + "_l" for n in bodies.FREE_JOINTS]
    np.testing.assert_array_equal(left.P, right.P)
    np.testing.assert_array_equal(left.joint_range, right.joint_range)
    np.testing.assert_array_equal(left.max_force, right.max_force)
    np.testing.assert_array_equal(left.canvas_centre, right.canvas_centre)
    np.testing.assert_array_equal(left.frame.right, right.frame.right)   # the user's right: -x
    assert ml.body(ml.body("controller").parentid[0]).name == "thirdmc_l"
    for z in (left.rest_z, left.rest_z + 0.3, np.array([1.6, 1.4, 0.9, 0.6, 0.2, 0.1, -0.1])):
        dr, dl = right.make_data(), left.make_data()
        right.set_posture(dr, z)
        left.set_posture(dl, z)
        np.testing.assert_allclose(left.tip(dl), MIRROR @ right.tip(dr), atol=1e-9)
        np.testing.assert_allclose(left.eye(dl), right.eye(dr), atol=1e-12)
        np.testing.assert_allclose(dl.actuator_length, dr.actuator_length, atol=1e-9)
    d = left.make_data()
    left.set_posture(d, left.rest_z)
    assert d.ncon == 0
    assert left.shoulder_grip_length() == pytest.approx(right.shoulder_grip_length(), abs=1e-9)


# -- the default body, hashes ----------------------------------------------------------------

def test_the_default_person_is_todays_scene():
    task = get_task("three")
    today = scene_for(task)
    assert body_of(None) == body_of(Person()) == BodySpec()
    assert scene_for(task, Person()) is today and scene_for(task, None) is today
    assert get_scene() is scene_for(Task.of(parse_design('[[buttons]]\nname = "a"\n'
                                                         '[[buttons]]\nname = "b"\n'
                                                         '[[buttons]]\nname = "c"\n')))
    assert "body" not in repr(SceneConfig())          # the config's repr, so the hash, is today's
    card = json.loads((ROOT / "models" / "motion_policy.json").read_text())
    assert today.body_hash == card["body_hash"]       # the body the shipped policy was trained on


def test_scene_and_body_hashes_differ_by_body():
    task = get_task("three")
    specs = [BodySpec(), BodySpec("left"), BodySpec("right", 1.1), BodySpec("right", 1.0, 1.5)]
    scenes = [get_scene(SceneConfig(canvas=task.canvas, button_sizes=task.button_sizes, body=b))
              for b in specs]
    assert len({s.hash for s in scenes}) == len({s.body_hash for s in scenes}) == len(specs)
    # The body hash is the body's: another canvas, the same body hash.
    other = get_scene(SceneConfig(canvas=Canvas(distance=0.5), button_sizes=(0.06,),
                                  body=BodySpec("left")))
    assert other.body_hash == scenes[1].body_hash and other.hash != scenes[1].hash


def test_bodyspec_refuses_what_is_not_a_body():
    for kwargs in ({"arm": "middle"}, {"scale": 0.0}, {"scale": float("nan")},
                   {"strength": -1.0}):
        with pytest.raises(ValueError):
            BodySpec(**kwargs)


# -- sizes -----------------------------------------------------------------------------------

@pytest.mark.parametrize("arm,s,strength", [("right", 0.89, 1.0), ("left", 1.15, 1.3)])
def test_scaling_laws_hold(arm, s, strength):
    base, big = scene_of(BodySpec(arm)), scene_of(BodySpec(arm, s, strength))
    mb, mg = base.model, big.model
    arm_ids = arm_bodies(base)
    assert (arm_bodies(big) == arm_ids).all() and len(arm_ids) > 20
    ctrl = mb.body("controller").id
    limb = arm_ids[arm_ids != ctrl]
    # Segment lengths (body and joint positions in their parents) by s.
    np.testing.assert_allclose(mg.body_pos[limb], s * mb.body_pos[limb], rtol=1e-12, atol=1e-15)
    arm_joints = np.flatnonzero(np.isin(mb.jnt_bodyid, limb))
    np.testing.assert_allclose(mg.jnt_pos[arm_joints], s * mb.jnt_pos[arm_joints], atol=1e-15)
    for a, b in (("humerus", "ulna"), ("ulna", "lunate"), ("clavicle", "humerus")):
        db, dg = base.make_data(), big.make_data()
        base.set_posture(db, base.rest_z)
        big.set_posture(dg, big.rest_z)
        part = base.body.part
        lb = np.linalg.norm(db.body(part(a)).xpos - db.body(part(b)).xpos)
        lg = np.linalg.norm(dg.body(part(a)).xpos - dg.body(part(b)).xpos)
        assert lg / lb == pytest.approx(s, rel=1e-9)
    assert big.shoulder_grip_length() / base.shoulder_grip_length() == pytest.approx(s, rel=1e-9)
    # Masses by s^3 and inertias by s^5 (explicit ones and those from the scaled geoms).
    heavy = limb[mb.body_mass[limb] > 0]
    np.testing.assert_allclose(mg.body_mass[heavy] / mb.body_mass[heavy], s ** 3, rtol=1e-9)
    np.testing.assert_allclose(mg.body_inertia[heavy], s ** 5 * mb.body_inertia[heavy],
                               rtol=1e-6, atol=1e-14)
    # Maximum forces by s^2 times strength (the passive curve's F0 too).
    np.testing.assert_allclose(big.max_force / base.max_force, s ** 2 * strength, rtol=1e-12)
    np.testing.assert_allclose(mg.actuator_biasprm[:, 2] / mb.actuator_biasprm[:, 2],
                               s ** 2 * strength, rtol=1e-12)
    # The torso, the head and the eye are not scaled; the controller keeps its size and mass.
    torso = np.array([b for b in range(mb.nbody) if b not in set(arm_ids)])
    np.testing.assert_array_equal(mg.body_mass[torso], mb.body_mass[torso])
    np.testing.assert_array_equal(mg.body_pos[torso], mb.body_pos[torso])
    np.testing.assert_array_equal(big.canvas_centre, base.canvas_centre)
    assert mg.body_subtreemass[ctrl] == mb.body_subtreemass[ctrl]
    np.testing.assert_allclose(mg.body_pos[ctrl], s * mb.body_pos[ctrl], rtol=1e-12)
    tip = big.tip_site
    np.testing.assert_allclose(mg.site_pos[tip], mb.site_pos[tip], rtol=1e-12)


def test_a_scaled_arm_gets_its_own_muscle_length_ranges():
    """Recomputed from the scaled geometry, not reused: a muscle whose whole path scales gets
    s times its range; one from the (unscaled) torso gets what its new lengths give."""
    s = 1.15
    base, big = scene_of(BodySpec("right")), scene_of(BodySpec("right", s))
    lr0, lr1 = base.model.actuator_lengthrange, big.model.actuator_lengthrange
    np.testing.assert_array_equal(lr0, bodies.shipped_lengthranges("right"))
    assert not np.allclose(lr1, lr0, rtol=0.02)
    coef, residual = bodies.lengthrange_fit("right", s)
    uniform = residual < 1e-9
    assert uniform.sum() >= 25 and not uniform.all()
    np.testing.assert_allclose(lr1[uniform], s * lr0[uniform], rtol=1e-9)
    np.testing.assert_allclose(coef[uniform, 0], s, rtol=1e-9)
    # Over the fit's postures the scaled lengths sit where the unscaled ones sat in their range.
    z = bodies.lengthrange_postures(base.model, base.body)
    l0 = bodies.muscle_lengths(base.model, base.body, z)
    l1 = bodies.muscle_lengths(big.model, big.body, z)
    norm0 = (l0 - lr0[:, 0]) / (lr0[:, 1] - lr0[:, 0])
    norm1 = (l1 - lr1[:, 0]) / (lr1[:, 1] - lr1[:, 0])
    assert np.abs(norm1 - norm0).max() < 0.15
    np.testing.assert_allclose(norm1[:, uniform], norm0[:, uniform], atol=1e-9)
    # The strength of a person does not change the ranges (they are geometry).
    np.testing.assert_array_equal(scene_of(BodySpec("right", s, 2.0)).model.actuator_lengthrange,
                                  lr1)


def test_shoulder_grip_lengths_follow_pheasant():
    assert [shoulder_grip_length("male", p) for p in (5, 50, 95)] == pytest.approx(
        [0.610, 0.665, 0.715], abs=1e-12)
    assert [shoulder_grip_length("female", p) for p in (5, 50, 95)] == pytest.approx(
        [0.555, 0.600, 0.645], abs=1e-12)
    men = [shoulder_grip_length("male", p) for p in range(1, 100)]
    assert all(a < b for a, b in zip(men, men[1:]))
    assert shoulder_grip_length("male", 84.134) == pytest.approx(0.665 + 0.050 / 1.6449, abs=1e-5)
    assert shoulder_grip_length("female", 1) < 0.555 and shoulder_grip_length("male", 99) > 0.715
    with pytest.raises(ValueError):
        shoulder_grip_length("other", 50)


def test_people_get_their_scale_from_the_measured_model_length():
    L_model = model_shoulder_grip_length()
    assert L_model == get_scene().shoulder_grip_length() and 0.55 < L_model < 0.70
    assert person_scale(Person()) == 1.0 and person_scale(Person(arm="left", strength=2)) == 1.0
    for p in EXAMPLE_PEOPLE:
        b = body_of(p)
        assert b.arm == p.arm and b.strength == p.strength
        assert b.scale == pytest.approx(shoulder_grip_length(p.sex, p.percentile) / L_model)
        scene = scene_for(SINGLE, p)
        assert scene.body == b
        assert scene.shoulder_grip_length() == pytest.approx(
            shoulder_grip_length(p.sex, p.percentile), rel=1e-9)
        d = scene.make_data()                  # the rest posture follows the body: no contact
        scene.set_posture(d, scene.rest_z)
        assert d.ncon == 0
    small, mid, big = (body_of(p).scale for p in EXAMPLE_PEOPLE)
    assert small < 1 < mid < big


def test_every_person_of_a_design_can_be_simulated(tmp_path):
    text = '[[buttons]]\nname = "ok"\n' + "".join(
        f'[[people]]\nname = "{p.name}"\narm = "{p.arm}"\nsex = "{p.sex}"\n'
        f"percentile = {p.percentile}\n" for p in EXAMPLE_PEOPLE) + (
        '[[people]]\nname = "strong"\nstrength = 1.5\n')
    path = tmp_path / "people.toml"
    path.write_text(text)
    from studio.cli.args import design_of  # the commands take a design with people now
    design = design_of(argparse.Namespace(design=str(path), task=None, buttons=None))
    assert design.people == parse_design(text).people and len(design.people) == 4
    task = Task.of(design)
    scenes = [scene_for(task, p) for p in design.people]
    assert [s.body for s in scenes] == [body_of(p) for p in design.people]
    assert len({s.hash for s in scenes}) == 4


# -- the planner on every body ---------------------------------------------------------------

def test_the_95th_percentile_man_presses_every_cell():
    cells = costmap("planner", trials=1, seed=0, scene=scene_for(SINGLE, BIG))
    assert [c.success_rate for c in cells] == [1.0] * 18


def test_the_left_arms_cost_map_mirrors_the_right_arms():
    right = costmap("planner", trials=2, seed=0, scene=scene_for(SINGLE))
    left = costmap("planner", trials=2, seed=0, scene=scene_for(SINGLE, Person(arm="left")))
    assert all(c.success_rate == 1.0 for c in left)
    agreement = mirror_agreement(right, left, CANVAS)
    assert agreement.cells == 18
    assert agreement.max_rel < 1e-6 and agreement.spearman_rho == 1.0
    unmirrored = mirror_agreement(right, right, CANVAS)
    assert unmirrored.spearman_rho < 0.5             # the pairing matters: it is the mirror


def test_the_left_arm_is_the_right_arms_exact_mirror_noise_included():
    right_scene, left_scene = scene_for(SINGLE), scene_for(SINGLE, Person(arm="left"))
    right, left = get_user("planner", right_scene), get_user("planner", left_scene)
    assert (right_scene.side, left_scene.side) == (1.0, -1.0)
    for cell in (0, 8, 15):
        a = run_rollout(right_scene, right, Layout((mirrored_cell(cell, CANVAS),)), SINGLE, 3)
        b = run_rollout(left_scene, left, Layout((cell,)), SINGLE, 3)
        assert a.success and b.success
        assert b.effort == pytest.approx(a.effort, rel=1e-6)
        np.testing.assert_allclose(b.series("tip"), a.series("tip") @ MIRROR, atol=1e-6)
        np.testing.assert_allclose(b.series("activation"), a.series("activation"), atol=1e-6)
    # Without the mirrored aim the two arms' trials differ by their aim (about as two seeds).
    unpaired = PlannerUser(left_scene)
    unpaired.aim = lambda target, rng, side=1.0: PlannerUser.aim(unpaired, target, rng, 1.0)
    b = run_rollout(left_scene, unpaired, Layout((8,)), SINGLE, 1)
    a = run_rollout(right_scene, right, Layout((mirrored_cell(8, CANVAS),)), SINGLE, 1)
    assert abs(b.effort - a.effort) / a.effort > 1e-3


def test_a_cell_out_of_reach_fails_with_the_penalty():
    """On a canvas 0.66 m away the 5th-percentile woman's left arm cannot reach cell 5 (no
    point of its button, whatever the IK seed); the default body presses it."""
    task = single_task(Canvas(distance=0.66))
    small, default = scene_for(task, SMALL_LEFT), scene_for(task)
    d = small.make_data()
    lo, hi = small.joint_range.T
    seeds = np.random.default_rng(0).uniform(lo, hi, size=(20, 7))
    u, v = task.canvas.cell_uv(5)
    square = [small.uv_to_world([u + a * 0.05, v + b * 0.05])[0]
              for a in (-1, 0, 1) for b in (-1, 0, 1)]
    assert min(solve_ik(small, p, z, None, data=d).error for p in square for z in seeds) > 0.01
    r = run_rollout(small, get_user("planner", small), Layout((5,), task.canvas), task, 0)
    assert not r.success and not r.presses[0].pressed
    assert r.transition_efforts[0] == pytest.approx(r.presses[0].effort + FAIL_PENALTY)
    ok = run_rollout(default, get_user("planner", default), Layout((5,), task.canvas), task, 0)
    assert ok.success and ok.effort < FAIL_PENALTY
    # A planner that has searched the button before gives the same numbers as a fresh one.
    again = run_rollout(small, get_user("planner", small), Layout((5,), task.canvas), task, 0)
    fresh = run_rollout(small, PlannerUser(small), Layout((5,), task.canvas), task, 0)
    assert again.effort == fresh.effort == r.effort


def test_a_short_arm_stretches_for_the_near_edge_of_a_button_whose_centre_is_out_of_reach():
    scene = scene_for(SINGLE, SMALL_LEFT)
    user = get_user("planner", scene)
    target = Target(scene.cell_world(5), 0.10, scene.frame)
    assert user.reach_error(scene, target.position) > user.config.reach_tol
    reach = user.reach_point(scene, target)
    assert user.reach_error(scene, reach) <= user.config.reach_tol
    r = run_rollout(scene, user, Layout((5,)), SINGLE, 0)
    assert r.success
    assert run_rollout(scene, PlannerUser(scene), Layout((5,)), SINGLE, 0).effort == r.effort
    u, v, _ = scene.frame.to_canvas(r.presses[0].tip[-1])
    cu, cv = CANVAS.cell_uv(5)
    assert max(abs(u - cu), abs(v - cv)) <= 0.05                 # on the button ...
    assert np.hypot(u - cu, v - cv) > 0.02                        # ... by its near part


def test_same_seed_same_numbers_on_every_body():
    for person in (SMALL_LEFT, BIG):
        scene = scene_for(get_task("three"), person)
        a = evaluate("8,9,10", trials=2, seed=5, scene=scene)
        b = evaluate("8,9,10", trials=2, seed=5, scene=scene)
        assert a.per_trial == b.per_trial and a.success_rate == 1.0
    default = evaluate("8,9,10", trials=2, seed=5)
    assert default.per_trial != a.per_trial


def test_the_bench_measures_the_planner_on_every_body():
    from studio.cli.bench import planner_ratio_per_body
    rows = planner_ratio_per_body(repeats=1)
    assert [r["person"] for r in rows] == ["default"] + [p.name for p in EXAMPLE_PEOPLE]
    for r in rows:
        assert r["planner_overhead_ratio"] > 0 and r["planner_trial_physics_steps"] > 0
        assert r["planner_overhead_ratio_spread"]["repeats"] == 1
