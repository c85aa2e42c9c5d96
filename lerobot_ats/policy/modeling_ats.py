"""The ATS meta-policy: route each instruction to its task's expert, learn new tasks without replay."""

from __future__ import annotations

import logging
import re
from collections import defaultdict
from pathlib import Path
from typing import Any

import torch
from huggingface_hub import ModelCard
from lerobot.configs import PreTrainedConfig
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.constants import ACTION, OBS_STATE
from torch import Tensor, nn

from lerobot_ats.hub import resolve_folder
from lerobot_ats.instructions import (
    DEFAULT_INSTRUCTIONS,
    DEFAULT_UNKNOWN_INSTRUCTIONS,
    load_unknown_instructions,
)
from lerobot_ats.policy.configuration_ats import ON_UNKNOWN_ERROR, ON_UNKNOWN_HOLD, ATSConfig
from lerobot_ats.policy.experts import Expert, ExpertCache, check_features, create_expert, load_expert
from lerobot_ats.policy.library import TaskLibrary
from lerobot_ats.policy.model_card import library_model_card
from lerobot_ats.policy.processor_ats import make_ats_pre_post_processors
from lerobot_ats.policy.task_data import (
    episodes_by_task,
    map_instructions_to_tasks,
    task_stats,
    training_instructions,
)
from lerobot_ats.router import AnalyticRouter

logger = logging.getLogger(__name__)

_HOLD = object()  # routing result: keep the robot where it is


class UnknownInstructionError(ValueError):
    """The router rejected an instruction and ``on_unknown`` is ``"error"``."""


def select_rows(batch: dict[str, Any], rows: list[int], batch_size: int) -> dict[str, Any]:
    """The sub-batch of the given rows: tensors and lists of the batch's length are indexed.

    All rows in order is the batch itself (no copy: the common case of one task per batch).
    """
    if rows == list(range(batch_size)):
        return batch
    index = torch.as_tensor(rows, dtype=torch.long)
    sub = {}
    for key, value in batch.items():
        if isinstance(value, Tensor) and value.ndim > 0 and value.shape[0] == batch_size:
            sub[key] = value[index.to(value.device)]
        elif isinstance(value, (list, tuple)) and len(value) == batch_size:
            sub[key] = [value[i] for i in rows]
        else:
            sub[key] = value
    return sub


def _module_key(task: str) -> str:
    return re.sub(r"\W", "_", task)


