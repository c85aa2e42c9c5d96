"""Editing a library outside training: add or remove a task, describe it, push it to the Hub."""

from __future__ import annotations

from pathlib import Path

from lerobot.configs import PreTrainedConfig
from safetensors import safe_open

from lerobot_ats.hub import resolve_folder
from lerobot_ats.instructions import DEFAULT_INSTRUCTIONS
from lerobot_ats.policy.configuration_ats import ATSConfig
from lerobot_ats.policy.experts import check_features
from lerobot_ats.policy.library import LOCK_FILE, MANIFEST_FILE, ExpertSource
from lerobot_ats.policy.modeling_ats import ATSPolicy
from lerobot_ats.policy.task_data import training_instructions


def _parameter_count(expert_dir: Path) -> int:
    with safe_open(str(expert_dir / "model.safetensors"), framework="pt") as weights:
        total = 0
        for key in weights.keys():  # noqa: SIM118 (safe_open is not a mapping)
            count = 1
            for size in weights.get_slice(key).get_shape():
                count *= size
            total += count
        return total


def _instructions_for(task: str, instructions_file: str | Path | None, extra: list[str]) -> list[str]:
    texts = list(extra)
    if instructions_file is not None or not texts:
        texts += training_instructions(task, instructions_file or DEFAULT_INSTRUCTIONS)
    if not texts:
        raise ValueError(
            f"no instruction for task {task!r}: give --instructions FILE with training rows for it, "
            "or --instruction TEXT"
        )
    return list(dict.fromkeys(texts))


def open_or_create(
    library_dir: str | Path, expert_config: PreTrainedConfig, device: str = "cpu"
) -> ATSPolicy:
    """The library at ``library_dir``, or a new empty one whose features are the expert's."""
    if (Path(library_dir) / MANIFEST_FILE).is_file():
        return ATSPolicy.from_pretrained(library_dir)
    config = ATSConfig(device=device)
    config.input_features = dict(expert_config.input_features)
    config.output_features = dict(expert_config.output_features)
    return ATSPolicy(config)


def add_task(
    library_dir: str | Path,
    task: str,
    expert: str,
    revision: str | None = None,
    instructions_file: str | Path | None = None,
    instructions: list[str] | None = None,
) -> dict:
    """Add a task whose expert is a LeRobot policy folder (copied in) or a Hub repo id (referenced).

    The expert's features are checked against the library's; the router learns the task's
    instructions by one RLS update; the library is rewritten atomically.
    """
    local = Path(expert).is_dir()
    expert_dir = Path(expert).resolve() if local else resolve_folder(expert, revision)
    expert_config = PreTrainedConfig.from_pretrained(expert_dir)
    policy = open_or_create(library_dir, expert_config)
    check_features(task, expert_config, policy.config.input_features, policy.config.output_features)
    source = ExpertSource(path=str(expert_dir)) if local else ExpertSource(repo_id=expert, revision=revision)
    texts = _instructions_for(task, instructions_file, instructions or [])
    policy.library.add_task(task, texts, source, expert_config.type, _parameter_count(expert_dir))
    policy.save_pretrained(library_dir)
    return {
        "library": str(library_dir),
        "added": task,
        "instructions": len(texts),
        "tasks": policy.library.task_names,
    }


def remove_task(library_dir: str | Path, task: str) -> dict:
    """Remove a task; the router forgets it exactly and its expert folder is deleted."""
    policy = ATSPolicy.from_pretrained(library_dir)
    policy.library.remove_task(task)
    policy.save_pretrained(library_dir)
    return {"library": str(library_dir), "removed": task, "tasks": policy.library.task_names}


def library_info(library_dir: str | Path) -> dict:
    """Tasks, expert types and sizes, instruction counts, router settings."""
    policy = ATSPolicy.from_pretrained(library_dir)
    library, router = policy.library, policy.router
    tasks = []
    for entry in library.tasks.values():
        row = {
            "task": entry.name,
            "expert_type": entry.policy_type,
            "parameters": entry.parameters,
            "instructions": len(router.task_instructions.get(entry.name, [])),
        }
        if entry.source.repo_id is not None:
            row["expert"] = {"repo_id": entry.source.repo_id, "revision": entry.source.revision}
        else:
            folder = library.expert_dir(entry.name)
            row["expert"] = entry.source.path
            row["size_mb"] = round(sum(f.stat().st_size for f in folder.rglob("*") if f.is_file()) / 2**20, 2)
        tasks.append(row)
    return {
        "library": str(library_dir),
        "tasks": tasks,
        "router": {
            "encoder": router.encoder.name_or_path,
            "expansion_dim": router.expansion.expansion_dim,
            "gamma": router.gamma,
            "threshold": router.threshold,
            "can_learn": router.can_learn,
        },
    }


def push_library(library_dir: str | Path, repo_id: str, private: bool | None = None) -> str:
    """Upload the library with its generated model card; returns the commit URL."""
    policy = ATSPolicy.from_pretrained(library_dir)
    return str(policy.push_to_hub(repo_id, private=private, ignore_patterns=[LOCK_FILE, ".staging-*"]))
