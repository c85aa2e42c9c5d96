"""Entry module for LeRobot's plugin discovery.

Importing it registers the ``ats`` and ``lang_act`` policy types and the ``rm65b`` environment type (with its
gymnasium ids) with LeRobot.
"""

import lerobot_ats.lang_act.processor_lang_act  # also registers the lang_act config
import lerobot_ats.policy.configuration_ats
import lerobot_ats.sim  # noqa: F401
