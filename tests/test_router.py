"""The analytic router end to end with the real packaged encoder."""

import json
from unittest import mock

import numpy as np
import pytest

from lerobot_ats.instructions import load_instructions, load_unknown_instructions
from lerobot_ats.router import AnalyticRouter, FeatureExpansion, RouterCannotLearnError, RouterFileError
from lerobot_ats.router.ridge import one_hot, ridge_weights

TASKS = ["pick_banana", "pick_corn", "stack_cans", "stack_tomatoes"]


@pytest.fixture(scope="module")
def instructions():
    return load_instructions()


def _pairs(instructions, tasks, split="train"):
    pairs = [p for p in instructions.split(split) if p[1] in tasks]
    return [t for t, _ in pairs], [k for _, k in pairs]


def _router(encoder, dim=512, seed=0, **kwargs):
    return AnalyticRouter(encoder, FeatureExpansion.random(encoder.feature_dim, dim, seed), **kwargs)


def _joint_weights(router, texts, tasks):
    X = router.expand(router.encoder.encode(texts, progress=False))
    index = {t: i for i, t in enumerate(router.tasks)}
    return ridge_weights(X, one_hot(np.array([index[t] for t in tasks]), len(router.tasks)), router.gamma)


def _relative_error(a, b):
    return float(np.abs(a - b).max() / np.abs(b).max())


def test_incremental_tasks_equal_the_joint_fit_and_route_correctly(encoder, instructions):
    router = _router(encoder)
    texts, tasks = _pairs(instructions, TASKS[:2])
    router.fit(texts, tasks)
    for task in TASKS[2:]:
        router.add_task(task, _pairs(instructions, [task])[0])
    assert router.tasks == TASKS
    all_texts, all_tasks = _pairs(instructions, TASKS)
    assert _relative_error(router.weights, _joint_weights(router, all_texts, all_tasks)) < 1e-9
    test_texts, test_tasks = _pairs(instructions, TASKS, "test")
    assert router.accuracy(test_texts, test_tasks) >= 0.95
    assert router.route_one("please put the banana into the basket").task == "pick_banana"


def test_more_instructions_for_a_known_task_are_absorbed(encoder, instructions):
    router = _router(encoder)
    texts, tasks = _pairs(instructions, TASKS)
    router.fit(texts[::2], tasks[::2])
    router.partial_fit(texts[1::2], tasks[1::2], batch_size=7)
    assert router.tasks == list(dict.fromkeys(tasks[::2]))
    assert (
        _relative_error(
            router.weights, _joint_weights(router, texts[::2] + texts[1::2], tasks[::2] + tasks[1::2])
        )
        < 1e-9
    )
    assert len(router.task_instructions["pick_corn"]) == tasks.count("pick_corn")


def test_removing_a_task_returns_the_router_that_never_saw_it(encoder, instructions):
    with_task = _router(encoder)
    with_task.fit(*_pairs(instructions, TASKS[:2]))
    with_task.add_task("stack_cans", _pairs(instructions, ["stack_cans"])[0])
    with_task.add_task("stack_tomatoes", _pairs(instructions, ["stack_tomatoes"])[0])
    with_task.remove_task("stack_cans")

    without = _router(encoder)
    without.fit(*_pairs(instructions, TASKS[:2]))
    without.add_task("stack_tomatoes", _pairs(instructions, ["stack_tomatoes"])[0])

    assert with_task.tasks == without.tasks
    assert "stack_cans" not in with_task.task_instructions
    assert _relative_error(with_task.weights, without.weights) < 1e-9
    assert _relative_error(with_task.state.inverse, without.state.inverse) < 1e-9
    probe = ["stack the cans", "stack the tomatoes please"]
    np.testing.assert_allclose(with_task.predict_proba(probe), without.predict_proba(probe), rtol=1e-8)
    with pytest.raises(KeyError, match="unknown task"):
        with_task.remove_task("stack_cans")


