"""What ATS costs on top of its experts, measured in one run so that the ratios compare like with like.

Prints: the time per control step of ATS ``select_action`` (with its processors) against the
same expert called bare (with the expert's own processors), at batch 1 and 8; the peak memory
of a 20-expert library with every expert loaded against ``max_loaded_experts=2``; and the time
to add a task to a 20-task library.

    python benchmarks/ats_overhead.py [--steps 300] [--image-size 96]
"""

from __future__ import annotations

import argparse
import gc
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")

import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.policies.act.configuration_act import ACTConfig
from tqdm.auto import tqdm

from lerobot_ats.instructions import load_instructions
from lerobot_ats.policy import ATSConfig, ATSPolicy, ExpertSource, make_ats_pre_post_processors
from lerobot_ats.policy.experts import create_expert

TASKS = load_instructions().tasks


def features(image_size: int) -> tuple[dict, dict]:
    inputs = {
        "observation.state": PolicyFeature(FeatureType.STATE, (7,)),
        "observation.images.wrist": PolicyFeature(FeatureType.VISUAL, (3, image_size, image_size)),
        "observation.images.exterior": PolicyFeature(FeatureType.VISUAL, (3, image_size, image_size)),
    }
    return inputs, {"action": PolicyFeature(FeatureType.ACTION, (7,))}


def stats(inputs: dict, outputs: dict) -> dict:
    result = {}
    for key, feature in {**inputs, **outputs}.items():
        shape = (3, 1, 1) if feature.type is FeatureType.VISUAL else feature.shape
        result[key] = {
            "mean": torch.zeros(shape),
            "std": torch.ones(shape),
            "min": -torch.ones(shape),
            "max": torch.ones(shape),
        }
    return result


def act_config(inputs: dict, outputs: dict, dim_model: int = 512) -> ACTConfig:
    """ACT with its defaults (chunk 100, ResNet-18 backbone, no pretrained weights)."""
    config = ACTConfig(device="cpu", pretrained_backbone_weights=None, dim_model=dim_model)
    config.input_features, config.output_features = dict(inputs), dict(outputs)
    return config


def make_library(directory: Path, n_tasks: int, image_size: int, dim_model: int) -> None:
    """A library of ``n_tasks`` ACT experts (random weights: timing and memory do not depend on them)."""
    inputs, outputs = features(image_size)
    config = ATSConfig(device="cpu", expansion_dim=1024)
    config.input_features, config.output_features = inputs, outputs
    policy = ATSPolicy(config)
    data = load_instructions()
    experts = {}
    for task_index in tqdm(range(n_tasks), desc=f"building a {n_tasks}-expert library"):
        task = TASKS[task_index % len(TASKS)] + ("" if task_index < len(TASKS) else f"_{task_index}")
        expert = create_expert(task, act_config(inputs, outputs, dim_model), stats(inputs, outputs))
        texts = [t for t, k in data.train if k == TASKS[task_index % len(TASKS)]]
        texts = texts if task_index < len(TASKS) else [f"{t} (variant {task_index})" for t in texts]
        policy.library.add_task(task, texts, None, "act", expert.parameter_count())
        experts[task] = expert
    policy.library.save(directory, in_memory=experts, write_extra=lambda d: config._save_pretrained(d))


def observation(batch: int, image_size: int, instructions: list[str]) -> dict:
    return {
        "observation.state": torch.randn(batch, 7),
        "observation.images.wrist": torch.rand(batch, 3, image_size, image_size),
        "observation.images.exterior": torch.rand(batch, 3, image_size, image_size),
        "task": instructions,
    }


