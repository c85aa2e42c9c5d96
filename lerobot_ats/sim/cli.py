"""``lerobot-ats sim check | sim render`` and ``lerobot-ats record``: the simulated world's commands.

``add_sim_commands(subparsers)`` adds them to the ``lerobot-ats`` argparse CLI; each sub-command sets
``func`` to a handler that takes the parsed ``argparse.Namespace``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path


def _task_names() -> list[str]:
    from lerobot_ats.sim.tasks import TASKS

    return sorted(TASKS)


def _sim_check(args: argparse.Namespace) -> dict:
    from lerobot_ats.sim.expert import run_expert_episode
    from lerobot_ats.sim.tasks import TASKS

    if args.episodes < 1:
        raise ValueError("--episodes must be at least 1")
    env = TASKS[args.task](obs_type="state", episode_length=args.max_steps)
    start = time.perf_counter()
    results = [run_expert_episode(env, seed) for seed in range(args.seed, args.seed + args.episodes)]
    env.close()
    report = {
        "task": args.task,
        "episodes": args.episodes,
        "success_rate": round(sum(r["is_success"] for r in results) / args.episodes, 4),
        "mean_score": round(sum(r["score"] for r in results) / args.episodes, 3),
        "mean_steps": round(sum(r["steps"] for r in results) / args.episodes, 2),
        "seconds": round(time.perf_counter() - start, 2),
    }
    print(json.dumps(report))
    return report


def _sim_render(args: argparse.Namespace) -> dict:
    from PIL import Image

    from lerobot_ats.sim.env import CAMERAS
    from lerobot_ats.sim.expert import ScriptedExpert
    from lerobot_ats.sim.tasks import TASKS

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    env = TASKS[args.task](observation_height=args.height, observation_width=args.width)
    obs, _ = env.reset(seed=args.seed)
    expert = ScriptedExpert(env)
    for _ in range(args.steps):
        obs, _, terminated, truncated, _ = env.step(expert.act())
        if terminated or truncated:
            break
    paths = {}
    for cam in CAMERAS:
        path = out / f"{args.task}_{cam}.png"
        Image.fromarray(obs["pixels"][cam]).save(path)
        paths[cam] = str(path)
    env.close()
    report = {"task": args.task, "seed": args.seed, "steps": args.steps, "images": paths}
    print(json.dumps(report))
    return report


def _record(args: argparse.Namespace) -> dict:
    from lerobot_ats.sim.record import record

    summary = record(
        args.task,
        args.episodes,
        args.repo_id,
        args.root,
        push_to_hub=args.push_to_hub,
        private=args.private,
        seed=args.seed,
        observation_height=args.height,
        observation_width=args.width,
        obs_type=args.obs_type,
        max_steps=args.max_steps,
        progress=not args.no_progress,
    ).to_dict()
    print(json.dumps(summary))
    return summary


def add_sim_commands(subparsers: argparse._SubParsersAction) -> None:
    """Add ``sim`` (``check``, ``render``) and ``record`` to the ``lerobot-ats`` CLI."""
    from lerobot_ats.sim.env import DEFAULT_HEIGHT, DEFAULT_WIDTH, OBS_TYPES
    from lerobot_ats.sim.record import DEFAULT_MAX_STEPS

    tasks = _task_names()
    sim = subparsers.add_parser("sim", help="the simulated RM65-B tabletop (MuJoCo)")
    sim_sub = sim.add_subparsers(dest="sim_command", required=True)

    check = sim_sub.add_parser(
        "check", help="run the scripted expert from randomised starts; print JSON success rate and mean score"
    )
    check.add_argument("--task", required=True, choices=tasks)
    check.add_argument("--episodes", type=int, default=100)
    check.add_argument("--seed", type=int, default=0, help="first episode seed; episode i uses seed + i")
    check.add_argument(
        "--max-steps", type=int, default=None, help="episode limit in control steps (default: two minutes)"
    )
    check.set_defaults(func=_sim_check)

    render = sim_sub.add_parser(
        "render", help="save both cameras' views (PNG): the episode start, or after --steps expert steps"
    )
    render.add_argument("--task", required=True, choices=tasks)
    render.add_argument(
        "--out", required=True, type=Path, help="directory for TASK_wrist.png, TASK_exterior.png"
    )
    render.add_argument("--seed", type=int, default=0)
    render.add_argument("--steps", type=int, default=0, help="run the scripted expert this many steps first")
    render.add_argument("--height", type=int, default=DEFAULT_HEIGHT)
    render.add_argument("--width", type=int, default=DEFAULT_WIDTH)
    render.set_defaults(func=_sim_render)

    rec = subparsers.add_parser(
        "record", help="record the scripted expert into a LeRobot v3 dataset (successful episodes only)"
    )
    rec.add_argument("--task", required=True, choices=tasks)
    rec.add_argument("--episodes", type=int, required=True, help="episodes the dataset should hold")
    rec.add_argument("--repo-id", required=True, help="dataset name, e.g. user/rm65b_pick_banana")
    rec.add_argument(
        "--root", type=Path, default=None, help="dataset directory (default: $HF_LEROBOT_HOME/REPO_ID)"
    )
    rec.add_argument("--push-to-hub", action="store_true", help="upload the dataset when done")
    rec.add_argument("--private", action="store_true", help="with --push-to-hub: a private repository")
    rec.add_argument("--seed", type=int, default=0, help="first episode seed (a resumed recording goes on)")
    rec.add_argument("--height", type=int, default=DEFAULT_HEIGHT)
    rec.add_argument("--width", type=int, default=DEFAULT_WIDTH)
    rec.add_argument(
        "--obs-type",
        default="pixels_agent_pos",
        choices=OBS_TYPES,
        help="what each frame observes, as --env.obs_type: both cameras, or the objects' poses (no video)",
    )
    rec.add_argument(
        "--max-steps", type=int, default=DEFAULT_MAX_STEPS, help="drop episodes longer than this"
    )
    rec.add_argument("--no-progress", action="store_true", help="no progress bar")
    rec.set_defaults(func=_record)
