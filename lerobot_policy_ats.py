"""Entry module for LeRobot's plugin discovery.

Importing it registers the ``ats`` policy type and the ``rm65b`` environment type (with its
gymnasium ids) with LeRobot.
"""

import lerobot_ats.policy.configuration_ats
import lerobot_ats.sim  # noqa: F401
