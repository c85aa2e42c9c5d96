"""The scripted expert solves every task from randomised starts (fixed seeds; 100 seeds: ``sim check``)."""

from __future__ import annotations

import pytest

from lerobot_ats.sim.expert import DifferentialIK, run_expert_episode, tool_down_matrix
from lerobot_ats.sim.tasks import TASKS

SEEDS = (0, 1, 2, 3)


@pytest.mark.parametrize("task", sorted(TASKS))
def test_expert_succeeds_on_fixed_seeds(task):
    env = TASKS[task](obs_type="state")
    for seed in SEEDS:
        result = run_expert_episode(env, seed)
        assert result["is_success"], f"{task} seed {seed}: {result}"
        assert result["score"] == 100.0 and not result["wrong_object"]
        assert result["steps"] < 200  # well inside the two-minute (1200-step) limit
    env.close()


def test_ik_reaches_a_tool_down_pose():
    env = TASKS["pick_cube"](obs_type="state")
    env.reset(seed=0)
    ik = DifferentialIK(env)
    target = [0.3, -0.15, 0.05]
    q, err = ik.solve(target, tool_down_matrix(0.7), env.home_qpos, iters=100)
    pos, rot = ik.forward(q)
    assert err < 1e-3
    assert abs(pos - target).max() < 1e-3
    assert rot[2, 2] == pytest.approx(-1.0, abs=1e-3)  # tool z pointing down
