"""The router's continual-learning benchmark (the paper's Table 2 protocol, with baselines).

A base phase learns several tasks at once; each later phase adds new tasks only, with no
access to earlier phases' data. After every phase each method is scored on the
cumulative test set. All methods share one encoder (and its cache) and, where they use
it, the router's own random expansion, so only the learning rule differs.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from lerobot_ats.evaluation.continual_metrics import (
    average_accuracy,
    average_forgetting,
    first_task_forgetting,
)
from lerobot_ats.evaluation.open_set import choose_threshold, open_set_scores
from lerobot_ats.evaluation.router_baselines import GradientHead, JointRidge, NearestClassMean
from lerobot_ats.instructions import InstructionSet
from lerobot_ats.router.encoder import TextEncoder
from lerobot_ats.router.expansion import FeatureExpansion
from lerobot_ats.router.ridge import one_hot, ridge_weights
from lerobot_ats.router.router import (
    DEFAULT_BATCH_SIZE,
    DEFAULT_EXPANSION_DIM,
    DEFAULT_GAMMA,
    AnalyticRouter,
)


@dataclass(frozen=True)
class PhaseProtocol:
    """How a dataset's tasks are split into phases: a base phase, then equal increments."""

    base_tasks: int
    tasks_per_phase: int

    def groups(self, ordered_tasks: Sequence[str]) -> list[list[str]]:
        rest = len(ordered_tasks) - self.base_tasks
        if rest < 0 or rest % self.tasks_per_phase:
            raise ValueError(
                f"{len(ordered_tasks)} tasks do not split into a base of {self.base_tasks} "
                f"plus phases of {self.tasks_per_phase}"
            )
        groups = [list(ordered_tasks[: self.base_tasks])]
        for start in range(self.base_tasks, len(ordered_tasks), self.tasks_per_phase):
            groups.append(list(ordered_tasks[start : start + self.tasks_per_phase]))
        return groups


@dataclass
class BenchmarkConfig:
    """Settings of one benchmark run (recorded in ``results.json``)."""

    seeds: int = 5
    expansion_dim: int = DEFAULT_EXPANSION_DIM
    gamma: float = DEFAULT_GAMMA
    batch_size: int = DEFAULT_BATCH_SIZE
    expansion_dims: list[int] = field(default_factory=lambda: [512, 1024, 2048, 4096, 8192])
    gammas: list[float] = field(default_factory=lambda: [0.01, 0.1, 1.0, 10.0])
    replay_per_class: int = 10
    mlp_hidden_dim: int = 256
    epochs: int = 30


METHOD_LABELS = {
    "ats": "ATS (RLS, ours)",
    "joint_ridge": "joint ridge refit (upper bound)",
    "finetune_linear": "linear head, fine-tuned, no replay",
    "finetune_mlp": "MLP head, fine-tuned, no replay",
    "replay_mlp": "MLP head, fine-tuned, replay buffer",
    "ncm": "nearest class mean",
}


# Few-task libraries, where rejection is hardest for a closed-set classifier.
OPEN_SET_SUBSETS = (("pick_banana", "pick_corn"),)


def restrict(dataset: InstructionSet, tasks: Sequence[str]) -> InstructionSet:
    """The dataset limited to some of its tasks."""
    keep = set(tasks)
    return InstructionSet(
        dataset.name,
        [t for t in dataset.tasks if t in keep],
        [p for p in dataset.train if p[1] in keep],
        [p for p in dataset.test if p[1] in keep],
    )


def task_order(tasks: Sequence[str], seed: int) -> list[str]:
    """Seed 0 keeps the dataset's order; other seeds shuffle it reproducibly."""
    if seed == 0:
        return list(tasks)
    return [tasks[i] for i in np.random.default_rng(seed).permutation(len(tasks))]


def _pairs_of(pairs: list[tuple[str, str]], tasks: Sequence[str]) -> tuple[list[str], list[str]]:
    wanted = set(tasks)
    chosen = [(text, task) for text, task in pairs if task in wanted]
    return [t for t, _ in chosen], [k for _, k in chosen]


