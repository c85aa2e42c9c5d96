"""``lang_act``: LeRobot's ACT conditioned on the instruction, with no change to ACT itself.

A processor step embeds each frame's instruction with a frozen text encoder and appends the
embedding to ``observation.environment_state``, which ACT already turns into one input token of
its transformer encoder; the config widens that token's input by the embedding's width.
"""

from lerobot_ats.lang_act.configuration_lang_act import LangACTConfig

__all__ = ["LangACTConfig"]
