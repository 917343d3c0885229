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
#: Below this condition number the normal equations' relative error, condition^2 * eps
#: < 3e-12, is left as it is; above, one refinement step (one more pass over the design)
#: brings it down to about condition * eps.
REFINE_CONDITION = 1e2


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
        as ``right``): the residual's normal-equation image, for the one refinement step
        (taken above REFINE_CONDITION only).
    design_and_target : callable, ``() -> (design (N, p), target)``: the problem formed, for
        the SVD when the normal matrix shows a condition number above NORMAL_CONDITION.
    """
    eigenvalues = np.linalg.eigvalsh(gram)
    if eigenvalues[0] > 0 and eigenvalues[-1] / eigenvalues[0] < NORMAL_CONDITION**2:
        factor = np.linalg.cholesky(gram)

        def normal_solve(vector):
            return np.linalg.solve(factor.T, np.linalg.solve(factor, vector))

        solution = normal_solve(right)
        condition = float(np.sqrt(eigenvalues[-1] / eigenvalues[0]))
        if condition > REFINE_CONDITION:
            # one step of refinement on the residual: the normal equations' error
            # (condition^2 times eps) falls to about the SVD's (condition times eps) for one
            # more N p product
            solution = solution + normal_solve(refinement(solution))
        return solution, condition
    design, target = design_and_target()
    solution, _, _, singular = np.linalg.lstsq(design, target, rcond=None)
    return solution, float(singular[0] / singular[-1]) if singular[-1] > 0 else float("inf")


class SeparableBlock:
    """Design columns (N l, p), rows sample-major (t, c), whose entries are
    ``sum_o states[o][t, m] * gains[o][c, m]``: p unit causes each with one time history per
    term o (N, p), seen by l channels through per-channel gains (l, p) - a modal model's free
    vibration from unit initial states. Its products come from the histories and the gains,
    never from its N l p entries.
    """

    def __init__(self, states, gains):
        self.states = [np.asarray(s, dtype=float) for s in states]  # each (N, p)
        self.gains = [np.asarray(g, dtype=float) for g in gains]  # each (l, p)

    @property
    def shape(self) -> tuple[int, int]:
        return self.states[0].shape[0] * self.gains[0].shape[0], self.states[0].shape[1]

    def rows(self, selected) -> SeparableBlock:
        """The block on the samples ``selected`` (a slice or a boolean mask of N)."""
        return SeparableBlock([s[selected] for s in self.states], self.gains)

    def weighted(self, weight: np.ndarray) -> SeparableBlock:
        """The block with channel c's rows times ``weight[c]``."""
        return SeparableBlock(self.states, [g * weight[:, None] for g in self.gains])

    def matmul(self, x: np.ndarray) -> np.ndarray:
        """(N l,) ``block @ x``."""
        return sum(s @ (g * x).T for s, g in zip(self.states, self.gains, strict=True)).ravel()

    def rmatmul(self, r: np.ndarray) -> np.ndarray:
        """(p,) ``block.T @ r`` for r (N l,)."""
        by_channel = r.reshape(self.states[0].shape[0], -1)
        return sum(((s.T @ by_channel) * g.T).sum(axis=1)
                   for s, g in zip(self.states, self.gains, strict=True))

    def gram_with(self, other) -> np.ndarray:
        """(p, q) ``block.T @ other`` for another SeparableBlock or a dense (N l, q) array."""
        if isinstance(other, SeparableBlock):
            return sum((s.T @ t) * (g.T @ h)
                       for s, g in zip(self.states, self.gains, strict=True)
                       for t, h in zip(other.states, other.gains, strict=True))
        samples, channels = self.states[0].shape[0], self.gains[0].shape[0]
        by_channel = other.reshape(samples, -1)  # (N, l q): one product over time
        total = 0.0
        for s, g in zip(self.states, self.gains, strict=True):
            over_time = (s.T @ by_channel).reshape(s.shape[1], channels, -1)  # (p, l, q)
            total = total + np.einsum("mcq,cm->mq", over_time, g)
        return total

    def time_products(self, history: np.ndarray) -> np.ndarray:
        """(r, l, p) ``history.T @ block`` per channel, for ``history`` (N, r) shared by
        every channel (a polynomial in time)."""
        return sum((history.T @ s)[:, None, :] * g[None]
                   for s, g in zip(self.states, self.gains, strict=True))

    def formed(self) -> np.ndarray:
        """(N l, p) the block itself."""
        full = sum(s[:, None, :] * g[None] for s, g in zip(self.states, self.gains, strict=True))
        return full.reshape(-1, self.shape[1])