@pytest.mark.parametrize("tasks", [TASKS[:2], None])
def test_unknown_instructions_are_rejected_with_background(encoder, instructions, tasks):
    tasks = tasks or instructions.tasks
    router = _router(encoder, dim=1024)
    router.fit(*_pairs(instructions, tasks), background=load_unknown_instructions(split="train"))
    unknown = load_unknown_instructions(split="test")
    decisions = router.route(unknown)
    assert sum(d.task is None for d in decisions) / len(unknown) >= 0.85
    known_texts, known_tasks = _pairs(instructions, tasks, "test")
    known = router.route(known_texts)
    assert sum(d.task == t for d, t in zip(known, known_tasks, strict=True)) / len(known) >= 0.9
    for decision in decisions:
        assert decision.best_task in router.tasks and 0.0 <= decision.confidence <= 1.0


def test_background_is_exact_ridge_with_zero_targets_and_survives_task_removal(encoder, instructions):
    background = load_unknown_instructions(split="train")[:30]
    texts, tasks = _pairs(instructions, TASKS[:3])
    incremental = _router(encoder)
    incremental.add_background(background[:10])
    incremental.partial_fit(texts, tasks)
    incremental.add_background(background[10:])
    joint = _router(encoder)
    joint.fit(texts, tasks, background=background)
    assert _relative_error(incremental.weights, joint.weights) < 1e-9
    incremental.remove_task("stack_cans")
    kept = [(t, k) for t, k in zip(texts, tasks, strict=True) if k != "stack_cans"]
    reference = _router(encoder)
    reference.fit([t for t, _ in kept], [k for _, k in kept], background=background)
    assert incremental.tasks == reference.tasks
    assert _relative_error(incremental.weights, reference.weights) < 1e-9


@pytest.mark.parametrize("bad", ["", "   \n\t", None, 3, b"pick the banana"])
def test_bad_instructions_raise_a_clear_value_error(encoder, instructions, bad):
    router = _router(encoder)
    router.fit(*_pairs(instructions, TASKS[:2]))
    with pytest.raises(ValueError, match="instruction must"):
        router.route([bad])
    with pytest.raises(ValueError, match="instruction must"):
        router.add_task("stack_cans", ["stack the cans", bad])
    assert router.tasks == TASKS[:2]  # nothing half-learned


def test_save_and_load_round_trip_is_bit_identical(encoder, instructions, tmp_path):
    router = _router(encoder, seed=3)
    router.fit(*_pairs(instructions, TASKS[:3]))
    probe = _pairs(instructions, TASKS, "test")[0][:20]
    before = router.predict_proba(probe)
    router.save_pretrained(tmp_path / "router")
    metadata = json.loads((tmp_path / "router" / "router.json").read_text())
    assert (
        metadata["tasks"] == router.tasks
        and set(router.tasks) == set(TASKS[:3])
        and metadata["expansion_dim"] == 512
        and metadata["seed"] == 3
    )

    loaded = AnalyticRouter.from_pretrained(tmp_path / "router")
    assert loaded.encoder is not encoder
    np.testing.assert_array_equal(loaded.predict_proba(probe), before)
    # a reloaded router goes on learning exactly like the original
    router.add_task("stack_tomatoes", _pairs(instructions, ["stack_tomatoes"])[0])
    loaded.add_task("stack_tomatoes", _pairs(instructions, ["stack_tomatoes"])[0])
    np.testing.assert_array_equal(loaded.weights, router.weights)


def test_inference_only_router_routes_the_same_but_cannot_learn(encoder, instructions, tmp_path):
    router = _router(encoder)
    router.fit(*_pairs(instructions, TASKS[:2]))
    router.save_pretrained(tmp_path / "full")
    router.save_pretrained(tmp_path / "small", learning_state=False)
    full_size = (tmp_path / "full" / "router.safetensors").stat().st_size
    small_size = (tmp_path / "small" / "router.safetensors").stat().st_size
    assert small_size < full_size / 2
    small = AnalyticRouter.from_pretrained(tmp_path / "small")
    probe = ["grab the corn", "banana into the basket"]
    np.testing.assert_array_equal(small.predict_proba(probe), router.predict_proba(probe))
    with pytest.raises(RouterCannotLearnError, match="inference only"):
        small.add_task("stack_cans", ["stack the cans"])
    with pytest.raises(RouterCannotLearnError, match="inference only"):
        small.remove_task("pick_corn")


