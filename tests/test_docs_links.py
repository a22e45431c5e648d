"""Every relative link in the README and the Markdown under ``docs/``, ``benchmarks/`` and ``study/`` points at
a file that exists and, where it names a ``#fragment`` of a Markdown file, at one of its headings."""
from __future__ import annotations

import re
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LINK = re.compile(r"\]\(([^)\s]+)\)")


def markdown_files(root: Path) -> list[Path]:
    return [root / "README.md", *sorted((root / "docs").glob("*.md")),
            *sorted((root / "benchmarks").rglob("*.md")), *sorted((root / "study").rglob("*.md"))]


def heading_anchor(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped (letters of any script kept),
    spaces as hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


@cache  # a page with many links to the same file reads that file once
def anchors(path: Path) -> frozenset[str]:
    found, in_code = set(), False
    for line in path.read_text().splitlines():
        if line.startswith("```"):
            in_code = not in_code
        elif not in_code and line.startswith("#"):
            found.add(heading_anchor(line.lstrip("#")))
    return frozenset(found)


def broken_links(files: list[Path]) -> list[str]:
    broken = []
    for source in files:
        for target in LINK.findall(source.read_text()):
            if re.match(r"[a-z]+:", target):  # http(s), mailto: not checked offline
                continue
            path, _, fragment = target.partition("#")
            resolved = (source.parent / path).resolve() if path else source
            if not resolved.exists():
                broken.append(f"{source.name}: {target} (no such file)")
            elif fragment and resolved.suffix == ".md" and fragment not in anchors(resolved):
                broken.append(f"{source.name}: {target} (no such heading)")
    return broken


def test_every_relative_link_in_the_docs_resolves():
    assert broken_links(markdown_files(ROOT)) == []


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("[ok](other.md#a-heading-β)", []),
        ("[gone](missing.md)", ["page.md: missing.md (no such file)"]),
        ("[typo](other.md#a-heading)", ["page.md: other.md#a-heading (no such heading)"]),
        ("[code](other.md#not-a-heading)", ["page.md: other.md#not-a-heading (no such heading)"]),
        ("[self](#top-part)", []),
        ("[web](https://example.org/x)", []),
    ],
)
def test_the_link_check_reports_missing_files_and_headings(tmp_path, text, expected):
    (tmp_path / "other.md").write_text("# A heading: β\n```\n# not a heading\n```\n")
    (tmp_path / "page.md").write_text(f"## Top part\n{text}\n")
    assert broken_links([tmp_path / "page.md"]) == expected
