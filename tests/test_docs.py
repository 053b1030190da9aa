"""The docs' included results: a page that includes part of a results file (`--8<-- "FILE:1:4,9:"`,
pymdownx.snippets' line ranges) pulls in only what the user's docs may show. The results files
keep their provenance (the commit that measured them) on lines the pages leave out; a rerun that
moves those lines must not slip one into a page, and `mkdocs build --strict` cannot see that."""

from __future__ import annotations

import re

import pytest

from tests.conftest import ROOT

INCLUDE = re.compile(r'^--8<-- "([^":]+)(?::([0-9:,]+))?"\s*$')
# A commit hash, or issue talk: history goes to CHANGELOG.md, not the user's pages.
HISTORY = re.compile(r"\b(?:commit|at) [0-9a-f]{7,40}\b|\bissue \d+|\bissue_\d+")


def included(text: str, ranges: str | None) -> list[str]:
    """The lines of `text` an include with these ranges pulls in, as pymdownx.snippets 14 reads
    them (`parse_snippet_target`, `extract_lines`): 1-based, `a:b` lines a to b, `a:` and a bare
    `a` from line a to the end, `:b` from the start to b."""
    lines = text.splitlines()
    if not ranges:
        return lines
    out = []
    for part in ranges.split(","):
        a, _, b = part.partition(":")
        out += lines[max(0, int(a) - 1) if a else None:int(b) if b else None]
    return out


def includes() -> list[tuple[str, str, str | None]]:
    """(page, file, ranges) of every include on the pages; an include in another form (a
    section, negative lines, indented) fails here, so the check below cannot pass it over."""
    out = []
    for page in sorted((ROOT / "docs").glob("*.md")):
        for line in page.read_text().splitlines():
            if line.lstrip().startswith("--8<--"):
                m = INCLUDE.match(line)
                assert m, f"{page.name}: an include this test cannot read: {line!r}"
                out.append((page.name, m.group(1), m.group(2)))
    return out


def test_the_line_ranges_read_as_snippets_reads_them():
    text = "\n".join(f"l{i}" for i in range(1, 11))
    assert included(text, "2:3,5:5,9:") == ["l2", "l3", "l5", "l9", "l10"]
    assert included(text, "8") == ["l8", "l9", "l10"] and included(text, ":2") == ["l1", "l2"]
    assert included(text, None) == text.splitlines()


def test_the_pages_include_many_results_files():
    found = includes()
    assert len(found) >= 30 and sum(r is not None for _, _, r in found) >= 8


@pytest.mark.parametrize(("page", "file", "ranges"), includes())
def test_no_included_line_carries_a_commit_or_issue_talk(page, file, ranges):
    path = ROOT / file
    assert path.is_file(), f"{page} includes {file}, which is missing"
    bad = [line for line in included(path.read_text(), ranges) if HISTORY.search(line)]
    assert not bad, f"{page} includes from {file}: {bad}"
