"""The ATS meta-policy with real, tiny LeRobot ACT experts trained on real datasets in temp dirs."""

import json
from pathlib import Path
from unittest import mock

import pytest
import torch
from conftest import write_tiny_dataset
from lerobot.datasets.factory import resolve_delta_timestamps
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.policies.factory import make_policy, make_pre_post_processors

from lerobot_ats import ATSConfig, ATSPolicy
from lerobot_ats.instructions import load_instructions
from lerobot_ats.policy import FeatureMismatchError, UnknownInstructionError

RECIPE = Path(__file__).resolve().parents[1] / "policies" / "act_tiny.json"
OFFSETS = {"pick_banana": 5.0, "pick_corn": -5.0, "stack_cans": 10.0}


def instructions_of(task: str, split: str = "train") -> list[str]:
    return [t for t, k in load_instructions().split(split) if k == task]


def build(root: Path, tasks: list[str], **config) -> tuple[ATSPolicy, LeRobotDataset, object, object]:
    episodes = [(instructions_of(task)[i], OFFSETS[task]) for task in tasks for i in range(2)]
    write_tiny_dataset(root, episodes)
    config.setdefault("expert_recipe", None if "expert_pretrained_path" in config else str(RECIPE))
    cfg = ATSConfig(expansion_dim=256, device="cpu", **config)
    dataset = LeRobotDataset("local/tiny", root=root)
    dataset = LeRobotDataset(
        "local/tiny", root=root, delta_timestamps=resolve_delta_timestamps(cfg, dataset.meta)
    )
    policy = make_policy(cfg, ds_meta=dataset.meta)
    pre, post = make_pre_post_processors(cfg, dataset_stats=dataset.meta.stats)
    return policy, dataset, pre, post


def train(policy, dataset, preprocessor, steps: int = 3) -> None:
    optimizer = torch.optim.AdamW(policy.get_optim_params(), lr=1e-3)
    loader = torch.utils.data.DataLoader(dataset, batch_size=8, shuffle=True)
    policy.train()
    for _, batch in zip(range(steps), loader, strict=False):
        loss, info = policy.forward(preprocessor(batch))
        assert set(info) <= {f"loss_{t}" for t in OFFSETS}
        loss.backward()
        optimizer.step()
        optimizer.zero_grad()
    policy.eval()


@pytest.fixture(scope="module")
def library(tmp_path_factory) -> Path:
    """A saved two-task library (banana, corn), trained a few steps."""
    base = tmp_path_factory.mktemp("ats")
    policy, dataset, pre, post = build(base / "data", ["pick_banana", "pick_corn"])
    train(policy, dataset, pre)
    policy.save_pretrained(base / "library")
    pre.save_pretrained(base / "library")
    post.save_pretrained(base / "library")
    return base / "library"


def observation(instructions: list[str]) -> dict:
    n = len(instructions)
    return {
        "observation.state": torch.zeros(n, 4),
        "observation.environment_state": torch.zeros(n, 3),
        "task": instructions,
    }


def test_each_instruction_gets_its_own_expert_in_env_order(library):
    policy = ATSPolicy.from_pretrained(library)
    corn, banana = instructions_of("pick_corn", "test")[0], instructions_of("pick_banana", "test")[0]
    batch = observation([corn, banana, corn, banana, banana])
    actions = policy.select_action(batch)
    assert actions.shape == (5, 4)
    # each expert un-normalises with its own task's statistics: banana actions near +5, corn near -5
    signs = torch.sign(actions.mean(dim=1)).tolist()
    assert signs == [-1.0, 1.0, -1.0, 1.0, 1.0]
    assert sorted(policy.loaded_experts()) == ["pick_banana", "pick_corn"]
    assert set(policy.expert_load_seconds) == {"pick_banana", "pick_corn"}


def test_each_expert_is_normalised_by_its_own_tasks_episodes_only(library):
    from lerobot.processor import NormalizerProcessorStep

    policy = ATSPolicy.from_pretrained(library)
    for task, offset in (("pick_banana", 5.0), ("pick_corn", -5.0)):
        step = next(
            s for s in policy.expert(task).preprocessor.steps if isinstance(s, NormalizerProcessorStep)
        )
        mean, std = step.stats["action"]["mean"], step.stats["action"]["std"]
        # the whole dataset's action mean is ~0 with std ~5; each task's is its own offset, std ~0.1
        assert abs(float(torch.as_tensor(mean).mean()) - offset) < 0.2
        assert float(torch.as_tensor(std).max()) < 0.3


