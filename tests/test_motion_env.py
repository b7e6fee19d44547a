"""The motion agent's Gymnasium environment: API contract, reward terms, seeding, presses."""

from __future__ import annotations

import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from studio.sim.scene import MAX_BUTTONS, PARK, SceneConfig, get_scene
from studio.users.bc import PlannerExpert
from studio.users.motion_env import ENV_ID, MotionEnv, register
from studio.users.motion_task import (
    OBS_SIZE,
    REWARD_TERMS,
    MotionTask,
    action_to_excitation,
    rest_activation,
)


@pytest.fixture(scope="module")
def scene():
    """The motion agent's scene: five button bodies (the sequence variant shows up to five)."""
    return get_scene(SceneConfig(button_sizes=(0.10,) * MAX_BUTTONS))


def _terms_sum(info) -> float:
    return sum(info["reward_terms"][k] for k in REWARD_TERMS)


def test_check_env_passes_without_warnings():
    register()
    env = gym.make(ENV_ID).unwrapped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    assert [str(w.message) for w in caught] == []
    assert env.observation_space.shape == (OBS_SIZE,) == (52,)
    assert env.action_space.shape == (32,)
    assert env.episode_steps == 1200          # 60 s of 50 ms control steps


def test_reward_terms_sum_to_the_reward(scene):
    env = MotionEnv(scene, episode_s=1.0)
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(20):
        obs, reward, terminated, truncated, info = env.step(
            rng.uniform(-1, 1, 32).astype(np.float32))
        assert set(info["reward_terms"]) == set(REWARD_TERMS)
        assert reward == pytest.approx(_terms_sum(info), abs=1e-12)
        assert info["reward_terms"]["distance"] == pytest.approx(np.exp(-info["distance"]) - 1)
        assert info["reward_terms"]["effort"] == pytest.approx(-0.01 * info["c_eff"])
        assert not terminated
    assert truncated                          # 1 s = 20 control steps


def test_same_seed_same_rollout_and_other_seeds_differ(scene):
    def rollout(seed):
        env = MotionEnv(scene, episode_s=2.0)
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(7)
        out, rewards = [obs], []
        for _ in range(15):
            obs, r, *_ = env.step(rng.uniform(-1, 1, 32).astype(np.float32))
            out.append(obs)
            rewards.append(r)
        # the next targets come from the env's seeded generator
        cells = [env._draw_cells(None)[0] for _ in range(10)]
        return np.array(out), np.array(rewards), cells

    a, b, c = rollout(11), rollout(11), rollout(12)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert a[2] == b[2]
    assert a[2] != c[2]


def test_planner_driven_press_pays_the_bonus_and_moves_the_target(scene):
    env = MotionEnv(scene, episode_s=10.0)
    obs, info0 = env.reset(seed=5)
    expert = PlannerExpert(env)
    expert.reset()
    first = env.cells[0]
    for _ in range(60):                       # the planner presses in about 1 s
        obs, reward, _, _, info = env.step(expert.label().astype(np.float32))
        if info["pressed"]:
            break
    assert info["pressed"], "the planner should press its first button within 3 s"
    assert info["cell"] == first and info["distance"] < 0.075     # on the 0.10 m square
    assert info["reward_terms"]["press"] == 5.0
    assert reward == pytest.approx(_terms_sum(info))
    assert env.cells[0] != first              # a new random cell, fatigue carried on
    assert env.fatigue.MF.sum() > 0
    np.testing.assert_allclose(obs[-3:] * 0.2 + (env.scene.tip(env.data)),
                               scene.cell_world(env.cells[0]), atol=1e-5)


def test_sequence_variant_shows_all_buttons_and_a_target_sphere(scene):
    env = MotionEnv(scene, episode_s=20.0, sequence=True, sequence_length=3)
    env.reset(seed=1)
    d = env.data
    assert len(set(env.cells)) == 3
    for i in range(3):
        np.testing.assert_allclose(d.mocap_pos[scene.button_mocap[i]], scene.cell_world(env.cells[i]))
    np.testing.assert_allclose(d.mocap_pos[scene.target_mocap], scene.cell_world(env.cells[0]))
    expert = PlannerExpert(env)
    expert.reset()
    bonuses, presses = [], 0
    for _ in range(200):
        _, reward, _, _, info = env.step(expert.label().astype(np.float32))
        if info["pressed"]:
            presses += 1
            bonuses.append(info["reward_terms"]["sequence"])
            assert reward == pytest.approx(_terms_sum(info))
            expert.retarget()
            if presses == 3:
                break
    assert bonuses == [0.0, 0.0, 15.0]
    # a new sequence is on the canvas, its first button marked by the sphere
    np.testing.assert_allclose(d.mocap_pos[scene.target_mocap], scene.cell_world(env.cells[0]))
    for i in range(3):
        np.testing.assert_allclose(d.mocap_pos[scene.button_mocap[i]], scene.cell_world(env.cells[i]))
    for i in (3, 4):
        np.testing.assert_allclose(d.mocap_pos[scene.button_mocap[i]], PARK)


def test_single_button_variant_parks_the_sphere_and_other_buttons(scene):
    env = MotionEnv(scene)
    env.reset(seed=0)
    np.testing.assert_allclose(env.data.mocap_pos[scene.target_mocap], PARK)
    for i in range(1, 5):
        np.testing.assert_allclose(env.data.mocap_pos[scene.button_mocap[i]], PARK)


def test_env_observation_is_what_the_rl_user_sees_in_the_core(scene):
    """The env starts like a core trial: rest posture, rest activations, fresh muscles."""
    from studio.sim.simulate import initial_fatigue, initial_state

    env = MotionEnv(scene)
    obs, _ = env.reset(seed=2)

    class Probe:
        name = "probe"

        def initial(self, scene, data):
            scene.set_posture(data, scene.rest_z)
            return None, rest_activation(scene)

    st = initial_state(scene, Probe())
    mujoco.mj_step1(scene.model, st.data)
    core_obs = MotionTask(scene).observe(st.data, env.target)
    np.testing.assert_array_equal(obs, core_obs)
    np.testing.assert_allclose(env.fatigue.MA, initial_fatigue(scene, st).MA)


def test_action_maps_to_excitations():
    np.testing.assert_allclose(action_to_excitation([-1.0, 0.0, 1.0, 3.0, -7.0]),
                               [0.0, 0.5, 1.0, 1.0, 0.0])
