"""The shipped instruction datasets and the CALVIN reader."""

import re
from collections import Counter

import pytest

import datasets
from lerobot_ats.instructions import (
    DEFAULT_INSTRUCTIONS,
    DEFAULT_UNKNOWN_INSTRUCTIONS,
    load_calvin,
    load_instructions,
    load_unknown_instructions,
)

PAPER_TASKS = [
    "pick_banana",
    "stack_tomatoes",
    "place_stapler",
    "select_die",
    "pour_water",
    "pick_cube",
    "redirect_rubiks_cube",
    "control_robot_dog",
    "stack_cans",
    "pick_corn",
]


def _normalise(text: str) -> str:
    return re.sub(r"[^a-z0-9 ]", "", text.lower()).strip()


def test_the_instruction_dataset_has_the_papers_shape():
    data = load_instructions()
    assert data.tasks == PAPER_TASKS
    pairs = data.split("all")
    assert Counter(task for _, task in pairs) == dict.fromkeys(PAPER_TASKS, 102)
    assert Counter(task for _, task in data.train) == dict.fromkeys(PAPER_TASKS, 71)
    texts = [text for text, _ in pairs]
    assert len(set(texts)) == len(texts)
    assert len({_normalise(t) for t in texts}) == len(texts), "a test string nearly repeats a train string"
    assert all(t == t.strip() and t for t in texts)


def test_it_loads_with_the_datasets_library(tmp_path):
    loaded = datasets.load_dataset("json", data_files=str(DEFAULT_INSTRUCTIONS), cache_dir=str(tmp_path))[
        "train"
    ]
    assert loaded.num_rows == 1020
    assert set(loaded.column_names) == {"task", "instruction", "split"}
    assert set(loaded["split"]) == {"train", "test"}


def test_unknown_instructions_belong_to_no_task():
    known = {_normalise(t) for t, _ in load_instructions().split("all")}
    unknown = load_unknown_instructions(DEFAULT_UNKNOWN_INSTRUCTIONS, "train") + load_unknown_instructions(
        DEFAULT_UNKNOWN_INSTRUCTIONS, "test"
    )
    assert len(unknown) == 150
    assert not known & {_normalise(t) for t in unknown}


def test_calvin_reader_keeps_train_and_validation_apart(tmp_path):
    (tmp_path / "new_playtable.yaml").write_text(
        '# rotation\nrotate_red_block_right: ["turn the red block right", "rotate the red block right"]\n'
        'open_drawer: ["open the drawer"]\n'
    )
    (tmp_path / "new_playtable_validation.yaml").write_text(
        'rotate_red_block_right: ["take the red block and rotate it to the right"]\n'
        'open_drawer: ["pull the handle"]\n'
    )
    calvin = load_calvin(tmp_path)
    assert calvin.tasks == ["rotate_red_block_right", "open_drawer"]
    assert len(calvin.train) == 3 and calvin.test == [
        ("take the red block and rotate it to the right", "rotate_red_block_right"),
        ("pull the handle", "open_drawer"),
    ]


def test_bad_files_give_clear_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="instruction file not found"):
        load_instructions(tmp_path / "missing.jsonl")
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"task": "a", "instruction": "b", "split": "validation"}\n')
    with pytest.raises(ValueError, match="split must be train or test"):
        load_instructions(bad)
    bad.write_text('{"task": "a", "split": "train"}\n')
    with pytest.raises(ValueError, match="lacks \\['instruction'\\]"):
        load_instructions(bad)
    (tmp_path / "new_playtable.yaml").write_text('a: ["x"]\n')
    (tmp_path / "new_playtable_validation.yaml").write_text('b: ["y"]\n')
    with pytest.raises(ValueError, match="different tasks"):
        load_calvin(tmp_path)
