"""docs/errors.md: one entry per case of the corpora, each with a fix.

That each entry's message is what its case prints now is asserted by the corpus tests
themselves (tests/cli/test_broken_inputs.py, tests/validate/test_checks.py), which run them.
"""

from __future__ import annotations

import re

from errors_page import FIXES, STALE, check_cases, corpora_importable, page_text

corpora_importable()
from test_broken_inputs import CORPUS  # noqa: E402


def _titles() -> list[str]:
    return [*CORPUS, *(title for title, _ in check_cases())]


def _entries() -> dict[str, str]:
    parts = re.split(r"^### (.+)$", page_text(), flags=re.MULTILINE)
    return dict(zip(parts[1::2], parts[2::2], strict=True))


def test_the_page_has_one_entry_per_case_and_no_other() -> None:
    titles = _titles()
    assert len(set(titles)) == len(titles)
    assert sorted(_entries()) == sorted(titles), STALE


def test_every_fix_written_for_a_case_belongs_to_a_case() -> None:
    assert set(FIXES) - set(_titles()) == set()


def test_every_entry_has_an_example_a_command_and_a_fix() -> None:
    for title, entry in _entries().items():
        assert re.search(r"^In `[^`]+`:$", entry, re.MULTILINE), title
        assert re.search(r"^\$ mmm ", entry, re.MULTILINE), title
        assert re.search(r"^Fix: \S", entry, re.MULTILINE), title
