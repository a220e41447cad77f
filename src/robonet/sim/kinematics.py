"""Tool-frame geometry and inverse kinematics used to place the arm at a reset."""

from __future__ import annotations

import mujoco
import numpy as np

_MAX_STEP = 0.1  # radians per iteration


def yaw_quat(yaw: float) -> np.ndarray:
    """(w, x, y, z) of a rotation by ``yaw`` about world z: a level tool frame."""
    return np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])


def frame_yaw(xmat: np.ndarray) -> float:
    """Yaw of a body frame's x axis about world z."""
    m = np.asarray(xmat).reshape(3, 3)
    return float(np.arctan2(m[1, 0], m[0, 0]))


def rotation_error(target: np.ndarray, current: np.ndarray) -> np.ndarray:
    """World-frame rotation vector taking ``current`` onto ``target`` (3x3 matrices)."""
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, (target @ current.T).reshape(-1))
    vel = np.zeros(3)
    mujoco.mju_quat2Vel(vel, quat, 1.0)
    return vel


def solve_ik(model: mujoco.MjModel, data: mujoco.MjData, body: int, qpos_adr: np.ndarray,
             dof_adr: np.ndarray, pos: np.ndarray, yaw: float, iterations: int = 40,
             damping: float = 0.05) -> float:
    """Move ``data.qpos[qpos_adr]`` so ``body`` reaches (pos, level frame at yaw).

    Damped least squares with a pull towards the current posture in the null space;
    returns the remaining position error in metres. The two terms settle within about 30
    iterations at under a millimetre, which the tool weld then removes.
    """
    target = np.zeros(9)
    mujoco.mju_quat2Mat(target, yaw_quat(yaw))
    target = target.reshape(3, 3)
    rest = data.qpos[qpos_adr].copy()
    low, high = _joint_limits(model, qpos_adr)
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    err = np.inf
    for _ in range(iterations):
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        e = np.concatenate([pos - data.xpos[body],
                            rotation_error(target, data.xmat[body].reshape(3, 3))])
        err = float(np.linalg.norm(e[:3]))
        if err < 1e-4 and np.linalg.norm(e[3:]) < 1e-3:
            break
        mujoco.mj_jacBody(model, data, jacp, jacr, body)
        jac = np.vstack([jacp[:, dof_adr], jacr[:, dof_adr]])
        inv = jac.T @ np.linalg.inv(jac @ jac.T + damping**2 * np.eye(6))
        q = data.qpos[qpos_adr]
        null = (np.eye(len(dof_adr)) - inv @ jac) @ (rest - q)
        step = inv @ e + 0.1 * null
        # Small steps keep the solver on the home posture's branch instead of jumping.
        step *= min(1.0, _MAX_STEP / max(np.abs(step).max(), 1e-12))
        data.qpos[qpos_adr] = np.clip(q + step, low, high)
    return err


def _joint_limits(model: mujoco.MjModel, qpos_adr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    joints = np.array([np.nonzero(model.jnt_qposadr == a)[0][0] for a in qpos_adr])
    limited = model.jnt_limited[joints].astype(bool)
    low = np.where(limited, model.jnt_range[joints, 0], -np.inf)
    high = np.where(limited, model.jnt_range[joints, 1], np.inf)
    return low, high
