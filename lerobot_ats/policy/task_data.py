"""Which frames of a LeRobot dataset belong to which task, and each task's own statistics."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np
from lerobot.datasets.compute_stats import aggregate_stats
from lerobot.datasets.io_utils import load_nested_dataset
from lerobot.datasets.utils import EPISODES_DIR

from lerobot_ats.instructions import DEFAULT_INSTRUCTIONS, load_instructions

_STATS_PREFIX = "stats/"


def _key(instruction: str) -> str:
    return " ".join(instruction.split()).casefold()


def map_instructions_to_tasks(
    instructions: list[str], task_name: str | None = None, instruction_file: str | Path | None = None
) -> dict[str, str]:
    """The task of every instruction: ``task_name`` for all, or looked up in an instruction file.

    The lookup ignores case and repeated whitespace. An instruction that is not in the file
    raises a ``ValueError`` that lists it, since guessing would train the wrong expert.
    """
    if task_name is not None:
        return dict.fromkeys(instructions, task_name)
    table = load_instructions(instruction_file or DEFAULT_INSTRUCTIONS)
    known = {_key(text): task for text, task in table.split("all")}
    missing = [text for text in instructions if _key(text) not in known]
    if missing:
        raise ValueError(
            f"{len(missing)} dataset instruction(s) are not in {instruction_file or DEFAULT_INSTRUCTIONS}, "
            f"so their task is unknown: {missing[:5]}; pass --policy.task_name=TASK when the whole "
            "dataset is one task, or --policy.instructions=FILE mapping them"
        )
    return {text: known[_key(text)] for text in instructions}


def training_instructions(task: str, instruction_file: str | Path) -> list[str]:
    """A task's training-split instructions from an instruction file (none if the file lacks the task)."""
    table = load_instructions(instruction_file)
    return [text for text, t in table.train if t == task]


def episodes_by_task(meta, instruction_tasks: dict[str, str]) -> dict[str, list[int]]:
    """Episode indices of each task, from the episodes' own instructions."""
    result: dict[str, list[int]] = defaultdict(list)
    for row in meta.episodes:
        tasks = {instruction_tasks[text] for text in row["tasks"]}
        if len(tasks) != 1:
            raise ValueError(f"episode {row['episode_index']} mixes instructions of tasks {sorted(tasks)}")
        result[tasks.pop()].append(int(row["episode_index"]))
    return dict(result)


def task_stats(meta, episode_indices: list[int]) -> dict[str, dict[str, np.ndarray]]:
    """Normalization statistics of the given episodes only, aggregated from LeRobot's per-episode stats."""
    table = load_nested_dataset(Path(meta.root) / EPISODES_DIR)
    wanted = set(episode_indices)
    rows = table.filter(lambda row: row["episode_index"] in wanted, keep_in_memory=True)
    per_episode = []
    for row in rows:
        stats: dict[str, dict[str, np.ndarray]] = defaultdict(dict)
        for column, value in row.items():
            if column.startswith(_STATS_PREFIX) and value is not None:
                feature, name = column[len(_STATS_PREFIX) :].rsplit("/", 1)
                stats[feature][name] = np.asarray(value)
        per_episode.append(dict(stats))
    if not per_episode:
        raise ValueError(f"no episode statistics found for episodes {sorted(wanted)}")
    return aggregate_stats(per_episode)
