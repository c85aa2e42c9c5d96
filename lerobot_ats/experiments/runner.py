"""Run the task-execution experiment stage by stage through ``lerobot-train`` and ``lerobot-eval``.

Tasks ``t_1 .. t_K`` arrive one after another. At stage ``k``:

- ``record``: the scripted expert's demonstrations of ``t_k`` (a LeRobot dataset of its own);
- ``ats_k``: ``lerobot-train --policy.type=ats`` adds ``t_k``'s expert to the library of
  ``ats_{k-1}`` (one RLS router update; the old experts are not touched);
- ``expert_<t_k>``: that expert evaluated alone, on ``t_k``;
- ``seq_k`` (k >= 2): the sequential policy ``seq_{k-1}`` fine-tuned on ``t_k``'s data alone
  (``seq_1`` is ``t_1``'s expert: with one task every strategy is that policy);
- ``mix_k`` (k >= 2): one policy trained from scratch on the data of ``t_1 .. t_k`` together;
- every policy of stage ``k`` is evaluated on ``t_1 .. t_k`` with the same seeds and the same
  paraphrased instructions (the instruction dataset's test split).

Each job's output goes under the run folder; a job whose output is complete is skipped, so an
interrupted run resumes where it stopped. ``results.json`` accumulates the scores and timings.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from tqdm.auto import tqdm

from lerobot_ats.experiments.preset import ExperimentPreset
from lerobot_ats.experiments.scores import read_eval_scores
from lerobot_ats.files import replace_text

REPO_ROOT = Path(__file__).resolve().parents[2]
LANG_ACT_CONFIG = REPO_ROOT / "configs" / "rm65b_lang_act.json"
ATS_CONFIG = REPO_ROOT / "configs" / "rm65b_ats.json"
EXPERT_RECIPE = REPO_ROOT / "policies" / "lang_act_state.json"
CHECKPOINT = Path("checkpoints") / "last" / "pretrained_model"
LOG_TAIL_CHARS = 3000


class JobFailedError(RuntimeError):
    """A ``lerobot-train`` / ``lerobot-eval`` subprocess of the experiment failed."""


@dataclass(frozen=True)
class Job:
    name: str
    run: Callable[[], None]
    done: Callable[[], bool]


def dataset_repo_id(task: str) -> str:
    return f"local/rm65b_state_{task}"


class ExperimentRunner:
    """Plan and run one experiment (see the module docstring) in the folder ``out``."""

    def __init__(self, preset: ExperimentPreset, out: str | Path, *, progress: bool = True):
        for path in (LANG_ACT_CONFIG, ATS_CONFIG, EXPERT_RECIPE):
            if not path.is_file():
                raise FileNotFoundError(
                    f"{path} is missing: run the experiment from a checkout of lerobot-ats"
                )
        self.preset = preset
        self.out = Path(out).resolve()  # the subprocesses run in the repository root
        self.progress = progress
        self.results_path = self.out / "results.json"
        self.results = self._load_results()

    # ------------------------------------------------------------------ bookkeeping

    def _load_results(self) -> dict:
        if self.results_path.is_file():
            results = json.loads(self.results_path.read_text())
            if results.get("preset") != json.loads(json.dumps(self.preset.to_dict())):
                raise ValueError(
                    f"{self.out} holds a run of another preset ({results.get('preset')}); "
                    "use a new --out folder or the same sizes"
                )
            return results
        return {
            "preset": self.preset.to_dict(),
            "machine": machine_description(),
            "seconds": {},
            "evaluations": {},
            "routing": {},
        }

    def _save(self) -> None:
        self.out.mkdir(parents=True, exist_ok=True)
        replace_text(self.results_path, json.dumps(self.results, indent=1))

    def data_root(self, name: str) -> Path:
        return self.out / "data" / name

    def run_dir(self, name: str) -> Path:
        return self.out / "runs" / name

    def policy_path(self, name: str) -> Path:
        return self.run_dir(name) / CHECKPOINT

    def expert_path(self, stage: int) -> Path:
        """The folder of stage ``stage``'s expert inside the ATS library (a complete LeRobot policy)."""
        from lerobot_ats.policy.library import TaskLibrary

        task = self.preset.tasks[stage - 1]
        library = self.policy_path(f"ats_{stage}")
        return TaskLibrary.load(library).expert_dir(task)

    def sequential_path(self, stage: int) -> Path:
        return self.expert_path(1) if stage == 1 else self.policy_path(f"seq_{stage}")

    def rescore(self) -> dict:
        """Re-read every finished evaluation's scores from its recorded rollouts (see ``scores``)."""
        for name, per_task in self.results["evaluations"].items():
            scores = read_eval_scores(self.out / "evals" / name, list(per_task))
            self.results["evaluations"][name] = {task: s.to_dict() for task, s in scores.items()}
        self._save()
        return self.results

    # ------------------------------------------------------------------ the plan

    def plan(self) -> list[Job]:
        """Every job of the experiment, in the order it runs."""
        jobs: list[Job] = []
        tasks = self.preset.tasks
        for stage in range(1, len(tasks) + 1):
            task, seen = tasks[stage - 1], list(tasks[:stage])
            jobs.append(self._record_job(task))
            jobs.append(self._train_ats_job(stage))
            jobs.append(self._eval_job(f"expert_{task}", lambda s=stage: self.expert_path(s), [task]))
            jobs.append(self._eval_job(f"ats_{stage}", lambda s=stage: self.policy_path(f"ats_{s}"), seen))
            if stage >= 2:
                jobs.append(self._train_sequential_job(stage))
                jobs.append(self._eval_job(f"seq_{stage}", lambda s=stage: self.sequential_path(s), seen))
                jobs.append(self._merge_job(stage))
                jobs.append(self._train_mix_job(stage))
                jobs.append(
                    self._eval_job(f"mix_{stage}", lambda s=stage: self.policy_path(f"mix_{s}"), seen)
                )
        return jobs

    def run(self) -> dict:
        """Run (or resume) every job; returns the results (also in ``results.json``)."""
        self.out.mkdir(parents=True, exist_ok=True)
        jobs = self.plan()
        bar = tqdm(jobs, desc=f"experiment {self.preset.name}", unit="job", disable=not self.progress)
        for job in bar:
            bar.set_postfix_str(job.name)
            if job.done():
                continue
            start = time.perf_counter()
            job.run()
            self.results["seconds"][job.name] = round(time.perf_counter() - start, 1)
            self._save()
        bar.close()
        self._save()
        return self.results

    # ------------------------------------------------------------------ jobs

    def _record_job(self, task: str) -> Job:
        root = self.data_root(task)

        def run() -> None:
            from lerobot_ats.sim.record import SIDECAR, record

            record(
                task,
                self.preset.demos_per_task,
                dataset_repo_id(task),
                root,
                seed=self.preset.record_seed,
                obs_type="state",
                progress=self.progress,
            )
            seeds = json.loads((root / SIDECAR).read_text())["seeds"]
            if max(seeds) >= self.preset.eval_seed:
                raise ValueError(
                    f"{root} holds demonstrations from seed {max(seeds)}, at or past the evaluation seeds "
                    f"({self.preset.eval_seed} on): evaluation would replay training layouts"
                )

        def done() -> bool:
            info = root / "meta" / "info.json"
            return (
                info.is_file()
                and json.loads(info.read_text())["total_episodes"] >= self.preset.demos_per_task
            )

        return Job(f"record_{task}", run, done)

    def _train_command(
        self, name: str, config: Path, dataset: str, steps: int, extra: list[str]
    ) -> list[str]:
        root = self.data_root(dataset)
        repo_id = dataset_repo_id(dataset)
        return [
            sys.executable,
            "-m",
            "lerobot.scripts.lerobot_train",
            f"--config_path={config}",
            f"--dataset.repo_id={repo_id}",
            f"--dataset.root={root}",
            f"--output_dir={self.run_dir(name)}",
            f"--job_name={self.preset.name}_{name}",
            f"--steps={steps}",
            f"--save_freq={steps}",
            f"--batch_size={self.preset.batch_size}",
            *extra,
        ]

    def _train_job(self, name: str, command: Callable[[], list[str]]) -> Job:
        def run() -> None:
            shutil.rmtree(self.run_dir(name), ignore_errors=True)  # an interrupted run starts over
            self._subprocess(name, command())

        return Job(f"train_{name}", run, lambda: (self.policy_path(name) / "config.json").is_file())

    def _train_ats_job(self, stage: int) -> Job:
        def command() -> list[str]:
            extra = [f"--policy.expert_recipe={EXPERT_RECIPE}"]
            if stage > 1:
                extra.append(f"--policy.library={self.policy_path(f'ats_{stage - 1}')}")
            return self._train_command(
                f"ats_{stage}", ATS_CONFIG, self.preset.tasks[stage - 1], self.preset.steps_per_task, extra
            )

        return self._train_job(f"ats_{stage}", command)

    def _train_sequential_job(self, stage: int) -> Job:
        def command() -> list[str]:
            return self._train_command(
                f"seq_{stage}",
                LANG_ACT_CONFIG,
                self.preset.tasks[stage - 1],
                self.preset.steps_per_task,
                [f"--policy.path={self.sequential_path(stage - 1)}", "--policy.push_to_hub=false"],
            )

        return self._train_job(f"seq_{stage}", command)

    def _merge_job(self, stage: int) -> Job:
        name = f"mix_{stage}"
        root = self.data_root(name)

        def run() -> None:
            from lerobot.datasets.aggregate import aggregate_datasets

            shutil.rmtree(root, ignore_errors=True)
            tasks = self.preset.tasks[:stage]
            aggregate_datasets(
                [dataset_repo_id(t) for t in tasks],
                dataset_repo_id(name),
                roots=[self.data_root(t) for t in tasks],
                aggr_root=root,
            )

        return Job(f"merge_{name}", run, lambda: (root / "meta" / "stats.json").is_file())

    def _train_mix_job(self, stage: int) -> Job:
        def command() -> list[str]:
            return self._train_command(
                f"mix_{stage}", LANG_ACT_CONFIG, f"mix_{stage}", stage * self.preset.steps_per_task, []
            )

        return self._train_job(f"mix_{stage}", command)

    def _eval_job(self, name: str, policy: Callable[[], Path], tasks: list[str]) -> Job:
        out = self.out / "evals" / name

        def run() -> None:
            shutil.rmtree(out, ignore_errors=True)
            preset = self.preset
            self._subprocess(
                f"eval_{name}",
                [
                    sys.executable,
                    "-m",
                    "lerobot.scripts.lerobot_eval",
                    f"--policy.path={policy()}",
                    "--env.type=rm65b",
                    f"--env.task={','.join(tasks)}",
                    "--env.obs_type=state",
                    "--env.instruction=test",
                    f"--env.episode_length={preset.episode_length}",
                    f"--eval.n_episodes={preset.trials}",
                    # one batch of every trial: LeRobot's eval recording supports a single batch
                    f"--eval.batch_size={preset.trials}",
                    "--eval.use_async_envs=false",
                    "--eval.recording=true",  # keeps every rollout as a dataset (and renders no video)
                    f"--seed={preset.eval_seed}",
                    f"--output_dir={out}",
                    # an instruction the router rejects: the robot holds still, and the trial counts
                    *(["--policy.on_unknown=hold"] if name.startswith("ats_") else []),
                ],
            )
            scores = read_eval_scores(out, tasks)
            self.results["evaluations"][name] = {task: scores[task].to_dict() for task in tasks}
            if name.startswith("ats_"):
                self.results["routing"][name] = self._routing_errors(policy(), tasks)

        return Job(f"eval_{name}", run, lambda: name in self.results["evaluations"])

    def _routing_errors(self, library: Path, tasks: list[str]) -> dict:
        """Which evaluated episodes' instructions the library's router sends to the wrong expert."""
        from lerobot_ats.policy.library import TaskLibrary
        from lerobot_ats.sim.tasks import TASKS

        router = TaskLibrary.load(library).router
        report = {}
        for task in tasks:
            env = TASKS[task](obs_type="state", instruction="test")
            seeds = range(self.preset.eval_seed, self.preset.eval_seed + self.preset.trials)
            instructions = []
            for seed in seeds:
                env.reset(seed=seed)
                instructions.append(env.task_description)
            env.close()
            routed = [d.task for d in router.route(instructions)]
            wrong = [(i, r) for i, r in zip(instructions, routed, strict=True) if r != task]
            report[task] = {
                "episodes": len(instructions),
                "misrouted": len(wrong),
                "rejected": sum(r is None for _, r in wrong),
                "misrouted_instructions": [{"instruction": i, "routed_to": r} for i, r in wrong],
            }
        return report

    def _subprocess(self, name: str, command: list[str]) -> None:
        log = self.out / "logs" / f"{name}.log"
        log.parent.mkdir(parents=True, exist_ok=True)
        env = {**os.environ}
        env.setdefault("HF_HUB_OFFLINE", "1")  # every input is local: never reach for the Hub
        env.setdefault("MUJOCO_GL", "egl")
        with log.open("w") as handle:
            handle.write(" ".join(command) + "\n\n")
            handle.flush()
            code = subprocess.call(command, stdout=handle, stderr=subprocess.STDOUT, env=env, cwd=REPO_ROOT)
        if code != 0:
            tail = log.read_text(errors="replace")[-LOG_TAIL_CHARS:]
            raise JobFailedError(f"{name} failed (exit {code}); its log is {log}:\n{tail}")


def machine_description() -> dict:
    """Where the figures were measured."""
    import torch

    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpus": os.cpu_count(),
        "torch": torch.__version__,
        "device": torch.cuda.get_device_name(0) if torch.cuda.is_available() else "cpu",
    }
