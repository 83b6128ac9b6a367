"""docs/index.md lists every page of docs/ once, and every page it links to exists."""

from __future__ import annotations

import re
from pathlib import Path

DOCS = Path(__file__).resolve().parents[2] / "docs"


def test_the_index_links_every_page_once_and_only_pages_that_exist() -> None:
    text = (DOCS / "index.md").read_text(encoding="utf-8")
    links = [link for link in re.findall(r"\]\(([^)#]+\.md)\)", text) if "../" not in link]
    pages = sorted(str(p.relative_to(DOCS)) for p in DOCS.rglob("*.md") if p.name != "index.md")
    assert sorted(links) == pages
