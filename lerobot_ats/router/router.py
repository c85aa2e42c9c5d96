"""The analytic scheduler: instruction -> task, learned in closed form and updated by RLS."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from lerobot_ats.router.encoder import DEFAULT_ENCODER, TextEncoder, validate_instruction
from lerobot_ats.router.expansion import FeatureExpansion
from lerobot_ats.router.ridge import (
    RidgeState,
    drop_column,
    empty_state,
    one_hot,
    remove_block,
    ridge_fit,
    rls_update,
)

# Defaults chosen with `lerobot-ats router benchmark` (README, "Router benchmark"):
# d_e = 4096 is the knee of accuracy against R's size (128 MiB; 8192 gains 0.1 point for 4x the
# memory); gamma by 5-fold cross-validation on the training splits only; the threshold on
# held-out training instructions and unknown ones (the confidence is the top task's score).
DEFAULT_EXPANSION_DIM = 4096
DEFAULT_GAMMA = 0.1
DEFAULT_THRESHOLD = 0.5
DEFAULT_BATCH_SIZE = 256  # the paper's batch size for the RLS blocks


def validate_task_name(task: object) -> str:
    """A task name is a non-empty string; raise a clear ``ValueError`` otherwise."""
    if not isinstance(task, str) or not task.strip():
        raise ValueError(f"a task name must be a non-empty string, got {task!r}")
    return task.strip()


class RouterCannotLearnError(RuntimeError):
    """Raised when a router saved for inference only (without R) is asked to learn or forget."""


@dataclass(frozen=True)
class RoutingDecision:
    """Where one instruction goes. ``task`` is ``None`` when the router rejects it (open set).

    ``confidence`` is the best task's regression score clipped to [0, 1]: the router is
    fit to output 1 for an instruction of that task and 0 otherwise (and 0 everywhere for
    its background instructions), so it reads the same whatever the number of tasks.
    """

    instruction: str
    task: str | None
    confidence: float
    best_task: str | None

    def to_dict(self) -> dict:
        return {"instruction": self.instruction, "task": self.task, "confidence": self.confidence}


def softmax(scores: np.ndarray) -> np.ndarray:
    """Row-wise softmax (eq. 21)."""
    z = scores - scores.max(axis=-1, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=-1, keepdims=True)


class AnalyticRouter:
    """Routes an instruction to one task of a growing set, without ever revisiting old data.

    Pipeline (paper eqs. 19-22): text encoder, mean over tokens, fixed random FC + ReLU
    expansion to ``expansion_dim``, ridge regression to one-hot task labels, softmax.
    Learning keeps only the statistics of :class:`RidgeState` (``R``, the autocorrelation
    and ``Q``), never old data; after any sequence of :meth:`fit`, :meth:`partial_fit`,
    :meth:`add_task` and :meth:`remove_task` calls the weights equal the joint ridge
    solution on the data that remains. Each task's own pooled encoder features are kept
    too, so that the task can be forgotten exactly. Without the learning state
    (``save_pretrained(..., learning_state=False)``) a router can only route.

    Args:
        encoder: the frozen language channel.
        expansion: the fixed random feature expansion.
        gamma: ridge regulariser (eq. 10).
        threshold: instructions whose confidence (see :class:`RoutingDecision`) is below it are rejected.
    """

    def __init__(
        self,
        encoder: TextEncoder,
        expansion: FeatureExpansion,
        gamma: float = DEFAULT_GAMMA,
        threshold: float = DEFAULT_THRESHOLD,
    ):
        if gamma <= 0:
            raise ValueError(f"gamma must be > 0, got {gamma}")
        if not 0.0 <= threshold <= 1.0:
            raise ValueError(f"threshold must lie in [0, 1], got {threshold}")
        self.encoder = encoder
        self.expansion = expansion
        self.gamma = float(gamma)
        self.threshold = float(threshold)
        self.tasks: list[str] = []
        self.weights = np.zeros((expansion.expansion_dim, 0))
        self.state: RidgeState | None = empty_state(expansion.expansion_dim, self.gamma)
        self.task_instructions: dict[str, list[str]] = {}
        self.task_features: dict[str, np.ndarray] = {}
        self.background_instructions: list[str] = []
        self._score_cache: dict[str, np.ndarray] = {}

    @classmethod
    def create(
        cls,
        encoder: str | TextEncoder = DEFAULT_ENCODER,
        expansion_dim: int = DEFAULT_EXPANSION_DIM,
        seed: int = 0,
        device: str = "cpu",
        **kwargs,
    ) -> AnalyticRouter:
        """A router with no task yet, its expansion drawn from ``seed``."""
        if isinstance(encoder, str):
            encoder = TextEncoder(encoder, device=device)
        expansion = FeatureExpansion.random(encoder.feature_dim, expansion_dim, seed)
        return cls(encoder, expansion, **kwargs)

    # ----------------------------------------------------------------- learning

    @property
    def can_learn(self) -> bool:
        """Whether the learning state is present, so that the router can still learn and forget."""
        return self.state is not None

    def _require_learning_state(self, action: str) -> RidgeState:
        if self.state is None:
            raise RouterCannotLearnError(
                f"cannot {action}: this router was saved for inference only, without its learning "
                "state (R and the correlation matrices); load a copy saved with learning_state=True"
            )
        return self.state

    def _set_state(self, state: RidgeState) -> None:
        self.state, self.weights = state, state.weights
        self._score_cache.clear()

    def expand(self, features: np.ndarray) -> np.ndarray:
        """Expanded features ``(N, d_e)`` from pooled encoder features (eq. 8 / 20)."""
        return self.expansion(features)

    def _labels(self, tasks: Sequence[str]) -> np.ndarray:
        index = {t: i for i, t in enumerate(self.tasks)}
        return one_hot(np.array([index[t] for t in tasks], dtype=np.int64), len(self.tasks))

    def _encode_pairs(
        self, instructions: Sequence[str], tasks: Sequence[str]
    ) -> tuple[list[str], list[str], np.ndarray]:
        instructions = [validate_instruction(t) for t in instructions]
        tasks = [validate_task_name(t) for t in tasks]
        if len(instructions) != len(tasks):
            raise ValueError(f"{len(instructions)} instructions but {len(tasks)} task labels")
        if not instructions:
            raise ValueError("no instructions to learn from")
        return instructions, tasks, self.encoder.encode(instructions)

    def _remember(self, instructions: list[str], tasks: list[str], features: np.ndarray) -> None:
        for task in dict.fromkeys(tasks):
            rows = [i for i, t in enumerate(tasks) if t == task]
            self.task_instructions.setdefault(task, []).extend(instructions[i] for i in rows)
            old = self.task_features.get(task, np.zeros((0, features.shape[1]), dtype=features.dtype))
            self.task_features[task] = np.concatenate([old, features[rows]])
            if task not in self.tasks:
                self.tasks.append(task)
        self._score_cache.clear()

    def fit(
        self, instructions: Sequence[str], tasks: Sequence[str], background: Sequence[str] = ()
    ) -> AnalyticRouter:
        """Closed-form base fit on all given pairs (eq. 11), replacing anything learned before.

        ``background`` instructions belong to no task: they are fit to score 0 for every task
        (see :meth:`add_background`).
        """
        instructions, tasks, features = self._encode_pairs(instructions, tasks)
        background = [validate_instruction(t) for t in background]
        self.tasks, self.task_instructions, self.task_features = [], {}, {}
        self._remember(instructions, tasks, features)
        X, Y = self.expand(features), self._labels(tasks)
        if background:
            X = np.vstack([X, self.expand(self.encoder.encode(background))])
            Y = np.vstack([Y, np.zeros((len(background), Y.shape[1]))])
        self.background_instructions = background
        self._set_state(ridge_fit(X, Y, self.gamma))
        return self

    def add_background(
        self, instructions: Sequence[str], batch_size: int = DEFAULT_BATCH_SIZE
    ) -> AnalyticRouter:
        """Learn instructions that belong to no task (target 0 for every task), by RLS.

        They teach the router what "none of these" looks like, so that open-set rejection
        works even with two or three tasks. Tasks added later see them as 0 too, which is
        exact, and removing a task leaves them in place.
        """
        self._require_learning_state("learn")
        texts = [validate_instruction(t) for t in instructions]
        X = self.expand(self.encoder.encode(texts))
        self._absorb(X, np.zeros((len(texts), len(self.tasks))), batch_size)
        self.background_instructions += texts
        return self

    def _absorb(self, X: np.ndarray, Y: np.ndarray, batch_size: int) -> None:
        """RLS updates (eqs. 16-18) with ``(X, Y)`` in blocks of ``batch_size`` rows."""
        if batch_size <= 0:
            raise ValueError(f"batch_size must be positive, got {batch_size}")
        state = self._require_learning_state("learn")
        for start in range(0, len(X), batch_size):
            block = slice(start, start + batch_size)
            state = rls_update(state, X[block], Y[block], overwrite=True)
        self._set_state(state)

    def partial_fit(
        self, instructions: Sequence[str], tasks: Sequence[str], batch_size: int = DEFAULT_BATCH_SIZE
    ) -> AnalyticRouter:
        """RLS update with new pairs (eqs. 16-18), in blocks of ``batch_size``.

        New task names become new columns in order of first appearance; pairs of known
        tasks add instructions to them. Only the learning state is used, never old data.
        """
        self._require_learning_state("learn")
        if batch_size <= 0:
            raise ValueError(f"batch_size must be positive, got {batch_size}")
        instructions, tasks, features = self._encode_pairs(instructions, tasks)
        self._remember(instructions, tasks, features)
        self._absorb(self.expand(features), self._labels(tasks), batch_size)
        return self

    def add_task(self, task: str, instructions: Sequence[str]) -> AnalyticRouter:
        """Learn a new task from its instructions (class-incremental RLS update)."""
        task = validate_task_name(task)
        if task in self.tasks:
            raise ValueError(f"task {task!r} is already known; use partial_fit to add instructions to it")
        return self.partial_fit(list(instructions), [task] * len(instructions))

    def remove_task(self, task: str) -> AnalyticRouter:
        """Forget a task exactly: subtract its own data's statistics, then drop its column.

        The result equals the router that never saw the task, with no replay of other tasks.
        """
        state = self._require_learning_state("forget a task")
        if task not in self.tasks:
            raise KeyError(f"unknown task {task!r}; known tasks: {self.tasks}")
        column = self.tasks.index(task)
        X = self.expand(self.task_features[task])
        Y = np.zeros((X.shape[0], len(self.tasks)))
        Y[:, column] = 1.0
        self._set_state(drop_column(remove_block(state, X, Y), column))
        self.tasks.pop(column)
        del self.task_instructions[task], self.task_features[task]
        return self

    # ---------------------------------------------------------------- inference

    def scores(self, instructions: Sequence[str], progress: bool = True) -> np.ndarray:
        """Raw regression outputs ``l W`` ``(N, K)``, cached per instruction until the router learns."""
        texts = [validate_instruction(t) for t in instructions]
        missing = list(dict.fromkeys(t for t in texts if t not in self._score_cache))
        if missing:
            computed = self.expand(self.encoder.encode(missing, progress=progress)) @ self.weights
            self._score_cache.update(zip(missing, computed, strict=True))
        if not texts:
            return np.zeros((0, len(self.tasks)))
        return np.stack([self._score_cache[t] for t in texts])

    def predict_proba(self, instructions: Sequence[str]) -> np.ndarray:
        """``p(k | instruction)`` over the known tasks, ``(N, K)`` (eq. 21)."""
        return softmax(self.scores(instructions))

    def predict(self, instructions: Sequence[str]) -> list[str]:
        """The most probable task for each instruction (eq. 22), with no rejection."""
        self._require_tasks()
        return [self.tasks[i] for i in self.scores(instructions).argmax(axis=1)]

    def route(self, instructions: str | Iterable[str]) -> list[RoutingDecision]:
        """Decisions with open-set rejection: ``task`` is ``None`` when the confidence is below
        :attr:`threshold`."""
        self._require_tasks()
        texts = [instructions] if isinstance(instructions, str) else list(instructions)
        decisions = []
        for text, s in zip(texts, self.scores(texts), strict=True):
            best = int(s.argmax())
            confidence = float(np.clip(s[best], 0.0, 1.0))
            accepted = confidence >= self.threshold
            decisions.append(
                RoutingDecision(text, self.tasks[best] if accepted else None, confidence, self.tasks[best])
            )
        return decisions

    def route_one(self, instruction: str) -> RoutingDecision:
        """:meth:`route` for a single instruction."""
        return self.route([instruction])[0]

    def _require_tasks(self) -> None:
        if not self.tasks:
            raise RuntimeError("the router has learned no task yet; call fit or add_task first")

    def accuracy(self, instructions: Sequence[str], tasks: Sequence[str]) -> float:
        """Fraction of instructions whose most probable task is the given one."""
        predicted = self.predict(instructions)
        return float(np.mean([p == t for p, t in zip(predicted, tasks, strict=True)]))

    # ------------------------------------------------------------- persistence

    def save_pretrained(self, directory, learning_state: bool = True):
        """Save to a folder (see :func:`~lerobot_ats.router.save_router`)."""
        from lerobot_ats.router.serialization import save_router

        return save_router(self, directory, learning_state=learning_state)

    @classmethod
    def from_pretrained(
        cls, path_or_repo_id, revision: str | None = None, device: str = "cpu"
    ) -> AnalyticRouter:
        """Load from a local folder or a Hub repo id (see :func:`~lerobot_ats.router.load_router`)."""
        from lerobot_ats.router.serialization import load_router

        return load_router(path_or_repo_id, revision=revision, device=device)
