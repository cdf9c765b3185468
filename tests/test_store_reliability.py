"""Reading inputs defensively and writing safely: configs that are not UTF-8 text, damaged
store files, writes that fail (a full disk), and ``phbench report`` / ``plot`` on a store of
runs that evaluate no controller."""

from __future__ import annotations

import errno
import json
import os
import re
from pathlib import Path

import pandas as pd
import pytest
import yaml

from phbench.cli.main import main
from phbench.sweep.locks import CLAIM
from phbench.sweep.store import MARKER, Store

ROOT = Path(__file__).resolve().parents[1]


def quick_simulate(folder: Path, seeds: list[int]) -> Path:
    """configs/quick-simulate.yaml at a short horizon with these seeds, written to folder."""
    config = yaml.safe_load((ROOT / "configs" / "quick-simulate.yaml").read_text())
    config["base"]["options"] |= {"horizon": 0.1, "dt": 0.01}
    config["sweep"]["seeds"] = seeds
    path = folder / "quick-simulate.yaml"
    path.write_text(yaml.safe_dump(config))
    return path


def sweep(config: Path) -> int:
    """``phbench sweep`` of ``config`` in this process, into the config's folder."""
    return main(["sweep", str(config), "--results", str(config.parent), "--workers", "1"])


@pytest.fixture
def simulate_store(tmp_path: Path) -> tuple[Path, Path]:
    """(config, store folder) of configs/quick-simulate.yaml at a short horizon."""
    path = quick_simulate(tmp_path, [0, 1])
    assert sweep(path) == 0
    return path, tmp_path / "quick-simulate"


def one_error_line(capsys: pytest.CaptureFixture) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
    return err[0]


def test_configs_that_are_not_utf8_are_one_line_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    utf16 = tmp_path / "utf16.yaml"
    utf16.write_bytes("name: x\n".encode("utf-16"))  # with a byte-order mark
    garbage = tmp_path / "garbage.yaml"
    garbage.write_bytes(bytes(range(128, 256)) * 4)
    for path in (utf16, garbage):
        for command in ("validate", "sweep"):
            assert main([command, str(path)]) == 2
            assert "not UTF-8 text" in one_error_line(capsys)


def test_report_and_plot_work_on_a_simulate_store(
    simulate_store: tuple[Path, Path], capsys: pytest.CaptureFixture
) -> None:
    _, folder = simulate_store
    capsys.readouterr()
    assert main(["report", str(folder)]) == 0
    out = capsys.readouterr().out
    assert "max_energy_drift mean [95 % CI]" in out and "evaluate no controller" in out
    assert main(["plot", str(folder)]) == 0
    assert "skipped distributions" in capsys.readouterr().out
    assert main(["report", str(folder), "--compare", "task=swingup,regulation"]) == 2
    assert "evaluate a controller" in one_error_line(capsys)


