"""LeRobot's ``EnvConfig`` for the RM65-B tabletop: ``--env.type=rm65b``.

``--env.task`` takes one task id or a comma-separated list; ``make_env`` then returns one suite
entry per task (``{task: {0: VectorEnv}}``), so ``lerobot-eval`` reports per-task and overall
figures. ``--env.episode_length`` defaults to the paper's two minutes per trial at ``--env.fps``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial

import gymnasium as gym
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.envs.utils import freeze_after_episode_end
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_IMAGES, OBS_STATE

from lerobot_ats.sim.env import (
    CAMERAS,
    CONTROL_HZ,
    DEFAULT_HEIGHT,
    DEFAULT_WIDTH,
    EPISODE_SECONDS,
    OBJECTS,
    OBS_TYPES,
)

STATE_DIM = 7  # six joints + gripper
ACTION_DIM = 7
ENV_STATE_DIM = 7 * len(OBJECTS) + 3


def parse_tasks(task: str | None) -> list[str]:
    """``"pick_banana, pick_corn"`` -> ``["pick_banana", "pick_corn"]``, checked against the known tasks."""
    from lerobot_ats.sim.tasks import TASKS

    names = [t.strip() for t in str(task or "").split(",") if t.strip()]
    if not names:
        raise ValueError(f"--env.task needs at least one task id; known: {sorted(TASKS)}")
    unknown = [t for t in names if t not in TASKS]
    if unknown:
        raise ValueError(f"unknown rm65b task(s) {unknown}; known: {sorted(TASKS)}")
    return list(dict.fromkeys(names))


def make_task_env(task: str, **kwargs) -> gym.Env:
    """``gym.make`` of one task's registered id (module level, so AsyncVectorEnv can pickle it)."""
    import lerobot_ats.sim  # noqa: F401  (registers the ids in a fresh worker process)
    from lerobot_ats.sim import ENV_IDS

    return gym.make(ENV_IDS[task], **kwargs)


@EnvConfig.register_subclass("rm65b")
@dataclass
class RM65BEnvConfig(EnvConfig):
    task: str | None = "pick_banana"
    fps: int = CONTROL_HZ
    episode_length: int | None = None  # None: EPISODE_SECONDS (120 s) x fps
    obs_type: str = "pixels_agent_pos"
    render_mode: str = "rgb_array"
    observation_height: int = DEFAULT_HEIGHT
    observation_width: int = DEFAULT_WIDTH
    instruction: str = "canonical"  # canonical | train | test (a paraphrase drawn per episode)
    features: dict[str, PolicyFeature] = field(
        default_factory=lambda: {ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(ACTION_DIM,))}
    )
    features_map: dict[str, str] = field(
        default_factory=lambda: {
            ACTION: ACTION,
            "agent_pos": OBS_STATE,
            "environment_state": OBS_ENV_STATE,
            **{f"pixels/{cam}": f"{OBS_IMAGES}.{cam}" for cam in CAMERAS},
        }
    )

    def __post_init__(self):
        if self.obs_type not in OBS_TYPES:
            raise ValueError(f"obs_type must be one of {OBS_TYPES}, got {self.obs_type!r}")
        if self.fps <= 0:
            raise ValueError(f"fps must be positive, got {self.fps}")
        self.features["agent_pos"] = PolicyFeature(type=FeatureType.STATE, shape=(STATE_DIM,))
        if self.obs_type == "pixels_agent_pos":
            for cam in CAMERAS:
                self.features[f"pixels/{cam}"] = PolicyFeature(
                    type=FeatureType.VISUAL, shape=(self.observation_height, self.observation_width, 3)
                )
        else:
            self.features["environment_state"] = PolicyFeature(type=FeatureType.ENV, shape=(ENV_STATE_DIM,))

    @property
    def package_name(self) -> str:
        return "lerobot_ats.sim"

    @property
    def gym_id(self) -> str:
        from lerobot_ats.sim import ENV_IDS

        return ENV_IDS[parse_tasks(self.task)[0]]

    @property
    def max_episode_steps(self) -> int:
        return int(self.episode_length or round(EPISODE_SECONDS * self.fps))

    @property
    def gym_kwargs(self) -> dict:
        return {
            "obs_type": self.obs_type,
            "render_mode": self.render_mode,
            "observation_height": self.observation_height,
            "observation_width": self.observation_width,
            "episode_length": self.max_episode_steps,
            "instruction": self.instruction,
            "control_hz": self.fps,
        }

    def create_envs(
        self, n_envs: int, use_async_envs: bool = False
    ) -> dict[str, dict[int, gym.vector.VectorEnv]]:
        """One vectorised env of ``n_envs`` copies per task: ``{task: {0: VectorEnv}}``."""
        async_ = use_async_envs and n_envs > 1
        env_cls = gym.vector.AsyncVectorEnv if async_ else gym.vector.SyncVectorEnv
        extra = {"context": "forkserver"} if async_ else {}
        kwargs = {**self.gym_kwargs, "disable_env_checker": self.disable_env_checker}
        out: dict[str, dict[int, gym.vector.VectorEnv]] = {}
        for task in parse_tasks(self.task):
            # a finished sub-env replays its last step (reward 0) until the rollout ends, instead of
            # starting a new episode with a new instruction that the rollout would discard
            fns = [freeze_after_episode_end(partial(make_task_env, task, **kwargs)) for _ in range(n_envs)]
            out[task] = {0: env_cls(fns, autoreset_mode=gym.vector.AutoresetMode.SAME_STEP, **extra)}
        return out