def run_order(
    dataset: InstructionSet,
    order: list[str],
    protocol: PhaseProtocol,
    encoder: TextEncoder,
    config: BenchmarkConfig,
    seed: int,
    expansion_dim: int,
    baselines: bool = True,
) -> dict:
    """One class order: every method through every phase; accuracy matrices and diffs vs joint."""
    groups = protocol.groups(order)
    class_index = {task: i for i, task in enumerate(order)}
    expansion = FeatureExpansion.random(encoder.feature_dim, expansion_dim, seed)
    router = AnalyticRouter(encoder, expansion, gamma=config.gamma)
    learners = [JointRidge(expansion, config.gamma)]
    if baselines:
        d_f = encoder.feature_dim
        learners += [
            GradientHead(
                "finetune_linear", expansion_dim, transform=expansion, epochs=config.epochs, seed=seed
            ),
            GradientHead("finetune_mlp", d_f, config.mlp_hidden_dim, epochs=config.epochs, seed=seed),
            GradientHead(
                "replay_mlp",
                d_f,
                config.mlp_hidden_dim,
                replay_per_class=config.replay_per_class,
                epochs=config.epochs,
                seed=seed,
            ),
            NearestClassMean(),
        ]
    names = ["ats"] + [learner.name for learner in learners]
    n = len(groups)
    matrices = {name: np.full((n, n), np.nan) for name in names}
    cumulative = {name: np.zeros(n) for name in names}
    max_abs_diff = max_rel_diff = 0.0
    agreement = []
    test_by_group = [_pairs_of(dataset.test, group) for group in groups]
    for k, group in enumerate(groups):
        texts, tasks = _pairs_of(dataset.train, group)
        if k == 0:
            router.fit(texts, tasks)
        else:
            router.partial_fit(texts, tasks, batch_size=config.batch_size)
        features = encoder.encode(texts, progress=False)
        labels = np.array([class_index[t] for t in tasks])
        n_classes = sum(len(g) for g in groups[: k + 1])
        for learner in learners:
            learner.learn_phase(features, labels, n_classes)
        joint = learners[0].weights[:, [class_index[t] for t in router.tasks]]
        diff = np.abs(router.weights - joint).max()
        max_abs_diff = max(max_abs_diff, float(diff))
        max_rel_diff = max(max_rel_diff, float(diff / np.abs(joint).max()))

        seen_texts, seen_tasks = _pairs_of(dataset.test, [t for g in groups[: k + 1] for t in g])
        truth = np.array([class_index[t] for t in seen_tasks])
        seen_features = encoder.encode(seen_texts, progress=False)
        predictions = {"ats": np.array([class_index[t] for t in router.predict(seen_texts)])}
        for learner in learners:
            predictions[learner.name] = learner.predict(seen_features)
        agreement.append(float(np.mean(predictions["ats"] == predictions["joint_ridge"])))
        group_of = np.array([next(j for j, g in enumerate(groups) if t in g) for t in seen_tasks])
        for name, predicted in predictions.items():
            correct = predicted == truth
            cumulative[name][k] = 100.0 * correct.mean()
            for j in range(k + 1):
                matrices[name][k, j] = 100.0 * correct[group_of == j].mean()
    last_texts, last_tasks = _pairs_of(dataset.test, order)
    final_correct = int(sum(p == t for p, t in zip(router.predict(last_texts), last_tasks, strict=True)))
    return {
        "matrices": matrices,
        "accuracy": cumulative,
        "max_abs_diff_vs_joint": max_abs_diff,
        "max_rel_diff_vs_joint": max_rel_diff,
        "prediction_agreement_vs_joint": float(min(agreement)),
        "final_correct": final_correct,
        "final_total": len(last_tasks),
        "test_sizes": [len(t[0]) for t in test_by_group],
    }


def summarise(runs: list[dict]) -> dict:
    """Mean over class orders of every method's per-phase figures."""
    methods = {}
    for name in runs[0]["accuracy"]:
        accuracy = np.array([run["accuracy"][name] for run in runs])
        forgetting = np.array([first_task_forgetting(run["matrices"][name]) for run in runs])
        avg_forgetting = np.array([average_forgetting(run["matrices"][name]) for run in runs])
        methods[name] = {
            "accuracy": accuracy.mean(axis=0).round(4).tolist(),
            "accuracy_std": accuracy.std(axis=0).round(4).tolist(),
            "forgetting": forgetting.mean(axis=0).round(4).tolist(),
            "average_forgetting": avg_forgetting.mean(axis=0).round(4).tolist(),
            "average_accuracy": round(float(np.mean([average_accuracy(a) for a in accuracy])), 4),
        }
    return {
        "methods": methods,
        "max_abs_diff_vs_joint": max(run["max_abs_diff_vs_joint"] for run in runs),
        "max_rel_diff_vs_joint": max(run["max_rel_diff_vs_joint"] for run in runs),
        "prediction_agreement_vs_joint": min(run["prediction_agreement_vs_joint"] for run in runs),
        "final_correct": [run["final_correct"] for run in runs],
        "final_total": runs[0]["final_total"],
    }


