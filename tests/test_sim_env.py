"""The gymnasium environments: registration, the checker, layout, determinism, scoring, LeRobot config."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import lerobot_ats.sim as sim
from lerobot_ats.instructions import load_instructions
from lerobot_ats.sim import env as sim_env
from lerobot_ats.sim.expert import ScriptedExpert
from lerobot_ats.sim.tasks import TASKS, PickBananaEnv

SMALL = {"observation_height": 48, "observation_width": 64}


def test_ids_registered_for_instruction_dataset_tasks():
    known = set(load_instructions().tasks)
    assert set(sim.ENV_IDS) == set(TASKS)
    assert set(TASKS) <= known  # task ids are the instruction dataset's
    assert {"pick_banana", "pick_corn", "pick_cube", "stack_cans"} <= set(TASKS)
    for env_id in sim.ENV_IDS.values():
        assert env_id in gym.registry
    assert sim.ENV_IDS["pick_banana"] == "lerobot_ats/RM65B-PickBanana-v0"


@pytest.mark.filterwarnings("ignore:.*(recommend using a symmetric|is probably too).*:UserWarning")
@pytest.mark.parametrize("obs_type", ["pixels_agent_pos", "state"])
def test_gymnasium_env_checker(obs_type):
    env = gym.make(sim.ENV_IDS["stack_cans"], obs_type=obs_type, **SMALL)
    check_env(env.unwrapped)
    env.close()


def test_observation_and_action_layout():
    env = gym.make(sim.ENV_IDS["pick_corn"], **SMALL)
    obs, info = env.reset(seed=0)
    assert obs["agent_pos"].shape == (7,) and obs["agent_pos"].dtype == np.float32
    assert set(obs["pixels"]) == {"wrist", "exterior"}
    for image in obs["pixels"].values():
        assert image.shape == (48, 64, 3) and image.dtype == np.uint8
        assert image.std() > 5  # a scene, not a blank frame
    assert env.action_space.shape == (7,)
    assert env.render().shape == (48, 64, 3)
    np.testing.assert_allclose(obs["agent_pos"][:6], env.unwrapped.home_qpos, atol=1e-3)
    assert obs["agent_pos"][6] == pytest.approx(1.0, abs=0.02)  # jaws open
    assert info == {"task": "pick_corn", "score": 0.0, "stages": info["stages"], "stage": 0,
                    "wrong_object": False, "is_success": False}  # fmt: skip
    state_env = gym.make(sim.ENV_IDS["pick_corn"], obs_type="state")
    state, _ = state_env.reset(seed=0)
    assert set(state) == {"agent_pos", "environment_state"}
    assert state["environment_state"].shape == (7 * len(sim.OBJECTS) + 3,)
    np.testing.assert_allclose(
        state["environment_state"][7:10], state_env.unwrapped.object_pos("corn"), atol=1e-6
    )
    env.close()
    state_env.close()


def test_layout_stays_in_documented_region():
    env = PickBananaEnv(obs_type="state")
    for seed in range(20):
        env.reset(seed=seed)
        bx, by = env.layout["basket"]
        assert sim_env.BASKET_REGION_X[0] <= bx <= sim_env.BASKET_REGION_X[1]
        assert sim_env.BASKET_REGION_Y[0] <= by <= sim_env.BASKET_REGION_Y[1]
        for name in sim.OBJECTS:  # every object is present in every episode
            x, y, _ = env.layout[name]
            assert sim_env.OBJECT_REGION_X[0] <= x <= sim_env.OBJECT_REGION_X[1]
            assert sim_env.OBJECT_REGION_Y[0] <= y <= sim_env.OBJECT_REGION_Y[1]
            assert sim_env.OBJECT_REGION_RADIUS[0] <= np.hypot(x, y) <= sim_env.OBJECT_REGION_RADIUS[1]
            p = env.object_pos(name)  # settled where it was put, upright
            assert np.hypot(p[0] - x, p[1] - y) < 0.005
            assert abs(p[2] - sim_env.OBJECT_SPECS[name].rest_z) < 0.005


def _rollout(env, seed: int, steps: int):
    obs, _ = env.reset(seed=seed)
    expert = ScriptedExpert(env)
    trace = [obs["agent_pos"]]
    info = {}
    for _ in range(steps):
        obs, _, terminated, _, info = env.step(expert.act())
        trace.append(obs["agent_pos"])
        if terminated:
            break
    return dict(env.layout), env.task_description, np.array(trace), env.environment_state(), info


def test_same_seed_same_episode():
    a = TASKS["pick_cube"](obs_type="state", instruction="train")
    b = TASKS["pick_cube"](obs_type="state", instruction="train")
    ra, rb = _rollout(a, 11, 25), _rollout(b, 11, 25)
    assert ra[0] == rb[0] and ra[1] == rb[1]
    np.testing.assert_array_equal(ra[2], rb[2])
    np.testing.assert_array_equal(ra[3], rb[3])
    rc = _rollout(a, 12, 25)
    assert rc[0] != ra[0]


def test_stages_in_order_and_rewards_sum_to_the_score():
    env = PickBananaEnv(obs_type="state")
    env.reset(seed=3)
    expert = ScriptedExpert(env)
    stages, rewards = [], []
    for _ in range(300):
        _, reward, terminated, truncated, info = env.step(expert.act())
        stages.append(info["stage"])
        rewards.append(reward)
        assert sum(rewards) == info["score"] == sum(np.array(sim_env.STAGE_POINTS)[info["stages"]])
        if terminated or truncated:
            break
    assert terminated and info["is_success"] and info["score"] == 100.0
    assert stages == sorted(stages) and set(stages) >= {1, 2, 3, 4}


def test_wrong_object_penalty_fires():
    env = PickBananaEnv(obs_type="state")
    env.reset(seed=5)
    expert = ScriptedExpert(env)
    expert.held = "corn"  # pick up the corn in the banana task
    rewards = []
    for _ in range(150):
        _, reward, terminated, _, info = env.step(expert.act())
        rewards.append(reward)
        if info["wrong_object"]:
            break
    assert info["wrong_object"] and not info["is_success"] and not terminated
    assert sum(rewards) == info["score"] == sum(np.array(sim_env.STAGE_POINTS)[info["stages"]]) - 25.0
    assert info["score"] < 0 and rewards[-1] < 0


def test_instruction_modes():
    instructions = load_instructions()
    train = {text for text, task in instructions.train if task == "pick_banana"}
    test = {text for text, task in instructions.test if task == "pick_banana"}
    canonical = PickBananaEnv(obs_type="state")
    canonical.reset(seed=0)
    assert canonical.task_description == "Pick up the banana and place it into the basket."
    assert canonical.task == canonical.task_description and canonical.task_id == "pick_banana"
    for mode, pool in (("train", train), ("test", test)):
        env = PickBananaEnv(obs_type="state", instruction=mode)
        drawn = set()
        for seed in range(12):
            env.reset(seed=seed)
            assert env.task_description in pool
            drawn.add(env.task_description)
        assert len(drawn) > 3  # a paraphrase per episode, not one fixed string


def test_time_limit():
    env = PickBananaEnv(obs_type="state")
    assert env._max_episode_steps == 1200  # two minutes at 10 Hz
    short = PickBananaEnv(obs_type="state", episode_length=3)
    short.reset(seed=0)
    hold = np.r_[short.home_qpos, 1.0]
    results = [short.step(hold)[2:4] for _ in range(3)]
    assert results == [(False, False), (False, False), (False, True)]


def test_lerobot_env_config_with_make_env():
    from lerobot.envs.factory import make_env, make_env_config
    from lerobot.envs.utils import env_to_policy_features, preprocess_observation

    cfg = make_env_config("rm65b", task="pick_banana,stack_cans", **SMALL)
    assert cfg.type == "rm65b" and cfg.max_episode_steps == 1200 and cfg.fps == 10
    features = env_to_policy_features(cfg)
    assert features["observation.state"].shape == (7,)
    assert features["observation.images.wrist"].shape == (3, 48, 64)
    assert features["observation.images.exterior"].shape == (3, 48, 64)
    assert features["action"].shape == (7,)
    envs = make_env(cfg, n_envs=2)
    assert list(envs) == ["pick_banana", "stack_cans"]  # one suite entry per task
    for task, suite in envs.items():
        vec = suite[0]
        obs, _ = vec.reset(seed=[0, 1])
        assert vec.call("task_id")[0] == task
        assert vec.call("task")[0] == vec.call("task_description")[0]
        assert vec.call("_max_episode_steps") == (1200, 1200)
        batch = preprocess_observation(obs)
        assert batch["observation.state"].shape == (2, 7)
        assert batch["observation.images.wrist"].shape == (2, 3, 48, 64)
        hold = np.tile(np.r_[vec.envs[0].unwrapped.home_qpos, 1.0], (2, 1)).astype(np.float32)
        obs, reward, _, _, info = vec.step(hold)
        assert reward.shape == (2,) and "is_success" in info
        vec.close()
    with pytest.raises(ValueError, match="unknown rm65b task"):
        make_env_config("rm65b", task="pick_banana,fly").create_envs(1)


@pytest.mark.parametrize("task", sorted(TASKS))
def test_holding_still_scores_nothing(task):
    env = TASKS[task](obs_type="state")
    for seed in range(6):
        env.reset(seed=seed)
        hold = np.r_[env.home_qpos, 1.0]
        for _ in range(3):
            _, reward, terminated, _, info = env.step(hold)
        assert reward == 0.0 and info["stage"] == 0 and not terminated