class ColumnBlocks:
    """A tall design ``[B_1 B_2 ...]`` kept as its column blocks (each (M, p_i): views of
    kept arrays, such as an operator's unit responses flattened, or a
    :class:`SeparableBlock`), never joined: its normal matrix block by block, its products
    block by block, the joined design only for the SVD when the normal matrix shows it is
    needed."""

    def __init__(self, blocks):
        self.blocks = [block if isinstance(block, SeparableBlock)
                       else np.asarray(block, dtype=float) for block in blocks]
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
                second = self.blocks[b]
                if isinstance(first, SeparableBlock):
                    block = first.gram_with(second)
                elif isinstance(second, SeparableBlock):
                    block = second.gram_with(first).T
                else:
                    block = first.T @ second
                out[rows, self.edges[b]:self.edges[b + 1]] = block
                out[self.edges[b]:self.edges[b + 1], rows] = block.T
        return out

    def apply(self, x: np.ndarray) -> np.ndarray:
        """(M,) ``design @ x``."""
        total = 0.0
        for a, block in enumerate(self.blocks):
            part = x[self.edges[a]:self.edges[a + 1]]
            total = total + (block.matmul(part) if isinstance(block, SeparableBlock)
                             else block @ part)
        return total

    def apply_transpose(self, r: np.ndarray) -> np.ndarray:
        """(p,) ``design.T @ r`` for r (M,)."""
        return np.concatenate([block.rmatmul(r) if isinstance(block, SeparableBlock)
                               else r @ block for block in self.blocks])

    def formed(self) -> np.ndarray:
        """(M, p) the design itself."""
        return np.concatenate([block.formed() if isinstance(block, SeparableBlock) else block
                               for block in self.blocks], axis=1)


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


