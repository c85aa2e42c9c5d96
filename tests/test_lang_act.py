"""The language-conditioned ACT (``lang_act``): the instruction reaches ACT through its processor."""

import json
from pathlib import Path

import pytest
import torch
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.processor import PolicyProcessorPipeline
from lerobot.utils.constants import ACTION, OBS_ENV_STATE, OBS_STATE

import lerobot_policy_ats  # noqa: F401  (registers lang_act like LeRobot's plugin discovery)
from lerobot_ats.lang_act.configuration_lang_act import LangACTConfig
from lerobot_ats.lang_act.modeling_lang_act import LangACTPolicy
from lerobot_ats.lang_act.processor_lang_act import (
    EnvStateStandardizerProcessorStep,
    make_lang_act_pre_post_processors,
)

REPO = Path(__file__).resolve().parents[1]
MINILM_WIDTH = 384


def tiny_config(env_dim: int | None = 5) -> LangACTConfig:
    inputs = {OBS_STATE: PolicyFeature(type=FeatureType.STATE, shape=(3,))}
    if env_dim is not None:
        inputs[OBS_ENV_STATE] = PolicyFeature(type=FeatureType.ENV, shape=(env_dim,))
    return LangACTConfig(
        input_features=inputs,
        output_features={ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(3,))},
        chunk_size=4,
        n_action_steps=4,
        dim_model=32,
        n_heads=2,
        dim_feedforward=64,
        n_encoder_layers=1,
        n_decoder_layers=1,
        n_vae_encoder_layers=1,
        latent_dim=8,
        pretrained_backbone_weights=None,
        device="cpu",
        push_to_hub=False,
    )


def stats(env_std: list[float]) -> dict:
    ones = torch.ones(3)
    return {
        OBS_STATE: {"mean": torch.zeros(3), "std": ones},
        ACTION: {"mean": torch.zeros(3), "std": ones},
        OBS_ENV_STATE: {"mean": torch.ones(len(env_std)), "std": torch.tensor(env_std)},
    }


def batch(tasks: list[str], env_dim: int | None = 5, env_value: float = 1.0) -> dict:
    n = len(tasks)
    out = {OBS_STATE: torch.zeros(n, 3), "task": tasks}
    if env_dim is not None:
        out[OBS_ENV_STATE] = torch.full((n, env_dim), env_value)
    return out


def test_the_env_state_token_is_widened_by_the_encoders_width_and_only_it():
    config = tiny_config()
    LangACTPolicy(config)
    assert config.instruction_dim == MINILM_WIDTH  # read from the packaged MiniLM's config
    assert config.env_state_feature.shape == (5 + MINILM_WIDTH,)
    assert config.input_features[OBS_ENV_STATE].shape == (5,)  # the dataset's feature is untouched
    no_env = tiny_config(env_dim=None)
    LangACTPolicy(no_env)  # plain ACT would refuse: no image and no environment state
    assert no_env.env_state_feature.shape == (MINILM_WIDTH,)


def test_the_processor_appends_the_instruction_embedding_after_standardising_the_env_state():
    config = tiny_config()
    LangACTPolicy(config)
    pre, _ = make_lang_act_pre_post_processors(config, stats([2.0, 2.0, 2.0, 2.0, 0.0]))
    out = pre(batch(["Pick up the banana.", "Pick up the corn.", "Pick up the banana."]))
    state = out[OBS_ENV_STATE]
    assert state.shape == (3, 5 + MINILM_WIDTH)
    # (1 - 1) / 2 = 0 everywhere: the zero-std coordinate is floored, not divided by ~0
    assert torch.equal(state[:, :5], torch.zeros(3, 5))
    embedding = state[:, 5:]
    assert torch.allclose(embedding.pow(2).mean(dim=1), torch.ones(3), atol=1e-5)
    assert torch.equal(embedding[0], embedding[2]) and not torch.allclose(embedding[0], embedding[1])


def test_the_standardiser_floors_the_std():
    step = EnvStateStandardizerProcessorStep.from_stats(
        {OBS_ENV_STATE: {"mean": [0.0, 0.0], "std": [1e-9, 2.0]}}, std_floor=0.05
    )
    from lerobot.processor import TransitionKey

    out = step({TransitionKey.OBSERVATION: {OBS_ENV_STATE: torch.tensor([[0.1, 4.0]])}})
    assert torch.allclose(out[TransitionKey.OBSERVATION][OBS_ENV_STATE], torch.tensor([[2.0, 2.0]]))


def test_a_batch_without_instructions_is_refused_clearly():
    config = tiny_config()
    LangACTPolicy(config)
    pre, _ = make_lang_act_pre_post_processors(config, stats([1.0] * 5))
    data = batch(["x"])
    del data["task"]
    with pytest.raises(ValueError, match="instruction"):
        pre(data)


def test_the_instruction_changes_the_action_and_a_saved_policy_acts_the_same(tmp_path):
    torch.manual_seed(0)
    config = tiny_config()
    policy = LangACTPolicy(config).eval()
    pre, post = make_lang_act_pre_post_processors(config, stats([0.5] * 5))
    tasks = ["Pick up the banana and place it into the basket.", "Stack the cans."]
    observed = batch(tasks, env_value=3.0)  # (3 - 1) / 0.5 = 4: a lost std would show
    with torch.no_grad():
        actions = post(policy.predict_action_chunk(pre(observed)))
    assert not torch.allclose(actions[0], actions[1])  # same observation, other instruction

    policy.save_pretrained(tmp_path)
    pre.save_pretrained(tmp_path, config_filename="policy_preprocessor.json")
    post.save_pretrained(tmp_path, config_filename="policy_postprocessor.json")
    loaded = LangACTPolicy.from_pretrained(tmp_path).eval()
    pre2 = PolicyProcessorPipeline.from_pretrained(tmp_path, config_filename="policy_preprocessor.json")
    assert torch.equal(pre2(batch(tasks, env_value=3.0))[OBS_ENV_STATE][:, :5], torch.full((2, 5), 4.0))
    with torch.no_grad():
        again = post(loaded.predict_action_chunk(pre2(batch(tasks, env_value=3.0))))
    assert torch.allclose(actions, again)
    # fine-tuning on another dataset overrides the normaliser's statistics, not the env-state scale
    other = {k: {"mean": v["mean"] + 7, "std": v["std"]} for k, v in stats([9.0] * 5).items()}
    tuned = PolicyProcessorPipeline.from_pretrained(
        tmp_path,
        config_filename="policy_preprocessor.json",
        overrides={"normalizer_processor": {"stats": other}},
    )
    assert torch.equal(tuned(batch(tasks, env_value=3.0))[OBS_ENV_STATE][:, :5], torch.full((2, 5), 4.0))


def test_normalising_the_env_state_twice_is_refused():
    from lerobot.configs import NormalizationMode

    with pytest.raises(ValueError, match="normalised twice"):
        LangACTConfig(normalization_mapping={"ENV": NormalizationMode.MEAN_STD})


def test_the_experiment_configs_share_one_architecture():
    recipe = json.loads((REPO / "policies" / "lang_act_state.json").read_text())
    single = json.loads((REPO / "configs" / "rm65b_lang_act.json").read_text())
    ats = json.loads((REPO / "configs" / "rm65b_ats.json").read_text())
    policy = {k: v for k, v in single.pop("policy").items() if k != "push_to_hub"}
    assert policy == recipe  # sequential / mix policies are the ATS experts' architecture
    assert ats["policy"]["expert_recipe"] == "policies/lang_act_state.json"
    ats.pop("policy")
    assert ats == single  # and the same training settings
