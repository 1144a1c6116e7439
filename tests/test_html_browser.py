"""report.html in a real browser (headless Chromium, network off): it loads without console
errors, every plot draws, and moving the replay's slider moves the arm and the plots' time
cursor. Skipped, with the reason, where Playwright or Chromium is missing -- except in CI
(CI=true), where .ci/run installs the browser and a skip would hide a failure."""

from __future__ import annotations

import io
import os

import numpy as np
import pytest

import browser
from make_fake_run import write_fake_run
from ur5_hd.outputs.html import write_html

WHY = browser.unavailable()
if WHY and os.environ.get("CI") == "true":
    raise RuntimeError(f"CI must run the browser tests: {WHY}")
pytestmark = pytest.mark.skipif(WHY is not None, reason=WHY or "")

LOAD_TIMEOUT_MS = 180_000        # software WebGL on a shared machine is slow


@pytest.fixture(scope="module")
def chromium():
    """One browser for the module (Playwright's sync API runs one at a time per thread)."""
    with browser.browser() as b:
        yield b


@pytest.fixture(scope="module")
def loaded(tmp_path_factory, chromium):
    run_dir = write_fake_run(tmp_path_factory.mktemp("browser") / "run", 2.0)
    path = write_html(run_dir)
    page, messages, blocked = browser.open_offline(chromium, path)
    page.wait_for_function("window.ur5Report && window.ur5Report.done",
                           timeout=LOAD_TIMEOUT_MS)
    yield page, messages, blocked


def _png(data: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB")).astype(int)


def test_loads_offline_without_errors(loaded):
    page, messages, blocked = loaded
    assert blocked == []
    errors = [m for m in messages if m[0] in ("error", "pageerror")]
    assert errors == []
    assert page.evaluate("window.ur5Report.errors") == []
    urls = page.evaluate("""[...document.querySelectorAll('[src],[href]')]
                             .map(e => e.getAttribute('src') || e.getAttribute('href'))""")
    assert [u for u in urls if "://" in u] == []


def test_every_plot_draws(loaded):
    page, _, _ = loaded
    status = page.evaluate("window.ur5Report")
    ids = page.evaluate("[...document.querySelectorAll('.plot')].map(d => d.id)")
    assert status["drawn"] == status["total"] == len(ids) >= 8
    assert status["replayDrawn"]
    replay = _png(page.locator("#replay").screenshot())
    assert replay.std() > 5, "the replay looks blank"
    for pid in ids:
        kind = page.evaluate(f"""(() => {{ const d = document.getElementById('{pid}');
            return {{plotly: d.classList.contains('js-plotly-plot'),
                     traces: (d._fullData || []).filter(t => t.visible === true).length,
                     lines: d.querySelectorAll('path.js-line').length}}; }})()""")
        assert kind["plotly"] and kind["traces"] > 0, pid
        assert kind["lines"] > 0, pid
        img = _png(page.locator(f"#{pid}").screenshot())
        assert img.std() > 5, f"{pid} looks blank"


def test_slider_moves_the_arm_and_the_time_cursor(loaded):
    page, _, _ = loaded
    replay = page.locator("#replay")
    page.evaluate("document.getElementById('replay').scrollIntoView()")
    last = int(page.get_attribute("#replay-slider", "max"))
    assert last >= 10

    def show(k):
        page.fill("#replay-slider", str(k))
        page.dispatch_event("#replay-slider", "input")
        page.wait_for_function(f"window.ur5Report.shown === {k}", timeout=60_000)
        page.wait_for_timeout(300)
        return _png(replay.screenshot())

    a, b = show(0), show(last)
    changed = np.abs(a - b).sum(axis=2) > 30
    assert changed.sum() > 200, "the arm did not move"
    # where the pictures differ is where the arm is in either: the pixels that change when
    # its mesh is hidden
    page.evaluate("window.ur5Replay.view.hideArm = true; window.ur5Replay.redraw()")
    page.wait_for_timeout(300)
    empty = _png(replay.screenshot())
    page.evaluate("window.ur5Replay.view.hideArm = false; window.ur5Replay.redraw()")
    arm = (np.abs(a - empty).sum(axis=2) > 30) | (np.abs(b - empty).sum(axis=2) > 30)
    assert arm.sum() > 200
    from scipy.ndimage import binary_dilation

    near = binary_dilation(arm, iterations=2)
    assert (changed & ~near).sum() <= 0.01 * changed.sum()
    t_last = page.evaluate("window.ur5Report.frameTime")
    cursors = page.evaluate("""(() => { const d = document.getElementById('plot-joint-errors');
        return d.layout.shapes.filter(s => s.type === 'line').map(s => s.x0); })()""")
    assert cursors and all(abs(x - t_last) < 1e-6 for x in cursors)
    assert abs(t_last - 2.0) < 1e-3


def test_sweep_page_draws_offline(tmp_path, chromium):
    from test_html import _sweep_rows
    from ur5_hd.sweep import html as sweep_html

    rows, runs = _sweep_rows()
    path = sweep_html.write(tmp_path, rows, ["control.feedforward", "stiffness"],
                            ["control.feedforward"], runs, "demo")
    page, messages, blocked = browser.open_offline(chromium, path)
    page.wait_for_function("window.ur5Report && window.ur5Report.done",
                           timeout=LOAD_TIMEOUT_MS)
    assert blocked == [] and [m for m in messages if m[0] in ("error", "pageerror")] == []
    status = page.evaluate("window.ur5Report")
    assert status["drawn"] == status["total"] == 7 and status["errors"] == []
    points = page.evaluate("""document.querySelectorAll(
        '#plot-metric-ss_pos_max_mm .scatterlayer .point').length""")
    assert points == 2 * 8              # every run in both panels, the failed one as a cross
