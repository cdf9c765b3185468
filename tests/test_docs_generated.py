"""Every result table in README.md and docs/*.md equals what the committed archive
regenerates (``phbench docs --check``)."""

from __future__ import annotations

from pathlib import Path

from phbench.report.generated import BLOCK, markdown_files, regenerate

ROOT = Path(__file__).resolve().parents[1]


def test_docs_tables_equal_what_the_archive_regenerates() -> None:
    files = markdown_files(ROOT)
    blocks = sum(len(BLOCK.findall(path.read_text())) for path in files)
    assert blocks >= 5  # the paper tables, the comparison, the claims and the archive
    stale = [block for path in files for block in regenerate(path, ROOT, write=False)]
    assert not stale, "run `phbench docs`: " + "; ".join(
        f"{block.path.name}:{block.line} {block.command}" for block in stale
    )
