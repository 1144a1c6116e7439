"""Headless Chromium for the page tests and scripts/bench_html.py: the Debian package's
browser (``/usr/bin/chromium``, or ``UR5_HD_CHROMIUM``) driven by Playwright, with every
request that is not a local file blocked and recorded."""

from __future__ import annotations

import os
import shutil
from contextlib import contextmanager
from pathlib import Path

ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run"]


def chromium_path() -> str | None:
    path = os.environ.get("UR5_HD_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
    return path if Path(path).is_file() else None


def unavailable() -> str | None:
    """Why the browser tests cannot run here, or None."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "playwright is not installed (the test extra)"
    if chromium_path() is None:
        return "no Chromium (apt-get install chromium; .ci/run does)"
    return None


@contextmanager
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium_path(), args=ARGS)
        try:
            yield b
        finally:
            b.close()


def open_offline(b, path: Path, viewport=(1300, 900)):
    """A new page on ``path`` with the network off: returns (page, console messages
    [(type, text)], blocked request URLs); the page starts loading (not waited for)."""
    page = b.new_page(viewport={"width": viewport[0], "height": viewport[1]})
    messages, blocked = [], []
    page.on("console", lambda m: messages.append((m.type, m.text)))
    page.on("pageerror", lambda e: messages.append(("pageerror", str(e))))

    def route(r):
        if r.request.url.startswith("file:"):
            r.continue_()
        else:
            blocked.append(r.request.url)
            r.abort()

    page.route("**/*", route)
    page.goto(Path(path).resolve().as_uri(), wait_until="commit")
    return page, messages, blocked
