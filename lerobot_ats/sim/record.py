"""Record the scripted expert into a LeRobot v3 dataset with LeRobot's own ``LeRobotDataset`` API.

Each frame holds ``observation.state`` (six joints + gripper opening), the two camera streams
(video-encoded; with ``obs_type="state"`` instead ``observation.environment_state``, the env's
object poses, and no video, like ``--env.obs_type=state``), ``action`` (six joint targets +
gripper command) and, as its ``task``, the
episode's instruction: a paraphrase drawn from the instruction dataset's train split. Only
successful episodes are kept, each with ``after_success_steps`` more frames of the expert after the
success step (letting go and backing off for the placing tasks, holding the object up for
``pick_cube`` and ``select_die``). Recording into an existing dataset resumes it: the episode seeds
already used are kept in ``meta/rm65b_record.json`` and recording goes on until the dataset holds
the requested number of episodes.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_ats.sim.env import (
    ARM_JOINTS,
    CAMERAS,
    DEFAULT_HEIGHT,
    DEFAULT_WIDTH,
    OBJECTS,
    OBS_TYPES,
    RM65BEnv,
)
from lerobot_ats.sim.expert import ScriptedExpert
from lerobot_ats.sim.tasks import TASKS

STATE_NAMES = [*ARM_JOINTS, "gripper"]
SIDECAR = "meta/rm65b_record.json"
DEFAULT_MAX_STEPS = 400  # 40 s at 10 Hz: the expert needs under 15 s; longer episodes are dropped
# Frames kept after the success step (the expert letting go and backing off, or holding the object
# up). The episode's last frames are what a policy learns to finish from; without them "open the
# gripper" is a single frame. Episodes last at most max_steps + this many frames.
DEFAULT_AFTER_SUCCESS_STEPS = 10


ENV_STATE_NAMES = [
    *(f"{name}_{part}" for name in OBJECTS for part in ("x", "y", "z", "qw", "qx", "qy", "qz")),
    "basket_x",
    "basket_y",
    "basket_z",
]


def dataset_features(
    height: int = DEFAULT_HEIGHT, width: int = DEFAULT_WIDTH, obs_type: str = "pixels_agent_pos"
) -> dict[str, dict]:
    """The dataset's features in LeRobot's format, mirroring the env's ``obs_type``."""
    if obs_type not in OBS_TYPES:
        raise ValueError(f"obs_type must be one of {OBS_TYPES}, got {obs_type!r}")
    features: dict[str, dict] = {
        "observation.state": {"dtype": "float32", "shape": (len(STATE_NAMES),), "names": STATE_NAMES},
    }
    if obs_type == "state":
        features["observation.environment_state"] = {
            "dtype": "float32",
            "shape": (len(ENV_STATE_NAMES),),
            "names": ENV_STATE_NAMES,
        }
    for cam in CAMERAS if obs_type == "pixels_agent_pos" else ():
        features[f"observation.images.{cam}"] = {
            "dtype": "video",
            "shape": (height, width, 3),
            "names": ["height", "width", "channels"],
        }
    features["action"] = {"dtype": "float32", "shape": (len(STATE_NAMES),), "names": STATE_NAMES}
    return features


@dataclass
class RecordSummary:
    repo_id: str
    root: str
    task: str
    episodes: int  # in the dataset now
    recorded: int  # added by this call
    attempts: int  # expert episodes run by this call
    frames: int  # in the dataset now
    seconds: float

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def _frame(obs: dict, action: np.ndarray, instruction: str) -> dict:
    frame = {"observation.state": obs["agent_pos"].astype(np.float32), "action": action.astype(np.float32)}
    if "environment_state" in obs:
        frame["observation.environment_state"] = obs["environment_state"].astype(np.float32)
    for cam in obs.get("pixels", {}):
        frame[f"observation.images.{cam}"] = obs["pixels"][cam]
    frame["task"] = instruction
    return frame


