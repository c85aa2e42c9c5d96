"""Entry module for LeRobot's plugin discovery.

Registers the ``ats`` policy type and the ``rm65b`` environment type (with its gymnasium ids).
"""

import lerobot_ats.policy.configuration_ats  # noqa: F401
import lerobot_ats.sim  # noqa: F401