def channel_products(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """(l, p, q) every channel's ``first[:, c].T @ second[:, c]`` for ``first`` (N, l, p) and
    ``second`` (N, l, q): one contraction over the samples per pair of columns (a few), no
    products between channels."""
    out = np.empty((first.shape[1], first.shape[2], second.shape[2]))
    same = first is second
    for p in range(first.shape[2]):
        for q in range(p if same else 0, second.shape[2]):
            out[:, p, q] = np.einsum("tc,tc->c", first[:, :, p], second[:, :, q])
            if same:
                out[:, q, p] = out[:, p, q]
    return out


#: Samples per block of :func:`channel_moments`: each block's products are sums of small
#: arrays kept in cache (a few hundred kilobytes), and no temporary of the record's size is
#: made (at every fresh megabyte of a long record's temporaries the memory itself costs).
MOMENT_BLOCK = 8192


def channel_moments(units: np.ndarray, free: SeparableBlock | None, shared: np.ndarray,
                    target: np.ndarray, offset: np.ndarray | None = None,
                    grams: np.ndarray | None = None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every channel's own least-squares moments of a design whose channel c has the columns
    ``[units[:, c] (k) | free's rows of channel c (m) | shared (q)]`` and the target
    ``target[:, c]`` (less ``offset[c]`` when given: the target is never formed):
    (gram (l, p, p), right (l, p), energy (l,)), p = k + m + q.

    ``units`` (N, l, k) per-channel columns (an operator's unit responses), ``free`` a
    :class:`SeparableBlock` of the same N samples and l channels (or None: m = 0),
    ``shared`` (N, q) columns common to every channel (a polynomial in time), ``target``
    (N, l). The products over the samples are sums over blocks of MOMENT_BLOCK samples of
    ``units``, ``target`` and the small time histories (free and shared together); the free
    block's per-channel moments come from its histories' and gains' (never formed). Any fit
    whose columns are these channels' (with per-channel weights or unknowns) has its normal
    matrix and right side as sums of them, and a solution's residual norm per channel as
    ``energy - 2 x.right + x.gram.x``. ``grams``: the units' own block (l, k, k)
    (:func:`channel_products` of ``units`` with themselves), when computed already.
    """
    samples, channels, k = units.shape
    states = [] if free is None else free.states
    gains = [] if free is None else free.gains
    m = 0 if free is None else free.shape[1]
    q = shared.shape[1]
    width = q + len(states) * m  # the time histories: shared, then each order's free ones
    hh = np.zeros((width, width))
    hu = np.zeros((width, channels * k))
    ht = np.zeros((width, channels))
    uu = np.zeros((channels, k, k)) if grams is None else grams
    ut = np.zeros((channels, k))
    energy = np.zeros(channels)
    histories = np.empty((min(MOMENT_BLOCK, samples), width))
    for first in range(0, samples, MOMENT_BLOCK):
        rows = slice(first, min(first + MOMENT_BLOCK, samples))
        size = rows.stop - rows.start
        block = histories[:size]
        block[:, :q] = shared[rows]
        for o, history in enumerate(states):
            block[:, q + o * m:q + (o + 1) * m] = history[rows]
        piece = units[rows]
        values = target[rows] if offset is None else target[rows] - offset
        hh += block.T @ block
        hu += block.T @ piece.reshape(size, -1)
        ht += block.T @ values
        if grams is None:
            uu += channel_products(piece, piece)
        for axle in range(k):  # axle by axle: a contraction over the samples each (faster)
            ut[:, axle] += np.einsum("tc,tc->c", piece[:, :, axle], values)
        energy += np.einsum("tc,tc->c", values, values)
    hu = hu.reshape(-1, channels, k)
    p = k + m + q
    gram = np.empty((channels, p, p))
    right = np.empty((channels, p))
    gram[:, :k, :k] = uu
    right[:, :k] = ut
    poly = slice(k + m, p)
    gram[:, poly, poly] = hh[:q, :q]
    gram[:, poly, :k] = np.swapaxes(hu[:q], 0, 1)
    gram[:, :k, poly] = np.swapaxes(gram[:, poly, :k], 1, 2)
    right[:, poly] = ht[:q].T
    if m:
        cols = slice(k, k + m)
        on = [slice(q + o * m, q + (o + 1) * m) for o in range(len(states))]
        # channel c's free column j is sum_o states[o][:, j] gains[o][c, j]
        free_units = sum(np.swapaxes(hu[on[o]], 0, 1) * gains[o][:, :, None]
                         for o in range(len(states)))  # (l, m, k)
        gram[:, cols, :k] = free_units
        gram[:, :k, cols] = np.swapaxes(free_units, 1, 2)
        gram[:, cols, cols] = sum(hh[on[o], on[r]][None] * gains[o][:, :, None]
                                  * gains[r][:, None, :]
                                  for o in range(len(states)) for r in range(len(states)))
        free_poly = sum(hh[:q, on[o]][None] * gains[o][:, None, :]
                        for o in range(len(states)))  # (l, q, m)
        gram[:, poly, cols] = free_poly
        gram[:, cols, poly] = np.swapaxes(free_poly, 1, 2)
        right[:, cols] = sum(ht[on[o]].T * gains[o] for o in range(len(states)))
    return gram, right, energy