def test_damaged_runs_are_named_skipped_counted_and_run_again(
    simulate_store: tuple[Path, Path], capsys: pytest.CaptureFixture
) -> None:
    config, folder = simulate_store
    runs = sorted((folder / "runs").iterdir())
    truncated, flipped, deleted = (run / "episodes.parquet" for run in runs[:3])
    truncated.write_bytes(truncated.read_bytes()[:100])
    data = bytearray(flipped.read_bytes())
    data[len(data) // 2] ^= 0x01  # same size: only the checksum tells
    flipped.write_bytes(bytes(data))
    deleted.unlink()
    old = runs[3] / MARKER  # written before checksums were recorded: still sound
    old.write_text(
        json.dumps({k: v for k, v in json.loads(old.read_text()).items() if k != "sha256"})
    )
    reasons = {truncated: r"\d+ bytes, \d+ written", flipped: "checksum", deleted: "missing"}
    capsys.readouterr()
    for command in (["summary"], ["report"], ["plot", "--kind", "phase"]):
        with pytest.warns(UserWarning) as caught:
            assert main([*command, str(folder)]) == 0
        lines = [str(warning.message) for warning in caught]
        for path, reason in reasons.items():
            pattern = rf"damaged run {path.parent.name} skipped \({re.escape(str(path))}: {reason}"
            assert any(re.match(pattern, line) for line in lines), (pattern, lines)
        assert "3 of 8 finished runs damaged and skipped" in lines[-1]
    assert "5 runs in" in capsys.readouterr().out.split("wrote")[0]
    assert set(Store(folder).finished()) == {run.name for run in runs[3:]}
    assert main(["store", "check", str(folder)]) == 1
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[:3] for line in out[:3]] == [
        [path.parent.name, "damaged", str(path)] for path in reasons
    ]
    assert out[3].endswith("5 sound, 3 damaged, 0 unfinished; `phbench sweep` runs them again")
    assert sweep(config) == 0
    assert "3 to run" in capsys.readouterr().err
    assert main(["store", "check", str(folder)]) == 0
    assert capsys.readouterr().out.endswith("8 sound, 0 damaged, 0 unfinished; all well\n")
    assert all(len(pd.read_parquet(path)) == 4 for path in reasons)  # whole again


def test_store_check_refuses_what_is_no_results_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    for folder in (tmp_path / "missing", tmp_path):
        assert main(["store", "check", str(folder)]) == 2
        assert "results folder" in one_error_line(capsys)


def inject(monkeypatch: pytest.MonkeyPatch, writer: str, code: int, nth: int) -> list[Path]:
    """Make the ``nth`` file of a run written by ``writer`` (``to_parquet``: a table,
    ``write_text``: a marker) fail with OSError(code) after writing part of it; returns the
    (temporary) paths written so far."""
    owner = pd.DataFrame if writer == "to_parquet" else Path
    real, calls = getattr(owner, writer), []

    def write(self, target, *args, **kwargs):  # type: ignore[no-untyped-def]
        path = Path(target) if writer == "to_parquet" else self
        if path.parent.parent.name == "runs":
            calls.append(path)
            if len(calls) == nth:
                path.write_bytes(b"PAR1 part of a file")
                raise OSError(code, os.strerror(code))
        return real(self, target, *args, **kwargs)

    monkeypatch.setattr(owner, writer, write)
    return calls


def test_failed_writes_leave_the_run_unfinished_and_a_rerun_completes_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    config = quick_simulate(tmp_path, [0])  # 4 runs
    store = Store(tmp_path / "quick-simulate")
    finished: set[str] = set()
    failures = [  # the writer, the error, which of its calls fails, runs stored after
        ("to_parquet", errno.ENOSPC, 3, 1),  # the second run's first table
        ("write_text", errno.EIO, 1, 1),  # the next run's marker
        ("to_parquet", errno.EACCES, 3, 2),
    ]
    for writer, code, nth, stored in failures:
        calls = inject(monkeypatch, writer, code, nth)
        assert sweep(config) == 1
        monkeypatch.undo()
        victim = calls[-1].parent / calls[-1].name[1:].rsplit(".", 2)[0]  # its final name
        text = f"{errno.errorcode[code]} (errno {code}): {os.strerror(code)}"
        errors = [line for line in capsys.readouterr().err.splitlines() if "error:" in line]
        assert errors == [
            f"error: {victim}: cannot write ({text}); the sweep stopped, rerun it to resume"
        ]
        assert finished <= set(store.finished()) and len(store.finished()) == stored
        finished = set(store.finished())
        assert not victim.parent.exists()  # nothing of the attempt is left, its claim neither
        assert not list(store.runs.glob("*/.*")) and not list(store.runs.glob(f"*/{CLAIM}"))
    assert sweep(config) == 0
    assert "2 to run" in capsys.readouterr().err
    assert main(["store", "check", str(store.root)]) == 0
    assert capsys.readouterr().out.endswith("4 sound, 0 damaged, 0 unfinished; all well\n")
