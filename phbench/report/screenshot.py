"""A page opened in headless Chromium: ``python -m phbench.report.screenshot PAGE PNG``.

Writes a full-page PNG screenshot of the HTML file ``PAGE`` (viewport ``--width`` pixels
wide, 1280 by default; with ``--colors N`` reduced to a palette of N colours, a file a
third the size for a page of text and plots) and prints ``wrote PNG``. It runs the
system's Chromium (the ``chromium`` command on the PATH) through Playwright (the
``playwright`` package, in the ``dev`` extra; its own browser downloads are not needed).
While the page loads, every console error, uncaught page error and request for anything
but the file itself or a ``data:`` URI is collected: the command lists them and exits 1,
so a page that is not self-contained or whose script fails does not pass unnoticed. The
browser test of the results page (tests/test_html_browser.py) opens pages through
``opened``.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from phbench.errors import PhbenchError

WIDTH = 1280
HEIGHT = 800
CHROMIUM = "chromium"
INSTALL = (
    "install Chromium (Debian: apt-get install -y --no-install-recommends chromium; `make "
    "setup` does it) and Playwright (pip install playwright, in the dev extra)"
)
LOCAL_SCHEMES = ("file:", "data:")


def chromium() -> str:
    """The path of the system's Chromium; an error saying how to install it if none."""
    path = shutil.which(CHROMIUM)
    if path is None:
        raise PhbenchError(f"no {CHROMIUM} on the PATH: {INSTALL}")
    return path


def _sync_playwright() -> Any:
    """Playwright's ``sync_playwright``; an error saying how to install it if missing."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        raise PhbenchError(f"the playwright package is not installed: {INSTALL}") from None
    return sync_playwright


def _watch(page: Any, problems: list[str]) -> None:
    """Collect into ``problems`` the page's console errors, uncaught errors and requests
    for anything outside itself (those are aborted)."""

    def on_console(message: Any) -> None:
        if message.type == "error":
            problems.append(f"console error: {message.text}")

    def on_request(route: Any) -> None:
        url = route.request.url
        if url.startswith(LOCAL_SCHEMES):
            route.continue_()
            return
        problems.append(f"request outside the page: {url}")
        route.abort()

    page.on("console", on_console)
    page.on("pageerror", lambda error: problems.append(f"page error: {error}"))
    page.route("**/*", on_request)


@contextmanager
def opened(html: Path, width: int = WIDTH) -> Iterator[tuple[Any, list[str]]]:
    """(the Playwright page of ``html`` loaded in headless Chromium at a viewport ``width``
    pixels wide, the list of its problems: console errors, page errors, outside requests;
    it grows while the page is in use). The browser closes when the block ends."""
    if not html.is_file():
        raise PhbenchError(f"{html}: no such page")
    executable = chromium()
    with _sync_playwright()() as playwright:
        browser = playwright.chromium.launch(executable_path=executable)
        try:
            page = browser.new_page(viewport={"width": width, "height": HEIGHT})
            problems: list[str] = []
            _watch(page, problems)
            page.goto(html.resolve().as_uri(), wait_until="load")
            yield page, problems
        finally:
            browser.close()


def screenshot(html: Path, png: Path, width: int = WIDTH) -> list[str]:
    """Save a full-page PNG of ``html`` to ``png``; the page's problems (see ``opened``)."""
    with opened(html, width) as (page, problems):
        png.parent.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(png), full_page=True)
    return problems


def reduce_colors(png: Path, colors: int) -> None:
    """Rewrite ``png`` with a palette of ``colors`` colours (median cut, no dithering)."""
    from PIL import Image

    with Image.open(png) as image:
        reduced = image.convert("RGB").quantize(
            colors=colors, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE
        )
    reduced.save(png, optimize=True)


def main(argv: Sequence[str] | None = None) -> int:
    """The command (see the module): 0 written, 1 the page has problems, 2 a user error."""
    parser = argparse.ArgumentParser(
        prog="python -m phbench.report.screenshot",
        description="a full-page PNG screenshot of an HTML page in headless Chromium",
    )
    parser.add_argument("page", type=Path, help="the HTML file")
    parser.add_argument("png", type=Path, help="the PNG file to write")
    parser.add_argument("--width", type=int, default=WIDTH, help=f"viewport width (px, {WIDTH})")
    parser.add_argument(
        "--colors", type=int, metavar="N", help="reduce to a palette of N colours (2 to 256)"
    )
    args = parser.parse_args(argv)
    try:
        if args.width < 1:
            raise PhbenchError(f"--width must be >= 1, got {args.width}")
        if args.colors is not None and not 2 <= args.colors <= 256:
            raise PhbenchError(f"--colors must be 2 to 256, got {args.colors}")
        problems = screenshot(args.page, args.png, args.width)
        if args.colors is not None:
            reduce_colors(args.png, args.colors)
    except PhbenchError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    for problem in problems:
        print(f"{args.page}: {problem}", file=sys.stderr)
    print(f"wrote {args.png}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
