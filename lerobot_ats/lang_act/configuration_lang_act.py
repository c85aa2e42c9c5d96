"""Configuration of ``lang_act``: ACT plus an instruction embedding in its environment-state token."""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs import FeatureType, PolicyFeature
from lerobot.configs.policies import PreTrainedConfig
from lerobot.policies.act.configuration_act import ACTConfig

from lerobot_ats.router.encoder import DEFAULT_ENCODER


def encoder_width(name_or_path: str) -> int:
    """Width of a transformers text encoder's token features, read from its config alone."""
    from transformers import AutoConfig

    from lerobot_ats.router.encoder import feature_width, resolve_encoder_path

    return feature_width(AutoConfig.from_pretrained(resolve_encoder_path(name_or_path)))


@PreTrainedConfig.register_subclass("lang_act")
@dataclass
class LangACTConfig(ACTConfig):
    """ACT whose environment-state input also carries the instruction's embedding.

    Args:
        instruction_encoder: transformers model id or folder of the frozen text encoder
            (mean-pooled token features, as the router's).
        instruction_dim: width of its features; read from the encoder's config when left out.
        env_state_std_floor: the environment state is standardised by its dataset statistics
            in the processor, its std floored at this (see ``EnvStateStandardizerProcessorStep``);
            ACT's own normaliser leaves it alone.

    The dataset's features stay as they are in ``input_features``; only the
    ``env_state_feature`` ACT builds its input projection from is widened (or created, for
    a dataset without environment state) by ``instruction_dim``.
    """

    instruction_encoder: str = DEFAULT_ENCODER
    instruction_dim: int | None = None
    env_state_std_floor: float = 0.05

    def __post_init__(self):
        super().__post_init__()
        if "ENV" in self.normalization_mapping:
            raise ValueError(
                "lang_act standardises the environment state in its own processor step; leave 'ENV' out "
                "of normalization_mapping (it would be normalised twice)"
            )
        if self.env_state_std_floor <= 0:
            raise ValueError(f"env_state_std_floor must be positive, got {self.env_state_std_floor}")

    def resolve_instruction_dim(self) -> int:
        """``instruction_dim``, read from the encoder's config the first time."""
        if self.instruction_dim is None:
            self.instruction_dim = encoder_width(self.instruction_encoder)
        if self.instruction_dim < 1:
            raise ValueError(f"instruction_dim must be positive, got {self.instruction_dim}")
        return self.instruction_dim

    def validate_features(self) -> None:
        self.resolve_instruction_dim()
        super().validate_features()

    @property
    def dataset_env_state_feature(self) -> PolicyFeature | None:
        """The environment state as the dataset has it (without the instruction)."""
        for feature in (self.input_features or {}).values():
            if feature.type is FeatureType.ENV:
                return feature
        return None

    @property
    def env_state_feature(self) -> PolicyFeature | None:
        if self.instruction_dim is None:
            return self.dataset_env_state_feature
        base = self.dataset_env_state_feature
        width = (base.shape[0] if base is not None else 0) + self.instruction_dim
        return PolicyFeature(type=FeatureType.ENV, shape=(width,))
