"""Every document the repository refers to is in the repository.

Scans the tracked text files (``.md``, ``.py``, ``.yaml``/``.yml``, ``.toml``) for

* mentions of ``*.md`` files (``docs/model.md §2``, ``see fidelity.md``): a mention must
  name a file that exists relative to the mentioning file's directory, to the
  repository's top directory, or to ``docs/`` (where a bare name such as
  ``"api.md"`` in a path built by code lives);
* markdown links and images to local paths (``[model](model.md)``): resolved, as a
  renderer does, from the linking file's own directory only, so that a link inside
  ``docs/`` to a sibling is ``model.md``, not ``docs/model.md``;
* citations of numbered parts of the model page (``docs/model.md §5``, ``docs/model.md R6``):
  the section heading or rule must exist there;

and checks that no file points outside the repository to the drafts the documents
were written from.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TEXT_SUFFIXES = {".md", ".py", ".yaml", ".yml", ".toml"}
SKIP_DIRS = {".git", ".venv", "build", "dist", "__pycache__", ".pytest_cache", ".hypothesis"}

URL = re.compile(r"[A-Za-z][A-Za-z0-9+.-]*://\S+")
MD_MENTION = re.compile(r"(?<![\w/.-])((?:\.{1,2}/)*[\w-][\w./-]*\.md)\b")
INLINE_LINK = re.compile(r"!?\[[^\]\n]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
REFERENCE_LINK = re.compile(r"^\s{0,3}\[[^\]\n]+\]:\s*<?(\S+?)>?(?:\s|$)", re.M)
MODEL_CITATION = re.compile(r"model\.md(?:'s)?,?\s+(?:rules?\s+)?(§\s*\d+(?:\s*[–-]\s*\d+)?|R\d+)")
# Spelt in pieces so that this file does not itself mention what it forbids.
FORBIDDEN = ("shar" + "ed/", "MODEL" + ".md", "SCENARIO" + ".md")


def tracked_files():
    """Tracked text files [paths relative to ROOT] (all text files if git is unavailable)."""
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
        paths = [Path(p) for p in out.decode().split("\0") if p]
    except (OSError, subprocess.CalledProcessError):
        paths = [p.relative_to(ROOT) for p in ROOT.rglob("*") if p.is_file()]
    return sorted(
        p
        for p in paths
        if p.suffix in TEXT_SUFFIXES
        and not SKIP_DIRS & set(p.parts)
        and not any(part.endswith(".egg-info") for part in p.parts)
        and (ROOT / p).is_file()
    )


FILES = tracked_files()


def text_of(path):
    return (ROOT / path).read_text(encoding="utf-8")


def md_mentions(text):
    """Mentioned ``*.md`` paths, URLs removed."""
    return set(MD_MENTION.findall(URL.sub(" ", text)))


def local_links(text):
    """Targets of markdown links and images that are local paths, fragments removed."""
    targets = INLINE_LINK.findall(text) + REFERENCE_LINK.findall(text)
    out = set()
    for target in targets:
        if re.match(r"^[A-Za-z][A-Za-z0-9+.-]*:", target) or target.startswith("#"):
            continue  # a URL, mailto: or an anchor in the same page
        target = target.split("#", 1)[0].split("?", 1)[0]
        if target:
            out.add(target)
    return out


def exists_inside(base, target):
    """Whether ``target`` resolved from ``base`` is an existing path inside the repository."""
    resolved = (base / target).resolve()
    return resolved.exists() and (resolved == ROOT or ROOT in resolved.parents)


def test_the_scan_sees_the_documents():
    names = {p.as_posix() for p in FILES}
    assert {"README.md", "docs/model.md", "docs/scenario.md", "micron_cov/scenario/loader.py"} <= names
    assert md_mentions("see docs/model.md §2 and fidelity.md, not https://x.org/a.md") == {
        "docs/model.md",
        "fidelity.md",
    }
    assert local_links("[a](model.md#1-frames) ![b](figures/x.png) [c](https://x.org) [d](#top)") == {
        "model.md",
        "figures/x.png",
    }


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.as_posix())
def test_mentioned_documents_exist(path):
    here = (ROOT / path).parent
    missing = sorted(
        m for m in md_mentions(text_of(path)) if not any(exists_inside(base, m) for base in (here, ROOT, ROOT / "docs"))
    )
    assert not missing, f"{path} mentions documents the repository does not contain: {missing}"


@pytest.mark.parametrize("path", [p for p in FILES if p.suffix == ".md"], ids=lambda p: p.as_posix())
def test_markdown_links_resolve_from_the_linking_file(path):
    here = (ROOT / path).parent
    broken = sorted(t for t in local_links(text_of(path)) if not exists_inside(here, t))
    assert not broken, f"{path} links to paths that do not exist relative to {path.parent.as_posix() or '.'}: {broken}"


def model_parts():
    """Section numbers and rule names that docs/model.md defines."""
    text = text_of(Path("docs/model.md"))
    sections = {int(n) for n in re.findall(r"^## (\d+)\. ", text, re.M)}
    rules = set(re.findall(r"\*\*(R\d+)\*\*", text))
    return sections, rules


def test_model_page_has_sections_one_to_seven_and_rules_r1_to_r6():
    sections, rules = model_parts()
    assert sections == set(range(1, 8))
    assert rules == {f"R{i}" for i in range(1, 7)}


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.as_posix())
def test_model_citations_name_existing_parts(path):
    sections, rules = model_parts()
    wrong = []
    for part in MODEL_CITATION.findall(text_of(path)):
        if part.startswith("R"):
            ok = part in rules
        else:
            numbers = [int(n) for n in re.findall(r"\d+", part)]
            ok = all(n in sections for n in range(numbers[0], numbers[-1] + 1))
        if not ok:
            wrong.append(part)
    assert not wrong, f"{path} cites parts of docs/model.md that it does not have: {wrong}"


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.as_posix())
def test_no_reference_outside_the_repository(path):
    text = text_of(path)
    found = [word for word in FORBIDDEN if word in text]
    assert not found, f"{path} refers to documents outside the repository: {found}"
