"""Scores from ``lerobot-eval`` outputs, and the continual-learning summaries built on them.

``eval_info.json`` holds, per task, each episode's summed reward; the RM65-B envs' rewards are
the staged score's increments, so that sum is the episode's final score (Table 1 of the paper).
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path

from lerobot_ats.sim.env import STAGE_POINTS

# The scores an episode can end with when it never lifts a wrong object: 0, 20, 50, 80, 100.
CLEAN_SCORES = frozenset([0.0, *itertools.accumulate(STAGE_POINTS)])


@dataclass(frozen=True)
class TaskScores:
    """One policy's episodes on one task."""

    scores: tuple[float, ...]
    successes: tuple[bool, ...]

    def __post_init__(self):
        if len(self.scores) != len(self.successes) or not self.scores:
            raise ValueError("need one success flag per score, and at least one episode")

    @property
    def trials(self) -> int:
        return len(self.scores)

    @property
    def mean(self) -> float:
        return sum(self.scores) / self.trials

    @property
    def std(self) -> float:
        """Population standard deviation of the episode scores."""
        mean = self.mean
        return math.sqrt(sum((s - mean) ** 2 for s in self.scores) / self.trials)

    @property
    def success_rate(self) -> float:
        return sum(self.successes) / self.trials

    @property
    def wrong_object_rate(self) -> float:
        """Share of episodes that lifted an object of no target (their score carries the penalty)."""
        return sum(s not in CLEAN_SCORES for s in self.scores) / self.trials

    def summary(self) -> dict:
        return {
            "score_mean": round(self.mean, 2),
            "score_std": round(self.std, 2),
            "success_rate": round(self.success_rate, 4),
            "wrong_object_rate": round(self.wrong_object_rate, 4),
            "trials": self.trials,
        }

    def to_dict(self) -> dict:
        return {"scores": list(self.scores), "successes": list(self.successes)}

    @classmethod
    def from_dict(cls, data: dict) -> TaskScores:
        return cls(tuple(float(s) for s in data["scores"]), tuple(bool(s) for s in data["successes"]))


def read_eval_info(path: str | Path) -> dict[str, TaskScores]:
    """Per-task scores from a ``lerobot-eval`` ``eval_info.json`` (its ``per_task`` entries)."""
    info = json.loads(Path(path).read_text())
    out: dict[str, TaskScores] = {}
    for entry in info["per_task"]:
        metrics = entry["metrics"]
        out[str(entry["task_group"])] = TaskScores(
            tuple(float(s) for s in metrics["sum_rewards"]), tuple(bool(s) for s in metrics["successes"])
        )
    return out


def average_after_each_stage(matrix: list[list[float]]) -> list[float]:
    """``matrix[k][j]``: score on task ``j`` after learning ``k + 1`` tasks (``j <= k``); the row means."""
    return [sum(row[: k + 1]) / (k + 1) for k, row in enumerate(matrix)]


def backward_transfer(matrix: list[list[float]]) -> float:
    """LIBERO's negative backward transfer (NBT): how much the old tasks lost, on average.

    NBT_k = mean over later stages tau > k of (c_{k,k} - c_{tau,k}), the drop of task k from when it
    was learned; NBT is the mean of NBT_k over every task but the last. Positive means forgetting.
    """
    stages = len(matrix)
    if stages < 2:
        raise ValueError("backward transfer needs at least two stages")
    per_task = []
    for k in range(stages - 1):
        drops = [matrix[k][k] - matrix[tau][k] for tau in range(k + 1, stages)]
        per_task.append(sum(drops) / len(drops))
    return sum(per_task) / len(per_task)
