"""Entry module for LeRobot's plugin discovery: importing it registers everything lerobot-ats provides."""

import lerobot_ats  # noqa: F401
