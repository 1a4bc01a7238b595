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
were written from; and that the pages a reader opens (README.md, tests/README.md, docs/)
render as written: every code fence closed, every link outside code to a local file or to a
heading (``#anchor``, ``cli.md#guarantees``, by GitHub's anchor rule) resolving.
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


# --- how the Markdown renders: code fences and links to headings -------------------------------
#: The Markdown pages a reader opens: the top README, tests/README.md and every page of docs/.
PAGES = [p for p in FILES if p.suffix == ".md" and (p.parent == Path() or p.parts[0] in {"docs", "tests"})]
FENCE = re.compile(r"^(?P<indent>\s*)(?P<fence>`{3,}|~{3,})(?P<info>.*)$")
HEADING = re.compile(r"^ {0,3}(#{1,6})[ \t]+(.*?)(?:[ \t]+#+)?[ \t]*$")
HTML_ANCHOR = re.compile(r"<a\s+(?:name|id)=\"([^\"]+)\"")
CODE_SPAN = re.compile(r"(`+)(.+?)\1")
LINK_TARGET = re.compile(r"(?<!\\)\[(?:[^\]\n]|\\\])*\]\(\s*<?([^)\s>]*)>?(?:\s+\"[^\"]*\")?\s*\)")


def fence_problems(text):
    """Code fences that do not render as written: ``[(line, what)]``, lines counted from 1.

    A fence opens with three or more backticks (or tildes) and closes, as CommonMark and
    GitHub read it, with a line of at least as many of the same character and nothing
    else. One left open turns the rest of the page into code; one opened inside another
    (a fence with an info string, ```` ```text ````, met while a block is open) is the
    sign that the block before it was not closed where the writer meant.
    """
    problems, open_at, opening = [], None, None
    for number, line in enumerate(text.splitlines(), 1):
        match = FENCE.match(line)
        if match is None:
            continue
        fence, info = match["fence"], match["info"].strip()
        if open_at is None:
            if fence[0] == "`" and "`" in info:
                continue  # an inline code span at the start of a line, not a fence
            open_at, opening = number, fence
        elif fence[0] == opening[0] and len(fence) >= len(opening) and not info:
            open_at, opening = None, None
        elif info and fence[0] == opening[0]:
            problems.append((number, f"a fence {fence}{info} inside the block opened at line {open_at}"))
    if open_at is not None:
        problems.append((open_at, "a code block that is never closed"))
    return problems


def prose_lines(text):
    """The page's lines with fenced code blanked (line numbers kept)."""
    lines, inside, opening = [], False, None
    for line in text.splitlines():
        match = FENCE.match(line)
        if match and not inside and not (match["fence"][0] == "`" and "`" in match["info"]):
            inside, opening = True, match["fence"]
            lines.append("")
        elif match and inside and match["fence"][0] == opening[0] and len(match["fence"]) >= len(opening):
            inside = bool(match["info"].strip())
            lines.append("")
        else:
            lines.append("" if inside else line)
    return lines


def github_anchor(heading):
    """The anchor GitHub gives a heading: its text, lower case, punctuation dropped, spaces as hyphens.

    The text is what the heading renders: code spans keep their content, links their text,
    emphasis loses its marks. Every character but a letter, a digit, ``_``, ``-`` and a
    space is dropped (``=``, ``…``, ``.``, ``/``, backticks), and each space becomes ``-``
    (so ``FILE --set`` gives ``file---set``).
    """
    text = CODE_SPAN.sub(lambda m: m[2].strip(), heading)
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", text)
    text = re.sub(r"<[^>]+>", "", text)
    text = re.sub(r"(\*{1,3}|(?<!\w)_{1,3}|_{1,3}(?!\w))", "", text)
    return "".join(c for c in text.strip().lower() if c.isalnum() or c in "_- ").replace(" ", "-")


def anchors(text):
    """Every anchor of a page: its headings' (``-1``, ``-2`` … after the first of a name) and HTML anchors."""
    seen, out = {}, set()
    for line in prose_lines(text):
        match = HEADING.match(line)
        if match:
            base = github_anchor(match[2])
            count = seen.get(base, 0)
            seen[base] = count + 1
            out.add(base if count == 0 else f"{base}-{count}")
        out.update(HTML_ANCHOR.findall(line))
    return out


def link_problems(path, text=None):
    """Links of a page (outside code) to a local file or a heading that does not exist: ``[(line, what)]``.

    A relative link resolves from the page's own directory; ``#anchor`` names a heading of
    the page, ``cli.md#guarantees`` a heading of that page (:func:`anchors`).
    """
    path = Path(path)
    page = path if path.is_absolute() else ROOT / path
    text = page.read_text(encoding="utf-8") if text is None else text
    problems = []
    for number, line in enumerate(prose_lines(text), 1):
        for target in LINK_TARGET.findall(CODE_SPAN.sub("", line)):
            if not target or re.match(r"^[A-Za-z][A-Za-z0-9+.-]*:", target):
                continue  # a URL or mailto:
            file, _, anchor = target.partition("#")
            linked = page if not file else (page.parent / file).resolve()
            if not linked.exists():
                problems.append((number, f"{target}: no file {file}"))
            elif anchor and linked.suffix == ".md" and anchor not in anchors(linked.read_text(encoding="utf-8")):
                problems.append((number, f"{target}: no heading with anchor #{anchor} in {linked.name}"))
    return problems


def test_the_markdown_check_sees_broken_fences_and_links(tmp_path):
    MD = ".md"  # spelt apart, so that this file mentions no missing document
    page = tmp_path / "cli.md"
    (tmp_path / "glossary.md").write_text("# Other page\n\n## `micron-cov sweep FILE --set KEY=VALUES …`\n")
    page.write_text(
        "# Top\n\n## Size limits\n\ntext\n\n## Size limits\n\n"
        "[ok](#size-limits) [ok](#size-limits-1) [ok](glossary.md#micron-cov-sweep-file---set-keyvalues-)\n"
        f"[dead](#size-limits-2) [dead](glossary.md#nothing) [dead](absent{MD}) `[code](#not-a-link)`\n\n"
        "```text\nsome output\n\n## not a heading\n```\n\n"
        "```text\nnot closed\n\n```text\nnext block\n```\n\n[dead](#after)\n\n~~~\nopen to the end\n[in-code](#x)\n"
    )
    text = page.read_text()
    assert "not-a-heading" not in anchors(text)
    assert {"top", "size-limits", "size-limits-1"} <= anchors(text)
    assert fence_problems(text) == [
        (21, "a fence ```text inside the block opened at line 18"),
        (27, "a code block that is never closed"),
    ]
    assert [what for _, what in link_problems(page)] == [
        "#size-limits-2: no heading with anchor #size-limits-2 in cli.md",
        "glossary.md#nothing: no heading with anchor #nothing in glossary.md",
        f"absent{MD}: no file absent{MD}",
        "#after: no heading with anchor #after in cli.md",
    ]


def test_github_anchors_of_headings_in_these_pages():
    assert github_anchor("`micron-cov sweep FILE --set KEY=VALUES …`") == "micron-cov-sweep-file---set-keyvalues-"
    assert github_anchor("On a full disk or an unwritable path") == "on-a-full-disk-or-an-unwritable-path"
    assert github_anchor("Ensembles: `--trials N`") == "ensembles---trials-n"
    assert github_anchor("2. The *error* model (§3) [R6](#r6)") == "2-the-error-model-3-r6"


def test_the_markdown_check_reads_the_pages():
    names = {p.as_posix() for p in PAGES}
    assert {"README.md", "tests/README.md", "docs/cli.md", "docs/figures/budget_tables.md"} <= names


@pytest.mark.parametrize("path", PAGES, ids=lambda p: p.as_posix())
def test_markdown_code_fences_close(path):
    problems = fence_problems(text_of(path))
    assert not problems, f"{path}: " + "; ".join(f"line {n}: {what}" for n, what in problems)


@pytest.mark.parametrize("path", PAGES, ids=lambda p: p.as_posix())
def test_markdown_links_name_existing_files_and_headings(path):
    problems = link_problems(path)
    assert not problems, f"{path}: " + "; ".join(f"line {n}: {what}" for n, what in problems)
