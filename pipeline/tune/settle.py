"""The answer of a tuning run as a property of its validation cost: a local minimum on a fixed
log grid, the set of equally good values, and a deterministic pick inside it.

A Monte Carlo cost is flat near its optimum: candidates whose costs differ by
less than the cost's own standard error cannot be told apart, and a search that
returns its best point returns one draw of that noise. So the answer is settled
on *validation draws* that do not depend on the search's seed, on a fixed grid
of ``GRID_DECADES`` in ``log10`` of every value (4.7 %: two answers one node apart
are within the 5 % a tuned value is reproduced to), by three deterministic steps:

1. **Descend**: from the best of the search's validated candidates, compass search
   on the grid (steps of ``DESCENT_STEPS`` nodes, largest first): move to the lowest
   neighbour while it lowers the cost; halve the step when none does. Its end is a
   local minimum ``J*`` of the grid with standard error ``se*``.
2. **Pick the gentlest equally good value** (the one-standard-error rule): from
   there, each value in turn (in a fixed order) as far in its *gentle* direction
   (smaller gains, process noise and cut-off; a larger boundary layer and
   measurement variance: a lower loop bandwidth, less noise and heat on the rig,
   more margin for what the model leaves out) as the cost stays within
   ``J* + se*``, by steps of ``WALK_STEPS`` nodes, a smaller one after a step
   that leaves the set.
3. **Range**: from the pick, each value alone toward its aggressive side, by
   ``RANGE_STEP`` nodes (0.32 decades) until the cost leaves the set. ``equally_good`` is, per
   value, the range over every validated candidate inside the set.

The walk may pass a node lower than ``J*`` (it is recorded, ``lowest``); the set
stays the one of ``J*``, so the answer is a function of where the descent ends. Every
tie is broken by the candidates' fixed order. Nothing here draws a random number:
the same validation cost gives the same answer on any machine, whatever the
search's path was, as long as the search's best lies in the same basin.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

GRID_DECADES = 0.02          # the fixed grid's step in log10: 10**0.02 = 1.047, finer than 5 %
DESCENT_STEPS = (8, 4, 2, 1)  # the descent's compass steps in grid nodes: 0.16 ... 0.02 decades
WALK_STEPS = (16, 8, 4, 2, 1)  # the pick's steps in grid nodes: 0.32 ... 0.02 decades
RANGE_STEP = 16              # the range's probe step in grid nodes: 0.32 decades

Index = tuple[int, ...]
Scorer = Callable[[Sequence[Index]], Sequence[tuple[float, float]]]   # nodes -> (cost, standard error)


@dataclass(frozen=True)
class Settled:
    """A settled answer, in grid nodes (``log10 value = node * GRID_DECADES``)."""

    pick: Index                         # the gentlest node within one standard error of the best
    best: Index                         # the descent's end: a local minimum of the validation cost
    threshold: float                    # best cost + its standard error: the equally good set's bound
    standard_error: float               # the best's Monte Carlo standard error
    ranges: tuple[tuple[int, int], ...]  # per value, the nodes' range inside the set
    scores: dict[Index, tuple[float, float]] = field(repr=False)   # every validated node
    lowest: Index = ()                  # the least cost validated anywhere (the walk may pass below the best)

    def cost(self, node: Index) -> float:
        return self.scores[node][0]


def to_node(x_log10: np.ndarray) -> Index:
    """The nearest grid node of a point given in ``log10``."""
    return tuple(int(v) for v in np.rint(np.asarray(x_log10) / GRID_DECADES))


def node_bounds(bounds_log10: Sequence[tuple[float, float]]) -> tuple[np.ndarray, np.ndarray]:
    """The lowest and highest nodes inside each ``(lo, hi)`` (in ``log10``)."""
    lo = np.array([int(np.ceil(a / GRID_DECADES - 1e-9)) for a, _ in bounds_log10])
    hi = np.array([int(np.floor(b / GRID_DECADES + 1e-9)) for _, b in bounds_log10])
    return lo, hi


def settle(score: Scorer, starts: Sequence[Index], lo: np.ndarray, hi: np.ndarray,
           gentle: Sequence[int], *, descent_steps: Sequence[int] = DESCENT_STEPS,
           walk_steps: Sequence[int] = WALK_STEPS, order: Sequence[int] | None = None,
           cache: dict[Index, tuple[float, float]] | None = None) -> Settled:
    """Settle the answer from the search's ``starts`` (validated first; the best is descended from).

    Parameters
    ----------
    score : callable
        Validation cost and its standard error of each node (batched).
    starts : nodes
        The search's candidates, best first.
    lo, hi : int arrays
        Grid bounds per value.
    gentle : sequence of +1 / -1
        Per value, the direction (in its log) that lowers the loop's bandwidth.
    order : sequence of int, optional
        The order the values are moved in (default: as given).
    cache : dict, optional
        Nodes already validated (filled in place): a second settling reuses the first's.
    """
    cache = {} if cache is None else cache

    def evaluate(nodes: Sequence[Index]) -> list[tuple[float, float]]:
        new = list(dict.fromkeys(n for n in nodes if n not in cache))
        if new:
            for n, r in zip(new, score(new)):
                cache[n] = (float(r[0]), float(r[1]))
        return [cache[n] for n in nodes]

    def clip(n: np.ndarray) -> Index:
        return tuple(int(v) for v in np.clip(n, lo, hi))

    dims = len(lo)
    starts = list(dict.fromkeys(clip(np.array(s)) for s in starts))
    evaluate(starts)
    node = min(starts, key=lambda s: (cache[s][0], starts.index(s)))
    best = _descend(evaluate, clip, node, dims, descent_steps)
    tau = cache[best][0] + cache[best][1]
    pick = _gentle_walk(evaluate, clip, best, tau, gentle, walk_steps,
                        range(dims) if order is None else order)
    _probe_ranges(evaluate, clip, pick, tau, gentle)
    inside = [k for k, (c, _) in cache.items() if c <= tau]
    ranges = tuple((min(k[j] for k in inside), max(k[j] for k in inside)) for j in range(dims))
    lowest = min(cache, key=lambda k: (cache[k][0], k))
    return Settled(pick=pick, best=best, threshold=tau, standard_error=cache[best][1], ranges=ranges,
                   scores=dict(cache), lowest=lowest)


def _descend(evaluate, clip, node: Index, dims: int, steps: Sequence[int]) -> Index:
    """Compass search: the lowest of the ``2 dims`` neighbours while it is lower; then a smaller step."""
    for s in steps:
        while True:
            here = evaluate([node])[0][0]
            nbrs = [clip(np.array(node) + s * sign * np.eye(dims, dtype=int)[j])
                    for j in range(dims) for sign in (-1, 1)]
            nbrs = [n for n in dict.fromkeys(nbrs) if n != node]
            if not nbrs:
                break
            costs = [c for c, _ in evaluate(nbrs)]
            i = int(np.argmin(costs))
            if costs[i] >= here:
                break
            node = nbrs[i]
    return node


def _gentle_walk(evaluate, clip, node: Index, tau: float, gentle: Sequence[int],
                 steps: Sequence[int], order: Sequence[int]) -> Index:
    """Each value in turn (in ``order``) as far in its gentle direction as the cost stays within
    ``tau``: steps of ``steps`` nodes, largest first, a smaller one after a step that leaves the set."""
    dims = len(gentle)
    for j in order:
        unit = gentle[j] * np.eye(dims, dtype=int)[j]
        for s in steps:
            while True:
                nxt = clip(np.array(node) + s * unit)
                if nxt == node or evaluate([nxt])[0][0] > tau:
                    break
                node = nxt
    return node


def _probe_ranges(evaluate, clip, node: Index, tau: float, gentle: Sequence[int]) -> None:
    """Each value alone toward its aggressive side, ``RANGE_STEP`` nodes at a time, until it leaves the set."""
    dims = len(gentle)
    reach = {j: node for j in range(dims)}
    while reach:
        moves = {j: clip(np.array(n) - RANGE_STEP * gentle[j] * np.eye(dims, dtype=int)[j])
                 for j, n in reach.items()}
        moves = {j: n for j, n in moves.items() if n != reach[j]}
        if not moves:
            break
        costs = dict(zip(moves, (c for c, _ in evaluate(list(moves.values())))))
        reach = {j: moves[j] for j in moves if costs[j] <= tau}