def cross_validate_gamma(
    dataset: InstructionSet,
    encoder: TextEncoder,
    expansion_dim: int,
    gammas: Sequence[float],
    folds: int = 5,
    seed: int = 0,
) -> list[dict]:
    """K-fold accuracy of the joint ridge router on the training split only, for each gamma."""
    features = encoder.encode([t for t, _ in dataset.train], progress=False)
    index = {task: i for i, task in enumerate(dataset.tasks)}
    labels = np.array([index[k] for _, k in dataset.train])
    X = FeatureExpansion.random(encoder.feature_dim, expansion_dim, seed)(features)
    fold = np.random.default_rng(seed).integers(0, folds, len(labels))
    rows = []
    for gamma in gammas:
        correct = 0
        for f in range(folds):
            fit, held = fold != f, fold == f
            W = ridge_weights(X[fit], one_hot(labels[fit], len(dataset.tasks)), gamma)
            correct += int(((X[held] @ W).argmax(axis=1) == labels[held]).sum())
        rows.append({"gamma": gamma, "cv_accuracy": round(100.0 * correct / len(labels), 4)})
    return rows


def open_set_evaluation(
    dataset: InstructionSet,
    unknown_train: list[str],
    unknown_test: list[str],
    encoder: TextEncoder,
    config: BenchmarkConfig,
    holdout_fraction: float = 0.2,
    background_fraction: float = 0.7,
    seed: int = 0,
) -> dict:
    """Choose the rejection threshold on held-out training data, then score it on the test split.

    Calibration: a router is fit on the training split minus a held-out part of every task
    (and, as background, on part of the unknown instructions' training split); the
    threshold is chosen on the held-out known instructions and the rest of the unknown
    training split. Test: the router refit on the whole training split (and all unknown
    training instructions as background) is scored with that threshold on the test split
    and on the unknown test split. The same is done without background, for comparison.
    """
    rng = np.random.default_rng(seed)
    fit_pairs, held_pairs = [], []
    for task in dataset.tasks:
        rows = [pair for pair in dataset.train if pair[1] == task]
        size = max(1, round(holdout_fraction * len(rows)))
        held = set(rng.choice(len(rows), size=size, replace=False).tolist())
        for i, pair in enumerate(rows):
            (held_pairs if i in held else fit_pairs).append(pair)
    order = rng.permutation(len(unknown_train))
    cut = round(background_fraction * len(unknown_train))
    background_fit = [unknown_train[i] for i in order[:cut]]
    unknown_calibration = [unknown_train[i] for i in order[cut:]]

    def confidences(pairs_to_fit, background, known_pairs, unknown):
        expansion = FeatureExpansion.random(encoder.feature_dim, config.expansion_dim, seed)
        router = AnalyticRouter(encoder, expansion, gamma=config.gamma)
        router.fit([t for t, _ in pairs_to_fit], [k for _, k in pairs_to_fit], background=background)
        known = router.route([t for t, _ in known_pairs])
        known_conf = np.array([d.confidence for d in known])
        known_correct = np.array([d.best_task == k for d, (_, k) in zip(known, known_pairs, strict=True)])
        unknown_conf = np.array([d.confidence for d in router.route(unknown)])
        return known_conf, known_correct, unknown_conf

    results = {}
    for name, calibration_background, test_background in (
        ("with_background", background_fit, unknown_train),
        ("without_background", [], []),
    ):
        calibration_unknown = unknown_calibration if calibration_background else unknown_train
        threshold = choose_threshold(
            *confidences(fit_pairs, calibration_background, held_pairs, calibration_unknown)
        )
        scores = open_set_scores(
            threshold, *confidences(dataset.train, test_background, dataset.test, unknown_test)
        )
        results[name] = {k: round(v, 4) for k, v in scores.items()}
    return {
        "threshold": results["with_background"]["threshold"],
        "calibration": {
            "held_out_known": len(held_pairs),
            "background": len(background_fit),
            "unknown": len(unknown_calibration),
        },
        "test": results["with_background"] | {"unknown": len(unknown_test)},
        "test_without_background": results["without_background"],
    }


