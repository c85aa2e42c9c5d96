"""The task-specific model library on disk: a manifest, the router, and one expert folder per task.

Layout of a library folder (which is also a LeRobot pretrained-policy folder)::

    config.json                 the ATS policy config (type "ats")
    library.json                the manifest: tasks, where each expert is, the router's folder
    router-<id>/                router.json + router.safetensors
    experts/<task>-<id>/        a plain LeRobot policy folder per task (config, weights, processors)
    policy_preprocessor.json    the ATS-level processors
    policy_postprocessor.json

Writes are atomic: new folders are written beside the old ones and ``library.json`` is
replaced last, in one ``os.replace``; only then are unreferenced folders removed. A crash
at any point leaves a loadable library, and a lock file refuses a second writer.
"""

from __future__ import annotations

import fcntl
import json
import os
import re
import shutil
import tempfile
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path

from lerobot_ats.files import replace_file
from lerobot_ats.hub import resolve_folder
from lerobot_ats.policy.experts import Expert
from lerobot_ats.router import AnalyticRouter, load_router, save_router

MANIFEST_FILE = "library.json"
LOCK_FILE = ".ats-library.lock"
EXPERTS_DIR = "experts"
FORMAT_VERSION = 1


class LibraryError(ValueError):
    """A library folder that cannot be read, or an operation the library refuses."""


class LibraryLockedError(RuntimeError):
    """Another process is writing the same library."""


@dataclass
class ExpertSource:
    """Where a task's expert lives: a folder (inside the library or outside it) or a Hub repo."""

    path: str | None = None
    repo_id: str | None = None
    revision: str | None = None

    def __post_init__(self) -> None:
        if (self.path is None) == (self.repo_id is None):
            raise LibraryError("an expert source is either a folder path or a Hub repo id")


@dataclass
class LibraryTask:
    """One entry of the manifest."""

    name: str
    source: ExpertSource | None  # None: an expert in memory, written when the library is saved
    policy_type: str
    parameters: int

    def to_json(self) -> dict:
        return {
            "name": self.name,
            "expert": {k: v for k, v in asdict(self.source).items() if v is not None},
            "policy_type": self.policy_type,
            "parameters": self.parameters,
        }

    @classmethod
    def from_json(cls, data: dict) -> LibraryTask:
        return cls(data["name"], ExpertSource(**data["expert"]), data["policy_type"], data["parameters"])


