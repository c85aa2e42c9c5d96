"""lerobot-ats: the Analytic Task Scheduler for LeRobot.

A library of task-specific policies behind an analytic language router that learns new
tasks by recursive least squares, never revisiting old data.
"""

from lerobot_ats.router import AnalyticRouter, RoutingDecision, TextEncoder

__version__ = "0.1.0"

__all__ = ["AnalyticRouter", "RoutingDecision", "TextEncoder", "__version__"]