def run_benchmark(
    datasets: dict[str, tuple[InstructionSet, PhaseProtocol]],
    encoder: TextEncoder,
    config: BenchmarkConfig,
    unknown: tuple[list[str], list[str]] | None = None,
    sweep_dataset: str | None = None,
) -> dict:
    """Run every dataset over ``config.seeds`` class orders; optionally the d_e sweep and open-set test."""
    results: dict = {"config": asdict(config), "datasets": {}}
    every_text = [text for dataset, _ in datasets.values() for text, _ in dataset.train + dataset.test]
    encoder.encode(every_text + [text for split in unknown or () for text in split], progress=True)
    jobs = [(name, seed) for name in datasets for seed in range(config.seeds)]
    runs: dict[str, list[dict]] = {name: [] for name in datasets}
    for name, seed in tqdm(jobs, desc="class orders", unit="order"):
        dataset, protocol = datasets[name]
        order = task_order(dataset.tasks, seed)
        runs[name].append(run_order(dataset, order, protocol, encoder, config, seed, config.expansion_dim))
    for name, (dataset, protocol) in datasets.items():
        summary = summarise(runs[name])
        groups = protocol.groups(dataset.tasks)
        summary.update(
            tasks=dataset.tasks,
            phases=len(groups),
            protocol=asdict(protocol),
            orders=[task_order(dataset.tasks, seed) for seed in range(config.seeds)],
            train_size=len(dataset.train),
            test_size=len(dataset.test),
            gamma_cv=cross_validate_gamma(dataset, encoder, config.expansion_dim, config.gammas),
        )
        results["datasets"][name] = summary
    if sweep_dataset is not None and config.expansion_dims:
        dataset, protocol = datasets[sweep_dataset]
        sweep = []
        jobs = [(d, seed) for d in config.expansion_dims for seed in range(config.seeds)]
        by_dim: dict[int, list[np.ndarray]] = {d: [] for d in config.expansion_dims}
        for d, seed in tqdm(jobs, desc="expansion sweep", unit="order"):
            run = run_order(
                dataset, task_order(dataset.tasks, seed), protocol, encoder, config, seed, d, baselines=False
            )
            by_dim[d].append(run["accuracy"]["ats"])
        for d, accuracies in by_dim.items():
            accuracies = np.array(accuracies)
            sweep.append(
                {
                    "expansion_dim": d,
                    "r_mib": d * d * 8 / 2**20,
                    "final_accuracy": round(float(accuracies[:, -1].mean()), 4),
                    "average_accuracy": round(float(accuracies.mean()), 4),
                }
            )
        results["expansion_dim_sweep"] = {"dataset": sweep_dataset, "rows": sweep}
    if unknown is not None and sweep_dataset is not None:
        dataset = datasets[sweep_dataset][0]
        results["open_set"] = {"all tasks": open_set_evaluation(dataset, *unknown, encoder, config)}
        for subset in OPEN_SET_SUBSETS:
            if set(subset) <= set(dataset.tasks):
                results["open_set"][" + ".join(subset)] = open_set_evaluation(
                    restrict(dataset, subset), *unknown, encoder, config
                )
    return results


