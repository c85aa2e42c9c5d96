"""``lerobot-eval --policy.path=<ATS library> --env.type=rm65b``, end to end in a subprocess."""

import json
import os
import subprocess
import sys
from pathlib import Path

import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from test_ats_policy import RECIPE

from lerobot_ats.policy import ATSConfig, ATSPolicy
from lerobot_ats.policy.configuration_ats import load_policy_config
from lerobot_ats.policy.experts import create_expert
from lerobot_ats.sim.env_config import ACTION_DIM, ENV_STATE_DIM, STATE_DIM
from lerobot_ats.sim.tasks import TASKS

BIN = Path(sys.executable).parent


def _library(directory: Path) -> Path:
    """Two tiny ACT experts for the state-only rm65b observation, behind a router."""
    inputs = {
        "observation.state": PolicyFeature(FeatureType.STATE, (STATE_DIM,)),
        "observation.environment_state": PolicyFeature(FeatureType.ENV, (ENV_STATE_DIM,)),
    }
    outputs = {"action": PolicyFeature(FeatureType.ACTION, (ACTION_DIM,))}
    config = ATSConfig(device="cpu", expansion_dim=256)
    config.input_features, config.output_features = inputs, outputs
    policy = ATSPolicy(config)
    for task in ("pick_banana", "pick_corn"):
        expert_config = load_policy_config(RECIPE)
        expert_config.input_features, expert_config.output_features = dict(inputs), dict(outputs)
        stats = {
            k: {"mean": torch.zeros(f.shape), "std": torch.ones(f.shape)}
            for k, f in {**inputs, **outputs}.items()
        }
        instructions = [TASKS[task].canonical_instruction, f"please {task.replace('_', ' ')}"]
        policy.add_expert(create_expert(task, expert_config, stats), instructions)
    policy.save_pretrained(directory)
    return directory


def test_lerobot_eval_runs_an_ats_library_on_a_multi_task_rm65b_suite(tmp_path):
    library = _library(tmp_path / "library")
    env = os.environ | {"HF_HUB_OFFLINE": "1", "TRANSFORMERS_OFFLINE": "1", "MUJOCO_GL": "egl"}
    result = subprocess.run(
        [
            str(BIN / "lerobot-eval"),
            f"--policy.path={library}",
            "--policy.device=cpu",
            "--env.type=rm65b",
            "--env.task=pick_banana,pick_corn",
            "--env.obs_type=state",
            "--env.episode_length=4",
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            f"--output_dir={tmp_path / 'eval'}",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-4000:]
    info = json.loads((tmp_path / "eval" / "eval_info.json").read_text())
    text = json.dumps(info)
    assert "pick_banana" in text and "pick_corn" in text
    assert info["overall"]["n_episodes"] == 2
