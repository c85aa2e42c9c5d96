"""``lerobot-train --policy.type=ats`` and the ``lerobot-ats library`` commands, run as a user runs them."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from unittest import mock

import pytest
from conftest import write_tiny_dataset
from test_ats_policy import OFFSETS, RECIPE, instructions_of

from lerobot_ats import ATSPolicy
from lerobot_ats.policy import LibraryLockedError, TaskLibrary
from lerobot_ats.policy import library as library_module

BIN = Path(sys.executable).parent
ENV = os.environ | {"HF_HUB_OFFLINE": "1", "TRANSFORMERS_OFFLINE": "1", "WANDB_MODE": "disabled"}


def run(*args, check: bool = True) -> subprocess.CompletedProcess:
    result = subprocess.run([str(a) for a in args], capture_output=True, text=True, env=ENV, timeout=600)
    if check:
        assert result.returncode == 0, result.stderr[-4000:]
    return result


def train_args(dataset: Path, output: Path, *policy_args: str, steps: int = 2) -> list[str]:
    return [
        BIN / "lerobot-train",
        "--dataset.repo_id=local/tiny",
        f"--dataset.root={dataset}",
        f"--output_dir={output}",
        f"--steps={steps}",
        "--batch_size=4",
        f"--save_freq={steps}",
        "--log_freq=1",
        "--num_workers=0",
        "--wandb.enable=false",
        "--policy.device=cpu",
        "--policy.push_to_hub=false",
        *policy_args,
    ]


# a plain `lerobot-train --policy.type=act` expert, small enough for a test
TINY_ACT = [
    "--policy.type=act",
    "--policy.dim_model=32",
    "--policy.n_heads=2",
    "--policy.dim_feedforward=64",
    "--policy.chunk_size=4",
    "--policy.n_action_steps=4",
    "--policy.n_vae_encoder_layers=1",
    "--policy.n_encoder_layers=1",
    "--policy.pretrained_backbone_weights=null",
]


def ats_args(*extra: str) -> list[str]:
    return ["--policy.type=ats", f"--policy.expert_recipe={RECIPE}", "--policy.expansion_dim=256", *extra]


def expert_bytes(library: Path) -> dict[str, bytes]:
    return {
        p.parent.name.rsplit("-", 1)[0]: p.read_bytes() for p in library.glob("experts/*/model.safetensors")
    }


@pytest.fixture(scope="module")
def act_expert(tmp_path_factory) -> Path:
    """A plain ACT policy trained by a plain ``lerobot-train --policy.type=act`` run."""
    base = tmp_path_factory.mktemp("act")
    write_tiny_dataset(base / "data", [("pick up the banana", 5.0), ("grab the banana", 5.0)])
    run(
        *train_args(
            base / "data",
            base / "run",
            *TINY_ACT,
        )
    )
    return base / "run" / "checkpoints" / "last" / "pretrained_model"


@pytest.fixture(scope="module")
def banana_library(act_expert, tmp_path_factory) -> Path:
    """A one-task library made with ``lerobot-ats library add-task`` (copy it before changing it)."""
    library = tmp_path_factory.mktemp("banana") / "lib"
    run(
        sys.executable,
        "-m",
        "lerobot_ats.cli",
        "library",
        "add-task",
        "--library",
        library,
        "--task",
        "pick_banana",
        "--expert",
        act_expert,
    )
    return library


def test_lerobot_train_builds_then_grows_a_library_without_touching_old_experts(tmp_path):
    episodes = [(instructions_of(t)[i], OFFSETS[t]) for t in ("pick_banana", "pick_corn") for i in range(2)]
    write_tiny_dataset(tmp_path / "data1", episodes)
    run(*train_args(tmp_path / "data1", tmp_path / "run1", *ats_args()))
    first = tmp_path / "run1" / "checkpoints" / "last" / "pretrained_model"
    assert json.loads((first / "config.json").read_text())["type"] == "ats"
    assert set(expert_bytes(first)) == {"pick_banana", "pick_corn"}

    # a second run adds a task from a dataset that is that task alone
    write_tiny_dataset(
        tmp_path / "data2", [("put those cans one on top of the other", OFFSETS["stack_cans"])]
    )
    run(
        *train_args(
            tmp_path / "data2",
            tmp_path / "run2",
            *ats_args(f"--policy.library={first}", "--policy.task_name=stack_cans"),
        )
    )
    second = tmp_path / "run2" / "checkpoints" / "last" / "pretrained_model"
    old, new = expert_bytes(first), expert_bytes(second)
    assert set(new) == {"pick_banana", "pick_corn", "stack_cans"}
    assert all(new[task] == old[task] for task in old)
    grown = ATSPolicy.from_pretrained(second)
    assert grown.router.tasks == ["pick_banana", "pick_corn", "stack_cans"]
    assert "put those cans one on top of the other" in grown.router.task_instructions["stack_cans"]


def test_unknown_dataset_instructions_fail_clearly(tmp_path):
    write_tiny_dataset(tmp_path / "data", [("juggle three oranges", 0.0)])
    result = run(*train_args(tmp_path / "data", tmp_path / "run", *ats_args()), check=False)
    assert result.returncode != 0
    assert "juggle three oranges" in result.stderr and "--policy.task_name" in result.stderr


def test_library_commands_add_info_remove(act_expert, tmp_path):
    library = tmp_path / "lib"
    cli = [sys.executable, "-m", "lerobot_ats.cli", "library"]
    added = json.loads(
        run(*cli, "add-task", "--library", library, "--task", "pick_banana", "--expert", act_expert).stdout
    )
    assert added["tasks"] == ["pick_banana"] and added["instructions"] == 71
    run(
        *cli,
        "add-task",
        "--library",
        library,
        "--task",
        "pick_corn",
        "--expert",
        act_expert,
        "--instruction",
        "corn into the basket",
        "--instruction",
        "grab the corn",
    )
    info = json.loads(run(*cli, "info", "--library", library).stdout)
    assert [t["task"] for t in info["tasks"]] == ["pick_banana", "pick_corn"]
    assert info["tasks"][1]["instructions"] == 2 and info["tasks"][0]["expert_type"] == "act"
    assert info["tasks"][0]["parameters"] > 0 and info["tasks"][0]["size_mb"] > 0
    # the copied expert is byte for byte the trained one
    assert expert_bytes(library)["pick_banana"] == (act_expert / "model.safetensors").read_bytes()

    removed = json.loads(run(*cli, "remove-task", "--library", library, "--task", "pick_corn").stdout)
    assert removed["tasks"] == ["pick_banana"]
    assert set(expert_bytes(library)) == {"pick_banana"}
    assert len(list(library.glob("router-*"))) == 1
    policy = ATSPolicy.from_pretrained(library)
    assert (
        policy.router.tasks == ["pick_banana"]
        and policy.router.route_one("grab the corn").best_task == "pick_banana"
    )


def test_adding_an_expert_with_other_features_names_the_expert_and_feature(banana_library, tmp_path):
    library = banana_library
    cli = [sys.executable, "-m", "lerobot_ats.cli", "library"]
    write_tiny_dataset(tmp_path / "data3", [("pick up the corn", -5.0)], action_dim=3)
    run(
        *train_args(
            tmp_path / "data3",
            tmp_path / "act3",
            *TINY_ACT,
            steps=1,
        )
    )
    other = tmp_path / "act3" / "checkpoints" / "last" / "pretrained_model"
    result = run(
        *cli, "add-task", "--library", library, "--task", "pick_corn", "--expert", other, check=False
    )
    assert result.returncode == 2
    assert "expert 'pick_corn' (act)" in result.stderr and "observation.state" in result.stderr
    assert TaskLibrary.load(library).task_names == ["pick_banana"]


def test_a_crash_mid_write_leaves_the_previous_library_loadable(banana_library, act_expert, tmp_path):
    library = tmp_path / "lib"
    shutil.copytree(banana_library, library)
    policy = ATSPolicy.from_pretrained(library)
    policy.library.add_task(
        "pick_corn", ["grab the corn"], library_module.ExpertSource(path=str(act_expert)), "act", 1
    )
    with (
        mock.patch.object(library_module, "replace_file", side_effect=OSError("disk full")),
        pytest.raises(OSError),
    ):
        policy.save_pretrained(library)
    survivor = ATSPolicy.from_pretrained(library)
    assert survivor.library.task_names == ["pick_banana"]
    assert survivor.router.route_one("put the banana in the basket").task == "pick_banana"
    policy.save_pretrained(library)  # the retry succeeds and clears what the crash left behind
    assert TaskLibrary.load(library).task_names == ["pick_banana", "pick_corn"]
    assert len(list((library / "experts").iterdir())) == 2 and len(list(library.glob("router-*"))) == 1


def test_a_library_being_written_by_another_process_is_refused(banana_library):
    library = banana_library
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import fcntl, sys, time; f = open(sys.argv[1], 'w'); fcntl.flock(f, fcntl.LOCK_EX); "
            "print('locked', flush=True); time.sleep(60)",
            str(library / library_module.LOCK_FILE),
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "locked"
        policy = ATSPolicy.from_pretrained(library)
        with pytest.raises(LibraryLockedError, match="being written by another process"):
            policy.save_pretrained(library)
    finally:
        holder.kill()
        holder.wait()


def test_lerobot_train_push_to_hub_uploads_the_library_with_its_card(tmp_path, monkeypatch):
    from lerobot.scripts import lerobot_train

    episodes = [(instructions_of(t)[i], OFFSETS[t]) for t in ("pick_banana", "pick_corn") for i in range(1)]
    write_tiny_dataset(tmp_path / "data", episodes)
    uploads = []

    def fake_upload(self, *, repo_id, folder_path, **kwargs):
        folder = Path(folder_path)
        uploads.append(
            {
                "repo_id": repo_id,
                "files": sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file()),
                "card": (folder / "README.md").read_text() if (folder / "README.md").exists() else "",
            }
        )
        return mock.Mock(repo_url=mock.Mock(url=f"https://hub/{repo_id}"))

    args = [str(a) for a in train_args(tmp_path / "data", tmp_path / "run", *ats_args())[1:]]
    args = [a for a in args if a != "--policy.push_to_hub=false"]
    args += ["--policy.push_to_hub=true", "--policy.repo_id=me/ats-library"]
    monkeypatch.setattr(sys, "argv", ["lerobot-train", *args])
    for key, value in ENV.items():
        monkeypatch.setenv(key, value)
    with (
        mock.patch("huggingface_hub.HfApi.create_repo", return_value=mock.Mock(repo_id="me/ats-library")),
        mock.patch("huggingface_hub.HfApi.upload_folder", autospec=True, side_effect=fake_upload),
    ):
        lerobot_train.main()
    library_upload = next(u for u in uploads if "library.json" in u["files"])
    assert library_upload["repo_id"] == "me/ats-library"
    assert "train_config.json" in library_upload["files"]
    assert sum(f.endswith("model.safetensors") for f in library_upload["files"]) == 2
    assert "pick_banana" in library_upload["card"] and "ATS task library" in library_upload["card"]
