"""Tall least squares through the small normal matrix, the SVD only where it is needed.

Shared by every fit over all the samples of a record (constant loads, baselines, gains,
influence lines): N rows, a handful of unknowns. :func:`tall_least_squares` takes the design
itself; :func:`normal_least_squares` takes its normal matrix and products with it, for a
design with a structure (block-diagonal columns, per-channel factors) that never needs to be
formed.
"""

from __future__ import annotations

import numpy as np

#: Below this condition number of a tall design matrix it is solved through its normal
#: equations (with one refinement step, which brings their NORMAL_CONDITION^2 * eps ~ 1e-8
#: relative error down to about NORMAL_CONDITION * eps); above, by the SVD.
NORMAL_CONDITION = 1e4


def tall_least_squares(design: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, float]:
    """(solution, condition number) of min ||design x - target|| for a tall design (N, p),
    N >> p, with columns of comparable norm; ``target`` (N,) or (N, m) (m right-hand sides).

    Through the small normal matrix (p, p) - N p^2 flops instead of the SVD's 2 N p^2 and its
    copies of the design - when its eigenvalues show a condition number below
    NORMAL_CONDITION; otherwise (nearly dependent columns) by the SVD, whose accuracy does
    not square the condition.
    """
    return normal_least_squares(design.T @ design, design.T @ target,
                                lambda x: design.T @ (target - design @ x),
                                lambda: (design, target))


def normal_least_squares(gram: np.ndarray, right: np.ndarray, refinement,
                         design_and_target) -> tuple[np.ndarray, float]:
    """(solution, condition number) of a tall least-squares problem given through its normal
    equations, as :func:`tall_least_squares` solves them.

    Parameters
    ----------
    gram : (p, p) ``design.T @ design`` (columns of comparable norm: scale them first).
    right : (p,) or (p, m) ``design.T @ target``.
    refinement : callable, ``refinement(x) -> design.T @ (target - design @ x)`` (same shape
        as ``right``): the residual's normal-equation image, for the one refinement step.
    design_and_target : callable, ``() -> (design (N, p), target)``: the problem formed, for
        the SVD when the normal matrix shows a condition number above NORMAL_CONDITION.
    """
    eigenvalues = np.linalg.eigvalsh(gram)
    if eigenvalues[0] > 0 and eigenvalues[-1] / eigenvalues[0] < NORMAL_CONDITION**2:
        factor = np.linalg.cholesky(gram)

        def normal_solve(vector):
            return np.linalg.solve(factor.T, np.linalg.solve(factor, vector))

        solution = normal_solve(right)
        # one step of refinement on the residual: the normal equations' error (condition^2
        # times eps) falls to about the SVD's (condition times eps) for one more N p product
        solution = solution + normal_solve(refinement(solution))
        return solution, float(np.sqrt(eigenvalues[-1] / eigenvalues[0]))
    design, target = design_and_target()
    solution, _, _, singular = np.linalg.lstsq(design, target, rcond=None)
    return solution, float(singular[0] / singular[-1]) if singular[-1] > 0 else float("inf")


class ColumnBlocks:
    """A tall design ``[B_1 B_2 ...]`` kept as its column blocks (each (M, p_i): views of
    kept arrays, such as an operator's unit and free responses, flattened), never joined:
    its normal matrix block by block, its products block by block, the joined design only
    for the SVD when the normal matrix shows it is needed."""

    def __init__(self, blocks):
        self.blocks = [np.asarray(block, dtype=float) for block in blocks]
        self.edges = np.cumsum([0, *(block.shape[1] for block in self.blocks)])

    @property
    def columns(self) -> int:
        return int(self.edges[-1])

    def gram(self) -> np.ndarray:
        """(p, p) ``design.T @ design``."""
        out = np.empty((self.columns, self.columns))
        for a, first in enumerate(self.blocks):
            rows = slice(self.edges[a], self.edges[a + 1])
            for b in range(a, len(self.blocks)):
                block = first.T @ self.blocks[b]
                out[rows, self.edges[b]:self.edges[b + 1]] = block
                out[self.edges[b]:self.edges[b + 1], rows] = block.T
        return out

    def apply(self, x: np.ndarray) -> np.ndarray:
        """(M,) ``design @ x``."""
        total = self.blocks[0] @ x[self.edges[0]:self.edges[1]]
        for a in range(1, len(self.blocks)):
            total = total + self.blocks[a] @ x[self.edges[a]:self.edges[a + 1]]
        return total

    def apply_transpose(self, r: np.ndarray) -> np.ndarray:
        """(p,) ``design.T @ r`` for r (M,)."""
        return np.concatenate([r @ block for block in self.blocks])

    def formed(self) -> np.ndarray:
        """(M, p) the design itself."""
        return np.concatenate(self.blocks, axis=1)


def blocked_least_squares(design: ColumnBlocks, target: np.ndarray
                          ) -> tuple[np.ndarray, float, np.ndarray]:
    """(solution, condition number, column norms) of min ||design x - target|| for a tall
    design given as :class:`ColumnBlocks`, ``target`` (M,): its columns scaled to unit norm
    (the condition number is the scaled design's), then as :func:`normal_least_squares`."""
    gram = design.gram()
    norms = np.sqrt(np.diag(gram))
    scale = np.where(norms > 0, norms, 1.0)
    solution, condition = normal_least_squares(
        gram / np.outer(scale, scale), design.apply_transpose(target) / scale,
        lambda x: design.apply_transpose(target - design.apply(x / scale)) / scale,
        lambda: (design.formed() / scale, target))
    return solution / scale, condition, norms
