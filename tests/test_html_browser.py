"""The HTML results page in a real browser: headless Chromium through Playwright.

The page of ``phbench report FOLDER --compare ... --html DIR`` loads with no console error,
no page error and no request outside itself; the text of its table cells, as the browser
renders them, holds every cell of the Markdown tables; a group's drill-down opens on a click
without any script; and a full-page screenshot is a PNG of the viewport's width, also
through the documented command ``python -m phbench.report.screenshot`` with a palette.

The system's Chromium (``chromium`` on the PATH, installed by ``make setup``) is required:
without it the test fails and says how to install it.
"""

from __future__ import annotations

import struct
from pathlib import Path

import leaderboard_boards
import pytest
from cli_runner import run_cli
from html_stores import compared_store, markdown_cells

from phbench.errors import PhbenchError
from phbench.report.leaderboard_document import markdown_leaderboard
from phbench.report.leaderboard_page import write_leaderboard_html
from phbench.report.screenshot import WIDTH, chromium, main, opened

pytestmark = pytest.mark.long  # a browser process per test

#: the text of every cell of every table, as the browser has it: tables -> rows -> cells
CELLS = """tables => tables.map(table => Array.from(table.rows,
    row => Array.from(row.cells, cell => cell.textContent.trim())))"""


def require_browser() -> None:
    """Fail (not skip) when there is no Chromium or no Playwright, saying how to get them."""
    try:
        chromium()
        import playwright.sync_api  # noqa: F401
    except (PhbenchError, ImportError) as error:
        missing = str(error)
    else:
        return
    pytest.fail(f"the browser test needs Chromium and Playwright: {missing}", pytrace=False)


def write_report(root: Path) -> tuple[Path, Path]:
    """(the report's --out folder, its page) of a report with --compare on a small store."""
    store = compared_store(root / "store")
    out, html = root / "report", root / "page"
    args = ("--compare", "controller=oes,pd_plus", "--out", str(out), "--html", str(html))
    done = run_cli("report", str(store), *args)
    assert done.returncode == 0, done.stderr
    return out, html / "index.html"


def png_size(path: Path) -> tuple[int, int]:
    """(width, height) in pixels from a PNG's IHDR chunk."""
    header = path.read_bytes()[:24]
    assert header[:8] == b"\x89PNG\r\n\x1a\n" and header[12:16] == b"IHDR"
    return struct.unpack(">II", header[16:24])


def test_the_page_renders_its_tables_without_errors_in_chromium(tmp_path: Path) -> None:
    require_browser()
    out, html = write_report(tmp_path)
    shot = tmp_path / "page.png"
    with opened(html) as (page, problems):
        tables = page.eval_on_selector_all("table", CELLS)
        group = page.locator("details").first
        cell = group.locator("td").first
        assert not cell.is_visible()  # a drill-down starts closed ...
        group.locator("summary").click()
        assert cell.is_visible()  # ... and opens on a click, no script needed
        page.screenshot(path=str(shot), full_page=True)
    assert problems == []
    for index, name in enumerate(("table.md", "compare.md")):
        expected = markdown_cells((out / name).read_text())
        assert tables[index] == [[text.replace("**", "") for text in row] for row in expected]
    assert shot.stat().st_size > 10_000
    width, height = png_size(shot)
    assert width == WIDTH and height > 800  # the full page, longer than the viewport
    reduced = tmp_path / "reduced.png"  # the documented command, with a palette
    assert main([str(html), str(reduced), "--colors", "64"]) == 0
    assert png_size(reduced)[0] == WIDTH  # (shorter: its drill-downs closed)
    assert reduced.read_bytes()[25] == 3  # IHDR colour type 3: a palette


def test_the_browser_check_sees_script_errors_and_outside_requests(tmp_path: Path) -> None:
    require_browser()
    html = tmp_path / "bad.html"
    html.write_text(
        '<!DOCTYPE html><html><body><img src="https://example.invalid/x.png">'
        '<script>console.error("logged"); undefinedFunction();</script></body></html>',
        encoding="utf-8",
    )
    with opened(html) as (page, problems):
        page.wait_for_load_state("load")
    assert any("logged" in problem for problem in problems)
    assert any(problem.startswith("page error:") for problem in problems)
    assert "request outside the page: https://example.invalid/x.png" in problems


def test_the_leaderboard_page_renders_the_markdown_tables_without_errors(tmp_path: Path) -> None:
    """The leaderboard's page of made-up runs: no console or page error, no outside
    request, and its first tables as the browser renders them are the Markdown's."""
    require_browser()
    board = leaderboard_boards.board()
    text = markdown_leaderboard(board)
    html = write_leaderboard_html(board, tmp_path / "page")
    with opened(html) as (page, problems):
        tables = page.eval_on_selector_all("table", CELLS)
    assert problems == []
    headings = ("### Across tasks", "### Probability of improvement", "### Performance profile")
    for index, heading in enumerate(headings):
        assert tables[index] == markdown_cells(text.split(heading)[1])
