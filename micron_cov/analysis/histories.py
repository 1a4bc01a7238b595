"""σ-history accessors shared by the results of a covariance run and of an alignment."""

from __future__ import annotations

import numpy as np

__all__ = ["StateHistories"]


class StateHistories:
    """σ-history accessors of a result with ``states`` and ``variance`` (shape (N, n) [SI²]).

    Shared by :class:`~micron_cov.analysis.propagate.Result` and :class:`~micron_cov.analysis.alignment.AlignmentResult`.
    """

    @property
    def rms(self):
        """RMS histories [SI], shape (N, n)."""
        return np.sqrt(np.maximum(self.variance, 0.0))

    @property
    def names(self):
        """State names, in column order."""
        return tuple(s.name for s in self.states)

    def index(self, name):
        """Column of a state.

        Parameters
        ----------
        name : str
            State name (``psi_N``, ``dr_E`` …).

        Returns
        -------
        int
            Its index.
        """
        return self.names.index(name)

    def rms_of(self, name):
        """RMS history of one state [SI].

        Parameters
        ----------
        name : str
            State name.

        Returns
        -------
        ndarray, shape (N,)
            Its RMS at each output time.
        """
        return self.rms[:, self.index(name)]
