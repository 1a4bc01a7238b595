"""The conventions every result's ``to_dataframe()`` and ``to_xarray()`` follow.

pandas and xarray are optional extras (``pip install 'micron-cov[pandas]'``,
``'micron-cov[xarray]'``): they are imported inside the methods, never when
:mod:`micron_cov` is, and a missing one raises :class:`MissingExtraError` (an
``ImportError``) naming the extra to install.

Columns
    A quantity with a unit is named ``NAME [UNIT]`` in display units (``display=True``, the
    default: the units of the result files, ``psi_N [arcsec]``, ``dr_N [nm]``) and plain
    ``NAME`` in SI (``display=False``: rad, m/s, m, s …, the values of the result's arrays).
    A column of a pure number (a ratio, a count) keeps its ``[-]`` in both.
Index
    Time where a result has one: ``t [s]``, always in seconds, whatever ``display``.
"""

from __future__ import annotations

import importlib

import numpy as np

from .errors import MicronCovError
from .units import display_factor

__all__ = ["MissingExtraError", "pandas_module", "xarray_module", "label", "unit_factors", "time_index", "TIME_INDEX"]

#: Name of the time index (and the time dimension of xarray objects).
TIME_INDEX = "t [s]"


class MissingExtraError(MicronCovError, ImportError):
    """An optional package (pandas, xarray) that a method needs is not installed."""


def _module(name, extra, what):
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        raise MissingExtraError(
            f"{what} needs {name}, an optional extra of micron-cov: pip install 'micron-cov[{extra}]'"
        ) from exc


def pandas_module(what="to_dataframe()"):
    """pandas, or a :class:`MissingExtraError` naming the ``pandas`` extra.

    Parameters
    ----------
    what : str
        The method that needs it (for the message).

    Returns
    -------
    module
        ``pandas``.
    """
    return _module("pandas", "pandas", what)


def xarray_module(what="to_xarray()"):
    """xarray, or a :class:`MissingExtraError` naming the ``xarray`` extra.

    Parameters
    ----------
    what : str
        The method that needs it (for the message).

    Returns
    -------
    module
        ``xarray``.
    """
    return _module("xarray", "xarray", what)


def label(name, unit, display=True):
    """A column name: ``NAME [UNIT]`` in display units, ``NAME`` in SI.

    Parameters
    ----------
    name : str
        The quantity (``psi_N``, ``psi_N mc`` …).
    unit : str
        Its display unit.
    display : bool
        Display units (True) or SI (False).

    Returns
    -------
    str
        The column name.
    """
    return f"{name} [{unit}]" if display else name


def unit_factors(units, display=True):
    """What SI values are divided by to be in the chosen units.

    Parameters
    ----------
    units : sequence of str
        Display units (:func:`micron_cov.units.display_factor`).
    display : bool
        Display units (True: each unit's SI value) or SI (False: ones).

    Returns
    -------
    ndarray, shape (len(units),)
        The divisors.
    """
    return np.array([display_factor(u) if display else 1.0 for u in units], float)


def time_index(pd, times):
    """The ``t [s]`` index of a frame.

    Parameters
    ----------
    pd : module
        pandas.
    times : array_like [s]
        Output times.

    Returns
    -------
    pandas.Index
        Named :data:`TIME_INDEX`.
    """
    return pd.Index(np.asarray(times, float), name=TIME_INDEX)
