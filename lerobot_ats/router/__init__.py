"""The analytic scheduler (router): language encoder, random expansion, ridge regression with RLS."""

from lerobot_ats.router.encoder import DEFAULT_ENCODER, TextEncoder
from lerobot_ats.router.expansion import FeatureExpansion
from lerobot_ats.router.router import AnalyticRouter, RouterCannotLearnError, RoutingDecision
from lerobot_ats.router.serialization import RouterFileError, load_router, save_router

__all__ = [
    "DEFAULT_ENCODER",
    "AnalyticRouter",
    "FeatureExpansion",
    "RouterCannotLearnError",
    "RouterFileError",
    "RoutingDecision",
    "TextEncoder",
    "load_router",
    "save_router",
]
