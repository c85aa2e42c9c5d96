"""Continual-learning metrics from a phase-by-group accuracy matrix (pure functions).

``matrix[k, j]`` is the accuracy after phase ``k`` on the test instructions of the task
group introduced in phase ``j`` (``nan`` for ``j > k``); group 0 is the base phase.
"""

from __future__ import annotations

import numpy as np


def average_accuracy(phase_accuracies: np.ndarray) -> float:
    """The paper's ``A-bar``: mean over phases of the cumulative-test-set accuracy."""
    return float(np.mean(phase_accuracies))


def first_task_forgetting(matrix: np.ndarray) -> np.ndarray:
    """The paper's ``F_k = A_1 - A_k`` on the base phase's tasks, for every phase ``k``."""
    return matrix[0, 0] - matrix[:, 0]


def average_forgetting(matrix: np.ndarray) -> np.ndarray:
    """Standard average forgetting per phase (Chaudhry et al., 2018).

    After phase ``k``, for every earlier group ``j < k``: the best accuracy it ever had
    before phase ``k`` minus its accuracy now, averaged over those groups; 0 at phase 0.
    """
    n_phases = matrix.shape[0]
    result = np.zeros(n_phases)
    for k in range(1, n_phases):
        drops = [np.nanmax(matrix[j:k, j]) - matrix[k, j] for j in range(k)]
        result[k] = float(np.mean(drops))
    return result
