"""The simulated RM65-B world: MuJoCo tabletop environments, a scripted expert, LeRobot datasets.

Importing this package registers one gymnasium id per task (``ENV_IDS``, e.g.
``lerobot_ats/RM65B-PickBanana-v0``) and LeRobot's ``EnvConfig`` type ``rm65b``.
"""

from __future__ import annotations

import os
import sys

if sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering; must precede the mujoco import

import gymnasium as gym

from lerobot_ats.sim.env import CAMERAS, CONTROL_HZ, DEFAULT_EPISODE_LENGTH, OBJECTS, RM65BEnv
from lerobot_ats.sim.tasks import TASKS

ENV_NAMESPACE = "lerobot_ats"


def _camel(task: str) -> str:
    return "".join(part.capitalize() for part in task.split("_"))


ENV_IDS: dict[str, str] = {task: f"{ENV_NAMESPACE}/RM65B-{_camel(task)}-v0" for task in TASKS}


def _register() -> None:
    for task, env_id in ENV_IDS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=f"lerobot_ats.sim.tasks:{TASKS[task].__name__}")


_register()

from lerobot_ats.sim.env_config import RM65BEnvConfig  # noqa: E402  (registers the "rm65b" EnvConfig)

__all__ = [
    "CAMERAS",
    "CONTROL_HZ",
    "DEFAULT_EPISODE_LENGTH",
    "ENV_IDS",
    "OBJECTS",
    "TASKS",
    "RM65BEnv",
    "RM65BEnvConfig",
]