def test_grouped_actions_equal_each_expert_called_alone_across_its_action_queue(library):
    policy = ATSPolicy.from_pretrained(library)
    corn, banana = instructions_of("pick_corn", "test")[1], instructions_of("pick_banana", "test")[1]
    instructions = [banana, corn, corn, banana]
    policy.reset()
    bare = {task: policy.expert(task) for task in ("pick_banana", "pick_corn")}
    for expert in bare.values():
        expert.policy.reset()
    torch.manual_seed(0)
    states = [torch.randn(4, 4) + 5 for _ in range(10)]  # 10 steps > the chunk of 8: the queues refill
    ats_actions = []
    for state in states:
        batch = observation(instructions) | {"observation.state": state}
        ats_actions.append(policy.select_action(batch))
    # the same experts, called bare on their own rows, from fresh queues
    policy.reset()
    for task, rows in (("pick_banana", [0, 3]), ("pick_corn", [1, 2])):
        expert = bare[task]
        for step, state in enumerate(states):
            sub = observation([instructions[i] for i in rows]) | {"observation.state": state[rows]}
            action = expert.postprocessor(expert.policy.select_action(expert.preprocessor(sub)))
            torch.testing.assert_close(ats_actions[step][rows], action, rtol=0, atol=0)


def test_an_expert_whose_rows_change_mid_queue_replans_for_its_new_rows(library):
    """A vectorised env that resets to another task's instruction leaves its expert's group."""
    policy = ATSPolicy.from_pretrained(library)
    corn, banana = instructions_of("pick_corn", "test")[2], instructions_of("pick_banana", "test")[2]
    policy.reset()
    state = torch.randn(3, 4) + 5
    policy.select_action(observation([banana, banana, banana]) | {"observation.state": state})
    # env 2 now has a corn instruction: banana's queue (3 rows) no longer fits its 2 rows
    actions = policy.select_action(observation([banana, banana, corn]) | {"observation.state": state})
    assert actions.shape == (3, 4)
    expert = policy.expert("pick_banana")
    expert.policy.reset()
    rows = observation([banana, banana]) | {"observation.state": state[:2]}
    fresh = expert.postprocessor(expert.policy.select_action(expert.preprocessor(rows)))
    torch.testing.assert_close(actions[:2], fresh, rtol=0, atol=0)  # a fresh plan for rows 0 and 1
    assert actions[2].mean() < 0  # corn's expert


def test_unknown_instructions_error_hold_or_fall_back(library):
    unknown = "what is the weather like today?"
    policy = ATSPolicy.from_pretrained(library)
    with pytest.raises(UnknownInstructionError, match="best guess") as error:
        policy.select_action(observation([unknown]))
    assert unknown in str(error.value) and "pick_banana" in str(error.value)

    hold = ATSPolicy.from_pretrained(library, config=_config(library, on_unknown="hold"))
    state = torch.tensor([[0.1, 0.2, 0.3, 0.4]])
    action = hold.select_action(observation([unknown]) | {"observation.state": state})
    torch.testing.assert_close(action, state)

    fallback = ATSPolicy.from_pretrained(library, config=_config(library, on_unknown="pick_corn"))
    assert fallback.select_action(observation([unknown])).mean() < 0

    with pytest.raises(ValueError, match="neither 'error', 'hold' nor a task"):
        ATSPolicy.from_pretrained(library, config=_config(library, on_unknown="pick_apple"))


def _config(library: Path, **overrides) -> ATSConfig:
    from lerobot.configs import PreTrainedConfig

    config = PreTrainedConfig.from_pretrained(library)
    for key, value in overrides.items():
        setattr(config, key, value)
    return config


def test_max_loaded_experts_keeps_the_least_recently_used_out(library):
    policy = ATSPolicy.from_pretrained(library, config=_config(library, max_loaded_experts=1))
    banana, corn = instructions_of("pick_banana", "test")[2], instructions_of("pick_corn", "test")[2]
    policy.select_action(observation([banana]))
    assert policy.loaded_experts() == ["pick_banana"]
    policy.select_action(observation([corn]))
    assert policy.loaded_experts() == ["pick_corn"]


