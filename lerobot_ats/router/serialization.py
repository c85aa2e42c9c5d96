"""Saving and loading an :class:`AnalyticRouter`: tensors in safetensors, metadata in JSON."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from safetensors.numpy import load_file, save_file

from lerobot_ats.files import replace_file
from lerobot_ats.hub import resolve_folder
from lerobot_ats.router.encoder import TextEncoder
from lerobot_ats.router.expansion import FeatureExpansion
from lerobot_ats.router.ridge import RidgeState
from lerobot_ats.router.router import AnalyticRouter

FORMAT_VERSION = 1
METADATA_FILE = "router.json"
TENSORS_FILE = "router.safetensors"


class RouterFileError(ValueError):
    """A saved router that this version cannot read: wrong version, missing or misshapen tensors."""


def save_router(router: AnalyticRouter, directory: str | Path, learning_state: bool = True) -> Path:
    """Write ``router.json`` and ``router.safetensors`` into ``directory``.

    With ``learning_state=False`` the learning state (``R``, the correlation matrices and
    the per-task features) is left out: the files are much smaller and route identically,
    but cannot learn or forget.
    Each file is written to a temporary name first and moved into place.
    """
    if learning_state and not router.can_learn:
        raise ValueError("this router has no learning state to save; use learning_state=False")
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    tensors = {
        "expansion.weight": router.expansion.weight,
        "expansion.bias": router.expansion.bias,
        "weights": router.weights,
    }
    if learning_state:
        tensors["inverse_autocorrelation"] = router.state.inverse
        tensors["autocorrelation"] = router.state.gram
        tensors["cross_correlation"] = router.state.cross
        for i, task in enumerate(router.tasks):
            tensors[f"task_features.{i}"] = router.task_features[task]
    metadata = {
        "format_version": FORMAT_VERSION,
        "tasks": router.tasks,
        "encoder": router.encoder.name_or_path,
        "encoder_revision": router.encoder.revision,
        "feature_dim": router.expansion.input_dim,
        "expansion_dim": router.expansion.expansion_dim,
        "gamma": router.gamma,
        "seed": router.expansion.seed,
        "threshold": router.threshold,
        "background_instructions": router.background_instructions,
        "learning_state": learning_state,
        "instructions": {task: router.task_instructions.get(task, []) for task in router.tasks},
    }
    replace_file(
        directory / TENSORS_FILE,
        lambda path: save_file({k: np.ascontiguousarray(v) for k, v in tensors.items()}, str(path)),
    )
    replace_file(directory / METADATA_FILE, lambda path: path.write_text(json.dumps(metadata, indent=2)))
    return directory


def load_router(
    path_or_repo_id: str | Path,
    revision: str | None = None,
    device: str = "cpu",
    encoder: TextEncoder | None = None,
) -> AnalyticRouter:
    """Load a router from a local folder or a Hub repo id, checking version and shapes.

    ``encoder`` overrides the one named in the metadata (to share one encoder between routers).
    """
    directory = resolve_folder(path_or_repo_id, revision, allow_patterns=[METADATA_FILE, TENSORS_FILE])
    meta_path, tensor_path = directory / METADATA_FILE, directory / TENSORS_FILE
    for path in (meta_path, tensor_path):
        if not path.is_file():
            raise RouterFileError(f"{directory} is not a saved router: {path.name} is missing")
    metadata = json.loads(meta_path.read_text())
    version = metadata.get("format_version")
    if version != FORMAT_VERSION:
        raise RouterFileError(
            f"{meta_path} has format_version {version!r}; this lerobot-ats reads version {FORMAT_VERSION}"
        )
    tensors = load_file(str(tensor_path))
    tasks = list(metadata["tasks"])
    d_f, d_e, k = metadata["feature_dim"], metadata["expansion_dim"], len(tasks)
    expected = {"expansion.weight": (d_f, d_e), "expansion.bias": (d_e,), "weights": (d_e, k)}
    if metadata["learning_state"]:
        expected["inverse_autocorrelation"] = (d_e, d_e)
        expected["autocorrelation"] = (d_e, d_e)
        expected["cross_correlation"] = (d_e, k)
        for i, task in enumerate(tasks):
            expected[f"task_features.{i}"] = (len(metadata["instructions"][task]), d_f)
    for name, shape in expected.items():
        if name not in tensors:
            raise RouterFileError(f"{tensor_path} has no tensor {name!r} (expected shape {shape})")
        if tuple(tensors[name].shape) != shape:
            raise RouterFileError(
                f"{tensor_path}: tensor {name!r} has shape {tuple(tensors[name].shape)}, "
                f"but {METADATA_FILE} implies {shape}"
            )
    if encoder is None:
        encoder = TextEncoder(metadata["encoder"], device=device, revision=metadata.get("encoder_revision"))
    expansion = FeatureExpansion(tensors["expansion.weight"], tensors["expansion.bias"], metadata["seed"])
    router = AnalyticRouter(
        encoder,
        expansion,
        gamma=metadata["gamma"],
        threshold=metadata["threshold"],
    )
    router.background_instructions = list(metadata["background_instructions"])
    router.tasks = tasks
    router.weights = tensors["weights"]
    router.task_instructions = {task: list(metadata["instructions"][task]) for task in tasks}
    if metadata["learning_state"]:
        router.state = RidgeState(
            tensors["inverse_autocorrelation"],
            tensors["autocorrelation"],
            tensors["cross_correlation"],
            router.weights,
        )
        router.task_features = {task: tensors[f"task_features.{i}"] for i, task in enumerate(tasks)}
    else:
        router.state = None
    return router
