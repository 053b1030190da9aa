"""What `make test` runs: the parallel part leaves out the tests marked `alone`, and its second
part collects only the files the Makefile's ALONE names, so a test marked `alone` anywhere else
would run nowhere."""

from __future__ import annotations

import re

from tests.conftest import ROOT


def test_every_file_with_an_alone_test_is_in_the_makefiles_list():
    make = (ROOT / "Makefile").read_text()
    listed = set(re.search(r"^ALONE = (.+)$", make, re.M).group(1).split())
    marked = {str(p.relative_to(ROOT)) for p in (ROOT / "tests").rglob("test_*.py")
              if re.search(r"pytest\.mark\.alone\b", p.read_text())}
    assert marked and marked == listed, (sorted(marked), sorted(listed))
    assert '-m "not alone"' in make and "-m alone $(ALONE)" in make
