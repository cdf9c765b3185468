"""Reading inputs defensively: configs that are not UTF-8 text, damaged store files, and
``phbench report`` / ``plot`` on a store of runs that evaluate no controller."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
import yaml

from phbench.cli.main import main
from phbench.sweep.store import Store

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def simulate_store(tmp_path: Path) -> tuple[Path, Path]:
    """(config, store folder) of configs/quick-simulate.yaml at a short horizon."""
    config = yaml.safe_load((ROOT / "configs" / "quick-simulate.yaml").read_text())
    config["base"]["options"] |= {"horizon": 0.1, "dt": 0.01}
    path = tmp_path / "quick-simulate.yaml"
    path.write_text(yaml.safe_dump(config))
    assert main(["sweep", str(path), "--results", str(tmp_path), "--workers", "1"]) == 0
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


def test_a_damaged_run_is_named_skipped_and_run_again(
    simulate_store: tuple[Path, Path], capsys: pytest.CaptureFixture
) -> None:
    config, folder = simulate_store
    victim = sorted((folder / "runs").iterdir())[0]
    episodes = victim / "episodes.parquet"
    episodes.write_bytes(episodes.read_bytes()[:100])  # truncated
    capsys.readouterr()
    for command in ("summary", "report"):
        with pytest.warns(UserWarning, match=f"damaged run {victim.name} skipped"):
            assert main([command, str(folder)]) == 0
    assert "7 runs" in capsys.readouterr().out
    assert victim.name not in Store(folder).finished()  # so the sweep runs it again
    assert main(["sweep", str(config), "--results", str(folder.parent), "--workers", "1"]) == 0
    assert "1 to run" in capsys.readouterr().err
    assert len(pd.read_parquet(episodes)) == 4  # whole again
    assert main(["summary", str(folder)]) == 0
    assert "8 runs" in capsys.readouterr().out
