"""The scripted expert: Cartesian waypoints, IK from MuJoCo's Jacobians, grasp, lift, carry, release.

The expert reads the simulator's true object poses (it is the demonstrator, not a policy) and emits
the environment's own action: six joint targets and the gripper command. Each control step it moves
a Cartesian TCP target (position + yaw, tool pointing down) towards the current waypoint at a bounded
speed and solves for the joints by damped least squares on ``mj_jacSite`` in a scratch ``MjData``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from lerobot_ats.sim.env import OBJECT_SPECS, RM65BEnv

TCP_SPEED = 0.30  # m/s, free-space moves
FINE_SPEED = 0.10  # m/s, descending onto an object and lowering it into place
YAW_SPEED = 2.0  # rad/s
HOVER = 0.10  # m above the grasp height before descending
CARRY_Z = 0.20  # m, TCP height while carrying (clears the cans and the basket rim)
MIN_GRASP_Z = 0.022  # m, lowest TCP height: the pads stop 5 mm above the table
CAN_GRASP_BELOW_TOP = 0.012  # m, a can is held by its top: TCP this far below the lid
CLOSE_SECONDS = 0.6  # jaws closing before the lift
RELEASE_SECONDS = 0.5  # jaws opening before the retreat
REACHED = 0.006  # m, waypoint reached


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


def tool_down_matrix(yaw: float) -> np.ndarray:
    """Rotation whose z axis points down and whose x axis (the jaw travel) is at ``yaw``."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])


class DifferentialIK:
    """Damped least-squares IK for the ``tcp`` site on a private copy of the arm's kinematics."""

    def __init__(self, env: RM65BEnv, damping: float = 1e-4):
        self.model = env.model
        self.data = mujoco.MjData(env.model)
        self.site = env.model.site("tcp").id
        self.qadr = env._arm_qpos
        self.vadr = env._arm_qvel
        self.low, self.high = env.joint_low, env.joint_high
        self.damping = damping
        self._jp = np.zeros((3, env.model.nv))
        self._jr = np.zeros((3, env.model.nv))

    def forward(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self.data.qpos[self.qadr] = q
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)
        return self.data.site_xpos[self.site].copy(), self.data.site_xmat[self.site].reshape(3, 3).copy()

    def solve(
        self, pos: np.ndarray, rot: np.ndarray, q0: np.ndarray, iters: int = 30, tol: float = 1e-4
    ) -> tuple[np.ndarray, float]:
        q = q0.copy()
        err_quat = np.zeros(4)
        err_rot = np.zeros(3)
        err = np.inf
        for _ in range(iters):
            p, r = self.forward(q)
            e_pos = pos - p
            mujoco.mju_mat2Quat(err_quat, (rot @ r.T).flatten())
            mujoco.mju_quat2Vel(err_rot, err_quat, 1.0)
            err = float(np.linalg.norm(e_pos) + 0.05 * np.linalg.norm(err_rot))
            if err < tol:
                break
            mujoco.mj_jacSite(self.model, self.data, self._jp, self._jr, self.site)
            jac = np.vstack([self._jp[:, self.vadr], self._jr[:, self.vadr]])
            e = np.r_[e_pos, err_rot]
            dq = jac.T @ np.linalg.solve(jac @ jac.T + self.damping * np.eye(6), e)
            q = np.clip(q + dq, self.low, self.high)
        return q, err


@dataclass
class _Waypoint:
    name: str
    pos: np.ndarray
    yaw: float
    gripper: float
    steps: int = 0  # dwell steps once reached (or for a pure gripper phase)


