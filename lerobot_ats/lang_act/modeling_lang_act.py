"""``LangACTPolicy``: LeRobot's ACT policy under the ``lang_act`` name and config.

The model is ACT unchanged; the instruction reaches it through the processor
(``processor_lang_act``), inside the environment-state token.
"""

from __future__ import annotations

from lerobot.policies.act.modeling_act import ACTPolicy

from lerobot_ats.lang_act.configuration_lang_act import LangACTConfig


class LangACTPolicy(ACTPolicy):
    """ACT conditioned on the instruction (see :class:`LangACTConfig`)."""

    config_class = LangACTConfig
    name = "lang_act"
