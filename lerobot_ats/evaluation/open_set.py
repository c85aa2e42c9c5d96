"""Choosing and scoring the router's rejection threshold for instructions of no known task."""

from __future__ import annotations

import numpy as np


def open_set_scores(
    threshold: float, known_confidence: np.ndarray, known_correct: np.ndarray, unknown_confidence: np.ndarray
) -> dict[str, float]:
    """Rates at one threshold.

    ``known_routed``: known instructions accepted and sent to the right task;
    ``known_rejected``: known instructions rejected; ``unknown_rejected``: unknown ones
    rejected; ``balanced``: the mean of ``known_routed`` and ``unknown_rejected``.
    """
    accepted = known_confidence >= threshold
    known_routed = float(np.mean(accepted & known_correct))
    unknown_rejected = float(np.mean(unknown_confidence < threshold))
    return {
        "threshold": float(threshold),
        "known_routed": known_routed,
        "known_rejected": float(np.mean(~accepted)),
        "unknown_rejected": unknown_rejected,
        "balanced": (known_routed + unknown_rejected) / 2,
    }


def choose_threshold(
    known_confidence: np.ndarray, known_correct: np.ndarray, unknown_confidence: np.ndarray
) -> float:
    """The threshold that maximises the balanced score on held-out data.

    Candidates are the midpoints between consecutive observed confidences; among equally
    good ones the midpoint of the best interval is returned, so the margin is largest.
    """
    values = np.unique(np.concatenate([known_confidence, unknown_confidence]))
    candidates = np.concatenate([[0.0], (values[1:] + values[:-1]) / 2, [1.0]])
    balanced = np.array(
        [
            open_set_scores(t, known_confidence, known_correct, unknown_confidence)["balanced"]
            for t in candidates
        ]
    )
    best = np.flatnonzero(balanced >= balanced.max() - 1e-12)
    return float((candidates[best[0]] + candidates[best[-1]]) / 2)
