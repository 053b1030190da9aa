"""The README stays a short front page whose figures are the files their commands wrote: each
headline block names its file, and every line of it must be found there word for word (a
benchmark rerun that moves a figure fails here until the README is copied again)."""

from __future__ import annotations

import re

from tests.conftest import ROOT

README = (ROOT / "README.md").read_text()
MAX_LINES = 200


def blocks() -> list[tuple[str, list[str]]]:
    """(results file, its quoted lines) for each `-> `experiments/results/NAME`` in the
    headline figures: the table rows and `>` quotes that follow it."""
    head = README[README.index("## Headline figures"):]
    head = head[:head.index("\n## ", 3)]
    out, current = [], None
    for line in head.splitlines():
        m = re.search(r"`(experiments/results/[^`]+\.md)`", line)
        if m:
            current = (m.group(1), [])
            out.append(current)
        elif current and (line.startswith("|") or line.startswith("> ")):
            current[1].append(line.removeprefix("> "))
    return out


def test_the_readme_is_short():
    assert len(README.splitlines()) <= MAX_LINES


def test_every_headline_figure_is_in_the_file_its_command_wrote():
    found = blocks()
    assert len(found) >= 3 and all(lines for _, lines in found)
    for name, lines in found:
        text = (ROOT / name).read_text()
        missing = [line for line in lines if line not in text]
        assert not missing, f"{name} no longer says: {missing}"


def test_every_local_link_leads_somewhere():
    links = re.findall(r"\]\(((?:docs/|CHANGELOG)[^)#]*)", README)
    assert len(links) >= 10
    assert not [p for p in links if not (ROOT / p).exists()]


def _summary(text: str) -> str:
    """The `== summary` block of `text`, its timings blanked: they are each machine's own, so a
    user's `make demo` (which rewrites demo.md) is no reason for `make test` to fail."""
    start = text.index("```text\n== summary")
    block = text[start:text.index("```\n", start + 3) + 3]
    return re.sub(r"\d+\.\d s\b", "_ s", block)


def test_the_demo_summary_is_the_one_make_demo_wrote():
    """The quick start's summary is experiments/results/demo.md's, line for line, timings
    aside (make demo writes that file; copy it again after a rerun that moves a figure)."""
    shown = _summary(README)
    assert shown == _summary((ROOT / "experiments" / "results" / "demo.md").read_text())
    assert shown.count("\n") >= 10 and "CV 98.9 %" in shown
