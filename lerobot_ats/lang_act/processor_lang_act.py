"""Processors of ``lang_act``: ACT's own, plus the instruction embedding after normalisation."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import torch
from lerobot.configs import FeatureType, PipelineFeatureType, PolicyFeature
from lerobot.policies.act.processor_act import make_act_pre_post_processors
from lerobot.processor import (
    EnvTransition,
    PolicyAction,
    PolicyProcessorPipeline,
    ProcessorStep,
    ProcessorStepRegistry,
    TransitionKey,
)
from lerobot.utils.constants import OBS_ENV_STATE

from lerobot_ats.lang_act.configuration_lang_act import LangACTConfig
from lerobot_ats.router.encoder import DEFAULT_ENCODER, TextEncoder

EMBEDDING_STEP = "lang_act_instruction_embedding"
STANDARDIZER_STEP = "lang_act_env_state_standardizer"


@lru_cache(maxsize=4)
def shared_encoder(name_or_path: str) -> TextEncoder:
    """One frozen encoder per model for the whole process (every expert's pipeline shares it)."""
    return TextEncoder(name_or_path)


def instruction_embedding(encoder: TextEncoder, instructions: list[str]) -> torch.Tensor:
    """Pooled features scaled to unit mean square per entry (an L2-normalised row times sqrt(width))."""
    features = torch.from_numpy(encoder.encode(instructions, progress=False)).to(torch.float32)
    norm = features.norm(dim=1, keepdim=True).clamp_min(1e-12)
    return features / norm * features.shape[1] ** 0.5


@ProcessorStepRegistry.register(STANDARDIZER_STEP)
@dataclass(eq=False)  # holds tensors: compared by identity
class EnvStateStandardizerProcessorStep(ProcessorStep):
    """Standardise ``observation.environment_state`` with its dataset mean and a floored std.

    A coordinate that never varies in the demonstrations (a resting object's height or tilt)
    has a std near zero; plain mean/std normalisation would blow it up the first time it
    varies. ``std_floor`` bounds that. The statistics are this step's own state, so
    fine-tuning on another dataset (which overrides the normaliser's statistics) keeps the
    environment state's scale fixed.
    """

    std_floor: float = 0.05
    mean: torch.Tensor | None = None
    std: torch.Tensor | None = None

    @classmethod
    def from_stats(
        cls, stats: dict[str, dict[str, Any]] | None, std_floor: float
    ) -> EnvStateStandardizerProcessorStep:
        """The step for a dataset's statistics (identity when it has no environment state)."""
        env = (stats or {}).get(OBS_ENV_STATE)
        if env is None:
            return cls(std_floor=std_floor)
        mean = torch.as_tensor(env["mean"], dtype=torch.float32).reshape(-1)
        std = torch.as_tensor(env["std"], dtype=torch.float32).reshape(-1)
        return cls(std_floor=std_floor, mean=mean, std=std)

    def __call__(self, transition: EnvTransition) -> EnvTransition:
        observation = transition.get(TransitionKey.OBSERVATION) or {}
        state = observation.get(OBS_ENV_STATE)
        if state is None or self.mean is None:
            return transition
        mean = self.mean.to(device=state.device, dtype=state.dtype)
        std = self.std.to(device=state.device, dtype=state.dtype).clamp_min(self.std_floor)
        new = dict(transition)
        new[TransitionKey.OBSERVATION] = {**observation, OBS_ENV_STATE: (state - mean) / std}
        return new

    def get_config(self) -> dict[str, Any]:
        return {"std_floor": self.std_floor}

    def state_dict(self) -> dict[str, torch.Tensor]:
        return {} if self.mean is None else {"mean": self.mean, "std": self.std}

    def load_state_dict(self, state: dict[str, torch.Tensor]) -> None:
        self.mean, self.std = state.get("mean"), state.get("std")

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        return features


@ProcessorStepRegistry.register(EMBEDDING_STEP)
@dataclass
class InstructionEmbeddingProcessorStep(ProcessorStep):
    """Append the embedding of each row's instruction (``task``) to ``observation.environment_state``.

    Creates that observation when the data has none. Runs after normalisation: the
    embedding has its own fixed scale.
    """

    encoder: str = DEFAULT_ENCODER
    instruction_dim: int | None = None

    def __call__(self, transition: EnvTransition) -> EnvTransition:
        observation = dict(transition.get(TransitionKey.OBSERVATION) or {})
        complementary = transition.get(TransitionKey.COMPLEMENTARY_DATA) or {}
        task = complementary.get("task")
        if task is None:
            raise ValueError(
                "lang_act needs each frame's instruction as 'task' (LeRobot datasets and lerobot-eval "
                "provide it); got a batch without one"
            )
        instructions = [task] if isinstance(task, str) else [str(t) for t in task]
        embedding = instruction_embedding(shared_encoder(self.encoder), instructions)
        if self.instruction_dim is not None and embedding.shape[1] != self.instruction_dim:
            raise ValueError(
                f"the encoder {self.encoder!r} gives {embedding.shape[1]} features, the policy expects "
                f"{self.instruction_dim}"
            )
        state = observation.get(OBS_ENV_STATE)
        if state is not None:
            if state.shape[0] != embedding.shape[0]:
                raise ValueError(f"{state.shape[0]} environment states but {embedding.shape[0]} instructions")
            embedding = embedding.to(device=state.device, dtype=state.dtype)
            observation[OBS_ENV_STATE] = torch.cat([state, embedding], dim=-1)
        else:
            reference = next((v for v in observation.values() if isinstance(v, torch.Tensor)), None)
            device = reference.device if reference is not None else "cpu"
            observation[OBS_ENV_STATE] = embedding.to(device)
        new = dict(transition)
        new[TransitionKey.OBSERVATION] = observation
        return new

    def get_config(self) -> dict[str, Any]:
        return {"encoder": self.encoder, "instruction_dim": self.instruction_dim}

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        if self.instruction_dim is None:
            return features
        observation = dict(features.get(PipelineFeatureType.OBSERVATION, {}))
        base = observation.get(OBS_ENV_STATE)
        width = (base.shape[0] if base is not None else 0) + self.instruction_dim
        observation[OBS_ENV_STATE] = PolicyFeature(type=FeatureType.ENV, shape=(width,))
        return {**features, PipelineFeatureType.OBSERVATION: observation}


def make_lang_act_pre_post_processors(
    config: LangACTConfig,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """ACT's pipelines (rename, batch, device, normalise / unnormalise, cpu), then the environment
    state standardised and the instruction embedding appended to it."""
    preprocessor, postprocessor = make_act_pre_post_processors(config, dataset_stats)
    preprocessor.steps.append(
        EnvStateStandardizerProcessorStep.from_stats(dataset_stats, config.env_state_std_floor)
    )
    preprocessor.steps.append(
        InstructionEmbeddingProcessorStep(
            encoder=config.instruction_encoder, instruction_dim=config.resolve_instruction_dim()
        )
    )
    return preprocessor, postprocessor
