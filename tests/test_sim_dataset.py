"""Recording the expert into a LeRobot v3 dataset; ACT trains on it; ``lerobot-eval`` runs on rm65b.

The subprocess tests use LeRobot's own console scripts; ``lerobot-eval`` finds ``--env.type=rm65b``
through LeRobot's plugin discovery (the ``lerobot_policy_ats`` distribution imports ``lerobot_ats``,
which imports ``lerobot_ats.sim``).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from lerobot_ats.instructions import load_instructions
from lerobot_ats.sim.record import SIDECAR, record

TASK = "pick_banana"
REPO_ID = "local/rm65b_pick_banana"
H, W = 48, 64
TINY_ACT = {
    "pretrained_backbone_weights": None,
    "dim_model": 32,
    "n_heads": 2,
    "dim_feedforward": 64,
    "n_encoder_layers": 1,
    "n_decoder_layers": 1,
    "n_vae_encoder_layers": 1,
    "latent_dim": 8,
    "chunk_size": 5,
    "n_action_steps": 5,
}
BIN = Path(sys.executable).parent


@pytest.fixture(scope="module")
def dataset_root(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("rm65b") / "ds"
    summary = record(TASK, 2, REPO_ID, root, observation_height=H, observation_width=W, progress=False)
    assert summary.episodes == 2 and summary.recorded == 2
    return root


def test_dataset_loads_with_features(dataset_root):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset(REPO_ID, root=dataset_root)
    assert ds.num_episodes == 2 and ds.fps == 10 and ds.meta.robot_type == "rm65b"
    features = ds.features
    assert (
        features["observation.state"]["shape"] == (7,) and features["observation.state"]["dtype"] == "float32"
    )
    assert features["action"]["shape"] == (7,)
    for cam in ("wrist", "exterior"):
        assert features[f"observation.images.{cam}"]["dtype"] == "video"
        assert features[f"observation.images.{cam}"]["shape"] == (H, W, 3)
        assert (dataset_root / "videos" / f"observation.images.{cam}").is_dir()
    item = ds[len(ds) - 1]
    assert item["observation.images.wrist"].shape == (3, H, W)
    assert item["observation.state"].shape == (7,) and item["action"].shape == (7,)
    train = {text for text, task in load_instructions().train if task == TASK}
    tasks = set(ds.meta.tasks.index)
    assert tasks <= train and len(tasks) >= 1  # each episode's task: a train-split paraphrase
    # the gripper closes and opens again within each (successful) episode
    grip = np.array([ds[i]["action"][6].item() for i in range(len(ds))])
    assert grip.min() == 0.0 and grip.max() == 1.0


def test_recording_resumes(dataset_root, tmp_path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root = tmp_path / "resumed"
    shutil.copytree(dataset_root, root)
    first = json.loads((root / SIDECAR).read_text())
    summary = record(TASK, 3, REPO_ID, root, observation_height=H, observation_width=W, progress=False)
    assert summary.episodes == 3 and summary.recorded == 1
    state = json.loads((root / SIDECAR).read_text())
    assert state["seeds"][:2] == first["seeds"] and state["seeds"][2] >= first["next_seed"]
    assert LeRobotDataset(REPO_ID, root=root).num_episodes == 3
    with pytest.raises(ValueError, match="differs"):
        record(TASK, 4, REPO_ID, root, observation_height=H + 2, observation_width=W, progress=False)


def test_one_act_training_step(dataset_root):
    from lerobot.datasets.factory import resolve_delta_timestamps
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata
    from lerobot.policies.act.configuration_act import ACTConfig
    from lerobot.policies.factory import make_policy, make_pre_post_processors

    cfg = ACTConfig(device="cpu", push_to_hub=False, **TINY_ACT)
    meta = LeRobotDatasetMetadata(REPO_ID, root=dataset_root)
    ds = LeRobotDataset(REPO_ID, root=dataset_root, delta_timestamps=resolve_delta_timestamps(cfg, meta))
    policy = make_policy(cfg, ds_meta=ds.meta)
    assert set(policy.config.input_features) == {
        "observation.state",
        "observation.images.wrist",
        "observation.images.exterior",
    }
    preprocessor, _ = make_pre_post_processors(cfg, dataset_stats=ds.meta.stats)
    batch = preprocessor(next(iter(torch.utils.data.DataLoader(ds, batch_size=2, shuffle=True))))
    assert batch["action"].shape == (2, 5, 7)
    optimizer = torch.optim.AdamW(policy.parameters(), lr=1e-4)
    policy.train()
    loss, _ = policy.forward(batch)
    loss.backward()
    optimizer.step()
    assert torch.isfinite(loss)


def _run(cmd: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"{cmd[0]} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-6000:]}"
    return proc


def test_lerobot_train_then_lerobot_eval_on_rm65b(dataset_root, tmp_path):
    """``lerobot-train --policy.type=act`` on the recorded data, then ``lerobot-eval --env.type=rm65b``."""
    act_args = [
        f"--policy.{k}={'null' if v is None else v}" for k, v in TINY_ACT.items()
    ]  # ACT's backbone weights set to none: nothing to download
    _run(
        [
            str(BIN / "lerobot-train"),
            f"--dataset.repo_id={REPO_ID}",
            f"--dataset.root={dataset_root}",
            "--policy.type=act",
            *act_args,
            "--policy.device=cpu",
            "--policy.push_to_hub=false",
            "--steps=1",
            "--batch_size=2",
            "--num_workers=0",
            "--save_freq=1",
            "--wandb.enable=false",
            f"--output_dir={tmp_path / 'train'}",
        ],
        tmp_path,
    )
    checkpoint = tmp_path / "train" / "checkpoints" / "last" / "pretrained_model"
    assert (checkpoint / "model.safetensors").is_file()
    _run(
        [
            str(BIN / "lerobot-eval"),
            f"--policy.path={checkpoint}",
            "--policy.device=cpu",
            "--env.type=rm65b",
            f"--env.task={TASK},stack_cans",
            "--env.episode_length=4",
            f"--env.observation_height={H}",
            f"--env.observation_width={W}",
            "--eval.n_episodes=1",
            "--eval.batch_size=1",
            f"--output_dir={tmp_path / 'eval'}",
        ],
        tmp_path,
    )
    info = json.loads((tmp_path / "eval" / "eval_info.json").read_text())
    assert set(info["per_group"]) == {TASK, "stack_cans"}  # per-task figures...
    assert info["overall"]["n_episodes"] == 2  # ...and overall


def test_a_state_recording_holds_the_object_poses_and_the_release(tmp_path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_ats.sim.expert import run_expert_episode
    from lerobot_ats.sim.record import DEFAULT_AFTER_SUCCESS_STEPS, ENV_STATE_NAMES
    from lerobot_ats.sim.tasks import TASKS

    root = tmp_path / "state"
    record(TASK, 1, REPO_ID, root, obs_type="state", progress=False)
    ds = LeRobotDataset(REPO_ID, root=root)
    features = ds.features
    assert features["observation.environment_state"]["shape"] == (45,) == (len(ENV_STATE_NAMES),)
    assert not any(key.startswith("observation.images") for key in features)
    assert not (root / "videos").exists()
    first = ds[0]["observation.environment_state"].numpy()
    env = TASKS[TASK](obs_type="state")
    seed = json.loads((root / SIDECAR).read_text())["seeds"][0]
    obs, _ = env.reset(seed=seed)
    assert np.allclose(first, obs["environment_state"])  # the env's own observation
    # the episode runs to the success step, then DEFAULT_AFTER_SUCCESS_STEPS frames more
    assert len(ds) == run_expert_episode(env, seed)["steps"] + DEFAULT_AFTER_SUCCESS_STEPS
    grip = np.array([ds[i]["action"][6].item() for i in range(len(ds))])
    # after the success step the expert keeps the jaws open: the release is more than one frame
    assert (grip[-DEFAULT_AFTER_SUCCESS_STEPS:] == 1.0).all()