def step_times(
    library: Path, batch: int, image_size: int, steps: int, rounds: int = 15
) -> tuple[float, float, float]:
    """Seconds per step: ATS with its processors, the routed expert bare with its own, and the part
    of each ATS step spent inside the expert's own calls. Medians over ``rounds`` alternating rounds
    of ``steps`` steps; the last figure is paired with the first, in the same steps."""
    policy = ATSPolicy.from_pretrained(library)
    pre, post = make_ats_pre_post_processors(policy.config)
    instruction = policy.router.task_instructions[policy.router.tasks[0]][0]
    obs = [observation(batch, image_size, [instruction] * batch) for _ in range(8)]
    expert = policy.expert(policy.router.tasks[0])
    results: dict[str, list[float]] = {"ats": [], "bare": [], "inside": []}
    inside = [0.0]  # time ATS spends inside the expert's own calls, measured in the ATS rounds

    def timed(fn):
        def wrapper(*args, **kwargs):
            start = time.perf_counter()
            out = fn(*args, **kwargs)
            inside[0] += time.perf_counter() - start
            return out

        return wrapper

    originals = (expert.preprocessor, expert.policy.select_action, expert.postprocessor)
    for name in ["ats", "bare"] * rounds:
        policy.reset()
        expert.policy.reset()
        inside[0] = 0.0
        if name == "ats":
            expert.preprocessor, expert.policy.select_action, expert.postprocessor = map(timed, originals)
        start = time.perf_counter()
        with torch.inference_mode():
            for i in range(steps):
                if name == "ats":
                    post(policy.select_action(pre(obs[i % 8])))
                else:
                    expert.postprocessor(expert.policy.select_action(expert.preprocessor(obs[i % 8])))
        results[name].append((time.perf_counter() - start) / steps)
        if name == "ats":
            results["inside"].append(inside[0] / steps)
            expert.preprocessor, expert.policy.select_action, expert.postprocessor = originals
    return tuple(statistics.median(results[k]) for k in ("ats", "bare", "inside"))


MEMORY_SCRIPT = """
import sys
from lerobot.configs import PreTrainedConfig
from lerobot_ats.policy import ATSPolicy
library, limit = sys.argv[1], sys.argv[2]
config = PreTrainedConfig.from_pretrained(library)
config.max_loaded_experts = None if limit == "none" else int(limit)
policy = ATSPolicy.from_pretrained(library, config=config)
for task in policy.router.tasks:
    policy.expert(task)
# VmHWM is this process's own peak (ru_maxrss would carry over the parent's across exec)
peak_kib = next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmHWM"))
print("RESULT", peak_kib / 1024, len(policy.loaded_experts()))
"""


def peak_memory_mib(library: Path, limit: str) -> tuple[float, int]:
    """Peak RSS of a fresh process that loads the library and uses every expert once."""
    run = subprocess.run(
        [sys.executable, "-c", MEMORY_SCRIPT, str(library), limit], capture_output=True, text=True, check=True
    )
    result = next(line for line in run.stdout.splitlines() if line.startswith("RESULT")).split()
    return float(result[1]), int(result[2])


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=200, help="control steps per round (chunk is 100)")
    parser.add_argument("--image-size", type=int, default=96)
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="ats-bench-"))
    try:
        make_library(work / "one", 2, args.image_size, dim_model=512)
        size = f"{args.image_size}x{args.image_size}"
        print(f"\n## select_action per control step (default ACT, 2 cameras {size}, chunk 100)")
        print("| batch | expert bare | ATS | ATS / bare | ATS's own work per step (paired) |")
        print("|---|---|---|---|---|")
        for batch in (1, 8):
            ats, bare, inside = step_times(work / "one", batch, args.image_size, args.steps)
            own = ats - inside
            print(
                f"| {batch} | {bare * 1e3:.3f} ms | {ats * 1e3:.3f} ms | {ats / bare:.3f} | "
                f"{own * 1e6:.0f} us = {100 * own / inside:.1f} % of the expert's |"
            )

        make_library(work / "twenty", 20, args.image_size, dim_model=256)
        print("\n## Peak memory of a 20-expert library (ACT, dim_model 256), every expert used once")
        print("| max_loaded_experts | peak RSS (MiB) | experts loaded at the end |")
        print("|---|---|---|")
        for limit in ("none", "2"):
            rss, loaded = peak_memory_mib(work / "twenty", limit)
            print(f"| {limit} | {rss:.0f} | {loaded} |")

        policy = ATSPolicy.from_pretrained(work / "twenty")
        inputs, outputs = features(args.image_size)
        expert = create_expert("new_task", act_config(inputs, outputs, 256), stats(inputs, outputs))
        expert.save(work / "new_expert")
        texts = [f"do the new thing number {i}" for i in range(102)]
        policy.router.encoder.encode(texts, progress=False)
        gc.collect()
        start = time.perf_counter()
        policy.library.add_task(
            "new_task", texts, ExpertSource(path=str(work / "new_expert")), "act", expert.parameter_count()
        )
        router_s = time.perf_counter() - start
        policy.save_pretrained(work / "twenty")
        total_s = time.perf_counter() - start
        print(
            f"\n## Adding a task (102 instructions) to a 20-task library (d_e = "
            f"{policy.router.expansion.expansion_dim})"
        )
        print(f"router update: {router_s:.3f} s; with the atomic rewrite of the library: {total_s:.3f} s")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
