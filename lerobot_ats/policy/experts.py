"""Experts: ordinary LeRobot policies with their own processors, one per task of a library."""

from __future__ import annotations

import inspect
import logging
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import torch
from lerobot.configs import PreTrainedConfig
from lerobot.configs.types import PolicyFeature
from lerobot.policies.factory import get_policy_class, make_pre_post_processors
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.processor import PolicyProcessorPipeline

logger = logging.getLogger(__name__)


class FeatureMismatchError(ValueError):
    """An expert's input or output features do not fit the dataset's or environment's."""


@dataclass
class Expert:
    """One task's policy with its own pre/post processors (and normalization statistics)."""

    task: str
    policy: PreTrainedPolicy
    preprocessor: PolicyProcessorPipeline
    postprocessor: PolicyProcessorPipeline

    @property
    def policy_type(self) -> str:
        return self.policy.config.type

    def save(self, directory: str | Path) -> None:
        """Write a standard LeRobot pretrained-policy folder (config, weights, processors)."""
        self.policy.save_pretrained(directory)
        self.preprocessor.save_pretrained(directory)
        self.postprocessor.save_pretrained(directory)

    def parameter_count(self) -> int:
        return sum(p.numel() for p in self.policy.parameters())


def check_features(
    task: str,
    expert_config: PreTrainedConfig,
    input_features: dict[str, PolicyFeature],
    output_features: dict[str, PolicyFeature],
) -> None:
    """Raise :class:`FeatureMismatchError` naming the expert and feature that do not fit."""
    for kind, needed, available in (
        ("input", expert_config.input_features or {}, input_features),
        ("output", expert_config.output_features or {}, output_features),
    ):
        for key, feature in needed.items():
            if key not in available:
                raise FeatureMismatchError(
                    f"expert {task!r} ({expert_config.type}) needs {kind} feature {key!r} "
                    f"{tuple(feature.shape)}, which the dataset/env does not provide "
                    f"(it has {sorted(available)})"
                )
            if tuple(available[key].shape) != tuple(feature.shape):
                raise FeatureMismatchError(
                    f"expert {task!r} ({expert_config.type}): {kind} feature {key!r} has shape "
                    f"{tuple(feature.shape)} in the expert but {tuple(available[key].shape)} "
                    "in the dataset/env"
                )


def load_expert(task: str, directory: str | Path, device: str) -> Expert:
    """Load an expert from a LeRobot pretrained-policy folder onto ``device``."""
    config = PreTrainedConfig.from_pretrained(directory)
    config.device = device
    policy = get_policy_class(config.type).from_pretrained(directory, config=config)
    preprocessor, postprocessor = make_pre_post_processors(
        config,
        pretrained_path=str(directory),
        preprocessor_overrides={"device_processor": {"device": device}},
    )
    return Expert(task, policy, preprocessor, postprocessor)


def create_expert(
    task: str,
    config: PreTrainedConfig,
    stats: dict[str, dict[str, torch.Tensor]],
    pretrained_path: str | None = None,
) -> Expert:
    """A new expert for ``task``: built from ``config`` (or loaded from ``pretrained_path``),
    with processors normalising by ``stats``, the task's own statistics."""
    policy_cls = get_policy_class(config.type)
    if pretrained_path is not None:
        policy = policy_cls.from_pretrained(pretrained_path, config=config)
    else:
        accepts_stats = "dataset_stats" in inspect.signature(policy_cls.__init__).parameters
        policy = policy_cls(config, dataset_stats=stats) if accepts_stats else policy_cls(config)
    policy.to(config.device)
    preprocessor, postprocessor = make_pre_post_processors(config, dataset_stats=stats)
    return Expert(task, policy, preprocessor, postprocessor)


class ExpertCache:
    """Experts loaded on first use, at most ``capacity`` at a time (least recently used leaves first).

    Args:
        loader: builds the expert of a task (from disk or the Hub).
        capacity: maximum number of loaded experts, ``None`` for no limit.
    """

    def __init__(self, loader: Callable[[str], Expert], capacity: int | None = None):
        self.loader = loader
        self.capacity = capacity
        self._experts: OrderedDict[str, Expert] = OrderedDict()
        self.load_seconds: dict[str, float] = {}

    def get(self, task: str) -> Expert:
        if task in self._experts:
            self._experts.move_to_end(task)
            return self._experts[task]
        if self.capacity is not None:
            while len(self._experts) >= self.capacity:
                evicted, _ = self._experts.popitem(last=False)
                logger.info("unloaded expert %r (max_loaded_experts=%d)", evicted, self.capacity)
                if torch.cuda.is_available():
                    torch.cuda.empty_cache()
        start = time.perf_counter()
        expert = self.loader(task)
        self.load_seconds[task] = time.perf_counter() - start
        logger.info("loaded expert %r (%s) in %.2f s", task, expert.policy_type, self.load_seconds[task])
        self._experts[task] = expert
        return expert

    def loaded(self) -> list[str]:
        return list(self._experts)

    def discard(self, task: str) -> None:
        self._experts.pop(task, None)
