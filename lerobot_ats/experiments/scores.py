"""Scores from ``lerobot-eval`` outputs, and the continual-learning summaries built on them.

The RM65-B envs' rewards are the staged score's increments, so an episode's rewards up to its
done step sum to its final score (Table 1 of the paper). The scores are read from the rollouts
``lerobot-eval --eval.recording=true`` records, cut at each episode's done step.
``eval_info.json``'s own sums keep one step past done (``done_index + 1``), which, with a vector
env that resets a finished sub-env in the same step, belongs to the next episode; they serve as a
cross-check of the success flags only.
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
        """Sample standard deviation (n - 1) of the episode scores; 0 for a single episode."""
        if self.trials < 2:
            return 0.0
        mean = self.mean
        return math.sqrt(sum((s - mean) ** 2 for s in self.scores) / (self.trials - 1))

    @property
    def success_rate(self) -> float:
        return sum(self.successes) / self.trials

    @property
    def wrong_object_rate(self) -> float:
        """Share of episodes that lifted an object of no target (their score carries the penalty)."""
        penalised = [min(abs(s - clean) for clean in CLEAN_SCORES) > 1e-3 for s in self.scores]
        return sum(penalised) / self.trials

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


def read_recorded_scores(eval_dir: str | Path, task: str) -> TaskScores:
    """Each recorded episode of ``task``'s rollouts: rewards summed up to its done step, and success.

    Episodes come in env order (``env_0``, ``env_1``, ...), which is the trial order of a
    single-batch evaluation.
    """
    import numpy as np
    import pandas as pd

    env_dirs = sorted(
        Path(eval_dir, "recordings").glob(f"{task}_*/env_*"),
        key=lambda p: (p.parent.name, int(p.name.rsplit("_", 1)[1])),
    )
    if not env_dirs:
        raise FileNotFoundError(f"no recorded rollouts of {task!r} under {eval_dir}")
    scores, successes = [], []
    for env_dir in env_dirs:
        frames = pd.concat([pd.read_parquet(f) for f in sorted(env_dir.glob("data/**/*.parquet"))])
        for _, episode in frames.groupby("episode_index", sort=True):
            done = episode["next.done"].to_numpy()
            end = int(np.argmax(done)) if done.any() else len(done) - 1
            scores.append(float(episode["next.reward"].to_numpy()[: end + 1].sum()))
            successes.append(bool(episode["next.success"].to_numpy()[end]))
    return TaskScores(tuple(scores), tuple(successes))


def read_eval_scores(eval_dir: str | Path, tasks: list[str]) -> dict[str, TaskScores]:
    """Per-task scores of one ``lerobot-eval`` run from its recordings, checked against ``eval_info.json``."""
    info = read_eval_info(Path(eval_dir) / "eval_info.json")
    out = {}
    for task in tasks:
        recorded = read_recorded_scores(eval_dir, task)
        if recorded.successes != info[task].successes:
            raise ValueError(f"{eval_dir}: the recorded rollouts of {task!r} disagree with eval_info.json")
        out[task] = recorded
    return out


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
