"""The fixed random feature expansion ``f_e`` of the ATS paper (eq. 8)."""

from __future__ import annotations

import numpy as np


class FeatureExpansion:
    """A frozen random fully connected layer with ReLU, from ``d_f`` to ``d_e`` dimensions, in float64.

    Weights are drawn once from a seeded generator (Gaussian, variance ``1 / d_f``, so
    pre-activations keep the scale of the input features) and never trained; they are
    saved with the router so a reloaded router reproduces its outputs bit for bit.
    """

    def __init__(self, weight: np.ndarray, bias: np.ndarray, seed: int | None = None):
        weight = np.asarray(weight, dtype=np.float64)
        bias = np.asarray(bias, dtype=np.float64)
        if weight.ndim != 2 or bias.shape != (weight.shape[1],):
            raise ValueError(f"expansion weight {weight.shape} and bias {bias.shape} do not fit together")
        self.weight = weight
        self.bias = bias
        self.seed = seed

    @classmethod
    def random(cls, input_dim: int, expansion_dim: int, seed: int) -> FeatureExpansion:
        """Draw the layer from ``numpy.random.default_rng(seed)``."""
        if input_dim <= 0 or expansion_dim <= 0:
            raise ValueError(f"dimensions must be positive, got {input_dim} -> {expansion_dim}")
        rng = np.random.default_rng(seed)
        weight = rng.standard_normal((input_dim, expansion_dim)) / np.sqrt(input_dim)
        bias = rng.standard_normal(expansion_dim) / np.sqrt(input_dim)
        return cls(weight, bias, seed)

    @property
    def input_dim(self) -> int:
        return self.weight.shape[0]

    @property
    def expansion_dim(self) -> int:
        return self.weight.shape[1]

    def __call__(self, features: np.ndarray) -> np.ndarray:
        """Expand pooled language features ``(N, d_f)`` to ``(N, d_e)``: ``ReLU(x A + b)``."""
        features = np.asarray(features, dtype=np.float64)
        if features.ndim != 2 or features.shape[1] != self.input_dim:
            raise ValueError(f"expected features of shape (N, {self.input_dim}), got {features.shape}")
        return np.maximum(features @ self.weight + self.bias, 0.0)
