"""The task-execution experiment end to end at a tiny size: record, lerobot-train, lerobot-eval, report."""

import contextlib
import io
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from lerobot_ats.cli import main
from lerobot_ats.experiments.preset import PRESETS
from lerobot_ats.experiments.report import write_reports
from lerobot_ats.experiments.runner import ExperimentRunner
from lerobot_ats.experiments.scores import TaskScores, average_after_each_stage, backward_transfer

TINY = PRESETS["demo"].with_overrides(
    tasks=("pick_banana", "pick_corn"), demos_per_task=2, steps_per_task=2, trials=2, episode_length=12
)
TINY_ARGS = [
    "--tasks=pick_banana,pick_corn",
    "--demos-per-task=2",
    "--steps-per-task=2",
    "--trials=2",
    "--episode-length=12",
]


def rollout_actions(eval_dir: Path, task: str) -> np.ndarray:
    """Every action of an evaluation's recorded rollouts of ``task``, env by env."""
    files = sorted((eval_dir / "recordings").glob(f"{task}_*/env_*/data/**/*.parquet"))
    assert files, f"no recorded rollouts under {eval_dir}"
    return np.concatenate([np.stack(pd.read_parquet(f)["action"].to_numpy()) for f in files])


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """``lerobot-ats demo`` at a tiny size, through the command line."""
    out = tmp_path_factory.mktemp("experiment")
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main(["demo", *TINY_ARGS, f"--out={out}", "--no-progress"]) == 0
    runner = ExperimentRunner(TINY, out, progress=False)
    return runner, runner.results, printed.getvalue()


def test_the_demo_prints_the_table_and_where_the_reports_are(run):
    runner, _, printed = run
    assert "| ATS | pick_banana |" in printed and "| mix (joint multi-task) | pick_corn |" in printed
    for name in ("table3.md", "continual.png", "results.json"):
        assert str(runner.out / name) in printed
        assert (runner.out / name).is_file()


def test_every_strategy_is_trained_and_evaluated(run):
    runner, results, _ = run
    assert set(results["evaluations"]) == {
        "expert_pick_banana",
        "expert_pick_corn",
        "ats_1",
        "ats_2",
        "seq_2",
        "mix_2",
    }
    assert set(results["evaluations"]["ats_2"]) == {"pick_banana", "pick_corn"}
    assert results["routing"]["ats_2"]["pick_corn"]["episodes"] == TINY.trials
    mix = json.loads((runner.data_root("mix_2") / "meta" / "info.json").read_text())
    assert mix["total_episodes"] == 2 * TINY.demos_per_task  # mix trains on both tasks' data


def test_old_experts_act_exactly_as_before_and_routing_costs_nothing(run):
    runner, results, _ = run
    evals = runner.out / "evals"
    alone = rollout_actions(evals / "expert_pick_banana", "pick_banana")
    after_one = rollout_actions(evals / "ats_1", "pick_banana")
    after_two = rollout_actions(evals / "ats_2", "pick_banana")
    assert results["routing"]["ats_2"]["pick_banana"]["misrouted"] == 0
    np.testing.assert_array_equal(alone, after_one)  # behind the router = the expert alone
    np.testing.assert_array_equal(after_one, after_two)  # learning corn left banana's behaviour alone


def test_a_finished_run_resumes_without_redoing_anything(run):
    runner, _, _ = run
    again = ExperimentRunner(TINY, runner.out, progress=False)
    assert all(job.done() for job in again.plan())
    with pytest.raises(ValueError, match="another preset"):
        ExperimentRunner(TINY.with_overrides(trials=3), runner.out, progress=False)


def test_reports_follow_the_issue_schema(run, tmp_path):
    _, results, _ = run
    written = write_reports(results, tmp_path)
    table = json.loads((tmp_path / "table3.json").read_text())
    configs = {(r["config"], r["task"]) for r in table["rows"]}
    assert configs == {
        (c, t) for c in ("sequential", "mix", "ats", "expert_alone") for t in ("pick_banana", "pick_corn")
    }
    for row in table["rows"]:
        assert {"config", "task", "score_mean", "score_std", "success_rate", "trials"} <= set(row)
        assert row["trials"] == TINY.trials
    assert "paper's score" in (tmp_path / "table3.md").read_text()
    assert written["continual"].stat().st_size > 0
    summary = json.loads((tmp_path / "continual.json").read_text())
    assert len(summary["strategies"]["ats"]["score_matrix"]) == 2


def test_wrong_object_episodes_are_told_by_their_penalised_score():
    scores = TaskScores((100.0, -25.0, 55.0, 0.0), (True, False, False, False))
    assert scores.wrong_object_rate == 0.5 and scores.success_rate == 0.25
    assert scores.summary()["score_mean"] == 32.5


def test_average_and_backward_transfer():
    matrix = [[80.0], [60.0, 90.0], [40.0, 70.0, 100.0]]
    assert average_after_each_stage(matrix) == [80.0, 75.0, 70.0]
    # task 1: drops 20 and 40 -> 30; task 2: drop 20 -> 20; mean 25
    assert backward_transfer(matrix) == 25.0
    assert backward_transfer([[50.0], [50.0, 10.0]]) == 0.0


def test_presets_are_valid_and_bad_sizes_are_refused():
    assert PRESETS["paper"].demos_per_task == 20 and PRESETS["paper"].trials == 20
    assert len(PRESETS["continual"].tasks) >= 4
    with pytest.raises(ValueError, match="two tasks"):
        TINY.with_overrides(tasks=("pick_banana",))
    with pytest.raises(ValueError, match="trials"):
        TINY.with_overrides(trials=0)
