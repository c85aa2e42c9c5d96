"""The RM65-B MJCF against RealMan's URDF: forward kinematics, limits, masses; the scene's naming."""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pytest

from lerobot_ats.sim.env import ARM_JOINTS, CAMERAS, ROBOT_XML, SCENE_XML

REPO_ROOT = Path(__file__).resolve().parents[1]
URDF_CANDIDATES = [
    Path(os.environ["RM65B_URDF"]) if os.environ.get("RM65B_URDF") else None,
    REPO_ROOT.parent / "shared" / "robots" / "rm65b" / "RM65-B.urdf",
    REPO_ROOT / "shared" / "robots" / "rm65b" / "RM65-B.urdf",
]


@pytest.fixture(scope="module")
def urdf() -> ET.Element:
    for path in URDF_CANDIDATES:
        if path is not None and path.is_file():
            return ET.parse(path).getroot()
    pytest.skip("RealMan's RM65-B.urdf not found (shared/robots/rm65b/ beside the repository)")


def _rpy_matrix(r: float, p: float, y: float) -> np.ndarray:
    """URDF rpy: fixed-axis roll about x, then pitch about y, then yaw about z."""
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = axis / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def _urdf_joints(urdf: ET.Element) -> dict[str, dict]:
    joints = {}
    for joint in urdf.findall("joint"):
        origin = joint.find("origin")
        limit = joint.find("limit")
        joints[joint.get("name")] = {
            "parent": joint.find("parent").get("link"),
            "child": joint.find("child").get("link"),
            "xyz": np.array([float(v) for v in origin.get("xyz").split()]),
            "rpy": np.array([float(v) for v in origin.get("rpy").split()]),
            "axis": np.array([float(v) for v in joint.find("axis").get("xyz").split()]),
            "lower": float(limit.get("lower")),
            "upper": float(limit.get("upper")),
            "effort": float(limit.get("effort")),
        }
    return joints


def _urdf_flange(joints: dict[str, dict], q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World pose of link_6's origin (the flange) by chaining the URDF joints from base_link."""
    rot, pos = np.eye(3), np.zeros(3)
    for name, angle in zip(ARM_JOINTS, q, strict=True):
        j = joints[name]
        pos = pos + rot @ j["xyz"]
        rot = rot @ _rpy_matrix(*j["rpy"]) @ _axis_angle(j["axis"], angle)
    return pos, rot


def test_forward_kinematics_matches_urdf(urdf):
    joints = _urdf_joints(urdf)
    assert [joints[n]["child"] for n in ARM_JOINTS] == [f"link_{i}" for i in range(1, 7)]
    model = mujoco.MjModel.from_xml_path(str(ROBOT_XML))
    data = mujoco.MjData(model)
    adr = [model.jnt_qposadr[model.joint(n).id] for n in ARM_JOINTS]
    flange = model.site("flange").id
    rng = np.random.default_rng(0)
    low = np.array([joints[n]["lower"] for n in ARM_JOINTS])
    high = np.array([joints[n]["upper"] for n in ARM_JOINTS])
    worst_pos = worst_rot = 0.0
    for _ in range(200):
        q = rng.uniform(low, high)
        data.qpos[adr] = q
        mujoco.mj_kinematics(model, data)
        pos, rot = _urdf_flange(joints, q)
        worst_pos = max(worst_pos, float(np.linalg.norm(data.site_xpos[flange] - pos)))
        worst_rot = max(worst_rot, float(np.abs(data.site_xmat[flange].reshape(3, 3) - rot).max()))
    assert worst_pos < 1e-3, f"flange position off by {worst_pos * 1000:.3f} mm"
    assert worst_rot < 1e-3


def test_zero_and_home_poses():
    model = mujoco.MjModel.from_xml_path(str(ROBOT_XML))
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    np.testing.assert_allclose(data.site("flange").xpos, [0, 0, 0.8505], atol=1e-4)  # straight up at q = 0
    axes = [data.xaxis[model.joint(n).id] for n in ARM_JOINTS]
    for axis, expected in zip(
        axes, ([0, 0, 1], [0, -1, 0], [0, -1, 0], [0, 0, 1], [0, -1, 0], [0, 0, 1]), strict=True
    ):
        np.testing.assert_allclose(axis, expected, atol=1e-4)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_kinematics(model, data)
    np.testing.assert_allclose(data.site("flange").xpos, [0.31, 0.0, 0.21], atol=0.01)
    np.testing.assert_allclose(
        data.site("flange").xmat.reshape(3, 3)[:, 2], [0, 0, -1], atol=1e-3
    )  # tool down


def test_limits_efforts_and_masses_match_urdf(urdf):
    joints = _urdf_joints(urdf)
    model = mujoco.MjModel.from_xml_path(str(ROBOT_XML))
    for name in ARM_JOINTS:
        j = joints[name]
        jid = model.joint(name).id
        np.testing.assert_allclose(model.jnt_range[jid], [j["lower"], j["upper"]])
        act = model.actuator(name)
        np.testing.assert_allclose(act.forcerange, [-j["effort"], j["effort"]])
        np.testing.assert_allclose(act.ctrlrange, [j["lower"], j["upper"]])
    for link in urdf.findall("link"):
        mass = float(link.find("inertial/mass").get("value"))
        assert model.body(link.get("name")).mass[0] == pytest.approx(mass)


def test_scene_is_fully_named_and_has_cameras():
    model = mujoco.MjModel.from_xml_path(str(SCENE_XML))
    for kind, count in (
        (mujoco.mjtObj.mjOBJ_BODY, model.nbody),
        (mujoco.mjtObj.mjOBJ_JOINT, model.njnt),
        (mujoco.mjtObj.mjOBJ_SITE, model.nsite),
        (mujoco.mjtObj.mjOBJ_CAMERA, model.ncam),
        (mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu),
    ):
        for i in range(1 if kind == mujoco.mjtObj.mjOBJ_BODY else 0, count):  # body 0 is the world
            assert mujoco.mj_id2name(model, kind, i), f"unnamed {kind} {i}"
    for cam in CAMERAS:
        assert model.cam_fovy[model.camera(cam).id] == pytest.approx(42.5)
    assert model.body(model.cam_bodyid[model.camera("wrist").id]).name == "gripper_base"
    assert model.key("home").id >= 0
    # gravity compensation on every moving robot body
    for body in ("link_1", "link_2", "link_3", "link_4", "link_5", "link_6", "gripper_base"):
        assert model.body_gravcomp[model.body(body).id] == 1.0


def test_gripper_opening_range():
    model = mujoco.MjModel.from_xml_path(str(ROBOT_XML))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    for command, expected in ((0.0, 0.0), (0.066, 0.066)):
        data.ctrl[model.actuator("gripper").id] = command
        mujoco.mj_step(model, data, nstep=200)
        assert data.ten_length[model.tendon("gripper_opening").id] == pytest.approx(expected, abs=1e-3)
