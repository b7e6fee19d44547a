"""Simulated users: the planner (no training) and the RL motion agent, by name."""

from __future__ import annotations

import threading

from studio.sim.scene import Scene, get_scene
from studio.sim.simulate import Controller
from studio.users.errors import UserError

USERS = ("planner", "rl")
__all__ = ["USERS", "UserError", "get_user"]


_USERS: dict[tuple[str, str, int], Controller] = {}


def get_user(name: str, scene: Scene | None = None) -> Controller:
    """The simulated user called ``name`` for ``scene``: one instance per process and
    thread (a controller keeps scratch arrays between its calls, so two threads running
    trials at once, as the studio's workers do, never share one)."""
    scene = scene or get_scene()
    key = (name, scene.hash, threading.get_ident())
    if key not in _USERS:
        if name == "planner":
            from studio.users.planner import PlannerUser
            _USERS[key] = PlannerUser(scene)
        elif name == "rl":
            from studio.users.rl_user import (
                load_rl_user,  # raises UserError with the training command
            )
            _USERS[key] = load_rl_user(scene)
        else:
            raise UserError(f"unknown user {name!r}; expected one of {', '.join(USERS)}")
    return _USERS[key]
