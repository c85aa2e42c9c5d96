"""Class-incremental learners that the router benchmark compares against ATS.

Every learner sees one phase at a time (features and global class indices, the classes of
a phase being new) and predicts over all classes seen so far. Features are the pooled
encoder features that the router itself consumes.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch

from lerobot_ats.router.expansion import FeatureExpansion
from lerobot_ats.router.ridge import one_hot, ridge_weights


class JointRidge:
    """The upper reference: ridge regression refit from scratch on all data seen so far."""

    name = "joint_ridge"

    def __init__(self, expansion: FeatureExpansion, gamma: float):
        self.expansion, self.gamma = expansion, gamma
        self._X: list[np.ndarray] = []
        self._y: list[np.ndarray] = []
        self.weights = np.zeros((expansion.expansion_dim, 0))

    def learn_phase(self, features: np.ndarray, labels: np.ndarray, n_classes: int) -> None:
        self._X.append(self.expansion(features))
        self._y.append(labels)
        self.weights = ridge_weights(
            np.vstack(self._X), one_hot(np.concatenate(self._y), n_classes), self.gamma
        )

    def predict(self, features: np.ndarray) -> np.ndarray:
        return (self.expansion(features) @ self.weights).argmax(axis=1)


class NearestClassMean:
    """Cosine nearest-class-mean on the encoder features (class means need no replay)."""

    name = "ncm"

    def __init__(self):
        self.means: np.ndarray | None = None

    @staticmethod
    def _normalise(x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        return x / np.linalg.norm(x, axis=1, keepdims=True)

    def learn_phase(self, features: np.ndarray, labels: np.ndarray, n_classes: int) -> None:
        x = self._normalise(features)
        means = np.zeros((n_classes, x.shape[1]))
        if self.means is not None:
            means[: len(self.means)] = self.means
        for c in np.unique(labels):
            means[c] = x[labels == c].mean(axis=0)
        self.means = means

    def predict(self, features: np.ndarray) -> np.ndarray:
        return (self._normalise(features) @ self._normalise(self.means).T).argmax(axis=1)


class GradientHead:
    """A linear or MLP head trained by Adam on cross-entropy, phase after phase.

    The output layer grows by one unit per new class. With ``replay_per_class > 0`` it
    keeps that many random examples of each old class and mixes them into later phases.

    Args:
        name: the method's name in the results.
        hidden_dim: 0 for a linear head, else the MLP's hidden width.
        transform: maps pooled encoder features to the head's input (e.g. the expansion).
        replay_per_class: size of the per-class replay buffer (0: fine-tuning without replay).
    """

    def __init__(
        self,
        name: str,
        input_dim: int,
        hidden_dim: int = 0,
        transform: Callable[[np.ndarray], np.ndarray] | None = None,
        replay_per_class: int = 0,
        epochs: int = 30,
        lr: float = 1e-3,
        batch_size: int = 256,
        seed: int = 0,
    ):
        self.name = name
        self.transform = transform or (lambda x: np.asarray(x, dtype=np.float64))
        self.replay_per_class = replay_per_class
        self.epochs, self.lr, self.batch_size = epochs, lr, batch_size
        self.generator = torch.Generator().manual_seed(seed)
        self.rng = np.random.default_rng(seed)
        torch.manual_seed(seed)
        self.body = (
            torch.nn.Sequential(torch.nn.Linear(input_dim, hidden_dim), torch.nn.ReLU())
            if hidden_dim
            else torch.nn.Identity()
        )
        self.head_input = hidden_dim or input_dim
        self.head: torch.nn.Linear | None = None
        self._buffer_x: list[np.ndarray] = []
        self._buffer_y: list[np.ndarray] = []

    def _grow_head(self, n_classes: int) -> None:
        old = self.head
        if old is not None and old.out_features == n_classes:
            return
        new = torch.nn.Linear(self.head_input, n_classes)
        if old is not None:
            with torch.no_grad():
                new.weight[: old.out_features] = old.weight
                new.bias[: old.out_features] = old.bias
        self.head = new

    def learn_phase(self, features: np.ndarray, labels: np.ndarray, n_classes: int) -> None:
        self._grow_head(n_classes)
        x_new = self.transform(features)
        x, y = x_new, labels
        if self._buffer_x:
            x = np.vstack([x_new, *self._buffer_x])
            y = np.concatenate([labels, *self._buffer_y])
        xt = torch.as_tensor(x, dtype=torch.float32)
        yt = torch.as_tensor(y, dtype=torch.long)
        model = torch.nn.Sequential(self.body, self.head)
        optimizer = torch.optim.Adam(model.parameters(), lr=self.lr)
        for _ in range(self.epochs):
            order = torch.randperm(len(yt), generator=self.generator)
            for start in range(0, len(yt), self.batch_size):
                batch = order[start : start + self.batch_size]
                loss = torch.nn.functional.cross_entropy(model(xt[batch]), yt[batch])
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
        if self.replay_per_class:
            for c in np.unique(labels):
                rows = np.flatnonzero(labels == c)
                keep = self.rng.choice(rows, size=min(self.replay_per_class, len(rows)), replace=False)
                self._buffer_x.append(x_new[keep])
                self._buffer_y.append(labels[keep])

    @torch.no_grad()
    def predict(self, features: np.ndarray) -> np.ndarray:
        x = torch.as_tensor(self.transform(features), dtype=torch.float32)
        return self.head(self.body(x)).argmax(dim=1).numpy()