class ScriptedExpert:
    """Solves every task from its randomised start; ``act(env)`` after each ``reset``."""

    def __init__(self, env: RM65BEnv):
        self.env = env
        self.ik = DifferentialIK(env)
        self.reset()

    def reset(self) -> None:
        env = self.env
        self.q_cmd = env.data.qpos[env._arm_qpos].copy()
        _, rot = self.ik.forward(self.q_cmd)
        self.pos_cmd = self.ik.data.site_xpos[self.ik.site].copy()
        self.yaw_cmd = math.atan2(rot[1, 0], rot[0, 0])
        self.gripper_cmd = 1.0
        self.phase = "rise"
        self.held = env.expert_pick_object()
        self.dwell = 0
        self.grasp_offset = np.zeros(3)
        self.yaw_offset = 0.0

    # -------------------------------------------------------------- grasp geometry
    def _grasp_yaw(self, name: str) -> float:
        env, spec = self.env, OBJECT_SPECS[name]
        base = env.object_yaw(name) + spec.grasp_yaw_offset
        period = spec.grasp_symmetry
        if period == 0.0:
            return self.yaw_cmd
        # the symmetric equivalent nearest to the current yaw: least wrist travel
        k = round((self.yaw_cmd - base) / period)
        return base + k * period

    def _grasp_pos(self, name: str) -> np.ndarray:
        env, spec = self.env, OBJECT_SPECS[name]
        p = env.object_pos(name)
        if spec.grasp_symmetry == 0.0:  # upright can: hold it by the top
            z = p[2] + spec.height / 2 - CAN_GRASP_BELOW_TOP
        else:
            z = max(p[2], MIN_GRASP_Z)
        return np.array([p[0], p[1], z])

    # -------------------------------------------------------------- control
    def _track(self, goal: np.ndarray, yaw: float, speed: float = TCP_SPEED) -> bool:
        """Move the Cartesian command one step towards ``goal``; True once it is there."""
        dt = 1.0 / self.env.control_hz
        delta = goal - self.pos_cmd
        dist = float(np.linalg.norm(delta))
        step = speed * dt
        self.pos_cmd = goal.copy() if dist <= step else self.pos_cmd + delta * (step / dist)
        dyaw = yaw - self.yaw_cmd
        max_dyaw = YAW_SPEED * dt
        self.yaw_cmd += float(np.clip(dyaw, -max_dyaw, max_dyaw))
        self.q_cmd, _ = self.ik.solve(self.pos_cmd, tool_down_matrix(self.yaw_cmd), self.q_cmd)
        tcp = self.env.tcp_pos
        return dist <= step and abs(yaw - self.yaw_cmd) < 1e-6 and float(np.linalg.norm(goal - tcp)) < REACHED

    def act(self) -> np.ndarray:
        env = self.env
        name = self.held
        if self.phase == "rise":  # straight up first: never sweep the jaws through the clutter
            if self._track(np.r_[self.pos_cmd[:2], CARRY_Z], self.yaw_cmd):
                self.phase = "approach"
        elif self.phase == "approach":
            goal = self._grasp_pos(name)
            goal[2] = max(goal[2] + HOVER, CARRY_Z)
            if self._track(goal, self._grasp_yaw(name)):
                self.phase = "descend"
        elif self.phase == "descend":
            if self._track(self._grasp_pos(name), self._grasp_yaw(name), FINE_SPEED):
                self.phase, self.dwell = "close", 0
        elif self.phase == "close":
            self.gripper_cmd = 0.0
            self._track(self.pos_cmd, self.yaw_cmd)
            self.dwell += 1
            if self.dwell >= math.ceil(CLOSE_SECONDS * env.control_hz):
                self.phase = "lift"
                rot = tool_down_matrix(self.yaw_cmd)
                self.grasp_offset = rot.T @ (env.object_pos(name) - env.tcp_pos)
                self.yaw_offset = env.object_yaw(name) - self.yaw_cmd
        elif self.phase == "lift":
            goal = np.r_[self.pos_cmd[:2], CARRY_Z]
            if self._track(goal, self.yaw_cmd):
                place = env.expert_place_pose(name)
                self.phase = "hold" if place is None else "carry"
                self.dwell = 0
        elif self.phase == "carry":
            centre, obj_yaw = env.expert_place_pose(name)
            yaw = self._carry_yaw(name, obj_yaw)
            tcp_goal = centre - tool_down_matrix(yaw) @ self.grasp_offset
            if self._track(np.r_[tcp_goal[:2], CARRY_Z], yaw):
                self.phase = "lower"
        elif self.phase == "lower":
            centre, obj_yaw = env.expert_place_pose(name)
            yaw = self._carry_yaw(name, obj_yaw)
            tcp_goal = centre - tool_down_matrix(yaw) @ self.grasp_offset
            if self._track(tcp_goal, yaw, FINE_SPEED):
                self.phase, self.dwell = "release", 0
        elif self.phase == "release":
            self.gripper_cmd = 1.0
            self._track(self.pos_cmd, self.yaw_cmd)
            self.dwell += 1
            if self.dwell >= math.ceil(RELEASE_SECONDS * env.control_hz):
                self.phase = "retreat"
        elif self.phase == "retreat":
            self._track(np.r_[self.pos_cmd[:2], CARRY_Z], self.yaw_cmd)
        else:  # hold
            self._track(self.pos_cmd, self.yaw_cmd)
        return np.r_[self.q_cmd, self.gripper_cmd].astype(np.float32)

    def _carry_yaw(self, name: str, obj_yaw: float | None) -> float:
        if obj_yaw is None:
            return self.yaw_cmd
        period = OBJECT_SPECS[name].grasp_symmetry or 2 * math.pi
        base = obj_yaw - self.yaw_offset
        k = round((self.yaw_cmd - base) / period)
        return base + k * period


def run_expert_episode(env: RM65BEnv, seed: int, max_steps: int | None = None) -> dict:
    """Run the expert for one episode; returns the final info plus the number of steps."""
    env.reset(seed=seed)
    expert = ScriptedExpert(env)
    limit = max_steps or env.episode_length
    info: dict = {}
    steps = 0
    for steps in range(1, limit + 1):  # noqa: B007
        _, _, terminated, truncated, info = env.step(expert.act())
        if terminated or truncated:
            break
    return {**info, "steps": steps}
