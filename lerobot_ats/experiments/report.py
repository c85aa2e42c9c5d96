"""Table 3 and the continual-learning curve from an experiment's ``results.json``."""

from __future__ import annotations

import json
from pathlib import Path

from lerobot_ats.experiments.scores import TaskScores, average_after_each_stage, backward_transfer
from lerobot_ats.files import replace_text

CONFIGS = ("sequential", "mix", "ats", "expert_alone")
STRATEGIES = ("sequential", "mix", "ats")
# Table 3 of the paper (real robot, 20 trials per task): mean staged score.
PAPER_TABLE3 = {
    ("sequential", "pick_banana"): 23.05,
    ("sequential", "pick_corn"): 48.33,
    ("mix", "pick_banana"): 50.71,
    ("mix", "pick_corn"): 45.71,
    ("ats", "pick_banana"): 66.27,
    ("ats", "pick_corn"): 66.50,
}
CONFIG_LABELS = {
    "sequential": "sequential fine-tuning",
    "mix": "mix (joint multi-task)",
    "ats": "ATS",
    "expert_alone": "expert alone",
}


def evaluation_name(config: str, stage: int, tasks: list[str], task: str) -> str:
    """Which evaluation of ``results.json`` holds ``config``'s policy after ``stage`` tasks.

    With one task every strategy is the first task's expert.
    """
    if config == "expert_alone":
        return f"expert_{task}"
    if config == "ats":
        return f"ats_{stage}"
    if stage == 1:
        return f"expert_{tasks[0]}"
    return {"sequential": "seq", "mix": "mix"}[config] + f"_{stage}"


def task_scores(results: dict, config: str, stage: int, task: str) -> TaskScores:
    tasks = list(results["preset"]["tasks"])
    name = evaluation_name(config, stage, tasks, task)
    try:
        return TaskScores.from_dict(results["evaluations"][name][task])
    except KeyError as error:
        raise KeyError(
            f"results.json has no evaluation {name!r} of task {task!r}: the run is incomplete"
        ) from error


def misrouted(results: dict, stage: int, task: str) -> int | None:
    entry = results.get("routing", {}).get(f"ats_{stage}", {}).get(task)
    return None if entry is None else int(entry["misrouted"])


def table3(results: dict) -> dict:
    """``{"rows": [...]}``: every config on the first two tasks, after both are learned."""
    tasks = list(results["preset"]["tasks"])[:2]
    rows = []
    for config in CONFIGS:
        for task in tasks:
            row = {"config": config, "task": task, **task_scores(results, config, 2, task).summary()}
            paper = PAPER_TABLE3.get((config, task))
            if paper is not None:
                row["paper_score_mean"] = paper
            if config == "ats":
                row["misrouted_trials"] = misrouted(results, 2, task)
            rows.append(row)
    return {"rows": rows, "preset": results["preset"], "machine": results["machine"]}


def table3_markdown(table: dict) -> str:
    """The table as markdown, with the paper's figures beside ours."""
    lines = [
        "| config | task | score (mean ± std) | success rate | wrong object | trials | paper's score |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in table["rows"]:
        paper = row.get("paper_score_mean")
        score = f"{row['score_mean']:.2f} ± {row['score_std']:.2f}"
        paper_cell = "—" if paper is None else f"{paper:.2f}"
        lines.append(
            f"| {CONFIG_LABELS[row['config']]} | {row['task']} | {score} "
            f"| {100 * row['success_rate']:.0f} % | {100 * row['wrong_object_rate']:.0f} % "
            f"| {row['trials']} | {paper_cell} |"
        )
    return "\n".join(lines) + "\n"


def continual(results: dict) -> dict:
    """Score and success matrices per strategy, average after each stage, backward transfer."""
    tasks = list(results["preset"]["tasks"])
    out: dict = {"tasks": tasks, "strategies": {}, "preset": results["preset"], "machine": results["machine"]}
    for config in STRATEGIES:
        scores, success = [], []
        for stage in range(1, len(tasks) + 1):
            row = [task_scores(results, config, stage, t) for t in tasks[:stage]]
            scores.append([r.mean for r in row])
            success.append([r.success_rate for r in row])
        entry = {
            "score_matrix": [[round(v, 2) for v in row] for row in scores],
            "success_matrix": [[round(v, 4) for v in row] for row in success],
            "average_score": [round(a, 2) for a in average_after_each_stage(scores)],
            "average_success": [round(a, 4) for a in average_after_each_stage(success)],
            "nbt_score": round(backward_transfer(scores), 2),
            "nbt_success": round(backward_transfer(success), 4),
        }
        if config == "ats":
            entry["misrouted_trials"] = [
                [misrouted(results, stage, t) for t in tasks[:stage]] for stage in range(1, len(tasks) + 1)
            ]
        out["strategies"][config] = entry
    return out


def continual_markdown(summary: dict) -> str:
    tasks = summary["tasks"]
    lines = [
        "| strategy | " + " | ".join(f"after {t}" for t in tasks) + " | NBT (score) |",
        "|---|" + "---|" * (len(tasks) + 1),
    ]
    for config in STRATEGIES:
        entry = summary["strategies"][config]
        cells = " | ".join(f"{a:.1f}" for a in entry["average_score"])
        lines.append(f"| {CONFIG_LABELS[config]} | {cells} | {entry['nbt_score']:.1f} |")
    return "\n".join(lines) + "\n"


def plot_continual(summary: dict, path: str | Path) -> Path:
    """One panel per task (its score from the stage it is learned on) and one of the average."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = summary["tasks"]
    stages = list(range(1, len(tasks) + 1))
    styles = {"sequential": ("tab:red", "s"), "mix": ("tab:blue", "^"), "ats": ("tab:green", "o")}
    fig, axes = plt.subplots(1, len(tasks) + 1, figsize=(3.2 * (len(tasks) + 1), 3.2), sharey=True)
    for j, task in enumerate(tasks):
        ax = axes[j]
        for config in STRATEGIES:
            matrix = summary["strategies"][config]["score_matrix"]
            color, marker = styles[config]
            ax.plot(
                stages[j:],
                [matrix[k][j] for k in range(j, len(tasks))],
                color=color,
                marker=marker,
                label=CONFIG_LABELS[config],
            )
        ax.set_title(task)
        ax.set_xlabel("tasks learned")
        ax.set_xticks(stages)
    ax = axes[-1]
    for config in STRATEGIES:
        color, marker = styles[config]
        ax.plot(
            stages,
            summary["strategies"][config]["average_score"],
            color=color,
            marker=marker,
            label=CONFIG_LABELS[config],
        )
    ax.set_title("average over tasks learned")
    ax.set_xlabel("tasks learned")
    ax.set_xticks(stages)
    axes[0].set_ylabel("staged score (0-100)")
    axes[0].set_ylim(-30, 105)
    axes[-1].legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def write_reports(results: dict, out: str | Path) -> dict[str, Path]:
    """Write ``table3.{md,json}`` and ``continual.{json,md,png}`` into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written: dict[str, Path] = {}
    table = table3(results)
    replace_text(out / "table3.json", json.dumps(table, indent=1) + "\n")
    replace_text(out / "table3.md", table3_markdown(table))
    written["table3"] = out / "table3.md"
    summary = continual(results)
    replace_text(out / "continual.json", json.dumps(summary, indent=1) + "\n")
    replace_text(out / "continual.md", continual_markdown(summary))
    written["continual"] = plot_continual(summary, out / "continual.png")
    return written
