"""Entry module for LeRobot's plugin discovery: registers the ``ats`` policy type with LeRobot."""

import lerobot_ats.policy.configuration_ats  # noqa: F401