def record(
    task: str,
    episodes: int,
    repo_id: str,
    root: str | Path | None = None,
    *,
    push_to_hub: bool = False,
    seed: int = 0,
    observation_height: int = DEFAULT_HEIGHT,
    observation_width: int = DEFAULT_WIDTH,
    obs_type: str = "pixels_agent_pos",
    max_steps: int = DEFAULT_MAX_STEPS,
    after_success_steps: int = DEFAULT_AFTER_SUCCESS_STEPS,
    max_attempts: int | None = None,
    progress: bool = True,
    private: bool = False,
) -> RecordSummary:
    """Record (or resume recording) ``episodes`` successful expert episodes of ``task``."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot.utils.constants import HF_LEROBOT_HOME
    from tqdm import tqdm

    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; known: {sorted(TASKS)}")
    if episodes < 1:
        raise ValueError("episodes must be at least 1")
    root = Path(root) if root is not None else HF_LEROBOT_HOME / repo_id
    sidecar = root / SIDECAR
    features = dataset_features(observation_height, observation_width, obs_type)
    env: RM65BEnv = TASKS[task](
        obs_type=obs_type,
        observation_height=observation_height,
        observation_width=observation_width,
        instruction="train",
    )
    if (root / "meta" / "info.json").is_file():
        dataset = LeRobotDataset.resume(repo_id, root=root)
        for key, spec in features.items():
            have = dataset.meta.features.get(key)
            if have is None or tuple(have["shape"]) != tuple(spec["shape"]) or have["dtype"] != spec["dtype"]:
                raise ValueError(
                    f"{root} holds a dataset whose feature {key!r} differs from this recording's"
                )
        if dataset.meta.fps != env.control_hz:
            raise ValueError(
                f"{root} was recorded at {dataset.meta.fps} fps, this env runs at {env.control_hz}"
            )
        state = json.loads(sidecar.read_text()) if sidecar.is_file() else {"seeds": [], "next_seed": seed}
        if state.get("task", task) != task:
            raise ValueError(f"{root} holds task {state['task']!r}, not {task!r}")
    else:
        dataset = LeRobotDataset.create(
            repo_id=repo_id,
            fps=env.control_hz,
            features=features,
            root=root,
            robot_type="rm65b",
            use_videos=obs_type == "pixels_agent_pos",
        )
        state = {"seeds": [], "next_seed": seed}
    state["task"] = task

    start = time.perf_counter()
    existing = dataset.meta.total_episodes
    recorded = attempts = 0
    limit = max_attempts if max_attempts is not None else 3 * episodes + 10
    bar = tqdm(total=episodes, initial=min(existing, episodes), desc=f"record {task}", disable=not progress)
    try:
        while dataset.meta.total_episodes < episodes:
            if attempts >= limit:
                raise RuntimeError(
                    f"the expert failed too often: {attempts} attempts for {recorded} episodes"
                )
            episode_seed = int(state["next_seed"])
            state["next_seed"] = episode_seed + 1
            attempts += 1
            obs, _ = env.reset(seed=episode_seed)
            expert = ScriptedExpert(env)
            instruction = env.task_description
            success = False
            for _ in range(max_steps):
                action = expert.act()
                dataset.add_frame(_frame(obs, action, instruction))
                obs, _, terminated, truncated, info = env.step(action)
                if terminated or truncated:
                    success = bool(info["is_success"])
                    break
            for _ in range(after_success_steps if success else 0):
                action = expert.act()
                dataset.add_frame(_frame(obs, action, instruction))
                obs, *_ = env.step(action)
            if not success:
                dataset.clear_episode_buffer()
                continue
            dataset.save_episode(parallel_encoding=False)  # no fork() of this threaded process
            state["seeds"].append(episode_seed)
            sidecar.parent.mkdir(parents=True, exist_ok=True)
            sidecar.write_text(json.dumps(state, indent=1))
            recorded += 1
            bar.update(1)
    finally:
        bar.close()
        if dataset.has_pending_frames():
            dataset.clear_episode_buffer()
        dataset.finalize()
        env.close()
    if push_to_hub:
        dataset.push_to_hub(private=private, tags=["lerobot-ats", "rm65b", task])
    return RecordSummary(
        repo_id=repo_id,
        root=str(root),
        task=task,
        episodes=dataset.meta.total_episodes,
        recorded=recorded,
        attempts=attempts,
        frames=dataset.meta.total_frames,
        seconds=round(time.perf_counter() - start, 3),
    )
