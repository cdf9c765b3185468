"""Every result table in README.md and docs/*.md equals what the committed archive
regenerates (``phbench docs --check``)."""

from __future__ import annotations

from pathlib import Path

from phbench.report.generated import BLOCK, markdown_files, regenerate_files

ROOT = Path(__file__).resolve().parents[1]


def test_docs_tables_equal_what_the_archive_regenerates() -> None:
    files = markdown_files(ROOT)
    blocks = sum(len(BLOCK.findall(path.read_text())) for path in files)
    assert blocks >= 5  # the paper tables, the comparison, the claims and the archive
    stale = regenerate_files(files, ROOT, write=False)
    assert not stale, "run `phbench docs`: " + "; ".join(
        f"{block.path.name}:{block.line} {block.command}" for block in stale
    )


def test_every_archived_run_is_a_run_of_its_config() -> None:
    """The archive stays valid: each finished run of evidence/NAME is a run that
    configs/paper/NAME.yaml (or, for a study beyond the paper's tables, configs/NAME.yaml)
    expands to with today's code (same run id), so a change of an
    options model or a version that would orphan it, and rerun the whole archive, fails
    here (``ExperimentOptions.LATER_OPTIONS``)."""
    from phbench.sweep.config import load_config
    from phbench.sweep.expand import expand
    from phbench.sweep.store import Store

    folders = [path for path in sorted((ROOT / "evidence").iterdir()) if (path / "runs").is_dir()]
    assert folders
    for folder in folders:
        paper = ROOT / "configs" / "paper" / f"{folder.name}.yaml"
        config = paper if paper.is_file() else ROOT / "configs" / f"{folder.name}.yaml"
        planned = {run.run_id for run in expand(load_config(config), str(config))}
        archived = set(Store(folder).finished())
        assert archived and archived <= planned, f"{folder.name}: {sorted(archived - planned)}"
