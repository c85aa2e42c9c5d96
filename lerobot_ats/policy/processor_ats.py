"""Processors of the ATS policy.

The ATS-level pipelines do no normalization: each expert normalises with its own task's
statistics inside the policy. They only rename, batch and place the data, so that
``lerobot-train`` and ``lerobot-eval`` can drive ATS like any other policy.
"""

from __future__ import annotations

from typing import Any

import torch
from lerobot.processor import (
    AddBatchDimensionProcessorStep,
    DeviceProcessorStep,
    PolicyAction,
    PolicyProcessorPipeline,
    RenameObservationsProcessorStep,
)
from lerobot.processor.factory import make_policy_processor_pipelines

from lerobot_ats.policy.configuration_ats import ATSConfig


def make_ats_pre_post_processors(
    config: ATSConfig,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """Rename -> batch -> device before the policy; back to the CPU after it.

    ``dataset_stats`` is accepted for LeRobot's factory signature and not used: statistics
    belong to the experts.
    """
    del dataset_stats
    return make_policy_processor_pipelines(
        input_steps=[
            RenameObservationsProcessorStep(rename_map={}),
            AddBatchDimensionProcessorStep(),
            DeviceProcessorStep(device=config.device),
        ],
        output_steps=[DeviceProcessorStep(device="cpu")],
    )
