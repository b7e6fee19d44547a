"""The trial fingerprint (the store's cache key) changes with everything that changes the numbers.

``tests/model_constants.json`` is the registry of the model's constants, one snapshot
per MODEL_VERSION. Changing a constant of a model module (3CC-r rates, failure
penalty, control step, planner defaults, ...) fails ``test_the_constants_are_the_
registered_ones`` until you bump ``MODEL_VERSION`` in ``studio/evaluate/fingerprint.py``
and append the new snapshot (printed by the failing test) under the new version,
with its digest in SNAPSHOT_DIGESTS below. Past entries are never edited.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import importlib
import json
import pkgutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from studio.design.task import get_task
from studio.evaluate import fingerprint as fpm
from studio.evaluate.fingerprint import (
    MODEL_MODULES,
    NOT_MODEL,
    code_dump,
    model_constants,
    trial_fingerprint,
)
from studio.sim.fatigue import ThreeCCrParams
from studio.sim.scene import get_scene
from studio.users import get_user
from studio.users.planner import PlannerConfig, PlannerUser

REGISTRY = Path(__file__).with_name("model_constants.json")
#: sha256 of each version's snapshot (json.dumps(..., sort_keys=True)): history, never edited.
SNAPSHOT_DIGESTS = {
    1: "1d90e5af0636643a598824b4158ff501e66b783202b9df89e4297cbc9cadd0b0",
    2: "89daf50ed3b9a21026fb160fb11b3efad3f57caddf7c3de3026239001494957c",
    3: "e6ae14ded6e03f7e570d4349b2cc891a6550e1adc2924a257298236021e8daf1",
    4: "22231784e32272551258340b51592c4085d29aebb94e7f27119d0ceb1deddcae",
    5: "9912591b029682b97cbb1d9ac6b734e3f40c0a4d716dfeb7d6a7cb143bbc8ad6",
    6: "db2b4ee8682540c58fde4f0886694a70b0986bf24328034c856845813bf3cedd",
    7: "74e484fd0a2fc44b0cc34adc5f8f4090fe189a9d760312e4bf2dc16f58c17e73",
}

THREE = get_task("three")


@pytest.fixture(scope="module")
def scene():
    return get_scene()


@pytest.fixture(scope="module")
def planner(scene):
    return get_user("planner", scene)


def fp(scene, controller, task=THREE) -> str:
    return trial_fingerprint(scene, controller, task)


def perturbed(value):
    """A different value of the same kind."""
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 1
    if isinstance(value, float):
        return value * 1.5 + 1e-3
    if isinstance(value, str):
        return value + "x"
    if isinstance(value, np.ndarray):
        return value + 1.0
    if isinstance(value, tuple):
        return (perturbed(value[0]),) + value[1:] if value else ("x",)
    if isinstance(value, dict):
        return {**value, "perturbed": 1}
    if dataclasses.is_dataclass(value):
        f = dataclasses.fields(value)[0]
        return dataclasses.replace(value, **{f.name: perturbed(getattr(value, f.name))})
    raise TypeError(f"no perturbation for {type(value).__name__}")


def module_constants():
    """(module, name) of every UPPER_CASE name of the model modules, found independently of
    ``model_constants``: private mutable ones are caches, NOT_MODEL says why it is left out."""
    out = []
    for mod_name in MODEL_MODULES:
        mod = importlib.import_module(mod_name)
        for name, value in vars(mod).items():
            bare = name.lstrip("_")
            if not bare or not bare.isupper() or f"{mod_name}.{name}" in NOT_MODEL:
                continue
            if name.startswith("_") and isinstance(value, (dict, list, set)):
                continue
            out.append((mod_name, name))
    return out


def test_every_simulation_module_is_a_model_module():
    import studio.sim
    sim = {f"studio.sim.{m.name}" for m in pkgutil.iter_modules(studio.sim.__path__)}
    expected = sim | {"studio.design.task", "studio.design.geometry", "studio.users.planner",
                      "studio.users.motion_task", "studio.users.rl_user", "studio.evaluate.trial"}
    assert expected <= set(MODEL_MODULES)


@pytest.mark.parametrize("module,name", module_constants(),
                         ids=[f"{m.rsplit('.', 1)[1]}.{n}" for m, n in module_constants()])
def test_every_constant_of_the_model_is_in_the_fingerprint(module, name, scene, planner,
                                                           monkeypatch):
    before = fp(scene, planner)
    monkeypatch.setattr(importlib.import_module(module), name,
                        perturbed(getattr(importlib.import_module(module), name)))
    assert fp(scene, planner) != before


@pytest.mark.parametrize("field", [f.name for f in dataclasses.fields(ThreeCCrParams)])
def test_every_3ccr_rate_is_in_the_fingerprint(field, scene, planner, monkeypatch):
    from studio.sim import fatigue
    before = fp(scene, planner)
    p = fatigue.DEFAULT_PARAMS
    monkeypatch.setattr(fatigue, "DEFAULT_PARAMS",
                        dataclasses.replace(p, **{field: perturbed(getattr(p, field))}))
    assert fp(scene, planner) != before


@pytest.mark.parametrize("field", [f.name for f in dataclasses.fields(PlannerConfig)])
def test_every_planner_parameter_is_in_the_fingerprint(field, scene, planner):
    c = planner.config
    other = PlannerUser(scene, dataclasses.replace(c, **{field: perturbed(getattr(c, field))}))
    assert fp(scene, other) != fp(scene, planner)
    assert fp(scene, PlannerUser(scene, c)) == fp(scene, planner)


@pytest.mark.parametrize("field", [f.name for f in dataclasses.fields(type(THREE))])
def test_every_task_parameter_is_in_the_fingerprint(field, scene, planner):
    other = dataclasses.replace(THREE, **{field: perturbed(getattr(THREE, field))})
    assert fp(scene, planner, other) != fp(scene, planner)


def test_the_rl_users_policy_and_action_rule_are_in_the_fingerprint(scene):
    rl = get_user("rl", scene)
    base = fp(scene, rl)
    deterministic = copy.copy(rl)
    deterministic.deterministic = not rl.deterministic
    other_policy = copy.copy(rl)
    other_policy.cache_id = "0" * 16
    assert len({base, fp(scene, deterministic), fp(scene, other_policy)}) == 3
    assert base != fp(scene, get_user("planner", scene))


def test_scene_code_and_model_version_are_in_the_fingerprint(scene, planner, monkeypatch):
    base = fp(scene, planner)
    with monkeypatch.context() as m:
        m.setitem(scene.__dict__, "hash", "0" * 16)          # Scene.hash is a cached_property
        assert fp(scene, planner) != base
    with monkeypatch.context() as m:
        m.setattr(fpm, "code_digest", lambda: "0" * 64)
        assert fp(scene, planner) != base
    with monkeypatch.context() as m:
        m.setattr(fpm, "MODEL_VERSION", fpm.MODEL_VERSION + 1)
        assert fp(scene, planner) != base
    assert fp(scene, planner) == base


def test_the_code_digest_sees_code_and_ignores_docstrings_and_comments():
    a = 'def f(x):\n    """Doc."""\n    return x * 2\n'
    b = '"""Module doc."""\n\n\ndef f(x):  # a comment\n    """Other doc."""\n    return (x *\n            2)\n'
    c = 'def f(x):\n    """Doc."""\n    return x * 3\n'
    assert code_dump(a) == code_dump(b) != code_dump(c)


def test_the_fingerprint_is_the_same_in_another_process(scene, planner):
    code = ("from studio.design.task import get_task; from studio.sim.scene import get_scene; "
            "from studio.users import get_user; "
            "from studio.evaluate.fingerprint import trial_fingerprint as f; "
            "s = get_scene(); print(f(s, get_user('planner', s), get_task('three')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300, check=True).stdout.strip()
    assert out == fp(scene, planner) and len(out) == 32


def test_the_constants_are_the_registered_ones():
    registry = json.loads(REGISTRY.read_text())
    assert sorted(int(v) for v in registry) == sorted(SNAPSHOT_DIGESTS) == list(
        range(1, fpm.MODEL_VERSION + 1)), "one snapshot per model version, 1 ... MODEL_VERSION"
    for version, snapshot in registry.items():
        digest = hashlib.sha256(json.dumps(snapshot, sort_keys=True).encode()).hexdigest()
        assert digest == SNAPSHOT_DIGESTS[int(version)], \
            f"the snapshot of model version {version} was edited; past entries never change"
    now = json.loads(json.dumps(model_constants()))
    registered = registry[str(fpm.MODEL_VERSION)]
    changed = sorted(k for k in now.keys() | registered.keys() if now.get(k) != registered.get(k))
    assert not changed, (
        f"model constants changed: {', '.join(changed)}. Bump MODEL_VERSION in "
        "studio/evaluate/fingerprint.py and append this snapshot to tests/model_constants.json "
        f"under the new version (and its digest to SNAPSHOT_DIGESTS):\n{json.dumps(now, sort_keys=True)}")


# -- the same inputs, the same fingerprints on any processor ---------------------------------
# Machines of this kind differ in processor; compiled arrays and values computed at import
# differ in their last bits there. These tests make those differences here.

def _ulps(x, n=3):
    """x moved n units in the last place (what another processor's arithmetic may give)."""
    x = np.asarray(x, dtype=float)
    for _ in range(n):
        x = np.nextafter(x, np.inf)
    return x


def test_compiled_arrays_perturbed_in_their_last_bits_keep_every_fingerprint(planner):
    from studio.sim.scene import Scene, SceneConfig

    fresh = Scene(SceneConfig())               # not the cached scene: its arrays are changed
    m = fresh.model
    for arr in (m.body_pos, m.body_quat, m.body_mass, m.body_inertia, m.jnt_range,
                m.dof_damping, m.actuator_gainprm, m.actuator_biasprm, m.actuator_lengthrange,
                m.tendon_lengthspring, m.geom_size, m.site_pos):
        arr[...] = _ulps(arr)
    base = get_scene()
    assert (fresh.hash, fresh.body_hash) == (base.hash, base.body_hash)
    assert fp(fresh, PlannerUser(fresh, planner.config)) == fp(base, planner)


def test_a_computed_scale_perturbed_in_its_last_bits_keeps_the_bodys_fingerprint():
    from studio.design.design import Person
    from studio.sim import scene as scene_module
    from studio.sim.body import BodySpec
    from studio.sim.scene import SceneConfig, body_of

    person = Person(sex="female", percentile=5, arm="left")
    body = body_of(person)
    nearby = BodySpec(body.arm, float(_ulps(body.scale)), body.strength)
    assert nearby.scale != body.scale
    a = scene_module.Scene.__new__(scene_module.Scene)
    b = scene_module.Scene.__new__(scene_module.Scene)
    a.config, b.config = SceneConfig(body=body), SceneConfig(body=nearby)   # hashes only
    assert (a.hash, a.body_hash) == (b.hash, b.body_hash)
    c = scene_module.Scene.__new__(scene_module.Scene)
    c.config = SceneConfig(body=BodySpec(body.arm, body.scale * (1 + 1e-6), body.strength))
    assert c.body_hash != a.body_hash and c.hash != a.hash       # a real change is seen


def test_a_constant_perturbed_in_its_last_bits_keeps_the_trial_fingerprint(scene, planner,
                                                                           monkeypatch):
    from studio.sim import fatigue
    before = fp(scene, planner)
    p = fatigue.DEFAULT_PARAMS
    monkeypatch.setattr(fatigue, "DEFAULT_PARAMS", dataclasses.replace(p, F=float(_ulps(p.F))))
    assert fp(scene, planner) == before


def test_the_physics_versions_are_in_the_scene_fingerprints(monkeypatch):
    from studio.sim import scene as scene_module
    from studio.sim.scene import SceneConfig

    def hashes():
        s = scene_module.Scene.__new__(scene_module.Scene)
        s.config = SceneConfig()
        return s.hash, s.body_hash

    before = hashes()
    real = scene_module.physics_versions()
    monkeypatch.setattr(scene_module, "physics_versions", lambda: {**real, "mujoco": "3.0.0"})
    scene_hash, body_hash = hashes()
    assert scene_hash != before[0] and body_hash == before[1]   # MuJoCo: checked on the card
    monkeypatch.setattr(scene_module, "physics_versions", lambda: {**real, "myo-sim": "0.0.1"})
    assert hashes()[0] != before[0] and hashes()[1] != before[1]
