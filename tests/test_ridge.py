"""RLS against the joint ridge solution, exact forgetting, and the paper's eq. (18)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lerobot_ats.router.ridge import (
    empty_state,
    one_hot,
    remove_block,
    ridge_fit,
    ridge_weights,
    rls_update,
    woodbury_update,
)


def _relative_error(a: np.ndarray, b: np.ndarray) -> float:
    """Max-norm error relative to ``b`` (absolute where ``b`` is all zeros)."""
    scale = np.abs(b).max()
    return float(np.abs(a - b).max() / (scale if scale > 0 else 1.0))


@st.composite
def incremental_problems(draw):
    """Random features and labels, a random class order and a random split into blocks."""
    n_classes = draw(st.integers(2, 6))
    dim = draw(st.integers(3, 40))
    per_class = draw(st.lists(st.integers(1, 12), min_size=n_classes, max_size=n_classes))
    seed = draw(st.integers(0, 2**31 - 1))
    gamma = draw(st.sampled_from([0.1, 1.0, 10.0]))
    rng = np.random.default_rng(seed)
    labels = np.concatenate([np.full(n, c) for c, n in enumerate(per_class)])
    X = np.maximum(rng.standard_normal((len(labels), dim)) + rng.standard_normal(dim), 0)
    # class-incremental order: classes arrive one after another in a random order,
    # rows inside the stream in random order within their class, blocks of random sizes
    class_order = rng.permutation(n_classes)
    rows = np.concatenate([rng.permutation(np.flatnonzero(labels == c)) for c in class_order])
    cuts = sorted(set(draw(st.lists(st.integers(1, len(rows) - 1), max_size=6)))) if len(rows) > 1 else []
    return X[rows], labels[rows], np.split(np.arange(len(rows)), cuts), gamma


def _column_of_first_appearance(labels: np.ndarray) -> np.ndarray:
    order = list(dict.fromkeys(labels.tolist()))
    return np.array([order.index(y) for y in labels])


@settings(max_examples=200, deadline=None)
@given(incremental_problems())
def test_rls_after_any_sequence_of_updates_equals_joint_ridge(problem):
    X, labels, blocks, gamma = problem
    columns = _column_of_first_appearance(labels)
    first = blocks[0]
    state = ridge_fit(X[first], one_hot(columns[first], columns[first].max() + 1), gamma)
    for block in blocks[1:]:
        seen = columns[: block[-1] + 1].max() + 1
        state = rls_update(state, X[block], one_hot(columns[block], seen))
    joint = ridge_weights(X, one_hot(columns, columns.max() + 1), gamma)
    assert state.weights.shape == joint.shape
    assert _relative_error(state.weights, joint) < 1e-9
    gram = X.T @ X + gamma * np.eye(X.shape[1])
    assert _relative_error(state.inverse, np.linalg.inv(gram)) < 1e-9
    assert _relative_error(state.gram, gram) < 1e-12


@settings(max_examples=50, deadline=None)
@given(incremental_problems())
def test_rls_from_the_empty_state_equals_joint_ridge(problem):
    X, labels, blocks, gamma = problem
    columns = _column_of_first_appearance(labels)
    state = empty_state(X.shape[1], gamma)
    for block in blocks:
        state = rls_update(state, X[block], one_hot(columns[block], columns[: block[-1] + 1].max() + 1))
    assert _relative_error(state.weights, ridge_weights(X, one_hot(columns, columns.max() + 1), gamma)) < 1e-9


@settings(max_examples=100, deadline=None)
@given(incremental_problems())
def test_downdate_returns_the_state_without_that_block(problem):
    X, labels, blocks, gamma = problem
    columns = _column_of_first_appearance(labels)
    Y = one_hot(columns, columns.max() + 1)
    state = ridge_fit(X[blocks[0]], Y[blocks[0]], gamma)
    for block in blocks[1:]:
        state = rls_update(state, X[block], Y[block])
    removed = blocks[len(blocks) // 2]
    kept = np.setdiff1d(np.arange(len(labels)), removed)
    state = remove_block(state, X[removed], Y[removed])
    if len(kept):
        assert _relative_error(state.weights, ridge_weights(X[kept], Y[kept], gamma)) < 1e-9
    else:
        assert np.abs(state.weights).max() < 1e-12
    reference = np.linalg.inv(X[kept].T @ X[kept] + gamma * np.eye(X.shape[1]))
    assert _relative_error(state.inverse, reference) < 1e-9


def test_eq18_as_printed_is_wrong_and_the_corrected_form_is_exact():
    # With a square block (N == d_e) the printed X X^T is computable, so it can be compared.
    rng = np.random.default_rng(0)
    d = 6
    X_old, X_new = rng.standard_normal((10, d)), rng.standard_normal((d, d))
    Y_old, Y_new = one_hot(rng.integers(0, 3, 10), 3), one_hot(rng.integers(0, 3, d), 3)
    old = ridge_fit(X_old, Y_old, 1.0)
    R, W = old.inverse, old.weights
    R_new, W_new = woodbury_update(R, W, X_new, Y_new)
    joint = ridge_weights(np.vstack([X_old, X_new]), np.vstack([Y_old, Y_new]), 1.0)
    printed = (np.eye(d) - R_new @ X_new @ X_new.T) @ W + R_new @ X_new.T @ Y_new
    corrected = (np.eye(d) - R_new @ X_new.T @ X_new) @ W + R_new @ X_new.T @ Y_new
    assert _relative_error(W_new, joint) < 1e-12
    assert _relative_error(corrected, joint) < 1e-12
    assert _relative_error(printed, joint) > 1e-3
    # eq. 17 with Q_K = R_K^-1 W_K gives the same weights
    eq17 = R_new @ (np.linalg.inv(R) @ W + X_new.T @ Y_new)
    assert _relative_error(eq17, joint) < 1e-10


def test_update_rejects_mismatched_shapes():
    state = ridge_fit(np.ones((3, 4)), one_hot(np.array([0, 1, 1]), 2), 1.0)
    with pytest.raises(ValueError, match="dimension 5"):
        rls_update(state, np.ones((2, 5)), one_hot(np.array([0, 1]), 2))
    with pytest.raises(ValueError, match="2 feature rows but 3 label rows"):
        rls_update(state, np.ones((2, 4)), one_hot(np.array([0, 1, 0]), 2))
    with pytest.raises(ValueError, match="already has 2 tasks"):
        rls_update(state, np.ones((1, 4)), np.ones((1, 1)))
    with pytest.raises(ValueError, match="gamma"):
        ridge_fit(np.ones((3, 4)), np.ones((3, 1)), 0.0)
