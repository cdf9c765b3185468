"""``phbench report`` and ``phbench plot`` on small real sweeps: files, images, numbers."""

from __future__ import annotations

import io
import json
import shlex
import shutil
import struct
from pathlib import Path

import matplotlib.image
import numpy as np
import pandas as pd
import pytest
import yaml
from tiny_options import COLEARN, POLICY

import phbench.results as results
from phbench.cli.main import main
from phbench.cli.plot import KIND_HELP
from phbench.experiments.figure_data import parameter_table, parameter_tree
from phbench.report.bootstrap import mean_interval
from phbench.report.data import Results
from phbench.report.figures import KIND_NAMES
from phbench.report.result_figures import POLICY_PHASES, value_text
from phbench.report.style import COLUMN, DPI, TEXT, safe_stem
from phbench.report.tables import comparison_table
from phbench.sweep.backfill import certify_folder
from phbench.sweep.config import load_config, parse_config
from phbench.sweep.executors import InProcess
from phbench.sweep.runner import run_sweep

ROOT = Path(__file__).resolve().parents[1]
CONTROLLER = "experiment.options.controller"
RHO = "experiment.options.rho"


def sweep(config: dict, folder: Path) -> Path:
    parsed = parse_config(config, "t.yaml")
    report = run_sweep(parsed, "t.yaml", InProcess(), folder, stream=io.StringIO())
    assert report.counts["ok"] > 0 and report.counts["failed"] == 0
    return report.folder


