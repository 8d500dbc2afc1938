"""Blocked least squares: the triangular factor of the augmented regressor by TSQR.

Every least-squares problem of :mod:`sysid` needs only the triangular factor of the
augmented regressor :math:`[\\Phi \\; Y]` (k regressor columns, m targets):

.. math::

    [\\Phi \\; Y] = Q \\begin{bmatrix} R_{11} & R_{12} \\\\ 0 & R_{22} \\end{bmatrix},
    \\qquad \\hat\\Theta = R_{11}^{-1} R_{12}, \\qquad
    \\sum_t e[t] e[t]^T = R_{22}^T R_{22}, \\qquad
    (\\Phi^T \\Phi)^{-1} = R_{11}^{-1} R_{11}^{-T}

TSQR (Demmel, Grigori, Hoemmen and Langou, "Communication-optimal parallel and
sequential QR and LU factorizations", SIAM J. Sci. Comput. 34(1), 2012, sec. 3): the R
factor of a stack of row blocks is the R factor of the stack of the blocks' R factors.
So the regressor is built and factorised one block of rows at a time (never whole,
never forming Q): time linear in N, memory bounded by one block. The same identity
combines per-flight factors into the factor of any set of flights (leave-one-out folds).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.linalg import lapack, solve_triangular

from ._regressors import Segments, regressor_blocks

__all__ = [
    "BLOCK_BYTES",
    "TSQR",
    "block_rows",
    "combine_factors",
    "qr_factor",
    "first_dependent_column",
    "gram_inverse_diagonal",
    "regressor_factor",
]

#: Size of one regressor block in bytes.
#: Choice: 2 MiB (about 1,700 rows of the 800-order sweep's 147 columns) fits the L2
#: cache; measured on a 2-core box, one BLAS thread, QR of 2,000-row blocks costs 3.6 us
#: per row against 6.2 us for 20,000-row blocks.
BLOCK_BYTES = 2 * 2**20


def block_rows(n_cols: int) -> int:
    """Rows per block: :data:`BLOCK_BYTES` of float64, and at least ``4 n_cols``."""
    return max(4 * n_cols, BLOCK_BYTES // (8 * max(n_cols, 1)))


def qr_factor(Z: np.ndarray) -> np.ndarray:
    """Upper-triangular R (min(r, c) x c) of ``Z``, overwriting it (no copy if Fortran)."""
    r, c = Z.shape
    qr, _tau, _work, info = lapack.dgeqrf(Z, lwork=max(64 * c, 1), overwrite_a=1)
    if info != 0:  # pragma: no cover - LAPACK reports bad arguments only
        raise RuntimeError(f"LAPACK dgeqrf failed with info = {info}")
    return np.triu(qr[: min(r, c)])


class TSQR:
    """Accumulate the R factor of a tall matrix given as row blocks or as R factors.

    Parameters
    ----------
    n_cols : int
        Columns of the matrix (k + m).
    rows : int
        The stack of pending R factors is reduced by one QR whenever it reaches this
        height, so memory stays bounded by one block.
    """

    def __init__(self, n_cols: int, rows: int) -> None:
        self.n_cols = int(n_cols)
        self.rows = int(rows)
        self._stack: list[np.ndarray] = []
        self._height = 0

    def add_block(self, Z: np.ndarray) -> None:
        """Add rows ``Z`` (r x n_cols); ``Z`` is overwritten."""
        self._push(qr_factor(Z))

    def add_factor(self, R: np.ndarray) -> None:
        """Add the R factor of some rows (those rows are then part of the matrix)."""
        self._push(np.asarray(R, dtype=np.float64))

    def _push(self, R: np.ndarray) -> None:
        self._stack.append(R)
        self._height += R.shape[0]
        if self._height >= self.rows and len(self._stack) > 1:
            self._reduce()

    def _reduce(self) -> None:
        S = np.empty((self._height, self.n_cols), order="F")
        np.concatenate(self._stack, axis=0, out=S)
        R = qr_factor(S)
        self._stack, self._height = [R], R.shape[0]

    def factor(self) -> np.ndarray:
        """The R factor, square (n_cols x n_cols; zero rows below the rank of few rows)."""
        if len(self._stack) > 1:
            self._reduce()
        out = np.zeros((self.n_cols, self.n_cols))
        if self._stack:
            R = self._stack[0]
            out[: R.shape[0]] = R
        return out


def regressor_factor(
    segs: Segments,
    y_lags: Sequence[int],
    u_lags: Sequence[int],
    p: int,
    trend: bool,
    *,
    weights: Sequence[np.ndarray] | None = None,
    per_segment: bool = False,
    owner: str = "VARX.fit",
) -> np.ndarray | list[np.ndarray]:
    """R factor of the (weighted) augmented regressor ``[Phi | Y]``, built block by block.

    Parameters
    ----------
    segs, y_lags, u_lags, p, trend
        As for :func:`sysid._regressors.lag_regressor`.
    weights : list of ndarray of shape (N_s - p,), optional
        Row weights per segment (rows scaled by their square roots).
    per_segment : bool, default=False
        Return one factor per segment instead of the factor of all of them.
    owner : str
        The caller, named in messages.

    Returns
    -------
    ndarray of shape (k + m, k + m), or a list of them
    """
    c = segs.m * len(y_lags) + segs.n * len(u_lags) + int(trend) + segs.m
    rows = block_rows(c)
    accs = [TSQR(c, rows) for _ in range(len(segs) if per_segment else 1)]
    for s, Z in regressor_blocks(
        segs, y_lags, u_lags, p, trend, rows=rows, weights=weights, owner=owner
    ):
        accs[s if per_segment else 0].add_block(Z)
    out = [a.factor() for a in accs]
    return out if per_segment else out[0]


def combine_factors(factors: Sequence[np.ndarray]) -> np.ndarray:
    """The R factor of the rows behind several R factors (one QR of their stack)."""
    c = factors[0].shape[1]
    acc = TSQR(c, block_rows(c))
    for R in factors:
        acc.add_factor(R)
    return acc.factor()


def first_dependent_column(R11: np.ndarray, rank_tol: float) -> tuple[int, float] | None:
    """The first column with ``|R_jj| <= rank_tol ||Phi_j||``, and that ratio, or None.

    ``||Phi_j|| = ||R_{:, j}||`` since Q is orthonormal, so the test needs only R.
    """
    norms = np.linalg.norm(R11, axis=0)
    ratio = np.abs(np.diag(R11)) / np.where(norms > 0, norms, 1.0)
    bad = np.flatnonzero((ratio <= rank_tol) | (norms == 0))
    return (int(bad[0]), float(ratio[bad[0]])) if bad.size else None


def gram_inverse_diagonal(R11: np.ndarray) -> np.ndarray:
    """Diagonal of :math:`(\\Phi^T \\Phi)^{-1} = R_{11}^{-1} R_{11}^{-T}`."""
    Rinv = solve_triangular(R11, np.eye(R11.shape[0]), lower=False)
    return np.sum(Rinv**2, axis=1)
