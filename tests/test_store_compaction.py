"""The compacted copy of a store (``phbench.sweep.compaction``): a store reads the same
tables from it as run by run, never hides a run that changed since, and a sweep writes it.
"""

from __future__ import annotations

import io
import json
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from phbench.cli.main import main
from phbench.sweep.compaction import FOLDER, INDEX
from phbench.sweep.config import parse_config
from phbench.sweep.executors import InProcess
from phbench.sweep.runner import run_sweep
from phbench.sweep.spec import RunOutcome
from phbench.sweep.store import Store


def outcome(index: int, value: float = 0.0) -> RunOutcome:
    """A finished run with a one-row ``runs`` table and a three-row ``episodes`` table."""
    run_id = f"{index:016x}"
    runs = pd.DataFrame({"run_id": [run_id], "seed": [index], "metric.x": [value + index]})
    episodes = pd.DataFrame(
        {"run_id": [run_id] * 3, "episode": [0, 1, 2], "cost": value + index + np.arange(3.0)}
    )
    return RunOutcome(run_id, "ok", "", 0.1, {"runs": runs, "episodes": episodes})


def store_of(root: Path, count: int) -> Store:
    store = Store(root)
    for index in range(count):
        store.write(outcome(index))
    return store


def run_by_run(store: Store) -> dict[str, pd.DataFrame]:
    """The tables as read without the compacted copy (in a copy of the store without it)."""
    index = store.root / FOLDER / INDEX
    saved = index.read_bytes()
    index.unlink()
    try:
        return store.load()
    finally:
        index.write_bytes(saved)


def parquet_reads(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """The paths ``pd.read_parquet`` is called on from now on."""
    paths: list[str] = []
    original = pd.read_parquet

    def counting(path, *args, **kwargs):  # type: ignore[no-untyped-def]
        paths.append(str(path))
        return original(path, *args, **kwargs)

    monkeypatch.setattr(pd, "read_parquet", counting)
    return paths


def test_the_compacted_copy_gives_the_same_tables_from_one_file_per_table(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    store = store_of(tmp_path, 12)
    before = store.load()
    store.compact()
    reads = parquet_reads(monkeypatch)
    after = store.load()
    assert sorted(Path(path).name for path in reads) == ["episodes.parquet", "runs.parquet"]
    assert all(f"/{FOLDER}/" in path for path in reads)
    for name, table in before.items():
        pd.testing.assert_frame_equal(after[name], table)
    assert store.read(["runs"]).tables.keys() == {"runs"}


def test_runs_changed_since_compaction_are_read_from_their_own_folders(tmp_path: Path) -> None:
    """A rerun run gives its new rows, a forgotten one none, a new one its rows, in run_id
    order; then a new compaction holds them all."""
    store = store_of(tmp_path, 6)
    store.compact()
    store.forget(outcome(2).run_id)
    store.write(outcome(2, value=100.0))  # rerun: new marker, new tables
    store.forget(outcome(4).run_id)
    store.write(outcome(9))
    tables = store.load()
    runs = tables["runs"]
    assert list(runs["run_id"]) == [outcome(i).run_id for i in (0, 1, 2, 3, 5, 9)]
    assert runs.set_index("seed").loc[2, "metric.x"] == 102.0
    assert list(tables["episodes"]["run_id"]) == [
        outcome(i).run_id for i in (0, 1, 2, 3, 5, 9) for _ in range(3)
    ]
    pd.testing.assert_frame_equal(tables["runs"], run_by_run(store)["runs"])
    store.compact()
    index = json.loads((store.root / FOLDER / INDEX).read_text())
    assert sorted(index["runs"]) == sorted(outcome(i).run_id for i in (0, 1, 2, 3, 5, 9))
    assert len([path for path in (store.root / FOLDER).iterdir() if path.is_dir()]) == 1
    pd.testing.assert_frame_equal(store.load()["episodes"], tables["episodes"])


def test_a_run_damaged_after_compaction_is_skipped_not_read_from_the_copy(
    tmp_path: Path,
) -> None:
    store = store_of(tmp_path, 4)
    store.compact()
    flipped = store.run_folder(outcome(1).run_id) / "episodes.parquet"
    data = bytearray(flipped.read_bytes())
    data[len(data) // 2] ^= 0x01  # same size, a new modification time
    flipped.write_bytes(bytes(data))
    with pytest.warns(UserWarning) as caught:
        loaded = store.read()
    messages = [str(warning.message) for warning in caught]
    assert messages[0].startswith(f"damaged run {outcome(1).run_id} skipped")
    assert messages[1].startswith("1 of 4 finished runs damaged and skipped")
    assert outcome(1).run_id not in set(loaded.tables["runs"]["run_id"])
    assert len(loaded.tables["episodes"]) == 9
    assert outcome(1).run_id not in store.finished()


def test_a_damaged_copy_is_ignored_with_a_warning(tmp_path: Path) -> None:
    store = store_of(tmp_path, 4)
    expected = store.load()
    store.compact()
    index = json.loads((store.root / FOLDER / INDEX).read_text())
    copied = store.root / FOLDER / index["generation"] / "runs.parquet"
    copied.write_bytes(copied.read_bytes()[:-10])
    with pytest.warns(UserWarning, match="compacted copy ignored .*runs.parquet"):
        tables = store.load()
    pd.testing.assert_frame_equal(tables["runs"], expected["runs"])
    (store.root / FOLDER / INDEX).write_text("{not json")
    with pytest.warns(UserWarning, match="not a compacted-copy index"):
        pd.testing.assert_frame_equal(store.load()["runs"], expected["runs"])


def test_a_sweep_compacts_its_store_at_the_end(tmp_path: Path) -> None:
    config = parse_config(
        {
            "name": "compacted",
            "experiment": {"kind": "simulate"},
            "base": {
                "system": {"name": "planar"},
                "backend": {"name": "torch", "dtype": "float64"},
                "options": {"batch": 2, "horizon": 0.1, "dt": 0.05},
            },
            "sweep": {"seeds": [0, 1, 2]},
        },
        "compacted.yaml",
    )
    report = run_sweep(config, "compacted.yaml", InProcess(), tmp_path, stream=io.StringIO())
    index = json.loads((report.folder / FOLDER / INDEX).read_text())
    assert len(index["runs"]) == 3 and "runs" in index["files"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert len(Store(report.folder).load()["runs"]) == 3


def test_store_compact_writes_the_copy_of_an_existing_store(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    store = store_of(tmp_path / "old", 3)
    assert main(["store", "compact", str(store.root)]) == 0
    assert capsys.readouterr().out.endswith("compacted copy of 3 sound finished runs\n")
    assert (store.root / FOLDER / INDEX).is_file()
    assert main(["store", "compact", str(tmp_path / "missing")]) == 2
    assert "no such results folder" in capsys.readouterr().err
