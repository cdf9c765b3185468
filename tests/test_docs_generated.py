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


def configs_by_folder(results: Path) -> dict[Path, Path]:
    """The folder under ``results`` that each config writes (``SweepConfig.output_folder``)
    -> the config; a folder two configs claim would be ambiguous."""
    from phbench.sweep.config import load_config

    found: dict[Path, Path] = {}
    for path in sorted((ROOT / "configs").rglob("*.yaml")):
        if path.name == "suite.yaml":  # a suite manifest, not a sweep
            continue
        folder = load_config(path).output_folder(str(path), results)
        assert folder not in found, f"{path} and {found[folder]} both write {folder}"
        found[folder] = path
    return found


def archive_folders(root: Path) -> list[Path]:
    """Every sweep folder of the archive (a folder with finished runs), at any depth (the
    suite's tasks sit in evidence/suite-v1/TASK), but the reruns staged in evidence/next."""
    staging = root / "next"
    return [
        runs.parent
        for runs in sorted(root.rglob("runs"))
        if runs.is_dir() and (runs.parent / "sweep.json").is_file() and staging not in runs.parents
    ]


def plain_spec(spec: dict) -> str:
    """A resolved spec as canonical JSON without its None values (as a runs row keeps it)."""
    from phbench.sweep.spec import canonical_json

    def drop_none(value: object) -> object:
        if isinstance(value, dict):
            return {k: drop_none(v) for k, v in value.items() if v is not None}
        return value

    return canonical_json(drop_none(spec))


def test_every_archived_run_is_a_run_of_its_config() -> None:
    """The archive stays valid: each finished run of evidence/NAME has the resolved spec of
    a run that its config expands to today, and its run id is the hash of that spec under
    the code versions that made it (``provenance.versions``). A folder made by an earlier
    version of its experiment kind is marked as such in the archive table
    (``phbench.report.archive``, column ``kind version``) until it is rerun; an options
    change that would orphan its runs fails here (``ExperimentOptions.LATER_OPTIONS``)."""
    import json

    import pandas as pd

    from phbench.experiments.stored_runs import spec_of
    from phbench.sweep.config import load_config
    from phbench.sweep.expand import expand
    from phbench.sweep.spec import run_hash
    from phbench.sweep.store import Store

    configs = configs_by_folder(ROOT / "evidence")
    folders = archive_folders(ROOT / "evidence")
    assert folders
    for folder in folders:
        config = configs.get(folder.resolve())
        assert config is not None, f"{folder}: no config writes this folder"
        planned = {
            plain_spec(run.spec): run.spec for run in expand(load_config(config), str(config))
        }
        finished = Store(folder).finished()
        assert finished, folder.name
        for run_id in finished:
            row = pd.read_parquet(folder / "runs" / run_id / "runs.parquet").iloc[0]
            spec = planned.get(plain_spec(spec_of(row)))  # a row keeps no None value
            assert spec is not None, f"{folder.name}/{run_id}: not a run of {config}"
            versions = json.loads(row["provenance.versions"])
            assert run_hash(spec, versions) == run_id, f"{folder.name}/{run_id}: its id"


def test_every_rerun_in_progress_is_a_run_of_todays_code() -> None:
    """evidence/next/NAME holds the reruns of a folder whose kind changed, committed as
    they finish and moved to evidence/NAME when complete: every run there has the run id
    its config gives with today's code."""
    from phbench.sweep.config import load_config
    from phbench.sweep.expand import expand
    from phbench.sweep.store import Store

    staging = ROOT / "evidence" / "next"
    configs = configs_by_folder(staging)
    for folder in archive_folders(staging):
        config = configs.get(folder.resolve())
        assert config is not None, f"{folder}: no config writes this folder"
        planned = {run.run_id for run in expand(load_config(config), str(config))}
        archived = set(Store(folder).finished())
        assert archived <= planned, f"next/{folder.name}: {sorted(archived - planned)}"
