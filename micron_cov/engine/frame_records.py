"""The records of the fixes of one call of the compiled two-stage frame, each made when it is read.

Pure bookkeeping: no model, no scenario, no I/O. A call of
:meth:`micron_cov.engine.frame_kernel.CompiledFrame.run_stretch` leaves its fixes' innovation σ
and the makings of their gains as arrays (one row a fix); :class:`FrameRecords` is the sequence of
the records :class:`~micron_cov.engine.two_stage.TwoStageFrame`'s sink is handed, one tuple
``(time, index, type, axes, innovation σ, (FrameGains, i), H)`` a fix, each formed from those arrays
when it is first asked for, so that a run of thousands of fixes pays for the tuples only where they
are read (the updates file, a budget, a test).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["FrameRecords"]


class FrameRecords(Sequence):
    """The fix records of one call of the compiled frame, in update order (module docstring).

    Parameters
    ----------
    times : ndarray, shape (N,) [s]
        The time of each fix.
    which : ndarray of int, shape (N,)
        Each fix's position in ``observations``.
    observations : list
        The measurements of the frame (``index``, ``kind``, ``axes``, ``H``, ``m`` each).
    sigma : ndarray, shape (N, 3) [SI]
        Each fix's innovation σ in its first m entries.
    gains : dict of int to FrameGains
        The gains of the fixes of each m, in update order.
    rank : ndarray of int, shape (N,) or None
        Each fix's position among the fixes of its m (None: every fix has the same m).
    """

    __slots__ = ("_times", "_which", "_obs", "_sigma", "_gains", "_rank", "_ms")

    def __init__(self, times, which, observations, sigma, gains, rank=None):
        self._times, self._which, self._obs, self._sigma = times, which, observations, sigma
        self._gains, self._rank = gains, rank
        self._ms = [o.m for o in observations]

    def __len__(self):
        return self._times.shape[0]

    def __getitem__(self, j):
        if isinstance(j, slice):
            return [self[i] for i in range(*j.indices(len(self)))]
        j = range(len(self))[j]  # negative indices; IndexError beyond the end
        o = self._obs[self._which[j]]
        m = self._ms[self._which[j]]
        r = j if self._rank is None else int(self._rank[j])
        return (self._times[j].item(), o.index, o.kind, o.axes, self._sigma[j, :m], (self._gains[m], r), o.H)

    def __iter__(self):
        for j in range(len(self)):
            yield self[j]

    @staticmethod
    def ranks(ms):
        """Each fix's position among the fixes of its m, or None where all share one m.

        Parameters
        ----------
        ms : ndarray of int, shape (N,)
            The m of each fix.

        Returns
        -------
        ndarray of int, shape (N,) or None
        """
        if ms.size == 0 or np.all(ms == ms[0]):
            return None
        rank = np.empty(ms.size, np.int64)
        for m in np.unique(ms).tolist():
            at = np.flatnonzero(ms == m)
            rank[at] = np.arange(at.size)
        return rank