def test_adding_a_task_leaves_old_experts_bit_identical(library, tmp_path):
    before = {
        p.parent.name.rsplit("-", 1)[0]: p.read_bytes() for p in library.glob("experts/*/model.safetensors")
    }
    policy, dataset, pre, _ = build(tmp_path / "data", ["stack_cans"], library=str(library))
    assert policy.library.task_names == ["pick_banana", "pick_corn", "stack_cans"]
    assert [n for n, _ in policy.named_parameters()] == [
        n for n, _ in policy.named_parameters() if n.startswith("new_experts.stack_cans.")
    ]
    train(policy, dataset, pre, steps=2)
    policy.save_pretrained(tmp_path / "grown")
    after = {
        p.parent.name.rsplit("-", 1)[0]: p.read_bytes()
        for p in (tmp_path / "grown").glob("experts/*/model.safetensors")
    }
    assert set(after) == {"pick_banana", "pick_corn", "stack_cans"}
    for task in ("pick_banana", "pick_corn"):
        assert after[task] == before[task]
    grown = ATSPolicy.from_pretrained(tmp_path / "grown")
    cans = instructions_of("stack_cans", "test")[0]
    assert grown.router.route_one(cans).task == "stack_cans"
    assert grown.select_action(observation([cans])).mean() > 7


def test_mismatched_expert_features_are_a_clear_error(library):
    config = _config(library)
    config.output_features = {
        "action": type(config.output_features["action"])(
            type=config.output_features["action"].type, shape=(7,)
        )
    }
    with pytest.raises(
        FeatureMismatchError, match=r"expert 'pick_banana' \(act\).*'action' has shape \(4,\)"
    ):
        ATSPolicy.from_pretrained(library, config=config)


def test_save_push_and_load_from_the_hub_round_trip(library, tmp_path):
    policy = ATSPolicy.from_pretrained(library)
    uploaded = {}

    def fake_upload(self, *, repo_id, folder_path, **kwargs):
        folder = Path(folder_path)
        uploaded["files"] = sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file())
        uploaded["card"] = (folder / "README.md").read_text()
        uploaded["copy"] = tmp_path / "hub-copy"
        import shutil

        shutil.copytree(folder, uploaded["copy"])
        return mock.Mock(repo_url=mock.Mock(url=f"https://hub/{repo_id}"))

    with (
        mock.patch("huggingface_hub.HfApi.create_repo", return_value=mock.Mock(repo_id="me/ats-lib")),
        mock.patch("huggingface_hub.HfApi.upload_folder", autospec=True, side_effect=fake_upload),
    ):
        policy.push_to_hub("me/ats-lib")
    assert "library.json" in uploaded["files"] and "config.json" in uploaded["files"]
    assert sum(f.endswith("model.safetensors") for f in uploaded["files"]) == 2
    card = uploaded["card"]
    assert "pick_banana" in card and "pick_corn" in card and "library_name: lerobot" in card
    assert "accuracy on its training" in card

    with mock.patch("huggingface_hub.snapshot_download", return_value=str(uploaded["copy"])) as download:
        from_hub = ATSPolicy.from_pretrained("me/ats-lib", revision="main")
    assert download.call_args.kwargs["repo_id"] == "me/ats-lib"
    instructions = [instructions_of("pick_banana", "test")[3], instructions_of("pick_corn", "test")[3]]
    torch.testing.assert_close(
        from_hub.select_action(observation(instructions)), policy.select_action(observation(instructions))
    )
    meta = json.loads((uploaded["copy"] / "library.json").read_text())
    assert [t["name"] for t in meta["tasks"]] == ["pick_banana", "pick_corn"]


def test_new_experts_can_start_from_a_pretrained_policy(library, tmp_path):
    from safetensors.torch import load_file

    source = next(library.glob("experts/pick_banana-*"))
    policy, *_ = build(tmp_path / "data", ["stack_cans"], expert_pretrained_path=str(source))
    expert = policy.expert("stack_cans")
    pretrained = load_file(str(source / "model.safetensors"))
    for name, tensor in expert.policy.state_dict().items():
        torch.testing.assert_close(tensor, pretrained[name], rtol=0, atol=0)
    # ... but normalised by the new task's own statistics
    assert policy.select_action(observation([instructions_of("stack_cans", "test")[0]])).mean() > 7