def test_loading_refuses_wrong_version_and_wrong_shapes(encoder, instructions, tmp_path):
    router = _router(encoder)
    router.fit(*_pairs(instructions, TASKS[:2]))
    folder = router.save_pretrained(tmp_path / "router")
    meta_path = folder / "router.json"
    metadata = json.loads(meta_path.read_text())

    meta_path.write_text(json.dumps(metadata | {"format_version": 99}))
    with pytest.raises(RouterFileError, match="format_version 99"):
        AnalyticRouter.from_pretrained(folder)

    meta_path.write_text(json.dumps(metadata | {"expansion_dim": 256}))
    with pytest.raises(RouterFileError, match=r"'expansion.weight' has shape \(384, 512\)"):
        AnalyticRouter.from_pretrained(folder)

    meta_path.write_text(
        json.dumps(
            metadata
            | {"tasks": [*TASKS[:2], "extra"], "instructions": metadata["instructions"] | {"extra": []}}
        )
    )
    with pytest.raises(RouterFileError, match="'weights' has shape"):
        AnalyticRouter.from_pretrained(folder)

    (folder / "router.safetensors").unlink()
    with pytest.raises(RouterFileError, match=r"router\.safetensors is missing"):
        AnalyticRouter.from_pretrained(folder)


def test_load_from_a_hub_repo_id_downloads_only_the_router_files(encoder, instructions, tmp_path):
    router = _router(encoder)
    router.fit(*_pairs(instructions, TASKS[:2]))
    folder = router.save_pretrained(tmp_path / "snapshot")
    with mock.patch("huggingface_hub.snapshot_download", return_value=str(folder)) as download:
        loaded = AnalyticRouter.from_pretrained("someone/ats-router", revision="v1")
    download.assert_called_once()
    kwargs = download.call_args.kwargs
    assert kwargs["repo_id"] == "someone/ats-router" and kwargs["revision"] == "v1"
    assert set(kwargs["allow_patterns"]) == {"router.json", "router.safetensors"}
    assert loaded.tasks == router.tasks


def test_other_transformers_encoders_work_including_encoder_decoder(tmp_path):
    """A tiny T5 (encoder-decoder) saved locally: the router uses its encoder only."""
    from transformers import AutoTokenizer, T5Config, T5Model

    from lerobot_ats.router import TextEncoder
    from lerobot_ats.router.encoder import DEFAULT_ENCODER, resolve_encoder_path

    tokenizer = AutoTokenizer.from_pretrained(resolve_encoder_path(DEFAULT_ENCODER))
    config = T5Config(
        vocab_size=tokenizer.vocab_size,
        d_model=32,
        d_kv=8,
        d_ff=64,
        num_layers=2,
        num_decoder_layers=1,
        num_heads=4,
        decoder_start_token_id=0,
    )
    T5Model(config).save_pretrained(tmp_path / "tiny-t5")
    tokenizer.save_pretrained(tmp_path / "tiny-t5")
    t5 = TextEncoder(str(tmp_path / "tiny-t5"))
    assert t5.feature_dim == 32
    router = AnalyticRouter.create(t5, expansion_dim=64)
    router.fit(["pick the banana", "stack the cans"], ["pick_banana", "stack_cans"])
    assert router.predict(["pick the banana"]) == ["pick_banana"]
    router.save_pretrained(tmp_path / "router")
    reloaded = AnalyticRouter.from_pretrained(tmp_path / "router")
    assert reloaded.encoder.name_or_path == str(tmp_path / "tiny-t5")
    np.testing.assert_array_equal(reloaded.scores(["stack the cans"]), router.scores(["stack the cans"]))


def test_features_of_an_instruction_do_not_depend_on_its_batch(encoder):
    alone = encoder._encode_one("pick up the corn")
    encoder.clear_cache()
    batch = encoder.encode(["a much longer instruction about stacking the tomatoes", "pick up the corn"])
    np.testing.assert_array_equal(batch[1], alone)
