"""The truth loop's node times when each trajectory segment has its own TLF (docs/mcsp.md, "Truth rate per segment").

A scenario whose ``trajectory.segments[i].tlf`` is given flies the truth loop at each segment's
own rate: segment i, from a_i to a_{i+1}, holds the nodes ``a_i + m / TLF_i`` (m = 0, 1, …) and a
node on its end, so its last step is shorter when its duration is not a whole number of its
steps; the last segment's rate holds on past the motion's end. :class:`TruthNodes` numbers these
nodes 0, 1, … from t = 0 and gives their times, each step's length, the step that holds a time
and the first node at or after one, from the segments' starts and rates alone (no table of
nodes is built).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["TruthNodes", "truth_nodes", "truth_steps"]

_NODE_TOLERANCE = 1e-9  # a time within this fraction of a step of a node is taken on it


class TruthNodes:
    """Nonuniform truth nodes: each segment's at its own rate, one on every segment boundary.

    Parameters
    ----------
    segments : sequence of (float, float)
        ``(start [s], TLF [Hz])`` of each segment, the first starting at 0, starts increasing.
    """

    def __init__(self, segments):
        starts, rates = (np.array([float(x[i]) for x in segments]) for i in (0, 1))
        if not len(starts) or starts[0] != 0.0 or np.any(np.diff(starts) <= 0) or np.any(rates <= 0):
            raise ValueError(
                f"truth segments: expected starts from 0, increasing, and positive rates; got {segments!r}"
            )
        self.starts, self.h = starts, 1.0 / rates
        spans = np.diff(starts) / self.h[:-1]
        counts = [max(1, math.ceil(x - _NODE_TOLERANCE)) for x in spans]
        self.first = np.concatenate([[0], np.cumsum(counts, dtype=np.int64)])  # node index of each start

    def _segment_of_step(self, j):
        """Segment of the steps (or nodes) j: a boundary node belongs to the segment it starts."""
        return np.searchsorted(self.first, j, side="right") - 1

    def times(self, j0, n):
        """Times of nodes j0 … j0 + n.

        Parameters
        ----------
        j0, n : int
            First node, steps.

        Returns
        -------
        ndarray, shape (n + 1,) [s]
            ``a_i + (j − J_i) h_i`` for node j of segment i (its start exactly on a boundary).
        """
        j = np.arange(j0, j0 + n + 1)
        i = self._segment_of_step(j)
        return self.starts[i] + (j - self.first[i]) * self.h[i]

    def steps(self, j0, n):
        """Lengths of steps j0 … j0 + n − 1.

        Parameters
        ----------
        j0, n : int
            First step, steps.

        Returns
        -------
        ndarray, shape (n,) [s]
            Each segment's h, its last step to its end.
        """
        t = self.times(j0, n)
        i = self._segment_of_step(np.arange(j0, j0 + n))
        h = self.h[i].copy()
        ends = np.isin(np.arange(j0 + 1, j0 + n + 1), self.first[1:])
        h[ends] = t[1:][ends] - t[:-1][ends]
        return h

    def node_at_or_after(self, t):
        """The first node at or after time t (within :data:`_NODE_TOLERANCE` of a step).

        Parameters
        ----------
        t : float [s]
            Time, ≥ 0.

        Returns
        -------
        int
            Node index.
        """
        i = int(np.searchsorted(self.starts, t, side="right") - 1)
        m = math.ceil((t - self.starts[i]) / self.h[i] - _NODE_TOLERANCE)
        if i + 1 < len(self.first):
            m = min(m, int(self.first[i + 1] - self.first[i]))
        return int(self.first[i]) + m

    def count(self, t):
        """Truth steps from 0 to time t (the node at or after it).

        Parameters
        ----------
        t : float [s]
            Time flown.

        Returns
        -------
        int
            Steps.
        """
        return self.node_at_or_after(t)

    @property
    def fastest(self):
        """The highest TLF of any segment [Hz]."""
        return float(1.0 / np.min(self.h))


def truth_nodes(rates):
    """The truth nodes of loop frequencies: :class:`TruthNodes` of ``rates.truth_segments``, or None.

    Parameters
    ----------
    rates : Rates
        Loop frequencies.

    Returns
    -------
    TruthNodes or None
        None when one TLF holds throughout (the nodes ``j / TLF``).
    """
    segments = getattr(rates, "truth_segments", ())
    return TruthNodes(segments) if segments else None


def truth_steps(rates, duration):
    """Truth steps of one trial of a given duration, each segment's counted at its own rate.

    Parameters
    ----------
    rates : Rates
        Loop frequencies.
    duration : float [s]
        Time flown.

    Returns
    -------
    float
        ``duration · TLF``, or the steps of every segment at its own TLF.
    """
    nodes = truth_nodes(rates)
    return duration * rates.tlf if nodes is None else float(nodes.count(duration))
