"""The ``lerobot-ats`` command line."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from lerobot_ats.instructions import DEFAULT_INSTRUCTIONS, DEFAULT_UNKNOWN_INSTRUCTIONS
from lerobot_ats.router.encoder import DEFAULT_ENCODER
from lerobot_ats.router.router import DEFAULT_EXPANSION_DIM, DEFAULT_GAMMA, DEFAULT_THRESHOLD


def _router_fit(args: argparse.Namespace) -> None:
    from lerobot_ats.instructions import load_instructions, load_unknown_instructions
    from lerobot_ats.router import AnalyticRouter

    pairs = load_instructions(args.instructions).split(args.split)
    background = [] if args.background is None else load_unknown_instructions(args.background, "train")
    router = AnalyticRouter.create(
        args.encoder,
        expansion_dim=args.expansion_dim,
        seed=args.seed,
        device=args.device,
        gamma=args.gamma,
        threshold=args.threshold,
    )
    router.fit([t for t, _ in pairs], [k for _, k in pairs], background=background)
    router.save_pretrained(args.out, learning_state=not args.inference_only)
    accuracy = router.accuracy([t for t, _ in pairs], [k for _, k in pairs])
    print(
        json.dumps(
            {
                "router": str(args.out),
                "tasks": len(router.tasks),
                "instructions": len(pairs),
                "background_instructions": len(background),
                "train_accuracy": round(accuracy, 4),
                "learning_state": not args.inference_only,
            }
        )
    )


def _route(args: argparse.Namespace) -> None:
    from lerobot_ats.router import AnalyticRouter

    if (args.text is None) == (args.input is None):
        raise ValueError("give either one instruction as TEXT or --input FILE (one instruction per line)")
    if args.input is not None:
        texts = [line for line in Path(args.input).read_text(encoding="utf-8").splitlines() if line.strip()]
    else:
        texts = [args.text]
    router = AnalyticRouter.from_pretrained(args.router, revision=args.revision, device=args.device)
    for decision in router.route(texts):
        print(json.dumps(decision.to_dict()))


def _router_benchmark(args: argparse.Namespace) -> None:
    from lerobot_ats.evaluation.router_benchmark import (
        BenchmarkConfig,
        PhaseProtocol,
        markdown_report,
        run_benchmark,
        write_results,
    )
    from lerobot_ats.instructions import load_calvin, load_instructions, load_unknown_instructions
    from lerobot_ats.router.encoder import TextEncoder

    config = BenchmarkConfig(
        seeds=args.seeds,
        expansion_dim=args.expansion_dim,
        gamma=args.gamma,
        expansion_dims=args.expansion_dims,
        epochs=args.epochs,
    )
    datasets = {"ats_instructions": (load_instructions(args.instructions), PhaseProtocol(5, 1))}
    if args.calvin is not None:
        datasets["calvin"] = (load_calvin(args.calvin), PhaseProtocol(10, 4))
    unknown = None
    if args.unknown is not None:
        unknown = (
            load_unknown_instructions(args.unknown, "train"),
            load_unknown_instructions(args.unknown, "test"),
        )
    encoder = TextEncoder(args.encoder, device=args.device)
    results = run_benchmark(datasets, encoder, config, unknown=unknown, sweep_dataset="ats_instructions")
    paths = write_results(results, args.out)
    print(markdown_report(results))
    print(f"results: {paths['json']}\nplot: {paths['plot']}")


def _library(args: argparse.Namespace) -> None:
    from lerobot_ats.policy import library_commands

    if args.library_command == "add-task":
        result = library_commands.add_task(
            args.library, args.task, args.expert, args.revision, args.instructions, args.instruction
        )
    elif args.library_command == "remove-task":
        result = library_commands.remove_task(args.library, args.task)
    elif args.library_command == "info":
        result = library_commands.library_info(args.library)
    else:
        result = {
            "pushed": args.repo_id,
            "commit": library_commands.push_library(args.library, args.repo_id, args.private),
        }
    print(json.dumps(result, indent=2))


def _dims(text: str) -> list[int]:
    return [int(x) for x in text.split(",") if x.strip()]


def _demo(args: argparse.Namespace) -> None:
    from lerobot_ats.experiments import report
    from lerobot_ats.experiments.preset import PRESETS
    from lerobot_ats.experiments.runner import ExperimentRunner

    preset = PRESETS[args.preset].with_overrides(
        tasks=tuple(t.strip() for t in args.tasks.split(",") if t.strip()) if args.tasks else None,
        demos_per_task=args.demos_per_task,
        steps_per_task=args.steps_per_task,
        trials=args.trials,
        episode_length=args.episode_length,
    )
    out = args.out if args.out is not None else Path("outputs") / preset.name
    runner = ExperimentRunner(preset, out, progress=not args.no_progress)
    results = runner.run()
    written = report.write_reports(results, args.report_dir or out)
    print(f"\nTable 3 in simulation ({preset.name} preset, tasks learned one after another):\n")
    print(report.table3_markdown(report.table3(results)))
    print("Average score over the tasks learned so far, after each stage:\n")
    print(report.continual_markdown(report.continual(results)))
    print(f"results: {runner.results_path}")
    for name, path in written.items():
        print(f"{name}: {path}")


# Commands of the simulated world; their module imports MuJoCo and LeRobot's envs, so it is
# loaded only when one of them (or the top-level help) is asked for.
SIM_COMMANDS = {"sim": "the simulated RM65-B tabletop (MuJoCo)", "record": "record scripted demonstrations"}


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The ``lerobot-ats`` parser (``argv`` decides whether the simulator's commands are loaded)."""
    from lerobot_ats.experiments.preset import PRESETS

    argv = sys.argv[1:] if argv is None else list(argv)
    parser = argparse.ArgumentParser(prog="lerobot-ats", description="Analytic Task Scheduler for LeRobot")
    commands = parser.add_subparsers(dest="command", required=True)

    def router_options(p: argparse.ArgumentParser) -> None:
        p.add_argument("--encoder", default=DEFAULT_ENCODER, help="transformers model id or path")
        p.add_argument("--expansion-dim", type=int, default=DEFAULT_EXPANSION_DIM, help="d_e")
        p.add_argument("--gamma", type=float, default=DEFAULT_GAMMA, help="ridge regulariser")
        p.add_argument("--device", default="cpu")

    router = commands.add_parser("router", help="fit or benchmark the language router")
    router_commands = router.add_subparsers(dest="router_command", required=True)

    fit = router_commands.add_parser("fit", help="fit a router on an instruction file and save it")
    fit.add_argument("--instructions", type=Path, default=DEFAULT_INSTRUCTIONS)
    fit.add_argument("--split", default="train", choices=["train", "test", "all"])
    fit.add_argument("--out", type=Path, required=True)
    fit.add_argument("--seed", type=int, default=0, help="seed of the random expansion")
    fit.add_argument("--threshold", type=float, default=DEFAULT_THRESHOLD, help="rejection threshold")
    fit.add_argument("--inference-only", action="store_true", help="save without R (smaller; cannot learn)")
    fit.add_argument(
        "--background",
        type=Path,
        default=DEFAULT_UNKNOWN_INSTRUCTIONS,
        help="instructions of no task (train rows), fit to score 0 for every task",
    )
    fit.add_argument("--no-background", dest="background", action="store_const", const=None)
    router_options(fit)
    fit.set_defaults(func=_router_fit)

    bench = router_commands.add_parser(
        "benchmark", help="the paper's continual-learning protocol with baselines"
    )
    bench.add_argument("--instructions", type=Path, default=DEFAULT_INSTRUCTIONS)
    bench.add_argument(
        "--unknown",
        type=Path,
        default=DEFAULT_UNKNOWN_INSTRUCTIONS,
        help="instructions of no task, for the open-set threshold",
    )
    bench.add_argument("--calvin", type=Path, default=None, help="folder with CALVIN's annotation YAML files")
    bench.add_argument("--seeds", type=int, default=5, help="number of class orders")
    bench.add_argument(
        "--expansion-dims",
        type=_dims,
        default=[512, 1024, 2048, 4096, 8192],
        help="comma-separated d_e values for the accuracy-vs-size sweep ('' to skip)",
    )
    bench.add_argument("--epochs", type=int, default=30, help="epochs per phase of the gradient baselines")
    bench.add_argument("--out", type=Path, required=True)
    router_options(bench)
    bench.set_defaults(func=_router_benchmark)

    library = commands.add_parser("library", help="edit an ATS task library outside training")
    library_commands = library.add_subparsers(dest="library_command", required=True)
    add = library_commands.add_parser(
        "add-task", help="add a task with its expert (a LeRobot policy folder or repo)"
    )
    add.add_argument("--library", type=Path, required=True, help="library folder (created if missing)")
    add.add_argument("--task", required=True)
    add.add_argument(
        "--expert", required=True, help="pretrained policy folder (copied in) or Hub repo id (referenced)"
    )
    add.add_argument("--revision", default=None, help="Hub revision of the expert")
    add.add_argument(
        "--instructions", type=Path, default=None, help="instruction file; its train rows of the task"
    )
    add.add_argument("--instruction", action="append", default=[], help="an instruction (repeatable)")
    remove = library_commands.add_parser("remove-task", help="remove a task; the router forgets it exactly")
    remove.add_argument("--library", type=Path, required=True)
    remove.add_argument("--task", required=True)
    info = library_commands.add_parser("info", help="tasks, expert types and sizes, instruction counts")
    info.add_argument("--library", type=Path, required=True)
    push = library_commands.add_parser("push", help="upload the library to the Hub with a model card")
    push.add_argument("--library", type=Path, required=True)
    push.add_argument("--repo-id", required=True)
    push.add_argument("--private", action="store_true", default=None)
    library.set_defaults(func=_library)

    route = commands.add_parser("route", help="route instructions with a saved router (JSON lines)")
    route.add_argument("--router", required=True, help="router folder or Hub repo id")
    route.add_argument("--revision", default=None)
    route.add_argument("--input", type=Path, default=None, help="file with one instruction per line")
    route.add_argument("--device", default="cpu")
    route.add_argument("text", nargs="?", default=None)
    route.set_defaults(func=_route)

    demo = commands.add_parser(
        "demo",
        help="the whole story in simulation: record, one expert per task, RLS library, lerobot-eval, "
        "against sequential fine-tuning and joint multi-task training",
    )
    demo.add_argument("--preset", default="demo", choices=sorted(PRESETS))
    demo.add_argument("--out", type=Path, default=None, help="run folder (default outputs/PRESET); resumes")
    demo.add_argument(
        "--report-dir", type=Path, default=None, help="where the tables and plots go (default --out)"
    )
    demo.add_argument("--tasks", default=None, help="comma-separated task ids, in learning order")
    demo.add_argument("--demos-per-task", type=int, default=None)
    demo.add_argument("--steps-per-task", type=int, default=None, help="training steps per task learned")
    demo.add_argument("--trials", type=int, default=None, help="evaluation episodes per task and policy")
    demo.add_argument("--episode-length", type=int, default=None, help="control steps per trial (10 Hz)")
    demo.add_argument("--no-progress", action="store_true")
    demo.set_defaults(func=_demo)

    if not argv or argv[0] in SIM_COMMANDS or argv[0] in ("-h", "--help"):
        from lerobot_ats.sim.cli import add_sim_commands

        add_sim_commands(commands)
    else:
        for name, text in SIM_COMMANDS.items():
            commands.add_parser(name, help=text)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``lerobot-ats`` console script."""
    args = build_parser(argv).parse_args(argv)
    try:
        args.func(args)
    except (ValueError, FileNotFoundError, KeyError, RuntimeError) as error:
        print(f"lerobot-ats: error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