class ATSPolicy(PreTrainedPolicy):
    """A library of task-specific LeRobot policies behind the analytic router (ATS).

    At inference, each distinct instruction of ``batch["task"]`` is routed once per episode;
    environments are grouped by expert and each group goes through its expert's own
    processors and policy; actions come back in environment order.

    Built with a dataset (``lerobot-train --policy.type=ats``), it adds the dataset's new
    tasks to the library: a fresh expert each, normalised by its own task's statistics,
    and one analytic router update. Only those new experts are modules of the policy, so
    only they train; the experts already in the library stay on disk, untouched.
    """

    config_class = ATSConfig
    name = "ats"

    def __init__(
        self,
        config: ATSConfig,
        dataset_meta=None,
        library: TaskLibrary | None = None,
        **kwargs,
    ):
        super().__init__(config)
        self.config: ATSConfig = config
        self.library = library if library is not None else self._open_library(config)
        self.new_experts = nn.ModuleDict()
        self._trained: dict[str, Expert] = {}
        self._task_of_instruction: dict[str, str] = {}
        self._experts = ExpertCache(self._load_library_expert, config.max_loaded_experts)
        self._routes: dict[str, Any] = {}
        self._queue_rows: dict[str, list[int]] = {}  # the rows each expert's action queue was filled for
        for task in self.library.task_names:
            if self.library.tasks[task].source.repo_id is None:
                self._check_expert(task, PreTrainedConfig.from_pretrained(self.library.expert_dir(task)))
        if dataset_meta is not None:
            self._add_tasks_from_dataset(dataset_meta)
        fallback = config.on_unknown
        if fallback not in (ON_UNKNOWN_ERROR, ON_UNKNOWN_HOLD) and fallback not in self.library.tasks:
            raise ValueError(
                f"on_unknown={fallback!r} is neither 'error', 'hold' nor a task of the library "
                f"{self.library.task_names}"
            )

    # ------------------------------------------------------------ the library

    @staticmethod
    def _open_library(config: ATSConfig) -> TaskLibrary:
        if config.library is not None:
            return TaskLibrary.load(config.library, config.library_revision)
        router = AnalyticRouter.create(
            config.encoder,
            expansion_dim=config.expansion_dim,
            seed=config.router_seed,
            gamma=config.gamma,
            threshold=config.threshold,
        )
        if config.background_instructions != "":
            path = config.background_instructions or DEFAULT_UNKNOWN_INSTRUCTIONS
            router.add_background(load_unknown_instructions(path, "train"))
        return TaskLibrary(router)

    @property
    def router(self) -> AnalyticRouter:
        return self.library.router

    def _check_expert(self, task: str, expert_config: PreTrainedConfig) -> None:
        if self.config.input_features or self.config.output_features:
            check_features(
                task, expert_config, self.config.input_features or {}, self.config.output_features or {}
            )

    def _load_library_expert(self, task: str) -> Expert:
        expert = load_expert(task, self.library.expert_dir(task), self.config.device)
        self._check_expert(task, expert.policy.config)
        return expert

    def expert(self, task: str) -> Expert:
        """The expert of a task, loaded on first use (see ``max_loaded_experts``)."""
        if task in self._trained:
            return self._trained[task]
        if task not in self.library.tasks:
            raise KeyError(f"unknown task {task!r}; the library has {self.library.task_names}")
        return self._experts.get(task)

    @property
    def expert_load_seconds(self) -> dict[str, float]:
        """How long each expert loaded so far took to load."""
        return dict(self._experts.load_seconds)

    def loaded_experts(self) -> list[str]:
        return list(self._trained) + self._experts.loaded()

    # ------------------------------------------------------------ learning new tasks

    def _add_tasks_from_dataset(self, meta) -> None:
        config = self.config
        instructions = [str(t) for t in meta.tasks.index]
        mapping = map_instructions_to_tasks(instructions, config.task_name, config.instructions)
        instruction_file = config.instructions
        if config.task_name is None and instruction_file is None:
            instruction_file = DEFAULT_INSTRUCTIONS
        for task, episodes in episodes_by_task(meta, mapping).items():
            if task in self.library.tasks:
                logger.warning(
                    "task %r is already in the library: its expert stays frozen and its %d episodes are not "
                    "used for training",
                    task,
                    len(episodes),
                )
                continue
            expert_config = config.expert_config()
            expert_config.input_features = dict(config.input_features)
            expert_config.output_features = dict(config.output_features)
            expert = create_expert(
                task, expert_config, task_stats(meta, episodes), config.expert_pretrained_path
            )
            texts = [t for t in instructions if mapping[t] == task]
            if instruction_file is not None:
                texts += training_instructions(task, instruction_file)
            texts = list(dict.fromkeys(texts))
            self.add_expert(expert, texts)
            logger.info("new task %r: %d episodes, %d router instructions", task, len(episodes), len(texts))
        self._task_of_instruction = mapping
        if not self._trained:
            logger.warning("the dataset brings no new task: nothing will be trained")

    def add_expert(self, expert: Expert, instructions: list[str]) -> None:
        """Add a task whose expert is in memory (trained here); the router learns its instructions.

        The expert becomes a module of this policy, so it is trained by ``lerobot-train``
        and written to disk by :meth:`save_pretrained`.
        """
        self._check_expert(expert.task, expert.policy.config)
        self.library.add_task(expert.task, instructions, None, expert.policy_type, expert.parameter_count())
        self._trained[expert.task] = expert
        self.new_experts[_module_key(expert.task)] = expert.policy

    def get_optim_params(self) -> list[dict]:
        """Parameter groups of the experts trained in this run only (the library's stay frozen)."""
        groups = []
        for expert in self._trained.values():
            params = expert.policy.get_optim_params()
            if isinstance(params, dict):
                params = [params]
            params = list(params)
            if params and isinstance(params[0], dict):
                groups += [g for g in params if list(g["params"])]
            else:
                groups.append({"params": params})
        return groups

    def forward(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict]:
        """Training loss: each frame goes to its task's new expert; the loss is the frame-weighted mean."""
        if not self._trained:
            raise RuntimeError("this ATS policy has no new expert to train (the dataset brought no new task)")
        instructions = batch["task"]
        rows: dict[str, list[int]] = defaultdict(list)
        for i, text in enumerate(instructions):
            task = self._task_of_instruction.get(text)
            if task in self._trained:
                rows[task].append(i)
        info: dict[str, float] = {}
        total, count = None, 0
        for task, index in rows.items():
            expert = self._trained[task]
            sub = expert.preprocessor(select_rows(batch, index, len(instructions)))
            loss, _ = expert.policy.forward(sub)
            info[f"loss_{task}"] = float(loss.detach())
            total = loss * len(index) if total is None else total + loss * len(index)
            count += len(index)
        if total is None:  # no frame of a new task in this batch
            total = sum(p.sum() * 0.0 for p in self.new_experts.parameters())
            return total, info
        return total / count, info

    # ------------------------------------------------------------ inference

    def reset(self) -> None:
        """Forget the episode's routing decisions and every loaded expert's action queues."""
        self._routes.clear()
        self._queue_rows.clear()
        for task in self.loaded_experts():
            self.expert(task).policy.reset()

    def route(self, instruction: str):
        """The expert task for an instruction (``_HOLD`` to hold still), cached until :meth:`reset`."""
        if instruction in self._routes:
            return self._routes[instruction]
        try:
            decision = self.router.route_one(instruction)
        except ValueError as error:
            raise UnknownInstructionError(f"cannot route instruction {instruction!r}: {error}") from error
        target = decision.task
        if target is None:
            if self.config.on_unknown == ON_UNKNOWN_ERROR:
                raise UnknownInstructionError(
                    f"the router does not know the instruction {instruction!r}: best guess "
                    f"{decision.best_task!r} with confidence {decision.confidence:.3f}, below the threshold "
                    f"{self.router.threshold}; known tasks: {self.router.tasks}. Set "
                    "--policy.on_unknown=hold (or a fallback task) to act anyway."
                )
            target = _HOLD if self.config.on_unknown == ON_UNKNOWN_HOLD else self.config.on_unknown
            logger.warning(
                "instruction %r rejected (best guess %r, confidence %.3f): %s",
                instruction,
                decision.best_task,
                decision.confidence,
                "holding still" if target is _HOLD else f"falling back to {target!r}",
            )
        self._routes[instruction] = target
        return target

    def _groups(self, instructions: list[str]) -> dict[Any, list[int]]:
        groups: dict[Any, list[int]] = defaultdict(list)
        for i, text in enumerate(instructions):
            groups[self.route(text)].append(i)
        return groups

    def _hold(self, batch: dict[str, Tensor], index: list[int]) -> Tensor:
        state = batch.get(OBS_STATE)
        action_shape = tuple(self.config.output_features[ACTION].shape)
        if state is None or tuple(state.shape[1:]) != action_shape:
            raise ValueError(
                f"on_unknown='hold' needs {OBS_STATE} of the action's shape {action_shape} to hold position"
            )
        return state[torch.as_tensor(index, device=state.device)].detach().to("cpu", torch.float32)

    def _run_groups(self, batch: dict[str, Tensor], call) -> list[tuple[list[int], Tensor]]:
        instructions = list(batch["task"])
        results = []
        for target, index in self._groups(instructions).items():
            if target is _HOLD:
                results.append((index, call(None, None, index)))
                continue
            expert = self.expert(target)
            sub = expert.preprocessor(select_rows(batch, index, len(instructions)))
            results.append((index, call(expert, sub, index)))
        return results

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        """One action per environment, each from its instruction's expert (unnormalised, on the CPU).

        An expert's queued actions belong to the rows it planned them for. When its rows change
        mid-episode (a vectorised env reset to an instruction routed elsewhere), it replans for
        its new rows: its queue is cleared first.
        """

        def act(expert: Expert | None, sub, index):
            if expert is None:
                return self._hold(batch, index)
            planned_for = self._queue_rows.get(expert.task)
            if planned_for is not None and planned_for != index:
                expert.policy.reset()
            self._queue_rows[expert.task] = list(index)
            return expert.postprocessor(expert.policy.select_action(sub, **kwargs)).to("cpu")

        results = self._run_groups(batch, act)
        if len(results) == 1:
            return results[0][1]
        out = torch.empty((len(batch["task"]), *results[0][1].shape[1:]), dtype=results[0][1].dtype)
        for index, actions in results:
            out[torch.as_tensor(index)] = actions.to(out.dtype)
        return out

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        """Action chunks per environment; experts with longer chunks are cut to the shortest."""

        def chunk(expert: Expert | None, sub, index):
            if expert is None:
                return self._hold(batch, index).unsqueeze(1)
            return expert.postprocessor(expert.policy.predict_action_chunk(sub, **kwargs)).to("cpu")

        results = self._run_groups(batch, chunk)
        if len(results) == 1:
            return results[0][1]
        horizon = min(c.shape[1] for _, c in results)
        out = torch.empty((len(batch["task"]), horizon, *results[0][1].shape[2:]), dtype=results[0][1].dtype)
        for index, chunks in results:
            out[torch.as_tensor(index)] = chunks[:, :horizon].to(out.dtype)
        return out

    # ------------------------------------------------------------ saving and loading

    def _save_pretrained(self, save_directory: Path, state_dict: dict[str, Tensor] | None = None) -> None:
        """Write the complete library (config, router, every expert, processors, model card)."""
        del state_dict  # the experts save their own weights

        def write_extra(staging: Path) -> None:
            self.config._save_pretrained(staging)
            preprocessor, postprocessor = make_ats_pre_post_processors(self.config)
            preprocessor.save_pretrained(staging)
            postprocessor.save_pretrained(staging)
            self.model_card().save(str(staging / "README.md"))

        self.library.save(save_directory, write_extra=write_extra, in_memory=self._trained)

    @classmethod
    def from_pretrained(
        cls,
        pretrained_name_or_path: str | Path,
        *,
        config: ATSConfig | None = None,
        revision: str | None = None,
        dataset_meta=None,
        **kwargs,
    ) -> ATSPolicy:
        """Load an ATS library from a local folder or a Hub repo id (experts load lazily)."""
        directory = resolve_folder(pretrained_name_or_path, revision)
        if config is None:
            config = PreTrainedConfig.from_pretrained(directory)
        if not isinstance(config, ATSConfig):
            raise ValueError(f"{pretrained_name_or_path} holds a {config.type!r} policy, not an ATS library")
        library = TaskLibrary.load(directory)
        policy = cls(config, dataset_meta=dataset_meta, library=library)
        policy.to(config.device)
        policy.eval()
        return policy

    def model_card(self) -> ModelCard:
        """A Hub model card: tasks, expert types and sizes, instruction counts, router accuracy."""
        return library_model_card(self.library, self.config)

    def generate_model_card(self, *args, **kwargs) -> ModelCard:
        """The card ``lerobot-train --policy.push_to_hub=true`` uploads: the library's own."""
        return self.model_card()
