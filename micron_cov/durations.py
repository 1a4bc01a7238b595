"""Durations as a reader reads them: ``5 min``, ``2 hr``, ``12.5 hr``, ``1.5 days``, ``0.0625 s``.

The one helper every message, table and progress line prints a duration or a time with
(``check``, the commands' summary lines, the size estimates, ``progress:`` lines), so that
a 5-minute run reads ``5 min`` everywhere and never ``0.0833333 hr``.
"""

from __future__ import annotations

import math

__all__ = ["duration_text", "duration_unit", "DURATION_UNITS"]

#: ``(name, seconds, used below [s])``: a duration is shown in s below 2 min, in min below 2 hr,
#: in hr below 2 days, in days below 2 years, in years beyond (unless it is a whole number of
#: tenths of a larger unit, see :func:`duration_text`; a year is 365.25 days).
DURATION_UNITS = (
    ("s", 1.0, 120.0),
    ("min", 60.0, 7200.0),
    ("hr", 3600.0, 172800.0),
    ("day", 86400.0, 2 * 3.15576e7),
    ("year", 3.15576e7, math.inf),
)


def _named(value, name):
    return f"{name}s" if name in ("day", "year") and value != 1 else name


def duration_unit(seconds):
    """The unit a duration of ``seconds`` reads best in, by size alone (the table's bands).

    Parameters
    ----------
    seconds : float [s]
        A duration (its magnitude counts).

    Returns
    -------
    size : float [s]
        Seconds per unit.
    name : str
        ``"s"``, ``"min"``, ``"hr"``, ``"days"`` or ``"years"`` (a column's or an axis's unit).
    """
    magnitude = abs(float(seconds))
    for name, size, below in DURATION_UNITS:
        if magnitude < below:
            return size, _named(2, name)
    raise AssertionError("unreachable")  # pragma: no cover


def duration_text(seconds, digits=6):
    """A duration in the unit that reads best.

    The largest of min, hr, days and years in which it is at least 1 (below 10 000) and a whole
    number of tenths (300 s is ``5 min``, 45000 s ``12.5 hr``, 129600 s ``1.5 days``, 3.15576e7 s
    ``1 year``); otherwise the unit of
    unit of :func:`duration_unit`, or a smaller one (below 10 000 of it) that needs fewer
    digits, with at most ``digits`` significant digits (260 s stays ``260 s``, 13740.5 s is
    ``3.81681 hr``; an estimate's 6490 s with ``digits=3`` is ``108 min``).

    Parameters
    ----------
    seconds : float [s]
        A duration or a time since the start.
    digits : int
        Significant digits shown when no unit holds it to a tenth.

    Returns
    -------
    str
        E.g. ``"5 min"``, ``"2 hr"``, ``"1 day"``, ``"0.0625 s"``, ``"4.47 years"``; ``"inf s"``
        or ``"nan s"`` for a value that is not finite.
    """
    seconds = float(seconds) + 0.0
    if not math.isfinite(seconds):
        return f"{seconds} s"
    magnitude = abs(seconds)
    for name, size, _ in reversed(DURATION_UNITS[1:]):
        tenths = 10 * magnitude / size
        if 10 <= tenths < 1e5 and abs(tenths - round(tenths)) <= 1e-9 * tenths:
            value = math.copysign(round(tenths) / 10, seconds)
            return f"{value:g} {_named(abs(value), name)}"
    band = [u for u in DURATION_UNITS if magnitude < u[2]][0]
    best = None
    for name, size, _ in DURATION_UNITS[: DURATION_UNITS.index(band) + 1]:
        if name != band[0] and magnitude / size >= 1e4:
            continue
        text = f"{seconds / size:.{digits}g}"
        if best is None or _significant(text) <= _significant(best[0]):
            best = (text, name)  # fewer digits wins; a tie goes to the larger unit
    text, name = best
    return f"{text} {_named(abs(float(text)), name)}"


def _significant(text):
    """Significant digits of a number as printed (``260`` has 2, ``4.33333`` 6)."""
    mantissa = text.lstrip("-").split("e")[0].replace(".", "")
    return len(mantissa.strip("0")) or 1
