"""The ATS meta-policy: LeRobot policy type ``ats``."""

from lerobot_ats.policy.configuration_ats import ATSConfig
from lerobot_ats.policy.experts import Expert, FeatureMismatchError
from lerobot_ats.policy.library import ExpertSource, LibraryError, LibraryLockedError, TaskLibrary
from lerobot_ats.policy.modeling_ats import ATSPolicy, UnknownInstructionError
from lerobot_ats.policy.processor_ats import make_ats_pre_post_processors

__all__ = [
    "ATSConfig",
    "ATSPolicy",
    "Expert",
    "ExpertSource",
    "FeatureMismatchError",
    "LibraryError",
    "LibraryLockedError",
    "TaskLibrary",
    "UnknownInstructionError",
    "make_ats_pre_post_processors",
]
