"""The hardened YAML reader every scenario and instrument file goes through.

A scenario is a few kB of YAML; this reader refuses what no scenario needs and
what would make parsing slow or unbounded: files over :data:`MAX_BYTES` or
:data:`MAX_LINES`, non-regular files (a FIFO would block for ever), more than
:data:`MAX_PARSED_NODES` values, nesting deeper than :data:`MAX_DEPTH`, more
than :data:`MAX_ALIASES` aliases or :data:`MAX_NODES` values once aliases are
expanded (the "billion laughs"), duplicate keys, and integer literals too long
for a float (kept as a marker, never converted). Numbers without a dot such as
``1e-5`` are floats, as in YAML 1.2.
"""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path

import yaml

from ..errors import ArgumentTypeError, ScenarioError, shorten
from .inputs import decode_text, read_input

__all__ = [
    "read_yaml",
    "parse_yaml",
    "check_path",
    "MAX_BYTES",
    "MAX_LINES",
    "MAX_PARSED_NODES",
    "MAX_INT_DIGITS",
    "MAX_DEPTH",
    "MAX_ALIASES",
    "MAX_NODES",
]

MAX_BYTES = 1024 * 1024  # largest scenario or instrument file [bytes] (a scenario is a few kB)
MAX_LINES = 50_000  # lines per file, counted before parsing
MAX_PARSED_NODES = 20_000  # YAML nodes composed per file before aliases (a scenario has a few hundred)
MAX_INT_DIGITS = 400  # longer integer literals exceed any float (1.8e308); kept as a marker, never converted
MAX_DEPTH = 20  # deepest nesting of mappings and lists (a scenario needs 7)
MAX_ALIASES = 100  # YAML aliases per file
MAX_NODES = 100_000  # YAML nodes per file, aliases expanded (billion laughs)


class _LimitError(yaml.MarkedYAMLError):
    """A YAML file exceeds one of the loader's limits."""


class _Loader(yaml.SafeLoader):
    """SafeLoader with limits on nesting and aliases, no duplicate keys, and YAML 1.2 floats."""

    yaml_implicit_resolvers = {
        first: [r for r in resolvers if r[0] != "tag:yaml.org,2002:float"]
        for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
    }

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0
        self._aliases = 0
        self._nodes = 0

    def compose_node(self, parent, index):
        mark = self.peek_event().start_mark
        self._nodes += 1
        if self._nodes > MAX_PARSED_NODES:
            raise _LimitError(
                None, None, f"more than {MAX_PARSED_NODES} YAML values; a scenario has a few hundred", mark
            )
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_ALIASES:
                raise _LimitError(None, None, f"more than {MAX_ALIASES} YAML aliases", mark)
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _LimitError(None, None, f"nested deeper than {MAX_DEPTH} levels", mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge" or not isinstance(key_node, yaml.ScalarNode):
                continue
            if key_node.value in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key '{key_node.value}'", key_node.start_mark
                )
            seen.add(key_node.value)
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node):
        """An integer; one too long to be a finite float becomes a :class:`_HugeInt` marker, never converted."""
        digits = len(node.value.replace("_", "").lstrip("+-"))
        if digits > MAX_INT_DIGITS:
            return _HugeInt.marker(digits, node.value.startswith("-"))
        return super().construct_yaml_int(node)


class _HugeInt(int):
    """Stands for an integer literal of ``digits`` digits (> MAX_INT_DIGITS) without converting it.

    Its value is ±10**MAX_INT_DIGITS, which no float holds, so every check that
    needs a finite number refuses it with the key path; ``digits`` keeps the
    length for the message.
    """

    digits = 0

    @classmethod
    def marker(cls, digits, negative):
        value = cls(-(10**MAX_INT_DIGITS) if negative else 10**MAX_INT_DIGITS)
        value.digits = digits
        return value


_Loader.add_constructor("tag:yaml.org,2002:int", _Loader.construct_yaml_int)
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                    |[-+]?\.[0-9][0-9_]*(?:[eE][-+]?[0-9]+)?
                    |[-+]?\.(?:inf|Inf|INF)
                    |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def read_yaml(path, where=""):
    """Parse one YAML file into Python objects, within the limits of this module.

    Parameters
    ----------
    path : str or path-like
        The file; it must be a regular file (not a FIFO, directory or device).
    where : str
        Key path or option used in error messages (``""`` for the scenario itself,
        ``instruments[1]``, ``--set instruments``).

    Returns
    -------
    object
        The document (dict, list, scalar, or None for an empty file).

    Raises
    ------
    ScenarioError
        Naming ``where`` and the file, for a missing, unreadable, non-regular,
        too large or invalid file.
    """
    path = Path(check_path(path, where or "scenario file"))
    refuse = _refusal(path, where)
    data = read_input(path, MAX_BYTES, refuse)
    if len(data) > MAX_BYTES:
        raise ScenarioError(where, f"{_shown(path)} is larger than {MAX_BYTES // 2**20} MB; a scenario is a few kB")
    lines = data.count(b"\n")
    if lines > MAX_LINES:
        raise ScenarioError(
            where, f"{_shown(path)} has {lines} lines, more than {MAX_LINES}; a scenario is a few hundred"
        )
    return parse_yaml(decode_text(data, refuse), _shown(path), where)