@contextmanager
def library_lock(directory: Path) -> Iterator[None]:
    """Hold the library's write lock, or raise :class:`LibraryLockedError` at once."""
    directory.mkdir(parents=True, exist_ok=True)
    with open(directory / LOCK_FILE, "w") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError as error:
            raise LibraryLockedError(
                f"the library {directory} is being written by another process"
            ) from error
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _slug(task: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", task).strip("_") or "task"


class TaskLibrary:
    """The router and the experts of every task it routes to.

    Experts stay on disk (or on the Hub) until asked for. A task added with an expert that
    exists in memory only (one being trained) gets its folder when the library is saved.
    """

    def __init__(
        self, router: AnalyticRouter, tasks: list[LibraryTask] | None = None, root: Path | None = None
    ):
        self.router = router
        self.tasks: dict[str, LibraryTask] = {t.name: t for t in tasks or []}
        self.root = root
        if list(self.tasks) != list(router.tasks):
            raise LibraryError(
                f"the manifest's tasks {list(self.tasks)} differ from the router's {router.tasks}"
            )

    @property
    def task_names(self) -> list[str]:
        return list(self.tasks)

    # ------------------------------------------------------------------ reading

    @classmethod
    def load(
        cls, path_or_repo_id: str | Path, revision: str | None = None, device: str = "cpu"
    ) -> TaskLibrary:
        """Read a library folder or Hub repo, checking its manifest version."""
        root = resolve_folder(path_or_repo_id, revision)
        manifest_path = root / MANIFEST_FILE
        if not manifest_path.is_file():
            raise LibraryError(f"{root} is not an ATS library: {MANIFEST_FILE} is missing")
        manifest = json.loads(manifest_path.read_text())
        if manifest.get("format_version") != FORMAT_VERSION:
            raise LibraryError(
                f"{manifest_path} has format_version {manifest.get('format_version')!r}; "
                f"this lerobot-ats reads version {FORMAT_VERSION}"
            )
        router = load_router(root / manifest["router"], device=device)
        return cls(router, [LibraryTask.from_json(t) for t in manifest["tasks"]], root)

    def expert_dir(self, task: str) -> Path:
        """The folder holding a task's expert (downloading a Hub-referenced one)."""
        source = self._task(task).source
        if source is None:
            raise LibraryError(
                f"the expert of task {task!r} exists in memory only until the library is saved"
            )
        if source.repo_id is not None:
            return resolve_folder(source.repo_id, source.revision)
        path = Path(source.path)
        if not path.is_absolute():
            if self.root is None:
                raise LibraryError(f"expert of {task!r} has a relative path but the library has no folder")
            path = self.root / path
        if not path.is_dir():
            raise LibraryError(f"the expert folder of task {task!r} is missing: {path}")
        return path

    def _task(self, task: str) -> LibraryTask:
        if task not in self.tasks:
            raise KeyError(f"unknown task {task!r}; the library has {self.task_names}")
        return self.tasks[task]

    # ------------------------------------------------------------------ editing

    def add_task(
        self,
        task: str,
        instructions: list[str],
        source: ExpertSource | None,
        policy_type: str,
        parameters: int,
    ) -> None:
        """Add a task: where its expert is (``None``: in memory, given to :meth:`save`) and its instructions.

        The router learns the instructions by one RLS update; the library changes on disk
        only when saved.
        """
        if task in self.tasks:
            raise LibraryError(f"task {task!r} is already in the library; remove it first to replace it")
        if not instructions:
            raise LibraryError(f"task {task!r} needs at least one instruction for the router")
        self.router.add_task(task, instructions)
        self.tasks[task] = LibraryTask(task, source, policy_type, parameters)

    def remove_task(self, task: str) -> None:
        """Remove a task; the router forgets it exactly (no other task's data is needed)."""
        self._task(task)
        self.router.remove_task(task)
        del self.tasks[task]

    # ------------------------------------------------------------------ writing

    def save(
        self,
        directory: str | Path,
        write_extra: Callable[[Path], None] | None = None,
        in_memory: dict[str, Expert] | None = None,
    ) -> Path:
        """Write the library to ``directory`` atomically, holding its lock.

        ``in_memory`` holds the experts that exist in memory (written afresh on every save,
        as they may still be training). ``write_extra(staging)`` may write further top-level
        files (the ATS config and processors) into a staging folder; they are moved in
        before the manifest.
        """
        directory = Path(directory).resolve()
        in_memory = in_memory or {}
        # a copy saved elsewhere (a checkpoint, a Hub upload) leaves this library where it is
        missing = [t.name for t in self.tasks.values() if t.source is None and t.name not in in_memory]
        if missing:
            raise LibraryError(f"no expert given for the in-memory task(s) {missing}")
        with library_lock(directory):
            entries = [self._store_expert(directory, entry, in_memory) for entry in self.tasks.values()]
            router_dir = f"router-{uuid.uuid4().hex[:8]}"
            save_router(self.router, directory / router_dir, learning_state=self.router.can_learn)
            if write_extra is not None:
                staging = Path(tempfile.mkdtemp(dir=directory, prefix=".staging-"))
                try:
                    write_extra(staging)
                    for item in staging.iterdir():
                        os.replace(item, directory / item.name)
                finally:
                    shutil.rmtree(staging, ignore_errors=True)
            manifest = {
                "format_version": FORMAT_VERSION,
                "router": router_dir,
                "tasks": [entry.to_json() for entry in entries],
            }
            replace_file(directory / MANIFEST_FILE, lambda p: p.write_text(json.dumps(manifest, indent=2)))
            self._collect_garbage(directory, router_dir, entries)
        if self.root is not None and self.root.resolve() == directory:  # saved in place
            self.tasks = {entry.name: entry for entry in entries}
        return directory

    def _store_expert(self, directory: Path, entry: LibraryTask, in_memory: dict[str, Expert]) -> LibraryTask:
        source = entry.source
        if entry.name not in in_memory:
            if source.repo_id is not None:
                return entry  # referenced by repo id and revision, not copied
            inside = not Path(source.path).is_absolute() and self.root is not None
            if inside and self.root.resolve() == directory:
                return entry  # already inside this library
        relative = f"{EXPERTS_DIR}/{_slug(entry.name)}-{uuid.uuid4().hex[:8]}"
        target = directory / relative
        if entry.name in in_memory:
            in_memory[entry.name].save(target)
        else:
            shutil.copytree(self.expert_dir(entry.name), target)
        return LibraryTask(entry.name, ExpertSource(path=relative), entry.policy_type, entry.parameters)

    @staticmethod
    def _collect_garbage(directory: Path, router_dir: str, entries: list[LibraryTask]) -> None:
        keep = {
            Path(e.source.path).name
            for e in entries
            if e.source.path and not Path(e.source.path).is_absolute()
        }
        for child in directory.glob("router-*"):
            if child.is_dir() and child.name != router_dir:
                shutil.rmtree(child, ignore_errors=True)
        experts = directory / EXPERTS_DIR
        if experts.is_dir():
            for child in experts.iterdir():
                if child.name not in keep:
                    shutil.rmtree(child, ignore_errors=True)