def markdown_report(results: dict) -> str:
    """Tables of per-phase accuracy and forgetting, the d_e sweep and the open-set figures."""
    lines = []
    for name, data in results["datasets"].items():
        phases = data["phases"]
        header = (
            ["method"]
            + ["base"]
            + [f"IL {k}" for k in range(1, phases)]
            + ["avg acc", "final F", "final avg F"]
        )
        lines += [
            f"### {name}: accuracy (%) on the cumulative test set, mean over {len(data['orders'])} orders",
            "",
        ]
        lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for method, m in data["methods"].items():
            row = [METHOD_LABELS.get(method, method)] + [f"{a:.2f}" for a in m["accuracy"]]
            row += [
                f"{m['average_accuracy']:.2f}",
                f"{m['forgetting'][-1]:.2f}",
                f"{m['average_forgetting'][-1]:.2f}",
            ]
            lines.append("| " + " | ".join(row) + " |")
        lines += [
            "",
            f"ATS vs joint ridge: max |W_rls - W_joint| = {data['max_abs_diff_vs_joint']:.3g} "
            f"(relative {data['max_rel_diff_vs_joint']:.3g}); prediction agreement "
            f"{100 * data['prediction_agreement_vs_joint']:.2f} %; final test correct per order: "
            f"{data['final_correct']} of {data['final_total']}",
            "",
        ]
    lines += ["### gamma: 5-fold cross-validation on each training split (test data unused)", ""]
    names = list(results["datasets"])
    lines += ["| gamma | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for i, row in enumerate(results["datasets"][names[0]]["gamma_cv"]):
        cells = [f"{results['datasets'][n]['gamma_cv'][i]['cv_accuracy']:.2f}" for n in names]
        lines.append(f"| {row['gamma']:g} | " + " | ".join(cells) + " |")
    lines.append("")
    if "expansion_dim_sweep" in results:
        sweep = results["expansion_dim_sweep"]
        lines += [
            f"### ATS accuracy against d_e ({sweep['dataset']})",
            "",
            "| d_e | R (MiB) | final acc | avg acc |",
        ]
        lines.append("|---|---|---|---|")
        for row in sweep["rows"]:
            cells = [str(row["expansion_dim"]), f"{row['r_mib']:.0f}", f"{row['final_accuracy']:.2f}"]
            lines.append("| " + " | ".join([*cells, f"{row['average_accuracy']:.2f}"]) + " |")
        lines.append("")
    if "open_set" in results:
        lines += [
            "### Open-set rejection (test split and unknown test instructions)",
            "",
            "| tasks | router | threshold | known routed correctly | known rejected | unknown rejected |",
            "|---|---|---|---|---|---|",
        ]
        for subset, o in results["open_set"].items():
            rows = (("with background", o["test"]), ("without background", o["test_without_background"]))
            for label, t in rows:
                lines.append(
                    f"| {subset} | {label} | {t['threshold']:.3f} | {100 * t['known_routed']:.2f} % | "
                    f"{100 * t['known_rejected']:.2f} % | {100 * t['unknown_rejected']:.2f} % |"
                )
        lines += ["", "thresholds chosen on held-out training data, never on the test split", ""]
    return "\n".join(lines)


def plot_accuracy(results: dict, path: Path) -> Path:
    """One column per dataset: cumulative accuracy per phase, a line per method.

    The lower row zooms in on the top of the scale, where the forgetting-free methods lie.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(results["datasets"])
    fig, axes = plt.subplots(
        2, len(names), figsize=(6 * len(names), 7.5), squeeze=False, gridspec_kw={"height_ratios": [3, 2]}
    )
    for column, name in enumerate(names):
        data = results["datasets"][name]
        phases = np.arange(data["phases"])
        for ax, low in ((axes[0][column], 0.0), (axes[1][column], 90.0)):
            for method, m in data["methods"].items():
                style = {"linewidth": 2.5} if method == "ats" else {}
                if method == "joint_ridge":
                    style = {"linestyle": "--", "marker": "x", "markersize": 9}
                ax.errorbar(
                    phases,
                    m["accuracy"],
                    yerr=m["accuracy_std"],
                    capsize=3,
                    label=METHOD_LABELS.get(method, method),
                    **({"marker": "o"} | style),
                )
            ax.set_xticks(phases, ["base"] + [f"IL {k}" for k in phases[1:]])
            ax.set_ylim(low, 100.5)
            ax.grid(alpha=0.3)
        axes[0][column].set_title(f"{name} ({len(data['tasks'])} tasks, {len(data['orders'])} class orders)")
        axes[0][column].set_ylabel("accuracy on cumulative test set (%)")
        axes[1][column].set_ylabel("zoom: 90-100 %")
    axes[0][0].legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_results(results: dict, out_dir: str | Path) -> dict[str, Path]:
    """``results.json``, ``results.md`` and ``accuracy_per_phase.png`` in ``out_dir``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {
        "json": out_dir / "results.json",
        "markdown": out_dir / "results.md",
        "plot": out_dir / "accuracy_per_phase.png",
    }
    paths["json"].write_text(json.dumps(results, indent=2))
    paths["markdown"].write_text(markdown_report(results))
    plot_accuracy(results, paths["plot"])
    return paths
