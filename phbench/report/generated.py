"""Generated blocks of Markdown: result tables written into the docs from a results folder.

A block is a command in an HTML comment, the generated text, and an end marker:

    <!-- phbench report evidence/torsional-oes-pd --by controller,eta --compact -->
    | controller | eta | seeds | ... |
    ...
    <!-- /phbench -->

``phbench docs`` rewrites the text of every block from the command (paths relative to the
folder it runs in, the repository's root); ``phbench docs --check`` changes nothing and
fails naming each block whose text differs, which the test suite runs, so no table in the
docs can drift from the archive that made it. The commands:

- ``archive ROOT``: the state of the archive (``phbench.report.archive``);
- ``claims FILE``: the paper's claims against the archive (``phbench.report.claims``);
- ``options KIND``: the options of an experiment kind, from its model
  (``phbench.report.options``);
- ``leaderboard SUITE ARCHIVE``: the built-in baselines' leaderboard of a standard suite
  from the archive, as ``phbench leaderboard --suite SUITE --archive ARCHIVE`` prints it
  (``phbench.report.leaderboard_document``);
- ``report FOLDER [--by COLUMNS] [--compact] [--plants drawn]``: the comparison table
  (``phbench.report.tables``; ``--plants drawn``: over the drawn plants);
  for runs that evaluate no controller (a ``fit`` sweep), the table of their summary metrics
  (``phbench.report.metrics``), ``--metrics NAMES`` choosing the columns (default all);
- ``report FOLDER --compare COLUMN=A,B [--by COLUMNS]``: the paired comparison
  (``phbench.report.compare``);
- ``report FOLDER --training [--by COLUMNS]``: training-length convergence
  (``phbench.report.training``);
- ``report FOLDER --model-error [--by COLUMNS]``: the final learned models' errors
  (``phbench.report.model_error``);
- ``--resamples N --seed S``: the bootstrap (defaults 1000 and 0, as ``phbench report``);
- ``figure FOLDER --kind KIND [--by COLUMNS]``: a ``phbench plot`` figure, its PNG and the
  data it plots (JSON, which the check compares) kept in ``figures/`` beside the Markdown
  file (``phbench.report.figure_blocks``).
"""

from __future__ import annotations

import argparse
import functools
import re
import shlex
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from phbench.errors import PhbenchError
from phbench.input_files import read_text
from phbench.report.bootstrap import RESAMPLES
from phbench.report.figure_blocks import refresh

BLOCK = re.compile(r"(<!-- phbench (?P<command>.+?) -->\n)(?P<text>.*?)(<!-- /phbench -->)", re.S)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise PhbenchError(message)


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="phbench report (docs block)", add_help=False)
    parser.add_argument("folder", type=Path)
    parser.add_argument("--by", type=lambda text: [p for p in text.split(",") if p])
    parser.add_argument("--compare")
    parser.add_argument("--compact", action="store_true")
    parser.add_argument("--training", action="store_true")
    parser.add_argument("--model-error", action="store_true")
    parser.add_argument("--metrics", type=lambda text: [p for p in text.split(",") if p])
    parser.add_argument("--resamples", type=int, default=RESAMPLES)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--plants", default="run")
    return parser


def render(command: str, root: Path) -> str:
    """The Markdown that ``command`` (``report FOLDER ...``) generates, folders under ``root``."""
    from phbench.report.compare import comparison, markdown_comparison, parse_compare
    from phbench.report.data import grouping, load_results
    from phbench.report.metrics import markdown_metrics, metric_names, metrics_table
    from phbench.report.tables import comparison_table, evaluated, markdown_table
    from phbench.report.training import markdown_training, training_table

    words = shlex.split(command)
    if words[:1] == ["archive"] and len(words) == 2:
        from phbench.report.archive import archive_table, markdown_archive

        return markdown_archive(archive_table(root / words[1]))
    if words[:1] == ["claims"] and len(words) == 2:
        from phbench.report.claims import markdown_claims

        return markdown_claims(root / words[1], root)
    if words[:1] == ["options"] and len(words) == 2:
        from phbench.report.options import markdown_options

        return markdown_options(words[1])
    if words[:1] == ["leaderboard"] and len(words) == 3:
        from phbench.report.leaderboard_document import leaderboard, markdown_leaderboard
        from phbench.sweep.suite import load_suite

        archive = root / words[2]
        board = leaderboard(load_suite(root / words[1]), archive, archive, [])
        return markdown_leaderboard(board)
    if not words or words[0] != "report":
        raise PhbenchError(
            f"docs block {command!r}: known blocks are 'archive ROOT', 'claims FILE', "
            "'options KIND', 'leaderboard SUITE ARCHIVE', 'report ...', 'figure ...'"
        )
    args = _parser().parse_args(words[1:])
    results = load_results(root / args.folder).on_plants(args.plants)
    by = grouping(results, args.by)
    options = {"resamples": args.resamples, "seed": args.seed}
    if args.compare:
        spec = parse_compare(results, args.compare)
        by = by if spec.column in by else [*by, spec.column]
        return markdown_comparison(comparison(results, by, spec, **options), by, spec)
    if args.training:
        return markdown_training(training_table(results, by), by)
    if args.model_error:
        from phbench.report.model_error import markdown_model_error, model_error_table

        return markdown_model_error(model_error_table(results, by, **options), by)
    if not evaluated(results):
        names = args.metrics or metric_names(results)
        return markdown_metrics(metrics_table(results, by, **options), by, names)
    return markdown_table(comparison_table(results, by, **options), by, compact=args.compact)


@dataclass(frozen=True)
class Stale:
    """A block whose committed text differs from what its command generates."""

    path: Path
    line: int
    command: str


def regenerate(
    path: Path, root: Path, write: bool, render_text: Callable[[str, Path], str] = render
) -> list[Stale]:
    """The stale blocks of one Markdown file; rewritten in place when ``write``. The text of
    a block other than a figure is ``render_text(command, root)``."""
    text = read_text(path, "Markdown")
    stale: list[Stale] = []

    def replace(match: re.Match[str]) -> str:
        words = shlex.split(match["command"])
        figures_stale = False
        if words[:1] == ["figure"]:
            fresh, figures_stale = refresh(words[1:], root, path, write)
        else:
            fresh = render_text(match["command"], root)
        if fresh != match["text"] or figures_stale:
            line = text.count("\n", 0, match.start()) + 1
            stale.append(Stale(path, line, match["command"]))
        return match.group(1) + fresh + match.group(4)

    updated = BLOCK.sub(replace, text)
    if write and updated != text:
        path.write_text(updated)
    return stale


def regenerate_files(files: list[Path], root: Path, write: bool) -> list[Stale]:
    """The stale blocks of every file of ``files`` (rewritten in place when ``write``), in
    file order. For this call only (an archive changed afterwards is read again), each
    results folder is read once for all of them (``shared_loads``) and a command that
    several blocks share (a table in README.md and in docs/reproducing.md) rendered once:
    its text is a function of the command and the archive, so each of those blocks is
    still compared with what the archive regenerates."""
    from phbench.report.data import shared_loads

    render_once = functools.cache(render)
    with shared_loads():
        return [block for path in files for block in regenerate(path, root, write, render_once)]


def markdown_files(root: Path) -> list[Path]:
    """README.md and docs/*.md under ``root``: the files whose blocks are generated."""
    files = [root / "README.md", *sorted((root / "docs").glob("*.md"))]
    return [path for path in files if path.is_file()]