def check_path(path, where):
    """``path`` as a string, refused unless it is a str or path-like without NUL characters.

    Parameters
    ----------
    path : object
        What the caller passed as a file path.
    where : str
        Key path or argument name for the message.

    Returns
    -------
    str
        The path.

    Raises
    ------
    ArgumentTypeError
        If ``path`` is neither a str nor path-like.
    ScenarioError
        If it holds a NUL character or is empty.
    """
    if isinstance(path, bytes) or not isinstance(path, (str, os.PathLike)):
        raise ArgumentTypeError(f"{where}: expected a file path (str or path-like), got {type(path).__name__}")
    text = os.fspath(path)
    if not isinstance(text, str):
        raise ArgumentTypeError(f"{where}: expected a file path (str or path-like), got {type(text).__name__}")
    if "\0" in text:
        raise ScenarioError(where, f"expected a file path, got {shorten(repr(text))} (it holds a NUL character)")
    if not text.strip():
        raise ScenarioError(where, "expected a file path, got an empty one")
    return text


def _refusal(path, where):
    """The ScenarioError of each refusal of :func:`micron_cov.scenario.inputs.read_input` for a YAML file."""
    shown = _shown(path)

    def refuse(kind, detail):
        if kind == "missing":
            return ScenarioError(where, f"file not found: {shown}")
        if kind == "directory":
            return ScenarioError(where, f"expected a YAML file, got the directory {shown}")
        if kind == "irregular":
            return ScenarioError(where, f"expected a YAML file (a regular file), got {_file_kind(detail)} {shown}")
        if kind == "encoding":
            return ScenarioError(
                where, f"expected UTF-8 text in {shown}, got byte {detail[0]:#04x} at offset {detail[1]}"
            )
        return ScenarioError(where, f"cannot read {shown}: {detail.strerror or detail}")

    return refuse


def _file_kind(mode):
    kinds = (
        (stat.S_ISDIR, "the directory"),
        (stat.S_ISFIFO, "the FIFO (named pipe)"),
        (stat.S_ISCHR, "the character device"),
        (stat.S_ISBLK, "the block device"),
        (stat.S_ISSOCK, "the socket"),
    )
    return next((name for test, name in kinds if test(mode)), "the non-regular file")


def _shown(path):
    return shorten(str(path), 120)


def parse_yaml(text, path="<text>", where=""):
    """Parse YAML text within the limits of this module (nesting, aliases, values, duplicate keys).

    Parameters
    ----------
    text : str
        The YAML document.
    path : str
        Label of its file in messages.
    where : str
        Key path or option used in error messages.

    Returns
    -------
    object
        The document.

    Raises
    ------
    ScenarioError
        For invalid YAML or a document beyond a limit.
    """
    try:
        loader = _Loader(text)  # the reader already refuses control characters here
    except yaml.reader.ReaderError as exc:
        raise ScenarioError(
            where,
            f"invalid YAML in {path} at character {exc.position}: "
            f"control character #x{exc.character:04x} is not allowed",
        ) from None
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _measure(node, 1, {})
        return loader.construct_document(node)
    except _LimitError as exc:
        raise ScenarioError(where, f"refused {path}{_at(exc.problem_mark)}: {exc.problem}") from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        what = f"{exc.context}, {exc.problem}" if exc.context else exc.problem
        raise ScenarioError(where, f"invalid YAML in {path}{_at(mark)}: {what}") from None
    except yaml.YAMLError as exc:
        raise ScenarioError(where, f"invalid YAML in {path}: {exc}") from None
    except ScenarioError:
        raise
    except ValueError as exc:  # e.g. an integer longer than Python converts
        raise ScenarioError(where, f"cannot read a value in {path}: {exc}") from None
    finally:
        loader.dispose()


def _at(mark):
    return f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""


def _measure(node, depth, memo):
    """Expanded (size, height) of a composed YAML node, counting an alias at every use."""
    key = id(node)
    if key in memo and memo[key] is None:
        raise _LimitError(None, None, "a YAML alias refers to its own ancestor", node.start_mark)
    if key not in memo:
        memo[key] = None
        children = (
            node.value
            if isinstance(node, yaml.SequenceNode)
            else ([n for pair in node.value for n in pair] if isinstance(node, yaml.MappingNode) else [])
        )
        size, height = 1, 0
        for child in children:
            child_size, child_height = _measure(child, depth + 1, memo)
            size, height = size + child_size, max(height, child_height + 1)
        memo[key] = (size, height)
    size, height = memo[key]
    if depth + height > MAX_DEPTH:
        raise _LimitError(None, None, f"nested deeper than {MAX_DEPTH} levels (aliases expanded)", node.start_mark)
    if size > MAX_NODES:
        raise _LimitError(None, None, f"more than {MAX_NODES} values with aliases expanded", node.start_mark)
    return size, height
