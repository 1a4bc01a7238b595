"""Typed exceptions for the errors a user can cause.

Every exception a user can trigger with a scenario file or a command-line
argument derives from :class:`MicronCovError`; the CLI turns each into a
one-line message and exit code 2.
"""

from __future__ import annotations

import numbers

#: Longest text echoed in a message [characters]; longer text is shortened with an ellipsis.
MAX_ECHO = 60
#: Longest message of a ScenarioError [characters], whatever it quotes.
MAX_MESSAGE = 600


class MicronCovError(Exception):
    """Base class of every error micron-cov reports to its user."""


class ScenarioError(MicronCovError, ValueError):
    """A scenario document is malformed.

    Parameters
    ----------
    path : str
        Dotted key path of the offending entry, e.g. ``errors.mesg1.bias_drift[2]``.
        Empty for whole-file problems (missing file, invalid YAML).
    message : str
        What was expected, and what was found.
    """

    def __init__(self, path: str, message: str):
        self.path = shorten(path, MAX_ECHO * 3)
        self.message = shorten(message, MAX_MESSAGE)  # a backstop: callers shorten what they echo
        super().__init__(f"{self.path}: {self.message}" if self.path else self.message)


class ArgumentTypeError(MicronCovError, TypeError):
    """A function of the API was given an argument of the wrong type (a text where a Scenario belongs …)."""


class ArgumentValueError(MicronCovError, ValueError):
    """A function of the API was given an argument of the right type but a value it cannot use
    (a negative seed, a snapshot time outside the run …)."""


class SelectionError(MicronCovError, ValueError):
    """An ``only`` selection of error sources names nothing, or a name that matches no source."""


class ResourceError(MicronCovError, MemoryError):
    """A run would not fit in memory or would take longer than the user allowed; refused before it starts."""


class CovarianceError(MicronCovError, ArithmeticError):
    """The propagated covariance stopped being a valid covariance.

    Parameters
    ----------
    time : float [s]
        Time at which the check failed.
    message : str
        What failed (asymmetry, negative eigenvalue, non-finite entries).
    """

    def __init__(self, time: float, message: str):
        self.time = time
        self.message = message
        super().__init__(f"covariance invalid at t = {time:.1f} s: {message}")


#: Longest word for which a nearest name is looked for [characters]; longer input is not a misspelling.
MAX_SUGGEST_LENGTH = 64


def shorten(text, limit=MAX_ECHO):
    """``text`` cut to at most ``limit`` characters, with an ellipsis where it was cut.

    Parameters
    ----------
    text : str
        Anything the user typed that a message echoes.
    limit : int
        Largest length kept [characters].

    Returns
    -------
    str
        The text, or its start and end around ``…`` and the full length.
    """
    text = str(text)
    if len(text) <= limit:
        return text
    head = max(1, limit - 30)
    return f"{text[:head]}…{text[-10:]} ({len(text)} characters)"


def nearest_name(word, options, max_distance=None):
    """The option a misspelt word most likely meant, or None.

    Ranks by edit distance with adjacent transpositions counted as one edit
    (``stie`` → ``site``, not ``time``), then by difflib's similarity. The cost
    is bounded: a word longer than :data:`MAX_SUGGEST_LENGTH` gets no
    suggestion, and options whose length differs from the word's by more than
    the largest distance are not scored (their distance cannot be smaller).

    Parameters
    ----------
    word : str
        What the user typed.
    options : iterable of str
        Valid spellings.
    max_distance : int, optional
        Largest distance still suggested; default a third of the word's length, at least 2.

    Returns
    -------
    str or None
        The best option, if any is close enough.
    """
    import difflib

    options = list(options)
    if not options or not isinstance(word, str) or len(word) > MAX_SUGGEST_LENGTH:
        return None
    limit = max(2, len(word) // 3) if max_distance is None else max_distance
    scored = [
        (_osa_distance(word.lower(), o.lower()), -difflib.SequenceMatcher(None, word, o).ratio(), o)
        for o in options
        if isinstance(o, str) and abs(len(o) - len(word)) <= limit
    ]
    if not scored:
        return None
    best = min(scored)
    return best[2] if best[0] <= limit else None


def _osa_distance(a, b):
    """Optimal-string-alignment edit distance (Levenshtein plus adjacent transpositions)."""
    d = [[0] * (len(b) + 1) for _ in range(len(a) + 1)]
    for i in range(len(a) + 1):
        d[i][0] = i
    for j in range(len(b) + 1):
        d[0][j] = j
    for i in range(1, len(a) + 1):
        for j in range(1, len(b) + 1):
            cost = 0 if a[i - 1] == b[j - 1] else 1
            d[i][j] = min(d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost)
            if i > 1 and j > 1 and a[i - 1] == b[j - 2] and a[i - 2] == b[j - 1]:
                d[i][j] = min(d[i][j], d[i - 2][j - 2] + 1)
    return d[len(a)][len(b)]


def require_seed(seed, where="seed"):
    """Refuse a seed that is not a non-negative integer, with the library's own error.

    Parameters
    ----------
    seed : object
        What the caller gave as a seed.
    where : str
        The argument's name, for the message.

    Returns
    -------
    int
        ``seed``, unchanged.

    Raises
    ------
    ArgumentValueError
        If ``seed`` is not an int (a bool is not) or is negative.
    """

    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise ArgumentValueError(f"{where} must be a non-negative integer, got {shorten(repr(seed))}")
    return int(seed)
