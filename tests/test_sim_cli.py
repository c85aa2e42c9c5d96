"""``sim check`` and ``sim render`` through the argparse commands ``add_sim_commands`` adds."""

from __future__ import annotations

import argparse
import json

import numpy as np
from PIL import Image

from lerobot_ats.sim.cli import add_sim_commands


def _run(argv: list[str]):
    parser = argparse.ArgumentParser(prog="lerobot-ats")
    add_sim_commands(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


def test_sim_check_prints_json(capsys):
    report = _run(["sim", "check", "--task", "stack_cans", "--episodes", "2", "--seed", "10"])
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert printed == report
    assert {"task", "episodes", "success_rate", "mean_score"} <= set(printed)
    assert printed["task"] == "stack_cans" and printed["episodes"] == 2
    assert printed["success_rate"] == 1.0 and printed["mean_score"] == 100.0


def test_sim_render_saves_both_cameras(tmp_path, capsys):
    report = _run(
        ["sim", "render", "--task", "pick_banana", "--out", str(tmp_path), "--height", "60", "--width", "80"]
    )
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1]) == report
    for cam in ("wrist", "exterior"):
        path = tmp_path / f"pick_banana_{cam}.png"
        assert report["images"][cam] == str(path)
        image = np.asarray(Image.open(path))
        assert image.shape == (60, 80, 3) and image.std() > 5


def test_record_command_is_wired():
    parser = argparse.ArgumentParser(prog="lerobot-ats")
    add_sim_commands(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["record", "--task", "pick_corn", "--episodes", "3", "--repo-id", "me/x"])
    assert args.func.__name__ == "_record" and args.root is None and not args.push_to_hub
