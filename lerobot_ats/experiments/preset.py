"""The experiment's sizes: tasks, demonstrations, training budget, trials."""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace


@dataclass(frozen=True)
class ExperimentPreset:
    """One run of the task-execution experiment.

    Tasks are learned one after another in ``tasks`` order. Every strategy gets
    ``steps_per_task`` optimisation steps of ``batch_size`` frames per task it learns
    (``mix``, trained from scratch on all tasks so far, gets that many times the number of
    tasks). Each policy is scored on ``trials`` episodes per task of ``episode_length``
    control steps, seeds ``eval_seed``, ``eval_seed + 1``, ... (the same for every strategy).
    """

    name: str
    tasks: tuple[str, ...]
    demos_per_task: int
    steps_per_task: int
    batch_size: int
    trials: int
    episode_length: int
    eval_seed: int = 1000
    record_seed: int = 0

    def __post_init__(self):
        if len(self.tasks) < 2:
            raise ValueError("the experiment needs at least two tasks")
        if len(set(self.tasks)) != len(self.tasks):
            raise ValueError(f"tasks must be distinct, got {self.tasks}")
        for field_name in ("demos_per_task", "steps_per_task", "batch_size", "trials", "episode_length"):
            if getattr(self, field_name) < 1:
                raise ValueError(f"{field_name} must be at least 1, got {getattr(self, field_name)}")
        # recording tries at most 3 * episodes + 10 seeds per task, from record_seed on
        if self.eval_seed < self.record_seed + 3 * self.demos_per_task + 10:
            raise ValueError("eval_seed must lie beyond the seeds the demonstrations can use")

    def with_overrides(self, **overrides) -> ExperimentPreset:
        """A copy with some sizes changed (``None`` values are ignored)."""
        return replace(self, **{k: v for k, v in overrides.items() if v is not None})

    def to_dict(self) -> dict:
        return asdict(self)


PRESETS: dict[str, ExperimentPreset] = {
    # The main job on a 2-core CPU in well under 30 minutes: two tasks, every strategy.
    "demo": ExperimentPreset(
        name="demo",
        tasks=("pick_banana", "pick_corn"),
        demos_per_task=100,
        steps_per_task=1500,
        batch_size=32,
        trials=10,
        episode_length=500,
    ),
    # The paper's protocol (section 4.3): 20 demonstrations per task, 20 trials of two minutes.
    "paper": ExperimentPreset(
        name="paper",
        tasks=("pick_banana", "pick_corn"),
        demos_per_task=20,
        steps_per_task=1500,
        batch_size=32,
        trials=20,
        episode_length=1200,
    ),
    # Beyond the paper: four tasks one after another, Table 3 from its first two.
    "continual": ExperimentPreset(
        name="continual",
        tasks=("pick_banana", "pick_corn", "pick_cube", "select_die"),
        demos_per_task=100,
        steps_per_task=1500,
        batch_size=32,
        trials=20,
        episode_length=500,
    ),
}
