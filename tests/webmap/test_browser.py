"""The live web map in a real browser: Debian's chromium, headless, driven by Playwright (its own
browser download is never used). The page is served by a real uvicorn server on 127.0.0.1; the
test asks a question through the page and checks that the answer marker and the route are drawn
where the answer says, and that clicking a memory shows its caption.

Without /usr/bin/chromium the test is skipped, unless METAMEMORY_REQUIRE_BROWSER=1 (set by
``.ci/run``, which installs chromium) makes that a failure.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from metamemory.cli import main
from recording_fixtures import write_corridor_captions

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",  # this machine's closed network refuses Chromium's own calls
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
QUESTION = "Where is the red vending machine?"
VENDING = (10.0, 0.0)


def _need_browser() -> None:
    if not Path(CHROMIUM).exists():
        if os.environ.get("METAMEMORY_REQUIRE_BROWSER") == "1":
            pytest.fail(f"{CHROMIUM} is missing: install Debian's chromium (apt-get install chromium)")
        pytest.skip("no chromium here (apt-get install chromium to run the browser test)")
    pytest.importorskip("playwright.sync_api")


@pytest.fixture
def memory_dir(tmp_path: Path) -> Path:
    captions = write_corridor_captions(tmp_path / "captions.json")
    mem = tmp_path / "mem"
    assert main(["-q", "build", str(captions), "--memory", str(mem), "--embedder", "fake:hash-64"]) == 0
    return mem


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def _serving(memory_dir: Path) -> Iterator[str]:
    import uvicorn

    from metamemory.config import load_settings
    from metamemory.serve.assemble import service_app
    from metamemory.serve.service import MemoryService

    service = MemoryService.open(memory_dir, load_settings(embedder="fake:hash-64"))
    app = service_app(service)  # what `metamemory serve` runs: API, MCP and the page
    port = _free_port()
    config = uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning", lifespan="on")
    srv = uvicorn.Server(config)
    thread = threading.Thread(target=srv.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not srv.started:
        assert time.monotonic() < deadline, "uvicorn did not start within 30 s"
        time.sleep(0.05)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        srv.should_exit = True
        thread.join(timeout=15)
        service.close()


@pytest.fixture
def server(memory_dir: Path):
    with _serving(memory_dir) as url:
        yield url


def test_a_question_asked_through_the_page_draws_its_answer_and_route(server, tmp_path):
    _need_browser()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1100, "height": 700})
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(server + "/", timeout=20_000)
            page.wait_for_function("document.getElementById('status').textContent.startsWith('30 memories')")
            page.fill("#question", QUESTION)
            page.click("#ask")
            page.wait_for_function("document.getElementById('map').dataset.answer", timeout=20_000)
            x, y = (float(v) for v in page.eval_on_selector("#map", "c => c.dataset.answer").split(","))
            assert (x, y) == pytest.approx(VENDING)
            assert int(page.eval_on_selector("#map", "c => c.dataset.routePoints")) >= 2
            assert page.inner_text("#answer-text") == "(10.0, 0.0)"
            assert "vending machine" in page.inner_text("#evidence")
            # the marker is really drawn there: the canvas pixel at the answer is the marker's red
            rgba = page.evaluate(
                """([x, y]) => { const c = document.getElementById('map');
                   const [px, py] = window.metamemoryMap.toScreen(x, y);
                   return Array.from(c.getContext('2d').getImageData(Math.round(px), Math.round(py), 1, 1).data); }""",
                [x, y],
            )
            assert rgba[0] > 180 and rgba[1] < 60 and rgba[2] < 60, rgba
            # and the route's start square is drawn in the route's blue
            start = page.evaluate("window.metamemoryMap.state.answer.route.waypoints[0]")
            rgba = page.evaluate(
                """([x, y]) => { const c = document.getElementById('map');
                   const [px, py] = window.metamemoryMap.toScreen(x, y);
                   return Array.from(c.getContext('2d').getImageData(Math.round(px), Math.round(py), 1, 1).data); }""",
                start,
            )
            assert rgba[2] > 180 and rgba[0] < 80, rgba
            # clicking a memory shows its caption
            px, py = page.evaluate("window.metamemoryMap.toScreen(40.0, 0.0)")
            box = page.locator("#map").bounding_box()
            page.mouse.click(box["x"] + px, box["y"] + py)
            page.wait_for_function("!document.getElementById('memory').hidden")
            assert page.inner_text("#memory-caption") == "a corridor with grey walls"
            shot = os.environ.get("METAMEMORY_SCREENSHOT")
            if shot:  # how the README's screenshot is made
                page.screenshot(path=shot)
            assert errors == []
        finally:
            browser.close()


def test_a_question_that_needs_the_map_shows_the_cognitive_map(server):
    """A "nearest" question makes MI draw its cognitive map; the page shows it as an image."""
    _need_browser()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1100, "height": 700})
            page.goto(server + "/", timeout=20_000)
            page.wait_for_function("document.getElementById('status').textContent.startsWith('30 memories')")
            page.fill("#question", "I am at [0, 0]. Where is the nearest vending machine?")
            page.click("#ask")
            page.wait_for_function("!document.getElementById('cognitive-map').hidden", timeout=20_000)
            src = page.eval_on_selector("#cognitive-map", "img => img.src")
            assert src.startswith("data:image/png;base64,")
            page.wait_for_function("document.getElementById('cognitive-map').naturalWidth > 0", timeout=10_000)
            size = page.evaluate(
                "[document.getElementById('cognitive-map').naturalWidth, document.getElementById('cognitive-map').naturalHeight]"
            )
            assert size[0] > 100 and size[1] > 100  # a decoded PNG, not a placeholder
        finally:
            browser.close()


# ---- every kind of answer, at desktop and at phone width -------------------------------------

#: a question of each kind the offline planner answers over the corridor, and what the page shows
KINDS = [
    ("Where is the red vending machine?", "position", r"^\(10\.0, 0\.0\)$"),
    ("When did I last see the red vending machine?", "time", r"^seen at 1970-01-01 00:01:55 UTC \(1\.2 min before"),
    ("How long was I in the corridor?", "duration", r"^1\.5 min \(1970-01-01 00:01:38 UTC to"),
    ("Did I pass a vending machine?", "binary", r"^yes$"),
    ("What colour is the vending machine?", "text", r"^no answer: a free-text answer needs an LLM"),
    ("Where is the piano?", "not_seen", r"^not seen$"),
]
#: the map's background (the canvas' CSS background) and how many other pixels a drawn map has at
#: least: the 30 points, the axes' labels, the scale bar, the north arrow and the place names (an
#: empty canvas has 0; measured 14,700-15,800 at 1100 px wide and 6,900-7,500 at 420 px)
BACKGROUND = (251, 252, 253)
PIXEL_FLOOR = 3000


def _drawn_pixels(png: bytes) -> int:
    import io

    import numpy as np
    from PIL import Image

    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    return int((np.abs(rgb - BACKGROUND).sum(axis=2) > 30).sum())


@contextlib.contextmanager
def _page(url: str, width: int = 1100, height: int = 700) -> Iterator[Any]:
    """A chromium page on the served map, its memories loaded; page errors collected in ``page.errors``."""
    _need_browser()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": width, "height": height})
            page.errors = []
            page.on("pageerror", lambda e: page.errors.append(str(e)))
            page.goto(url + "/", timeout=20_000)
            page.wait_for_function("document.getElementById('status').textContent.startsWith('30 memories')")
            yield page
        finally:
            browser.close()


@pytest.fixture
def places_server(tmp_path: Path):
    specials = {5: "a red vending machine next to a door", 12: "A sign reads 'Library'. A corridor with grey walls.",
                13: "This is the Library reading room with a sofa.", 24: "the Gym entrance, a bench"}  # fmt: skip
    captions = write_corridor_captions(tmp_path / "captions.json", specials=specials)
    mem = tmp_path / "mem"
    assert main(["-q", "build", str(captions), "--memory", str(mem), "--embedder", "fake:hash-64"]) == 0
    with _serving(mem) as url:
        yield url


@pytest.mark.parametrize("width", [1100, 420])
def test_every_kind_of_answer_is_shown_and_the_map_reads_like_a_map(places_server, width):
    import re

    with _page(places_server, width, 800) as page:
        box = page.locator("#map").bounding_box()
        assert box["width"] >= 0.9 * width - 20 if width < 700 else box["width"] > 600, box
        assert box["height"] >= 300, box  # no 80 px strip at phone width
        assert page.evaluate("document.documentElement.scrollWidth") <= width  # nothing sticks out
        assert int(page.eval_on_selector("#map", "c => c.dataset.places")) >= 2  # Library, Gym
        assert {"Library", "Gym"} <= set(page.evaluate("window.metamemoryMap.state.places.map(p => p.name)"))
        for question, kind, shown in KINDS:
            page.fill("#question", question)
            page.click("#ask")
            page.wait_for_function(
                "([q, k]) => window.metamemoryMap.state.answer && window.metamemoryMap.state.answer.question === q"
                " && document.getElementById('map').dataset.kind === k",
                arg=[question, kind],
                timeout=20_000,
            )
            text = page.inner_text("#answer-text")
            assert re.search(shown, text), (question, text)
            drawn = _drawn_pixels(page.locator("#map").screenshot())
            assert drawn >= PIXEL_FLOOR, (question, width, drawn)
        # an empty question leaves no earlier answer standing
        page.fill("#question", "")
        page.click("#ask")
        assert page.inner_text("#answer-text").startswith("no answer: type a question first")
        assert page.errors == [], page.errors


def test_the_cognitive_map_opens_large_on_click_and_ingestion_shows(server):
    with _page(server) as page:
        page.fill("#question", "I am at [0, 0]. Where is the nearest vending machine?")
        page.click("#ask")
        page.wait_for_function("document.getElementById('cognitive-map').naturalWidth > 0", timeout=20_000)
        page.click("#cognitive-map")
        assert page.locator("#overlay").is_visible()
        large = page.locator("#overlay-image").bounding_box()
        assert large["width"] > 500 or large["height"] > 500, large  # the panel's copy is ~316 px wide
        page.click("#overlay")
        assert not page.locator("#overlay").is_visible()
        # the status line reads the fields /v1/status really sends
        line = page.evaluate("ingesting({frames: {frames_pending: 12, batches_pending: 2}, ingestion: {writing: true}})")
        assert line == " · ingesting 12 frames in 2 batches, storing posted segments"
        assert page.errors == [], page.errors
