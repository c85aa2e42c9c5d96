"""Measure the simulated world's figures: env steps per second and recording throughput.

    MUJOCO_GL=egl python -m lerobot_ats.sim.benchmark --out docs/results/sim_benchmark.json

Env steps/s time ``env.step`` alone (physics, scoring and, with pixels, both cameras at the
default 240 x 320), driven by the scripted expert's actions; recording throughput times
``record`` end to end (expert, rendering, PNG writing, video encoding, parquet) per kept episode.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

from lerobot_ats.sim.env import DEFAULT_HEIGHT, DEFAULT_WIDTH
from lerobot_ats.sim.expert import ScriptedExpert
from lerobot_ats.sim.tasks import TASKS


def env_steps_per_second(
    task: str,
    steps: int,
    obs_type: str = "pixels_agent_pos",
    height: int = DEFAULT_HEIGHT,
    width: int = DEFAULT_WIDTH,
) -> float:
    env = TASKS[task](obs_type=obs_type, observation_height=height, observation_width=width)
    env.reset(seed=0)
    expert = ScriptedExpert(env)
    env.step(expert.act())  # first frame creates the GL context: not timed
    elapsed = 0.0
    seed = 0
    for _ in range(steps):
        action = expert.act()
        start = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(action)
        elapsed += time.perf_counter() - start
        if terminated or truncated:
            seed += 1
            env.reset(seed=seed)
            expert = ScriptedExpert(env)
    env.close()
    return steps / elapsed


def recording_episodes_per_minute(task: str, episodes: int) -> dict:
    from lerobot_ats.sim.record import record

    with tempfile.TemporaryDirectory() as tmp:
        summary = record(task, episodes, "local/benchmark", Path(tmp) / "ds", progress=False)
    return {
        "episodes": summary.episodes,
        "frames": summary.frames,
        "seconds": summary.seconds,
        "episodes_per_minute": round(60.0 * summary.episodes / summary.seconds, 2),
        "frames_per_second": round(summary.frames / summary.seconds, 1),
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="pick_banana", choices=sorted(TASKS))
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--episodes", type=int, default=5, help="episodes to record for the throughput")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    report = {
        "task": args.task,
        "image_size": [DEFAULT_HEIGHT, DEFAULT_WIDTH],
        "env_steps_per_second_pixels": round(env_steps_per_second(args.task, args.steps), 1),
        "env_steps_per_second_state": round(env_steps_per_second(args.task, args.steps, "state"), 1),
        "recording": recording_episodes_per_minute(args.task, args.episodes),
        "machine": {
            "cpus": os.cpu_count(),
            "processor": platform.processor() or platform.machine(),
            "mujoco_gl": os.environ.get("MUJOCO_GL", ""),
        },
    }
    text = json.dumps(report, indent=2)
    print(text)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")
    return report


if __name__ == "__main__":
    main()
