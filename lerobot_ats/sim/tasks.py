"""The tasks: each a small subclass of the base environment with its targets and stage-4 test.

Every task shares the scene (all objects present, layout from ``env.sample_layout``) and stages 1-3
(see ``RM65BEnv._update_score``); a task names the objects that count as its target, its canonical
instruction (the instruction dataset's first training instruction for that task id) and what
"placed at the designated location" means.
"""

from __future__ import annotations

import math

import numpy as np

from lerobot_ats.sim.env import OBJECT_SPECS, RM65BEnv

PLACE_DROP_HEIGHT = 0.10  # m, the object's centre above the basket floor when the expert lets go
HOLD_HEIGHT = 0.10  # m above its resting height: the designated location of pick_cube and select_die
STACK_TOLERANCE_Z = 0.012  # m, |bottom of the upper can - top of the lower can|
STACK_TOLERANCE_XY = 0.02  # m, horizontal offset of the two can axes
STACK_MAX_TILT = math.radians(15)  # the upper can's axis from vertical


class _PickIntoBasket(RM65BEnv):
    """Pick up the target and place it into the basket.

    Stage 4: the target's origin is inside the basket's inner walls and below the rim, and it touches
    neither jaw pad (it has been let go).
    """

    def placed(self) -> bool:
        target = self.targets[0]
        return self.in_basket(target) and not self.touches_gripper(target)

    def expert_place_pose(self, held: str) -> tuple[np.ndarray, float | None]:
        centre = self.basket_pos + np.array([0.0, 0.0, PLACE_DROP_HEIGHT])
        return centre, 0.0  # long axis along the basket's long (x) side


class PickBananaEnv(_PickIntoBasket):
    task_id = "pick_banana"
    targets = ("banana",)
    canonical_instruction = "Pick up the banana and place it into the basket."


class PickCornEnv(_PickIntoBasket):
    task_id = "pick_corn"
    targets = ("corn",)
    canonical_instruction = "Pick up the corn and place it into the basket."


class _PickAndLift(RM65BEnv):
    """Pick the target up and hold it.

    Stage 4 (the designated location is "in the hand, lifted clear"): the target is held by both jaw
    pads with its centre at least ``HOLD_HEIGHT`` above its resting height.
    """

    def placed(self) -> bool:
        target = self.targets[0]
        return self.grasped(target) and self.object_pos(target)[2] >= self.rest_z(target) + HOLD_HEIGHT

    def expert_place_pose(self, held: str) -> None:
        return None


class PickCubeEnv(_PickAndLift):
    task_id = "pick_cube"
    targets = ("cube",)
    canonical_instruction = "Pick up the cube."


class SelectDieEnv(_PickAndLift):
    """Select the die: pick the die (not the similar-looking wooden cube) off the table."""

    task_id = "select_die"
    targets = ("die",)
    canonical_instruction = "Select the die from the table."


class StackCansEnv(RM65BEnv):
    """Stack the cans: either can may go on top of the other.

    Stage 4: one can stands on the other: the upper can's bottom within ``STACK_TOLERANCE_Z`` of the
    lower can's top, axes within ``STACK_TOLERANCE_XY`` horizontally, the upper can tilted less than
    ``STACK_MAX_TILT``, and the upper can touches neither jaw pad (let go).
    """

    task_id = "stack_cans"
    targets = ("can_red", "can_blue")
    canonical_instruction = "Stack the cans."

    def _on_top(self, upper: str, lower: str) -> bool:
        height = OBJECT_SPECS[lower].height
        pu, pl = self.object_pos(upper), self.object_pos(lower)
        quat = self.object_quat(upper)
        # z axis of the upper can in the world frame: third column of its rotation matrix
        _, x, y, _ = quat
        axis_z = 1 - 2 * (x * x + y * y)
        return (
            abs((pu[2] - OBJECT_SPECS[upper].height / 2) - (pl[2] + height / 2)) <= STACK_TOLERANCE_Z
            and math.hypot(pu[0] - pl[0], pu[1] - pl[1]) <= STACK_TOLERANCE_XY
            and axis_z >= math.cos(STACK_MAX_TILT)
            and not self.touches_gripper(upper)
        )

    def placed(self) -> bool:
        return self._on_top("can_red", "can_blue") or self._on_top("can_blue", "can_red")

    def expert_place_pose(self, held: str) -> tuple[np.ndarray, float | None]:
        lower = "can_blue" if held == "can_red" else "can_red"
        p = self.object_pos(lower)
        top = p[2] + OBJECT_SPECS[lower].height / 2
        return np.array([p[0], p[1], top + OBJECT_SPECS[held].height / 2 + 0.006]), None


TASKS: dict[str, type[RM65BEnv]] = {
    cls.task_id: cls for cls in (PickBananaEnv, PickCornEnv, PickCubeEnv, StackCansEnv, SelectDieEnv)
}
