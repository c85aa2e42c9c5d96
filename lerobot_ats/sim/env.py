"""The RM65-B tabletop base environment: MuJoCo, rendering, observation layout and scoring.

One base class owns the physics, the cameras, the observation and action layout, the per-episode
layout sampling and the paper's staged score (Table 1); each task (``tasks.py``) is a small subclass
that names its target objects, its instruction and its stage-4 ("placed") test.

Timing: physics at 500 Hz (``timestep`` 0.002 s), control at ``control_hz`` (default
``CONTROL_HZ`` = 10 Hz, 50 physics steps per ``step``); the default episode is the paper's two
minutes per trial: 120 s x 10 Hz = 1200 steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

ASSETS_DIR = Path(__file__).resolve().parent / "assets"
ROBOT_XML = ASSETS_DIR / "rm65b.xml"
SCENE_XML = ASSETS_DIR / "scene.xml"

ARM_JOINTS = tuple(f"joint_{i}" for i in range(1, 7))
FINGER_JOINTS = ("finger_left", "finger_right")
CAMERAS = ("wrist", "exterior")
OBJECTS = ("banana", "corn", "cube", "can_red", "can_blue", "die")

CONTROL_HZ = 10
EPISODE_SECONDS = 120.0
DEFAULT_EPISODE_LENGTH = int(EPISODE_SECONDS * CONTROL_HZ)
DEFAULT_HEIGHT = 240
DEFAULT_WIDTH = 320
GRIPPER_MAX_OPENING = 0.066  # m, EG2-4C2 jaw opening
OBS_TYPES = ("pixels_agent_pos", "state")
INSTRUCTION_MODES = ("canonical", "train", "test")

# Scoring (the paper's Table 1) and the geometric thresholds of each stage.
STAGE_POINTS = (20.0, 30.0, 30.0, 20.0)
WRONG_OBJECT_PENALTY = -25.0
STAGE1_MIN_TRAVEL = 0.03  # m the TCP must have moved from its start
STAGE1_FRACTION = 0.5  # ... and its horizontal distance to the target fallen to this fraction of the start
STAGE1_NEAR = 0.05  # ... or below this many metres, whichever is larger
STAGE2_RADIUS = 0.04  # m, horizontal TCP-to-object distance for "above it"
STAGE2_HEIGHT = 0.15  # m, the TCP at most this high above the object's origin (and not below it)
LIFT_HEIGHT = 0.03  # m above the object's resting height, held by both jaw pads: "picked up"

# Per-episode layout region (world frame, metres; origin at the robot base on the table top).
OBJECT_REGION_X = (0.18, 0.40)
OBJECT_REGION_Y = (-0.28, 0.12)
OBJECT_REGION_RADIUS = (0.20, 0.38)  # distance of each object's origin from the base axis
BASKET_REGION_X = (0.10, 0.14)
BASKET_REGION_Y = (0.28, 0.32)
BASKET_HALF_OUTER = (0.135, 0.115)
BASKET_HALF_INNER = (0.125, 0.105)
BASKET_RIM_HEIGHT = 0.06
OBJECT_GAP = 0.05  # m, minimum clearance between two objects' footprints (room for the jaws)
BASKET_GAP = 0.03  # m, minimum clearance between an object footprint and the basket
HOME_TCP_XY = (0.31, 0.0)  # the TCP at the home pose is above this point, its jaws 67 mm over the table:
HOME_CLEARANCE = 0.08  # m, no object's origin this close (nothing starts "reached")...
HOME_CLEARANCE_TALL = 0.10  # m, ...and no object taller than the jaws' height this close
HOME_JAW_HEIGHT = 0.06


@dataclass(frozen=True)
class ObjectSpec:
    """Geometry facts of one object: its 2-D footprint (a capsule in the body frame) and heights."""

    name: str
    footprint: tuple[float, float, float, float]  # centre x, centre y, half-length along x, radius
    rest_z: float  # height of the body origin when resting on the table
    height: float  # overall height when resting
    grasp_symmetry: float  # yaw period of the grasp (pi: a long object, pi/2: a cube, 0: any yaw)
    grasp_yaw_offset: float  # gripper yaw relative to the object's yaw (jaws close across the object)


OBJECT_SPECS: dict[str, ObjectSpec] = {
    "banana": ObjectSpec("banana", (0.0, 0.013, 0.09, 0.03), 0.017, 0.034, math.pi, math.pi / 2),
    "corn": ObjectSpec("corn", (-0.014, 0.0, 0.08, 0.022), 0.022, 0.044, math.pi, math.pi / 2),
    "cube": ObjectSpec("cube", (0.0, 0.0, 0.0, 0.029), 0.02, 0.04, math.pi / 2, 0.0),
    "can_red": ObjectSpec("can_red", (0.0, 0.0, 0.0, 0.025), 0.045, 0.09, 0.0, 0.0),
    "can_blue": ObjectSpec("can_blue", (0.0, 0.0, 0.0, 0.025), 0.045, 0.09, 0.0, 0.0),
    "die": ObjectSpec("die", (0.0, 0.0, 0.0, 0.018), 0.0125, 0.025, math.pi / 2, 0.0),
}


@lru_cache(maxsize=1)
def _scene_model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(SCENE_XML))


def load_scene() -> mujoco.MjModel:
    """A fresh copy of the tabletop model (each environment moves its own basket)."""
    return _scene_model().__copy__()


def yaw_quat(yaw: float) -> np.ndarray:
    """MuJoCo (w, x, y, z) quaternion of a rotation by ``yaw`` about world z."""
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def quat_yaw(quat: np.ndarray) -> float:
    """Yaw (rotation about world z) of a (w, x, y, z) quaternion's x axis."""
    w, x, y, z = quat
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def _segment_distance(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> float:
    """Smallest distance between two 2-D segments (points are degenerate segments)."""

    def point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
        ab = b - a
        denom = float(ab @ ab)
        t = 0.0 if denom < 1e-12 else min(1.0, max(0.0, float((p - a) @ ab) / denom))
        return float(np.linalg.norm(p - (a + t * ab)))

    def cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    d1, d2 = cross(p2, q2, p1), cross(p2, q2, q1)
    d3, d4 = cross(p1, q1, p2), cross(p1, q1, q2)
    if d1 * d2 < 0 and d3 * d4 < 0:
        return 0.0
    return min(
        point_segment(p1, p2, q2),
        point_segment(q1, p2, q2),
        point_segment(p2, p1, q1),
        point_segment(q2, p1, q1),
    )


def footprint_segment(spec: ObjectSpec, x: float, y: float, yaw: float) -> tuple[np.ndarray, np.ndarray]:
    """World 2-D end points of an object's footprint segment at pose (x, y, yaw)."""
    cx, cy, half, _ = spec.footprint
    c, s = math.cos(yaw), math.sin(yaw)
    centre = np.array([x + c * cx - s * cy, y + s * cx + c * cy])
    axis = np.array([c, s]) * half
    return centre - axis, centre + axis


def sample_layout(rng: np.random.Generator) -> tuple[np.ndarray, dict[str, tuple[float, float, float]]]:
    """Sample the basket centre and every object's (x, y, yaw) in the documented region.

    Objects are drawn uniformly in ``OBJECT_REGION_X`` x ``OBJECT_REGION_Y`` with the origin
    ``OBJECT_REGION_RADIUS`` from the base axis and a uniform yaw, rejected while a footprint comes
    within ``OBJECT_GAP`` of another or within ``BASKET_GAP`` of the basket. The basket centre is
    uniform in ``BASKET_REGION_X`` x ``BASKET_REGION_Y``, axis-aligned.
    """
    for _ in range(100):
        basket = np.array([rng.uniform(*BASKET_REGION_X), rng.uniform(*BASKET_REGION_Y)])
        placed: dict[str, tuple[float, float, float]] = {}
        segments: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for name in OBJECTS:
            spec = OBJECT_SPECS[name]
            for _ in range(500):
                x, y = rng.uniform(*OBJECT_REGION_X), rng.uniform(*OBJECT_REGION_Y)
                yaw = rng.uniform(-math.pi, math.pi)
                if not OBJECT_REGION_RADIUS[0] <= math.hypot(x, y) <= OBJECT_REGION_RADIUS[1]:
                    continue
                clearance = HOME_CLEARANCE_TALL if spec.height > HOME_JAW_HEIGHT else HOME_CLEARANCE
                if math.hypot(x - HOME_TCP_XY[0], y - HOME_TCP_XY[1]) < clearance:
                    continue
                seg = footprint_segment(spec, x, y, yaw)
                radius = spec.footprint[3]
                if any(
                    _segment_distance(*seg, *segments[other])
                    < radius + OBJECT_SPECS[other].footprint[3] + OBJECT_GAP
                    for other in segments
                ):
                    continue
                # clearance to the basket's outer rectangle, checked along the footprint
                ok = True
                for t in np.linspace(0.0, 1.0, 7):
                    p = seg[0] + t * (seg[1] - seg[0]) - basket
                    dx = max(abs(p[0]) - BASKET_HALF_OUTER[0], 0.0)
                    dy = max(abs(p[1]) - BASKET_HALF_OUTER[1], 0.0)
                    if math.hypot(dx, dy) < radius + BASKET_GAP:
                        ok = False
                        break
                if ok:
                    placed[name] = (x, y, yaw)
                    segments[name] = seg
                    break
            else:
                break
        if len(placed) == len(OBJECTS):
            return basket, placed
    raise RuntimeError("could not sample a collision-free layout")


class RM65BEnv(gym.Env):
    """Base environment: the RM65-B, its gripper, two cameras, the basket and every task object.

    Observation (``obs_type="pixels_agent_pos"``, the default)::

        {"agent_pos": float32[7],            # joint_1..joint_6 (rad), gripper opening in [0, 1]
         "pixels": {"wrist": uint8[H, W, 3], "exterior": uint8[H, W, 3]}}

    ``obs_type="state"`` replaces ``pixels`` with ``environment_state``: float32[45], each object's
    position and (w, x, y, z) quaternion in ``OBJECTS`` order, then the basket centre.

    Action: float32[7], the six joint position targets (rad, clipped to the joint limits) and the
    gripper command in [0, 1] (0 closed, 1 open = 66 mm; x1000 is the real EG2-4C2's command).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": CONTROL_HZ}

    task_id: ClassVar[str] = ""
    targets: ClassVar[tuple[str, ...]] = ()
    canonical_instruction: ClassVar[str] = ""

    def __init__(
        self,
        obs_type: str = "pixels_agent_pos",
        render_mode: str | None = "rgb_array",
        observation_height: int = DEFAULT_HEIGHT,
        observation_width: int = DEFAULT_WIDTH,
        episode_length: int | None = None,
        instruction: str = "canonical",
        instructions_path: str | Path | None = None,
        control_hz: int = CONTROL_HZ,
    ):
        super().__init__()
        if not self.task_id:
            raise TypeError("RM65BEnv is a base class; make a task environment (see lerobot_ats.sim.tasks)")
        if obs_type not in OBS_TYPES:
            raise ValueError(f"obs_type must be one of {OBS_TYPES}, got {obs_type!r}")
        if instruction not in INSTRUCTION_MODES:
            raise ValueError(f"instruction must be one of {INSTRUCTION_MODES}, got {instruction!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.obs_type = obs_type
        self.render_mode = render_mode
        self.observation_height = int(observation_height)
        self.observation_width = int(observation_width)
        self.control_hz = int(control_hz)
        if self.control_hz <= 0:
            raise ValueError(f"control_hz must be positive, got {control_hz}")
        self.metadata = {**self.metadata, "render_fps": self.control_hz}
        # the paper's two minutes per trial unless set
        self.episode_length = int(episode_length or round(EPISODE_SECONDS * self.control_hz))
        self._max_episode_steps = self.episode_length  # lerobot_eval.rollout reads this
        self.instruction_mode = instruction
        self.instructions_path = instructions_path

        self.model = load_scene()
        self.model.vis.global_.offwidth = max(self.model.vis.global_.offwidth, self.observation_width)
        self.model.vis.global_.offheight = max(self.model.vis.global_.offheight, self.observation_height)
        self.data = mujoco.MjData(self.model)
        self.n_substeps = max(1, round(1.0 / (self.control_hz * self.model.opt.timestep)))
        self._renderer: mujoco.Renderer | None = None
        self._frame_cache: dict[str, np.ndarray] = {}

        m = self.model
        self._arm_qpos = np.array([m.jnt_qposadr[m.joint(j).id] for j in ARM_JOINTS])
        self._finger_qpos = np.array([m.jnt_qposadr[m.joint(j).id] for j in FINGER_JOINTS])
        self._arm_qvel = np.array([m.jnt_dofadr[m.joint(j).id] for j in ARM_JOINTS])
        self._tcp = m.site("tcp").id
        self._basket = m.body("basket").id
        self._obj_body = {name: m.body(name).id for name in OBJECTS}
        self._obj_qpos = {name: m.jnt_qposadr[m.joint(f"{name}_joint").id] for name in OBJECTS}
        self._obj_qvel = {name: m.jnt_dofadr[m.joint(f"{name}_joint").id] for name in OBJECTS}
        self._pad_left = m.geom("finger_left_pad").id
        self._pad_right = m.geom("finger_right_pad").id
        self._geom_object = {
            g: name for name, b in self._obj_body.items() for g in range(m.ngeom) if m.geom_bodyid[g] == b
        }
        self._home_key = m.key("home").id
        self.joint_low = m.jnt_range[[m.joint(j).id for j in ARM_JOINTS], 0].copy()
        self.joint_high = m.jnt_range[[m.joint(j).id for j in ARM_JOINTS], 1].copy()
        self.home_qpos = m.key_qpos[self._home_key][self._arm_qpos].copy()

        self.action_space = spaces.Box(
            low=np.r_[self.joint_low, 0.0].astype(np.float32),
            high=np.r_[self.joint_high, 1.0].astype(np.float32),
            dtype=np.float32,
        )
        agent_pos = spaces.Box(
            low=np.r_[self.joint_low, 0.0].astype(np.float32),
            high=np.r_[self.joint_high, 1.0].astype(np.float32),
            dtype=np.float32,
        )
        if obs_type == "pixels_agent_pos":
            image = spaces.Box(0, 255, (self.observation_height, self.observation_width, 3), dtype=np.uint8)
            self.observation_space = spaces.Dict(
                {"agent_pos": agent_pos, "pixels": spaces.Dict({cam: image for cam in CAMERAS})}
            )
        else:
            n = 7 * len(OBJECTS) + 3
            self.observation_space = spaces.Dict(
                {
                    "agent_pos": agent_pos,
                    "environment_state": spaces.Box(-np.inf, np.inf, (n,), dtype=np.float32),
                }
            )

        self.task_description = self.canonical_instruction
        self._step_count = 0
        self._stages = np.zeros(4, dtype=bool)
        self._wrong_pick = False
        self._rest_z: dict[str, float] = {}
        self._tcp_start = np.zeros(3)
        self._start_dist: dict[str, float] = {}
        self.layout: dict[str, Any] = {}

    # ----------------------------------------------------------------- task hooks
    def placed(self) -> bool:
        """Stage 4: the task's own "placed at the designated location" test."""
        raise NotImplementedError

    def expert_pick_object(self) -> str:
        """The object the scripted expert picks up."""
        return self.targets[0]

    def expert_place_pose(self, held: str) -> tuple[np.ndarray, float | None] | None:
        """Where the expert lets go of ``held``: centre position and yaw (None: any), or None: hold it."""
        raise NotImplementedError

    # ----------------------------------------------------------------- state access
    @property
    def task(self) -> str:
        """The episode's instruction, as ``task_description`` (the task id is ``task_id``)."""
        return self.task_description

    @property
    def tcp_pos(self) -> np.ndarray:
        return self.data.site_xpos[self._tcp].copy()

    def object_pos(self, name: str) -> np.ndarray:
        return self.data.xpos[self._obj_body[name]].copy()

    def object_quat(self, name: str) -> np.ndarray:
        return self.data.xquat[self._obj_body[name]].copy()

    def object_yaw(self, name: str) -> float:
        return quat_yaw(self.object_quat(name))

    @property
    def basket_pos(self) -> np.ndarray:
        return self.data.xpos[self._basket].copy()

    @property
    def gripper_opening(self) -> float:
        """Measured jaw opening as a fraction of the 66 mm maximum."""
        q = self.data.qpos[self._finger_qpos]
        return float(np.clip(q.sum() / GRIPPER_MAX_OPENING, 0.0, 1.0))

    def rest_z(self, name: str) -> float:
        return self._rest_z[name]

    def pad_contacts(self) -> dict[str, tuple[bool, bool]]:
        """For every object: whether it touches the (left, right) jaw pad."""
        touch = {name: [False, False] for name in OBJECTS}
        d = self.data
        for i in range(d.ncon):
            g1, g2 = int(d.contact.geom1[i]), int(d.contact.geom2[i])
            for pad, side in ((self._pad_left, 0), (self._pad_right, 1)):
                other = g2 if g1 == pad else g1 if g2 == pad else None
                if other is not None and other in self._geom_object:
                    touch[self._geom_object[other]][side] = True
        return {name: (t[0], t[1]) for name, t in touch.items()}

    def grasped(self, name: str, contacts: dict[str, tuple[bool, bool]] | None = None) -> bool:
        """The object touches both jaw pads."""
        left, right = (contacts or self.pad_contacts())[name]
        return left and right

    def touches_gripper(self, name: str, contacts: dict[str, tuple[bool, bool]] | None = None) -> bool:
        left, right = (contacts or self.pad_contacts())[name]
        return left or right

    def lifted(self, name: str, contacts: dict[str, tuple[bool, bool]] | None = None) -> bool:
        """Stage-3 test for one object: held by both pads, LIFT_HEIGHT above its resting height."""
        return self.grasped(name, contacts) and self.object_pos(name)[2] >= self._rest_z[name] + LIFT_HEIGHT

    def in_basket(self, name: str) -> bool:
        """The object's origin lies inside the basket's inner walls, below the rim."""
        p = self.object_pos(name) - self.basket_pos
        return (
            abs(p[0]) <= BASKET_HALF_INNER[0]
            and abs(p[1]) <= BASKET_HALF_INNER[1]
            and p[2] <= BASKET_RIM_HEIGHT
        )

    # ----------------------------------------------------------------- gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        m, d = self.model, self.data
        mujoco.mj_resetDataKeyframe(m, d, self._home_key)
        basket, poses = sample_layout(self.np_random)
        m.body_pos[self._basket] = [basket[0], basket[1], 0.0]
        for name, (x, y, yaw) in poses.items():
            adr = self._obj_qpos[name]
            d.qpos[adr : adr + 3] = [x, y, OBJECT_SPECS[name].rest_z]
            d.qpos[adr + 3 : adr + 7] = yaw_quat(yaw)
        d.ctrl[:] = m.key_ctrl[self._home_key]
        mujoco.mj_forward(m, d)
        for _ in range(25):  # let the objects settle on the table (0.05 s)
            mujoco.mj_step(m, d)
        d.time = 0.0
        self.layout = {"basket": (float(basket[0]), float(basket[1])), **poses}

        self._step_count = 0
        self._stages[:] = False
        self._wrong_pick = False
        self._rest_z = {name: float(self.object_pos(name)[2]) for name in OBJECTS}
        self._tcp_start = self.tcp_pos
        self._start_dist = {t: self._hdist(self._tcp_start, self.object_pos(t)) for t in self.targets}
        self.task_description = self._draw_instruction()
        self._frame_cache = {}
        return self._observation(), self._info()

    def step(self, action):
        action = np.asarray(action, dtype=np.float64).reshape(-1)
        if action.shape != (7,):
            raise ValueError(f"action must have 7 entries (6 joints + gripper), got {action.shape}")
        if not np.all(np.isfinite(action)):
            raise ValueError("action contains NaN or inf")
        d = self.data
        d.ctrl[:6] = np.clip(action[:6], self.joint_low, self.joint_high)
        d.ctrl[6] = float(np.clip(action[6], 0.0, 1.0)) * GRIPPER_MAX_OPENING
        mujoco.mj_step(self.model, d, nstep=self.n_substeps)
        self._step_count += 1
        self._frame_cache = {}
        before = self.score
        self._update_score()
        success = bool(self._stages[3])
        terminated = success
        truncated = self._step_count >= self.episode_length and not terminated
        reward = self.score - before  # the episode's rewards sum to its final staged score
        return self._observation(), reward, terminated, truncated, self._info()

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return self._camera_image("exterior")

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ----------------------------------------------------------------- scoring
    @property
    def score(self) -> float:
        return float(np.dot(self._stages, STAGE_POINTS) + (WRONG_OBJECT_PENALTY if self._wrong_pick else 0.0))

    @property
    def stages(self) -> np.ndarray:
        return self._stages.copy()

    @staticmethod
    def _hdist(a: np.ndarray, b: np.ndarray) -> float:
        return float(math.hypot(a[0] - b[0], a[1] - b[1]))

    def _update_score(self) -> None:
        contacts = self.pad_contacts()
        tcp = self.tcp_pos
        reached = np.zeros(4, dtype=bool)
        moved = float(np.linalg.norm(tcp - self._tcp_start)) >= STAGE1_MIN_TRAVEL
        # stage 1: moved, and heading for a target: closest object, distance halved (or < STAGE1_NEAR)
        dists = {name: self._hdist(tcp, self.object_pos(name)) for name in OBJECTS}
        nearest = min(dists, key=dists.get)
        if moved and nearest in self.targets:
            reached[0] = dists[nearest] <= max(STAGE1_FRACTION * self._start_dist[nearest], STAGE1_NEAR)
        # stage 2: the TCP (having moved) above a target
        for t in self.targets:
            dz = tcp[2] - self.object_pos(t)[2]
            if moved and dists[t] <= STAGE2_RADIUS and 0.0 <= dz <= STAGE2_HEIGHT:
                reached[1] = True
        # stage 3: a target picked up
        reached[2] = any(self.lifted(t, contacts) for t in self.targets)
        # stage 4: the task's placement test
        reached[3] = self.placed()
        # latched, and a later stage credits the earlier ones
        for k in range(3, -1, -1):
            if reached[k]:
                self._stages[: k + 1] = True
                break
        if not self._wrong_pick:
            self._wrong_pick = any(self.lifted(o, contacts) for o in OBJECTS if o not in self.targets)

    def _info(self) -> dict[str, Any]:
        return {
            "task": self.task_id,
            "score": self.score,
            "stages": self._stages.copy(),
            "stage": int(self._stages.sum()),
            "wrong_object": self._wrong_pick,
            "is_success": bool(self._stages[3]),
        }

    # ----------------------------------------------------------------- observation
    def agent_pos(self) -> np.ndarray:
        q = np.clip(self.data.qpos[self._arm_qpos], self.joint_low, self.joint_high)  # soft limits
        return np.r_[q, self.gripper_opening].astype(np.float32)

    def environment_state(self) -> np.ndarray:
        parts = [np.r_[self.object_pos(n), self.object_quat(n)] for n in OBJECTS]
        return np.concatenate([*parts, self.basket_pos]).astype(np.float32)

    def _observation(self) -> dict[str, Any]:
        obs: dict[str, Any] = {"agent_pos": self.agent_pos()}
        if self.obs_type == "pixels_agent_pos":
            obs["pixels"] = {cam: self._camera_image(cam) for cam in CAMERAS}
        else:
            obs["environment_state"] = self.environment_state()
        return obs

    def _camera_image(self, camera: str) -> np.ndarray:
        if camera not in self._frame_cache:
            if self._renderer is None:
                self._renderer = mujoco.Renderer(self.model, self.observation_height, self.observation_width)
            self._renderer.update_scene(self.data, camera=camera)
            self._frame_cache[camera] = self._renderer.render().copy()
        return self._frame_cache[camera]

    # ----------------------------------------------------------------- instructions
    def _draw_instruction(self) -> str:
        if self.instruction_mode == "canonical":
            return self.canonical_instruction
        pool = instruction_pool(self.task_id, self.instruction_mode, self.instructions_path)
        if not pool:
            return self.canonical_instruction
        return pool[int(self.np_random.integers(len(pool)))]


@lru_cache(maxsize=32)
def _instruction_pools(path: str | None) -> dict[tuple[str, str], tuple[str, ...]]:
    from lerobot_ats.instructions import DEFAULT_INSTRUCTIONS, load_instructions

    instructions = load_instructions(path or DEFAULT_INSTRUCTIONS)
    pools: dict[tuple[str, str], list[str]] = {}
    for split in ("train", "test"):
        for text, task in instructions.split(split):
            pools.setdefault((task, split), []).append(text)
    return {key: tuple(texts) for key, texts in pools.items()}


def instruction_pool(task: str, split: str, path: str | Path | None = None) -> tuple[str, ...]:
    """The instruction dataset's paraphrases of ``task`` in ``split`` (train or test), in file order."""
    return _instruction_pools(None if path is None else str(path)).get((task, split), ())
