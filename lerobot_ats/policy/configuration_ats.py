"""Configuration of the ATS meta-policy: a task library behind the analytic router."""

from __future__ import annotations

import copy
import json
import tempfile
from dataclasses import dataclass
from pathlib import Path

from lerobot.configs import PreTrainedConfig
from lerobot.optim import LRSchedulerConfig, OptimizerConfig

from lerobot_ats.router.encoder import DEFAULT_ENCODER
from lerobot_ats.router.router import DEFAULT_EXPANSION_DIM, DEFAULT_GAMMA, DEFAULT_THRESHOLD

ON_UNKNOWN_ERROR = "error"
ON_UNKNOWN_HOLD = "hold"


def load_policy_config(recipe: str | Path) -> PreTrainedConfig:
    """A LeRobot policy config from a JSON file (a ``config.json`` with a ``type`` key) or a folder."""
    path = Path(recipe)
    if path.is_dir():
        return PreTrainedConfig.from_pretrained(path)
    if not path.is_file():
        raise FileNotFoundError(f"expert recipe not found: {recipe}")
    data = json.loads(path.read_text())
    if "type" not in data:
        raise ValueError(f"expert recipe {recipe} has no 'type' key naming the LeRobot policy type")
    with tempfile.TemporaryDirectory() as folder:
        (Path(folder) / "config.json").write_text(json.dumps(data))
        return PreTrainedConfig.from_pretrained(folder)


@PreTrainedConfig.register_subclass("ats")
@dataclass
class ATSConfig(PreTrainedConfig):
    """The ATS policy: one expert policy per task, chosen per instruction by the analytic router.

    Library:
        library: an existing ATS library (local folder or Hub repo id) that training extends;
            ``None`` starts a new one.
        library_revision: Hub revision of ``library``.

    New tasks (used by ``lerobot-train --policy.type=ats``):
        task_name: the whole dataset is this one task. Without it, each frame's instruction is
            looked up in ``instructions`` to find its task.
        instructions: an instruction file (JSON lines ``{"task", "instruction", "split"}``)
            mapping instructions to task ids; its training instructions of each new task are also
            given to the router. ``None`` uses the shipped instruction dataset.
        expert_recipe: a LeRobot policy config JSON (``{"type": "act", ...}``, e.g. under
            ``policies/``) from which each new task's expert is built fresh.
        expert_type: the LeRobot policy type used with its defaults when there is no recipe.
        expert_pretrained_path: initialise each new expert from this pretrained policy (folder
            or repo id) instead, the paper's "fine-tune the foundation model per task".

    Router (a new library only; an existing library keeps its own):
        encoder, expansion_dim, gamma, threshold, router_seed: see :class:`AnalyticRouter`.
        background_instructions: a file of instructions of no task (``{"instruction", "split"}``
            rows, train split used) that the router learns to score 0, so that it can reject
            unknown instructions even with few tasks; ``None`` uses the shipped set, ``""`` none.

    Inference:
        on_unknown: what to do with an instruction the router rejects: ``"error"`` (raise with
            the best guess and its confidence), ``"hold"`` (keep the robot where it is: the action
            is the current ``observation.state``) or the name of a fallback task.
        max_loaded_experts: keep at most this many experts on the device, least recently used
            leaving first; ``None`` keeps every expert that was used.
    """

    library: str | None = None
    library_revision: str | None = None

    task_name: str | None = None
    instructions: str | None = None
    expert_recipe: str | None = None
    expert_type: str = "act"
    expert_pretrained_path: str | None = None

    encoder: str = DEFAULT_ENCODER
    expansion_dim: int = DEFAULT_EXPANSION_DIM
    gamma: float = DEFAULT_GAMMA
    threshold: float = DEFAULT_THRESHOLD
    router_seed: int = 0
    background_instructions: str | None = None

    on_unknown: str = ON_UNKNOWN_ERROR
    max_loaded_experts: int | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.max_loaded_experts is not None and self.max_loaded_experts < 1:
            raise ValueError(f"max_loaded_experts must be >= 1 or None, got {self.max_loaded_experts}")
        if not self.on_unknown or not self.on_unknown.strip():
            raise ValueError("on_unknown must be 'error', 'hold' or a task name")
        if self.expert_recipe is not None and self.expert_pretrained_path is not None:
            raise ValueError("give expert_recipe or expert_pretrained_path, not both")
        self._expert_config: PreTrainedConfig | None = None

    def expert_config(self) -> PreTrainedConfig:
        """A fresh copy of the config each new expert starts from (recipe, pretrained or defaults)."""
        if self._expert_config is None:
            if self.expert_recipe is not None:
                self._expert_config = load_policy_config(self.expert_recipe)
            elif self.expert_pretrained_path is not None:
                self._expert_config = PreTrainedConfig.from_pretrained(self.expert_pretrained_path)
            else:
                self._expert_config = PreTrainedConfig.get_choice_class(self.expert_type)()
            if self._expert_config.type == "ats":
                raise ValueError("an ATS expert cannot itself be an ATS policy")
        config = copy.deepcopy(self._expert_config)
        config.device = self.device
        return config

    # The dataset loader builds its frame windows from these: they are the experts'.
    @property
    def observation_delta_indices(self) -> list | None:
        return self.expert_config().observation_delta_indices

    @property
    def action_delta_indices(self) -> list | None:
        return self.expert_config().action_delta_indices

    @property
    def reward_delta_indices(self) -> list | None:
        return self.expert_config().reward_delta_indices

    def get_optimizer_preset(self) -> OptimizerConfig:
        return self.expert_config().get_optimizer_preset()

    def get_scheduler_preset(self) -> LRSchedulerConfig | None:
        return self.expert_config().get_scheduler_preset()

    def validate_features(self) -> None:
        """Each expert checks its own features against the library's when it is added or loaded."""
