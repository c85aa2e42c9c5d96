"""The task-execution experiments in simulation: sequential fine-tuning, joint multi-task, ATS.

``preset`` names the sizes, ``runner`` drives LeRobot's own ``lerobot-train`` and
``lerobot-eval`` stage by stage, ``scores`` turns their outputs into the score matrix and
its summaries, and ``report`` writes Table 3, the continual-learning curve and the plots.
"""
