"""Router speed and memory, measured in one run so that the ratios compare like with like.

Prints: the time to route a cached instruction; the router's own work (expansion and
weights) for one new instruction against the encoder's time for it; the time of
``add_task`` (102 instructions) after 1, 10 and 100 tasks already learned, against a
joint ridge refit on all data; and the memory of R at each d_e.

    python benchmarks/router_speed.py [--expansion-dim 4096] [--add-task-dim 8192] [--tasks 1,10,100]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("HF_HUB_OFFLINE", "1")

import numpy as np
from tqdm.auto import tqdm

from lerobot_ats.instructions import load_instructions
from lerobot_ats.router import AnalyticRouter, FeatureExpansion, TextEncoder
from lerobot_ats.router.ridge import one_hot, ridge_fit, ridge_weights
from lerobot_ats.router.router import DEFAULT_EXPANSION_DIM, DEFAULT_GAMMA


def timed(fn, repeat: int) -> float:
    """Median wall time of ``fn()`` in seconds."""
    samples = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - start)
    return statistics.median(samples)


def routing_figures(encoder: TextEncoder, dim: int) -> None:
    data = load_instructions()
    router = AnalyticRouter(encoder, FeatureExpansion.random(encoder.feature_dim, dim, 0))
    router.fit([t for t, _ in data.train], [k for _, k in data.train])
    cached = data.test[0][0]
    router.route_one(cached)
    cached_s = timed(lambda: router.route_one(cached), 2000)

    fresh = [t for t, _ in data.test[1:201]]
    encoder_s = statistics.median(
        [timed(lambda t=t: encoder._encode_one(t), 1) for t in tqdm(fresh, desc="encoder, one instruction")]
    )
    pooled = encoder.encode(fresh[:1], progress=False)
    router_s = timed(lambda: router.expand(pooled) @ router.weights, 500)
    print(f"\n## Routing (d_e = {dim}, {len(router.tasks)} tasks)")
    print(f"route a cached instruction:            {cached_s * 1e3:8.4f} ms")
    print(f"encoder, one new instruction:          {encoder_s * 1e3:8.3f} ms")
    print(
        f"router's own work, one instruction:    {router_s * 1e3:8.3f} ms "
        f"({100 * router_s / encoder_s:.1f} % of the encoder's time)"
    )


def add_task_figures(encoder: TextEncoder, dim: int, task_counts: list[int], per_task: int = 102) -> None:
    data = load_instructions()
    new_texts = [t for t, k in data.split("all") if k == "pick_corn"][:per_task]
    encoder.encode(new_texts, progress=False)
    rng = np.random.default_rng(0)
    expansion = FeatureExpansion.random(encoder.feature_dim, dim, 0)
    # Old tasks: random pooled features of the encoder's scale, fit in closed form (their
    # values do not change the cost of an update, which depends on shapes alone).
    scale = float(np.abs(encoder.encode(new_texts, progress=False)).mean())
    print(f"\n## Adding a task of {per_task} instructions at d_e = {dim}")
    print("| tasks already learned | add_task (RLS) s | joint refit on all data s |")
    print("|---|---|---|")
    for count in tqdm(task_counts, desc="task counts"):
        old = rng.standard_normal((count * per_task, encoder.feature_dim)) * scale
        labels = np.repeat(np.arange(count), per_task)
        X_old = expansion(old)
        state = ridge_fit(X_old, one_hot(labels, count), DEFAULT_GAMMA)
        router = AnalyticRouter(encoder, expansion)
        router.tasks = [f"task_{i}" for i in range(count)]
        router.state, router.weights = state, state.weights
        start = time.perf_counter()
        router.add_task("pick_corn", new_texts)
        add_s = time.perf_counter() - start
        X_new = expansion(encoder.encode(new_texts, progress=False))
        start = time.perf_counter()
        ridge_weights(
            np.vstack([X_old, X_new]),
            one_hot(np.append(labels, [count] * per_task), count + 1),
            DEFAULT_GAMMA,
        )
        joint_s = time.perf_counter() - start
        print(f"| {count} | {add_s:.3f} | {joint_s:.3f} |")
        del X_old, state, router


def memory_table(dims: list[int]) -> None:
    print("\n## Learning-state memory per d_e")
    print("| d_e | R (MiB) | R + autocorrelation (MiB) | inference-only weights, 10 tasks (KiB) |")
    print("|---|---|---|---|")
    for d in dims:
        print(f"| {d} | {d * d * 8 / 2**20:.0f} | {2 * d * d * 8 / 2**20:.0f} | {d * 10 * 8 / 2**10:.0f} |")


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--expansion-dim", type=int, default=DEFAULT_EXPANSION_DIM)
    parser.add_argument("--add-task-dim", type=int, default=8192)
    parser.add_argument("--tasks", default="1,10,100")
    args = parser.parse_args()
    encoder = TextEncoder()
    routing_figures(encoder, args.expansion_dim)
    if args.add_task_dim != args.expansion_dim:
        routing_figures(encoder, args.add_task_dim)
    add_task_figures(encoder, args.add_task_dim, [int(x) for x in args.tasks.split(",")])
    memory_table([512, 1024, 2048, 4096, 8192])


if __name__ == "__main__":
    main()
