"""Continual-learning metrics and the open-set threshold, on hand-made numbers."""

import numpy as np

from lerobot_ats.evaluation.continual_metrics import (
    average_accuracy,
    average_forgetting,
    first_task_forgetting,
)
from lerobot_ats.evaluation.open_set import choose_threshold, open_set_scores

NAN = np.nan
MATRIX = np.array(
    [
        [100.0, NAN, NAN],
        [90.0, 80.0, NAN],
        [95.0, 60.0, 70.0],
    ]
)


def test_first_task_forgetting_is_the_drop_on_the_base_tasks():
    np.testing.assert_allclose(first_task_forgetting(MATRIX), [0.0, 10.0, 5.0])


def test_average_forgetting_uses_the_best_earlier_accuracy_of_each_group():
    # phase 1: group 0 dropped 100 -> 90; phase 2: group 0 best 100 -> 95, group 1 best 80 -> 60
    np.testing.assert_allclose(average_forgetting(MATRIX), [0.0, 10.0, (5.0 + 20.0) / 2])


def test_average_accuracy_is_the_mean_over_phases():
    assert average_accuracy(np.array([100.0, 90.0, 80.0])) == 90.0


def test_threshold_separates_known_from_unknown():
    known = np.array([0.99, 0.97, 0.95, 0.60])
    correct = np.array([True, True, True, False])
    unknown = np.array([0.30, 0.50, 0.70])
    threshold = choose_threshold(known, correct, unknown)
    assert 0.70 < threshold < 0.95
    scores = open_set_scores(threshold, known, correct, unknown)
    assert scores["known_routed"] == 0.75 and scores["unknown_rejected"] == 1.0
    assert scores["known_rejected"] == 0.25
