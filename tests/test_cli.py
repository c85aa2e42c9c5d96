"""The lerobot-ats console script, run as a user runs it."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from lerobot_ats.instructions import load_instructions, load_unknown_instructions

CLI = [sys.executable, "-m", "lerobot_ats.cli"]


def run(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    env = os.environ | {"HF_HUB_OFFLINE": "1", "TRANSFORMERS_OFFLINE": "1"}
    result = subprocess.run([*CLI, *args], capture_output=True, text=True, env=env, timeout=600)
    if check:
        assert result.returncode == 0, result.stderr
    return result


def _small_instruction_file(path: Path, per_task: int = 8) -> Path:
    data = load_instructions()
    rows = []
    for task in data.tasks:
        texts = [t for t, k in data.split("all") if k == task][:per_task]
        rows += [
            {"task": task, "instruction": t, "split": "test" if i % 4 == 3 else "train"}
            for i, t in enumerate(texts)
        ]
    path.write_text("\n".join(json.dumps(r) for r in rows) + "\n")
    return path


def test_fit_then_route_text_and_file(tmp_path):
    instructions = _small_instruction_file(tmp_path / "instructions.jsonl")
    fitted = run(
        "router",
        "fit",
        "--instructions",
        str(instructions),
        "--out",
        str(tmp_path / "router"),
        "--expansion-dim",
        "256",
        "--threshold",
        "0.0",
    )
    summary = json.loads(fitted.stdout.strip().splitlines()[-1])
    assert summary["tasks"] == 10 and summary["learning_state"] is True

    one = run("route", "--router", str(tmp_path / "router"), "please pick up the banana")
    decision = json.loads(one.stdout)
    assert decision == {
        "instruction": "please pick up the banana",
        "task": "pick_banana",
        "confidence": decision["confidence"],
    }

    (tmp_path / "in.txt").write_text("stack the cans\n\nturn the rubik's cube\n")
    many = run("route", "--router", str(tmp_path / "router"), "--input", str(tmp_path / "in.txt"))
    lines = [json.loads(line) for line in many.stdout.splitlines()]
    assert [line["instruction"] for line in lines] == ["stack the cans", "turn the rubik's cube"]
    assert lines[0]["task"] == "stack_cans"


def test_route_rejects_with_null_task_and_bad_input_is_a_clear_error(tmp_path):
    instructions = _small_instruction_file(tmp_path / "instructions.jsonl")
    run(
        "router",
        "fit",
        "--instructions",
        str(instructions),
        "--out",
        str(tmp_path / "router"),
        "--expansion-dim",
        "256",
        "--threshold",
        "0.999",
        "--inference-only",
    )
    decision = json.loads(run("route", "--router", str(tmp_path / "router"), "what time is it").stdout)
    assert decision["task"] is None
    empty = run("route", "--router", str(tmp_path / "router"), "   ", check=False)
    assert empty.returncode == 2 and "must not be empty" in empty.stderr
    missing = run("route", "--router", str(tmp_path / "nowhere"), "hi", check=False)
    assert missing.returncode != 0


def _tiny_calvin(directory: Path) -> Path:
    directory.mkdir()
    colours = ["red", "blue", "pink", "green", "yellow", "white", "black"]
    train, validation = [], []
    for colour in colours:
        for verb, word in (("lift", "lift"), ("push", "push")):
            task = f"{verb}_{colour}_block"
            phrases = [
                f"{word} the {colour} block",
                f"please {word} the {colour} block",
                f"{word} up the {colour} cube",
            ]
            train.append(f"{task}: {json.dumps(phrases)}")
            validation.append(f"{task}: {json.dumps([f'go {word} the {colour} block'])}")
    (directory / "new_playtable.yaml").write_text("\n".join(train) + "\n")
    (directory / "new_playtable_validation.yaml").write_text("\n".join(validation) + "\n")
    return directory


def test_benchmark_runs_end_to_end_on_a_small_subset(tmp_path):
    instructions = _small_instruction_file(tmp_path / "instructions.jsonl")
    unknown = tmp_path / "unknown.jsonl"
    texts = load_unknown_instructions(split="train")[:10] + load_unknown_instructions(split="test")[:5]
    unknown.write_text(
        "\n".join(
            json.dumps({"instruction": t, "split": "train" if i < 10 else "test"})
            for i, t in enumerate(texts)
        )
        + "\n"
    )
    out = tmp_path / "bench"
    result = run(
        "router",
        "benchmark",
        "--instructions",
        str(instructions),
        "--unknown",
        str(unknown),
        "--calvin",
        str(_tiny_calvin(tmp_path / "calvin")),
        "--seeds",
        "2",
        "--expansion-dim",
        "256",
        "--expansion-dims",
        "128,256",
        "--epochs",
        "2",
        "--out",
        str(out),
    )
    assert "ATS (RLS, ours)" in result.stdout
    results = json.loads((out / "results.json").read_text())
    assert set(results["datasets"]) == {"ats_instructions", "calvin"}
    for name, phases in (("ats_instructions", 6), ("calvin", 2)):
        data = results["datasets"][name]
        assert {"ats", "joint_ridge", "finetune_linear", "finetune_mlp", "replay_mlp", "ncm"} <= set(
            data["methods"]
        )
        for method in data["methods"].values():
            assert len(method["accuracy"]) == len(method["forgetting"]) == phases
            assert 0.0 <= method["average_accuracy"] <= 100.0
        assert data["max_rel_diff_vs_joint"] < 1e-9
        assert data["methods"]["ats"]["accuracy"] == data["methods"]["joint_ridge"]["accuracy"]
    assert [row["expansion_dim"] for row in results["expansion_dim_sweep"]["rows"]] == [128, 256]
    assert set(results["open_set"]) == {"all tasks", "pick_banana + pick_corn"}
    for subset in results["open_set"].values():
        assert 0.0 <= subset["threshold"] <= 1.0
        assert 0.0 <= subset["test"]["unknown_rejected"] <= 1.0
    assert (out / "accuracy_per_phase.png").stat().st_size > 10_000
    assert (out / "results.md").read_text().startswith("### ats_instructions")


@pytest.mark.parametrize("args", [["router"], ["route"], ["router", "fit"]])
def test_usage_errors_exit_non_zero(args):
    assert run(*args, check=False).returncode != 0
