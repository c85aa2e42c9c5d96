"""lerobot-ats: the Analytic Task Scheduler for LeRobot.

A library of task-specific policies behind an analytic language router that learns new
tasks by recursive least squares, never revisiting old data. The names below import on
first use, so that the router alone does not pay for importing LeRobot's policies.
"""

import importlib

__version__ = "0.1.0"

_EXPORTS = {
    "ATSConfig": "lerobot_ats.policy",
    "ATSPolicy": "lerobot_ats.policy",
    "TaskLibrary": "lerobot_ats.policy",
    "make_ats_pre_post_processors": "lerobot_ats.policy",
    "AnalyticRouter": "lerobot_ats.router",
    "RoutingDecision": "lerobot_ats.router",
    "TextEncoder": "lerobot_ats.router",
}

__all__ = [*_EXPORTS, "__version__"]


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'lerobot_ats' has no attribute {name!r}")