@pytest.fixture(scope="module")
def quick(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """configs/quick.yaml (2 controllers x 2 seeds) at toy sizes, on torch, with rho swept."""
    config = yaml.safe_load((ROOT / "configs" / "quick.yaml").read_text())
    config["base"]["backend"] = {"name": "torch", "dtype": "float64"}
    config["base"]["options"] |= POLICY
    controllers = config["sweep"].pop("zip")[0]["base.options.controller"]  # iters: POLICY
    config["sweep"]["grid"] = {"base.options.controller": controllers}
    config["sweep"]["grid"]["base.options.rho"] = [0.001, 0.1]
    return sweep(config, tmp_path_factory.mktemp("quick"))


@pytest.fixture(scope="module")
def learned(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One co-learning run (oes, learned model, one outer iteration) at toy sizes."""
    options = COLEARN | {"certificate": True}
    config = {
        "name": "learned",
        "experiment": {"kind": "colearn"},
        "base": {"system": {"name": "torsional"}, "task": "swingup", "options": options},
    }
    return sweep(config, tmp_path_factory.mktemp("learned"))


def png_size(path: Path) -> tuple[int, int]:
    """(width, height) in pixels from a PNG's IHDR chunk."""
    header = path.read_bytes()[:24]
    assert header[:8] == b"\x89PNG\r\n\x1a\n" and header[12:16] == b"IHDR"
    return struct.unpack(">II", header[16:24])


def check_figures(folder: Path) -> dict[str, list[dict]]:
    """Every indexed figure is a PNG of its recorded size and a PDF; kind -> entries."""
    entries = json.loads((folder / "figures.json").read_text())
    kinds: dict[str, list[dict]] = {}
    for entry in entries:
        png, pdf = folder / entry["png"], folder / entry["pdf"]
        assert png.stat().st_size > 10_000, png
        assert pdf.read_bytes()[:5] == b"%PDF-", pdf
        width, height = png_size(png)
        assert width in (round(COLUMN * DPI), round(TEXT * DPI))
        assert (width, height) == (
            round(entry["width_in"] * DPI),
            round(entry["height_in"] * DPI),
        )
        kinds.setdefault(entry["kind"], []).append(entry)
    return kinds


def expected_table(folder: Path, by: list[str]) -> pd.DataFrame:
    """The report's numbers by a direct pandas computation on the store."""
    tables = results.load(folder)
    episodes = tables["episodes"].merge(tables["runs"][["run_id", *by]], on="run_id")
    kept = episodes[~episodes["diverged"]]
    grouped = kept.groupby(by)
    return pd.DataFrame(
        {
            "runs": tables["runs"].groupby(by).size(),
            "episodes": episodes.groupby(by).size(),
            "effort_u2_mean": grouped["effort_u2"].mean(),
            "effort_u2_median": grouped["effort_u2"].median(),
            "terminal_error_mean": grouped["terminal_error"].mean(),
            "terminal_error_median": grouped["terminal_error"].median(),
            "success_rate": episodes.groupby(by)["success"].mean(),
        }
    ).reset_index()


@pytest.mark.parametrize("by", [None, "controller"])
def test_report_numbers_equal_pandas_on_the_store(
    quick: Path, tmp_path: Path, by: str | None
) -> None:
    out = tmp_path / "report"
    argv = ["report", str(quick), "--out", str(out)] + (["--by", by] if by else [])
    assert main(argv) == 0
    for name in ("table.md", "table.tex", "table.csv", "report.md"):
        assert (out / name).stat().st_size > 0
    columns = [CONTROLLER] if by else [CONTROLLER, RHO]
    table = pd.read_csv(out / "table.csv")
    expected = expected_table(quick, columns)
    merged = table.merge(expected, on=columns, suffixes=("", "_pandas"))
    assert len(merged) == len(expected) == (2 if by else 4)
    for column in expected.columns.drop(columns):
        np.testing.assert_allclose(merged[column], merged[f"{column}_pandas"], rtol=1e-12)
    for name in ("effort_u2", "terminal_error"):
        assert (table[f"{name}_lo"] <= table[f"{name}_mean"]).all()
        assert (table[f"{name}_mean"] <= table[f"{name}_hi"]).all()
    assert (table[["failed_runs", "diverged_runs"]] == 0).all().all()
    latex = (out / "table.tex").read_text()
    assert r"\toprule" in latex and r"\textbf{" in latex and r"pd\_plus" in latex
    assert "**" in (out / "table.md").read_text()


def test_plot_draws_the_learned_model_and_convergence(learned: Path, tmp_path: Path) -> None:
    kinds = "phase,model_error,model_fit,convergence,data_efficiency"
    assert main(["plot", str(learned), "--kind", kinds, "--out", str(tmp_path)]) == 0
    drawn = check_figures(tmp_path)
    assert set(drawn) == set(kinds.split(","))
    phase = tmp_path / drawn["phase"][0]["png"]
    tables = results.load(learned)
    assert set(tables["trajectories"]["model"]) == {"true", "design"}
    assert png_size(phase)[0] == round(COLUMN * DPI)
    assert set(tables["model_components"]["component"]) == {"mass_inv", "potential", "input_matrix"}
    # the warm-up's step trajectories, then one outer iteration's policy rollouts more
    used = tables["iterations"].groupby("iteration")["plant_trajectories"].unique()
    step = COLEARN["warmup_states"] * 5
    assert [list(values) for values in used] == [[step], [step + COLEARN["policy_trajectories"]]]


def test_the_certificate_of_a_learned_run_is_reported_and_rebuilt_from_the_store(
    learned: Path, tmp_path: Path
) -> None:
    """The run's own certificate (learned model in memory) equals the one recomputed from the
    store (the model rebuilt from its stored parameters), and report.md shows it."""
    stored = results.load(learned)["certificates"]
    assert values_of(stored)["eps"] > 0  # a learned model is not the plant
    recomputed = certify_folder(learned, force=True)
    (table,) = recomputed.values()
    assert isinstance(table, pd.DataFrame)
    np.testing.assert_allclose(table["value"], stored["value"], rtol=1e-9, atol=1e-12)
    assert main(["report", str(learned), "--out", str(tmp_path)]) == 0
    report = (tmp_path / "report.md").read_text()
    assert "## Stability certificates" in report and f"`{stored['run_id'].iloc[0]}`" in report
    figures = tmp_path / "figures"
    assert main(["plot", str(learned), "--kind", "certificate", "--out", str(figures)]) == 0
    assert set(check_figures(figures)) == {"certificate"}


def values_of(table: pd.DataFrame) -> dict[str, float]:
    rows = table[table["model"] == "true"]
    return dict(zip(rows["check"], rows["value"], strict=True))


def test_sweep_kinds_say_why_they_skip_an_unswept_folder(
    learned: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    assert main(["plot", str(learned), "--kind", "sensitivity,front", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    for kind in ("sensitivity", "front"):
        assert f"skipped {kind}: needs a swept numeric column" in out


def test_failed_runs_and_diverged_episodes_are_counted() -> None:
    runs = pd.DataFrame(
        {
            "run_id": ["a", "b", "c", "d"],
            CONTROLLER: ["oes", "oes", "oes", "pd_plus"],
            "seed": [0, 1, 2, 0],
            "status": ["ok", "diverged", "failed", "ok"],
        }
    )
    episodes = pd.DataFrame(
        {
            "run_id": ["a"] * 3 + ["b"] * 2 + ["d"] * 2,
            "effort_u2": [1.0, 2.0, 3.0, 1e9, 4.0, 10.0, 20.0],
            "terminal_error": [0.1, 0.2, 0.3, np.inf, 0.4, 0.01, 0.02],
            "success": [True, False, True, False, False, True, True],
            "diverged": [False, False, False, True, False, False, False],
        }
    )
    store = Results(Path("x"), {"runs": runs, "episodes": episodes}, [CONTROLLER])
    table = comparison_table(store, [CONTROLLER], resamples=200).set_index(CONTROLLER)
    oes = table.loc["oes"]
    assert (oes["runs"], oes["failed_runs"], oes["diverged_runs"]) == (3, 1, 1)
    assert (oes["episodes"], oes["diverged_episodes"]) == (5, 1)
    assert oes["effort_u2_mean"] == pytest.approx(2.5)  # the diverged episode left out
    assert oes["success_rate"] == pytest.approx(2 / 5)  # ... but counted as a failure
    assert table.loc["pd_plus", "terminal_error_median"] == pytest.approx(0.015)


def test_bootstrap_is_seeded_and_resamples_runs_first() -> None:
    flat = np.array([[0.0, 0.0, 0.0, 10.0, 10.0, 10.0]])
    one = mean_interval(flat, resamples=300, seed=3)
    assert one == mean_interval(flat, resamples=300, seed=3)
    # two runs of constant episodes: only resampling the runs can move the mean
    low, high = mean_interval(np.array([[0.0] * 3, [10.0] * 3]), resamples=300, seed=3)
    assert (low, high) == (0.0, 10.0)


def test_user_errors_are_one_line(
    quick: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    for argv in (
        ["report", str(quick), "--by", "nonsense"],
        ["report", str(quick), "--by", "name"],
        ["report", str(quick), "--format", "md,pdf"],
        ["report", str(tmp_path / "missing")],
        ["plot", str(quick), "--kind", "phase,bogus"],
    ):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("error: "), err


def test_file_names_stay_in_their_folder() -> None:
    for text in ("../../etc/x", "a/b", "..", "oes, rho=0.1"):
        stem = safe_stem(text)
        assert "/" not in stem and not stem.startswith(".")
    assert safe_stem("oes, rho=0.1") == "oes_rho=0.1"


def test_parameters_round_trip() -> None:
    tree = {"potential": [{"w": np.arange(6.0).reshape(2, 3), "b": np.ones(3)}], "raw": np.zeros(1)}
    back = parameter_tree(parameter_table(tree))
    np.testing.assert_array_equal(back["potential"][0]["w"], tree["potential"][0]["w"])
    np.testing.assert_array_equal(back["raw"], tree["raw"])


def test_front_labels_are_short() -> None:
    texts = [value_text(v) for v in (1e-4, 0.001, 0.01, 0.03, 0.1, 0.5, 300, 1000, 2.5e4)]
    assert texts == ["1e-4", "1e-3", "0.01", "0.03", "0.1", "0.5", "300", "1e3", "2.5e4"]


def test_plot_help_lists_every_kind() -> None:
    assert KIND_HELP.split(", ") == list(KIND_NAMES)


def test_make_demo_plots_every_kind_that_applies_and_reports_them(
    quick: Path, tmp_path: Path
) -> None:
    """The phbench commands of ``make demo``, run in its order on a copy of the ``quick``
    fixture (configs/quick.yaml at toy sizes, standing for the demo's sweep, whose folder
    is results/quick), all succeed: the plot draws every kind that applies to the sweep
    (its groups: controller x rho) and report.md embeds every figure (so ``plot`` comes
    before ``report``)."""
    recipe = (ROOT / "Makefile").read_text().split("\ndemo:")[1].split("\n\n")[0]
    commands = [shlex.split(line)[1:] for line in recipe.splitlines()[1:]]
    assert ["sweep", "configs/quick.yaml"] in commands
    config = load_config(ROOT / "configs" / "quick.yaml")
    assert config.output_folder("quick.yaml", ROOT / "results") == ROOT / "results" / "quick"
    folder = tmp_path / "quick"
    shutil.copytree(quick, folder, ignore=shutil.ignore_patterns("figures", "report"))
    for argv in commands:
        if argv[0] != "sweep":
            assert main([str(folder) if word == "results/quick" else word for word in argv]) == 0
    kinds = check_figures(folder / "figures")
    expected = {
        "phase",
        "potential",
        "damping",
        "distributions",
        "profiles",
        "sensitivity",
        "front",
    }
    assert set(kinds) == expected
    assert len(kinds["phase"]) == 4 and len(kinds["damping"]) == 2  # oes only
    assert [entry["png"] for entry in kinds["front"]] == ["front-rho.png"]
    front = kinds["front"][0]
    assert (front["width_in"], front["height_in"]) == (COLUMN, 2.6)
    size = (round(COLUMN * DPI), round(2.6 * DPI))
    assert png_size(folder / "figures" / "front-rho.png") == size
    report = (folder / "report" / "report.md").read_text()
    for entries in kinds.values():
        for entry in entries:
            assert f"](../figures/{entry['png']})" in report


def test_a_figure_block_embeds_the_archive_figure_and_goes_stale_with_its_data(
    learned: Path, tmp_path: Path
) -> None:
    """``phbench docs`` draws a ``figure`` block's PNG and plotted data beside the page and
    embeds the PNG; the check passes on the fresh figure, also with other pixels (it does
    not depend on the rasterizer), and fails on a missing PNG or data file and on a point
    moved by a relative 1e-6 (a relative 1e-12 is rounding, not a move)."""
    root = learned.parent
    page = tmp_path / "page.md"
    command = f"figure {learned.name} --kind data_efficiency"
    page.write_text(f"Intro.\n\n<!-- phbench {command} -->\n<!-- /phbench -->\n")
    check = ["docs", str(page), "--root", str(root), "--check"]
    write = ["docs", str(page), "--root", str(root)]
    assert main(check) == 1
    assert main(write) == 0
    png = tmp_path / "figures" / f"{learned.name}-data_efficiency.png"
    data_file = png.with_suffix(".json")
    assert f"](figures/{png.name})" in page.read_text() and png_size(png)[0] > 0
    assert main(check) == 0
    data = json.loads(data_file.read_text())
    iterations = results.load(learned)["iterations"]
    policy = iterations[iterations["phase"].isin(POLICY_PHASES)]
    success = 100 * policy.groupby("plant_trajectories")["success_rate"].mean()
    (line,) = data["axes"][0]["lines"]
    np.testing.assert_allclose(line, np.column_stack([success.index, success]), rtol=1e-12)
    pixels = matplotlib.image.imread(png)
    pixels[0, 0] = 1.0 - pixels[0, 0]
    matplotlib.image.imsave(png, pixels)
    assert main(check) == 0
    for factor, code in ((1 + 1e-12, 0), (1 + 1e-6, 1)):
        moved = json.loads(json.dumps(data))
        moved["axes"][1]["lines"][0][-1][0] *= factor  # its x: trajectories, > 0
        data_file.write_text(json.dumps(moved))
        assert main(check) == code, factor
    for path in (data_file, png):
        assert main(write) == 0 and main(check) == 0
        path.unlink()
        assert main(check) == 1
    assert main(write) == 0 and main(check) == 0


def test_the_model_error_table_is_the_final_models_error_on_its_policys_closed_loop(
    learned: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    errors = results.load(learned)["model_error"]
    final = errors[(errors["phase"] == "final") & (errors["model"] == "final")]
    expected = final.set_index("distribution")["err_mean"]
    assert main(["report", str(learned), "--out", str(tmp_path), "--model-error"]) == 0
    text = (tmp_path / "model_error.md").read_text()
    assert text in capsys.readouterr().out
    header, _, row = text.splitlines()[:3]
    cells = dict(zip(header.split("|"), row.split("|"), strict=True))
    assert cells[" err_policy mean [95 % CI] "].strip() == f"{expected['policy']:.4g}"
    assert cells[" err_step mean [95 % CI] "].strip() == f"{expected['step']:.4g}"


def test_the_report_states_success_in_the_task_s_radius_and_the_plant_s_units() -> None:
    """Per system and task: its own success radius in its coordinates' unit (rad for the
    pendulums); a plant that is not installed gets the radius in words."""
    from phbench.report.document import success_criteria

    runs = pd.DataFrame(
        {"system.name": ["torsional", "two_link", "elsewhere"], "task": ["swingup"] * 3}
    )
    text = success_criteria(Results(Path("."), {"runs": runs}, []))
    assert text == (
        "‖q_T − q*‖ below the task's success radius (elsewhere, swingup); "
        "< 0.05 rad (torsional, swingup); < 0.05 rad (two_link, swingup)"
    )
