"""Ridge regression and its recursive least-squares (RLS) updates, in float64.

Notation follows the ATS paper (equations 9-18): ``X`` is a block of expanded language
features (rows are instructions, eq. 8), ``Y`` its one-hot task labels, ``R`` the inverse
regularised autocorrelation matrix (eq. 12), ``Q`` the cross-correlation matrix (eq. 13)
and ``W = R Q`` the router weights (eq. 14). Every function is pure: it returns new
arrays and keeps no data.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg


@dataclass(frozen=True)
class RidgeState:
    """Everything the router keeps to go on learning, and nothing of the data itself.

    ``inverse`` is ``R = (X^T X + gamma I)^-1`` (eq. 12), used by the Woodbury update;
    ``gram`` is ``X^T X + gamma I`` itself and ``cross`` is ``Q = X^T Y`` (eq. 13), from
    which a block can be subtracted exactly to forget it; ``weights`` is ``W = R Q``.
    """

    inverse: np.ndarray
    gram: np.ndarray
    cross: np.ndarray
    weights: np.ndarray

    @property
    def dim(self) -> int:
        return self.inverse.shape[0]


def _as_float64(*arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    return tuple(np.asarray(a, dtype=np.float64) for a in arrays)


def _check_block(X: np.ndarray, Y: np.ndarray, dim: int | None = None) -> None:
    if X.ndim != 2 or Y.ndim != 2:
        raise ValueError(f"features and labels must be 2-D, got shapes {X.shape} and {Y.shape}")
    if X.shape[0] != Y.shape[0]:
        raise ValueError(f"{X.shape[0]} feature rows but {Y.shape[0]} label rows")
    if dim is not None and X.shape[1] != dim:
        raise ValueError(f"features have dimension {X.shape[1]}, the router expects {dim}")


def _check_gamma(gamma: float) -> None:
    if gamma <= 0:
        raise ValueError(f"gamma must be > 0, got {gamma}")


def _symmetric(M: np.ndarray) -> np.ndarray:
    M += M.T
    M *= 0.5
    return M


def empty_state(dim: int, gamma: float) -> RidgeState:
    """The state before any data: ``R = I / gamma``, no task column yet."""
    _check_gamma(gamma)
    return RidgeState(np.eye(dim) / gamma, gamma * np.eye(dim), np.zeros((dim, 0)), np.zeros((dim, 0)))


def ridge_fit(X: np.ndarray, Y: np.ndarray, gamma: float) -> RidgeState:
    """Closed-form ridge solution on all data at once (eqs. 11-14).

    With fewer rows than features, ``R`` is formed through the ``N x N`` kernel matrix
    (Woodbury from ``R_0 = I / gamma``): the same matrix at a fraction of the cost.
    """
    X, Y = _as_float64(X, Y)
    _check_block(X, Y)
    _check_gamma(gamma)
    n, d = X.shape
    gram = X.T @ X + gamma * np.eye(d)
    if n < d:
        kernel = scipy.linalg.cho_factor(X @ X.T + gamma * np.eye(n))
        R = (np.eye(d) - X.T @ scipy.linalg.cho_solve(kernel, X)) / gamma
    else:
        R = scipy.linalg.cho_solve(scipy.linalg.cho_factor(gram), np.eye(d))
    R = _symmetric(R)
    Q = X.T @ Y  # eq. 13
    return RidgeState(R, gram, Q, R @ Q)  # eq. 14


def ridge_weights(X: np.ndarray, Y: np.ndarray, gamma: float) -> np.ndarray:
    """The joint ridge weights ``argmin ||Y - X W||^2 + gamma ||W||^2`` (eq. 10) by a direct solve.

    Solves the normal equations (or, with fewer rows than features, the equivalent
    kernel form ``W = X^T (X X^T + gamma I)^-1 Y``) without forming ``R``: the reference
    that every sequence of RLS updates must reproduce.
    """
    X, Y = _as_float64(X, Y)
    _check_block(X, Y)
    _check_gamma(gamma)
    n, d = X.shape
    if n < d:
        return X.T @ scipy.linalg.cho_solve(scipy.linalg.cho_factor(X @ X.T + gamma * np.eye(n)), Y)
    return scipy.linalg.cho_solve(scipy.linalg.cho_factor(X.T @ X + gamma * np.eye(d)), X.T @ Y)


def _add_outer(C: np.ndarray, A: np.ndarray, alpha: float) -> np.ndarray:
    """``C += alpha * A^T A`` in place for a symmetric ``C``, with no ``d x d`` temporary.

    BLAS writes into a Fortran-ordered array: ``C`` itself, or the view ``C.T`` of a
    C-ordered ``C``, which is the same update as ``C`` is symmetric. (Allocating fresh
    ``d x d`` arrays, not the arithmetic, is what dominates an update at large ``d_e``.)
    """
    target = C.T if C.flags.c_contiguous else C  # either is C itself, C being symmetric
    out = scipy.linalg.blas.dgemm(alpha, A, A, beta=1.0, c=target, trans_a=True, overwrite_c=True)
    if not np.shares_memory(out, C):  # BLAS had to copy (C was not contiguous)
        C[...] = out
    return C


def woodbury_update(
    R: np.ndarray, W: np.ndarray, X: np.ndarray, Y: np.ndarray, overwrite: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """The paper's recursive step: new ``(R, W)`` from old ``(R, W)`` and a block ``(X, Y)``.

    ``Y`` has the same columns as ``W``. With ``overwrite=True`` the new ``R`` is written
    into the old one's memory.
    """
    R_old = R if overwrite else R.copy()
    RXt = R_old @ X.T
    # (I + X R_K X^T) = L L^T, so that R_K X^T (I + X R_K X^T)^-1 X R_K = B B^T with B = R_K X^T L^-T
    L = scipy.linalg.cholesky(np.eye(X.shape[0]) + X @ RXt, lower=True)
    B = scipy.linalg.solve_triangular(L, RXt.T, lower=True)  # B^T, (N, d)
    gain = scipy.linalg.solve_triangular(L.T, B, lower=False).T  # = R_{K+1} X^T
    # eq. 16 (Woodbury): R_{K+1} = R_K - R_K X^T (I + X R_K X^T)^-1 X R_K
    R_new = _add_outer(R_old, B, -1.0)
    # eq. 18, corrected: W_{K+1} = (I - R_{K+1} X^T X) W_K + R_{K+1} X^T Y
    # (the paper prints X X^T there, which does not even have the right shape;
    # this is eq. 17 with Q_K = R_K^-1 W_K)
    W_new = W - gain @ (X @ W) + gain @ Y
    return R_new, W_new


def rls_update(state: RidgeState, X: np.ndarray, Y: np.ndarray, overwrite: bool = False) -> RidgeState:
    """Absorb a new block ``(X, Y)`` without the old data.

    ``Y`` has one column per task known after the update: columns of tasks that the
    state does not have yet are appended as zeros first, which is exact because no
    earlier instruction belongs to them (class-incremental learning). With
    ``overwrite=True`` the old state's ``d x d`` matrices are updated in place (the
    old state must not be used afterwards); that is much faster at large ``d_e``.
    """
    X, Y = _as_float64(X, Y)
    _check_block(X, Y, state.dim)
    W, Q = _pad_columns(state.weights, Y.shape[1]), _pad_columns(state.cross, Y.shape[1])
    R, W = woodbury_update(state.inverse, W, X, Y, overwrite=overwrite)
    gram = _add_outer(state.gram if overwrite else state.gram.copy(), X, 1.0)
    return RidgeState(R, gram, Q + X.T @ Y, W)


def remove_block(state: RidgeState, X: np.ndarray, Y: np.ndarray) -> RidgeState:
    """Forget a block that was absorbed before, exactly: subtract its contribution and re-solve.

    ``X^T X`` leaves the autocorrelation and ``X^T Y`` the cross-correlation; ``R`` and
    ``W`` are then solved from them directly, so the result equals the ridge solution
    on the data that remains to the precision of a fresh fit, with no other data used.
    """
    X, Y = _as_float64(X, Y)
    _check_block(X, Y, state.dim)
    if Y.shape[1] != state.weights.shape[1]:
        raise ValueError(f"labels have {Y.shape[1]} columns, the weights {state.weights.shape[1]}")
    gram = _add_outer(state.gram.copy(), X, -1.0)
    Q = state.cross - X.T @ Y
    factor = scipy.linalg.cho_factor(gram)
    R = _symmetric(scipy.linalg.cho_solve(factor, np.eye(state.dim)))
    return RidgeState(R, gram, Q, scipy.linalg.cho_solve(factor, Q))


def drop_column(state: RidgeState, column: int) -> RidgeState:
    """The state without one task's column (whose targets must all be zero by now)."""
    return RidgeState(
        state.inverse,
        state.gram,
        np.delete(state.cross, column, axis=1),
        np.delete(state.weights, column, axis=1),
    )


def _pad_columns(M: np.ndarray, n_columns: int) -> np.ndarray:
    if n_columns < M.shape[1]:
        raise ValueError(f"labels have {n_columns} columns but the router already has {M.shape[1]} tasks")
    if n_columns == M.shape[1]:
        return M
    return np.hstack([M, np.zeros((M.shape[0], n_columns - M.shape[1]))])


def one_hot(labels: np.ndarray, n_classes: int) -> np.ndarray:
    """Float64 one-hot label matrix ``Y_l`` for integer class indices."""
    labels = np.asarray(labels, dtype=np.int64)
    if labels.size and (labels.min() < 0 or labels.max() >= n_classes):
        raise ValueError(f"class indices must lie in [0, {n_classes}), got {labels.min()}..{labels.max()}")
    Y = np.zeros((labels.shape[0], n_classes))
    Y[np.arange(labels.shape[0]), labels] = 1.0
    return Y
