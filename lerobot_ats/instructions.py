"""Instruction datasets for the router: the shipped ATS set, unknown instructions, and CALVIN's."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import yaml

REPO_ROOT = Path(__file__).resolve().parents[1]
DEFAULT_INSTRUCTIONS = REPO_ROOT / "datasets" / "instructions" / "instructions.jsonl"
DEFAULT_UNKNOWN_INSTRUCTIONS = REPO_ROOT / "datasets" / "instructions" / "unknown.jsonl"
CALVIN_TRAIN_FILE = "new_playtable.yaml"
CALVIN_VALIDATION_FILE = "new_playtable_validation.yaml"


@dataclass(frozen=True)
class InstructionSet:
    """Labelled instructions with a fixed train/test split; ``tasks`` keeps the file's order."""

    name: str
    tasks: list[str]
    train: list[tuple[str, str]]
    test: list[tuple[str, str]]

    def split(self, name: str) -> list[tuple[str, str]]:
        """The ``(instruction, task)`` pairs of ``train``, ``test`` or ``all``."""
        if name == "all":
            return self.train + self.test
        if name not in ("train", "test"):
            raise ValueError(f"unknown split {name!r}; choose train, test or all")
        return getattr(self, name)


def _read_jsonl(path: str | Path, required: tuple[str, ...]) -> list[dict]:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"instruction file not found: {path}")
    rows = []
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        if not line.strip():
            continue
        row = json.loads(line)
        missing = [key for key in required if key not in row]
        if missing:
            raise ValueError(f"{path}:{number}: row lacks {missing}")
        if row.get("split", "train") not in ("train", "test"):
            raise ValueError(f"{path}:{number}: split must be train or test, got {row['split']!r}")
        rows.append(row)
    return rows


def load_instructions(path: str | Path = DEFAULT_INSTRUCTIONS) -> InstructionSet:
    """Read a JSON-lines file of ``{"task", "instruction", "split"}`` rows."""
    rows = _read_jsonl(path, ("task", "instruction", "split"))
    tasks = list(dict.fromkeys(row["task"] for row in rows))
    pairs = {
        split: [(r["instruction"], r["task"]) for r in rows if r["split"] == split]
        for split in ("train", "test")
    }
    return InstructionSet(Path(path).stem, tasks, pairs["train"], pairs["test"])


def load_unknown_instructions(
    path: str | Path = DEFAULT_UNKNOWN_INSTRUCTIONS, split: str = "train"
) -> list[str]:
    """Instructions that belong to no task (``{"instruction", "split"}`` rows), for open-set rejection."""
    return [r["instruction"] for r in _read_jsonl(path, ("instruction", "split")) if r["split"] == split]


def _read_calvin_yaml(path: Path) -> dict[str, list[str]]:
    if not path.is_file():
        raise FileNotFoundError(f"CALVIN annotation file not found: {path}")
    data = yaml.safe_load(path.read_text(encoding="utf-8"))
    if not isinstance(data, dict) or not all(isinstance(v, list) for v in data.values()):
        raise ValueError(f"{path} is not a CALVIN annotation file (task: [instructions, ...])")
    return data


def load_calvin(directory: str | Path) -> InstructionSet:
    """CALVIN's language annotations: fit on ``new_playtable.yaml``, test on its validation file.

    The validation file is a test set; nothing here fits or tunes on it.
    """
    directory = Path(directory)
    train = _read_calvin_yaml(directory / CALVIN_TRAIN_FILE)
    test = _read_calvin_yaml(directory / CALVIN_VALIDATION_FILE)
    if set(train) != set(test):
        raise ValueError(f"CALVIN train and validation files name different tasks: {set(train) ^ set(test)}")
    tasks = list(train)
    return InstructionSet(
        "calvin",
        tasks,
        [(text, task) for task in tasks for text in train[task]],
        [(text, task) for task in tasks for text in test[task]],
    )
