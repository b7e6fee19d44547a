"""Inverse kinematics of the controller tip over the 7 free joints (damped least squares)."""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

from studio.sim.scene import Scene


class IKResult(NamedTuple):
    z: np.ndarray        # free-joint angles (radians)
    error: float         # remaining tip-to-target distance (metres)
    iterations: int


def tip_jacobian(scene: Scene, data: mujoco.MjData) -> np.ndarray:
    """d(tip position)/dz, shape (3, 7), at the kinematics stored in ``data``."""
    jacp = np.zeros((3, scene.model.nv))
    mujoco.mj_jacSite(scene.model, data, jacp, None, scene.tip_site)
    return jacp @ scene.P


def solve_ik(scene: Scene, target: np.ndarray, z0: np.ndarray, z_pref: np.ndarray | None = None,
             data: mujoco.MjData | None = None, damping: float = 0.02, posture_weight: float = 0.05,
             joint_weights: np.ndarray | None = None,
             tol: float = 5e-4, max_iter: int = 200, stall: int = 20,
             stall_tol: float = 1e-5) -> IKResult:
    """Free-joint angles that put the controller tip on ``target`` (world, metres).

    Damped least squares, with a pull towards ``z_pref`` (radians, weighted per
    joint by ``joint_weights``) in the null space of the tip task, and joint limits
    enforced by clipping. Stops at ``tol`` metres, after ``max_iter`` iterations, or once
    ``stall`` iterations in a row improved the error by less than ``stall_tol`` metres (a
    target out of reach); returns the best posture it evaluated and that posture's error.
    """
    w = np.ones(len(z0)) if joint_weights is None else np.asarray(joint_weights, dtype=float)
    m = scene.model
    d = data if data is not None else mujoco.MjData(m)
    lo, hi = scene.joint_range[:, 0], scene.joint_range[:, 1]
    z = np.clip(np.asarray(z0, dtype=float).copy(), lo, hi)
    z_pref = z if z_pref is None else np.asarray(z_pref, dtype=float)
    best_z, best_err, since = z, np.inf, 0
    for it in range(1, max_iter + 1):
        d.qpos[:] = scene.P @ z
        mujoco.mj_kinematics(m, d)
        e = target - d.site_xpos[scene.tip_site]
        err = float(np.linalg.norm(e))
        if err < best_err - stall_tol:
            since = 0
        else:
            since += 1
        if err < best_err:
            best_z, best_err = z, err
        if err < tol or since >= stall:
            break
        mujoco.mj_comPos(m, d)
        J = tip_jacobian(scene, d)
        JJt = J @ J.T + damping**2 * np.eye(3)
        Jpinv = J.T @ np.linalg.inv(JJt)
        step = Jpinv @ e + (np.eye(len(z)) - Jpinv @ J) @ (posture_weight * w * (z_pref - z))
        z = np.clip(z + step, lo, hi)
    return IKResult(best_z, best_err, it)
