"""The measurement updates of an aided covariance run: one record an update, made when it is read.

:class:`UpdateRecord` is one update (a named tuple); :class:`UpdateRecords` is the sequence of a
run's updates that :attr:`micron_cov.analysis.propagate.Result.updates` holds. Updates applied on the
dense P are kept as records; those of the compiled two-stage frame arrive as the arrays the loop
left (:class:`~micron_cov.engine.frame_records.FrameRecords`, a call's fixes at a time), and each
of their records is made the first time it is read and kept, so that ``updates[i]`` is the same
object every time and a run that never reads its thousands of records does not pay for them.
"""

from __future__ import annotations

from bisect import bisect_right
from collections.abc import Sequence
from itertools import repeat
from typing import NamedTuple

import numpy as np

from ..engine.frame_records import FrameRecords

__all__ = ["UpdateRecord", "UpdateRecords"]


class UpdateRecord(NamedTuple):
    """One measurement update of an aided run (immutable; a named tuple: an aided run makes thousands).

    Parameters
    ----------
    time : float [s]
        When it was applied (after the propagation to this time).
    index : int
        Position of its measurement in ``scenario.measurements``.
    type : str
        The measurement's type.
    axes : tuple of str
        Its measured axes.
    innovation_sigma : ndarray, shape (m,) [SI]
        √diag(S), S = H P⁻ Hᵀ + R: the 1σ of each axis's innovation.
    gain_source : ndarray, shape (n, m), or tuple (FrameGains, int)
        The gain K applied, or where to form it (an update in the two-stage frame: its batch's
        gains are formed when one of them is first asked for,
        :class:`micron_cov.engine.two_stage.FrameGains`). Read :attr:`gain`.
    H : ndarray, shape (m, n)
        The observation matrix applied.
    """

    time: float
    index: int
    type: str
    axes: tuple
    innovation_sigma: np.ndarray
    gain_source: object
    H: np.ndarray

    @property
    def gain(self):
        """The gain K applied, shape (n, m), in the model's state order."""
        source = self.gain_source
        return source if isinstance(source, np.ndarray) else source[0].gain(source[1])


_new_record = tuple.__new__  # UpdateRecord from a tuple in one C call (its _make is a Python classmethod)


class UpdateRecords(Sequence):
    """A run's :class:`UpdateRecord` s in time order (module docstring): a sequence as a tuple is.

    Indexing (also negative and by a slice, which gives a tuple), ``len``, iteration and equality
    with a tuple or list of the same records answer as the tuple of the records would.
    """

    __hash__ = None

    def __init__(self):
        self._pieces = []  # lists of UpdateRecord, or (FrameRecords, its records made so far: None until read)
        self._ends = []  # updates up to the end of each piece
        self._n = 0

    def append(self, record):
        """Add one record (an update on the dense P).

        Parameters
        ----------
        record : UpdateRecord
        """
        self.extend((record,))

    def extend(self, records):
        """Add records: a :class:`~micron_cov.engine.frame_records.FrameRecords` kept as it is, made when read.

        Parameters
        ----------
        records : FrameRecords or iterable of tuple
            The frame's records, or ``(time, index, type, axes, innovation σ, gain source, H)`` each.
        """
        if isinstance(records, FrameRecords):
            if len(records):
                self._pieces.append((records, [None] * len(records)))
                self._close()
            return
        made = list(map(_new_record, repeat(UpdateRecord), records))
        if not made:
            return
        if self._pieces and isinstance(self._pieces[-1], list):
            self._pieces[-1].extend(made)
            self._ends[-1] += len(made)
            self._n += len(made)
            return
        self._pieces.append(made)
        self._close()

    def _close(self):
        # the last piece's end
        last = self._pieces[-1]
        self._n += len(last) if isinstance(last, list) else len(last[0])
        self._ends.append(self._n)

    def __len__(self):
        return self._n

    def __getitem__(self, i):
        if isinstance(i, slice):
            return tuple(self[j] for j in range(*i.indices(self._n)))
        i = range(self._n)[i]  # negative indices; IndexError beyond the end
        k = bisect_right(self._ends, i)
        return self._made(self._pieces[k], i - (self._ends[k - 1] if k else 0))

    def __iter__(self):
        for piece in self._pieces:
            if isinstance(piece, list):
                yield from piece
            else:
                for j in range(len(piece[1])):
                    yield self._made(piece, j)

    def __eq__(self, other):
        if isinstance(other, (UpdateRecords, tuple, list)):
            return tuple(self) == tuple(other)
        return NotImplemented

    def __repr__(self):
        return f"UpdateRecords({len(self)} updates)"

    @staticmethod
    def _made(piece, j):
        # the j-th record of a piece (made and kept on first read)
        if isinstance(piece, list):
            return piece[j]
        made = piece[1][j]
        if made is None:
            made = piece[1][j] = _new_record(UpdateRecord, piece[0][j])
        return made
