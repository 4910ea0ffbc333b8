"""A page on another origin, opened in a real browser (Debian's chromium, headless), tries to write
into a memory served on loopback with the requests a browser sends without asking (a text/plain
POST, a form's multipart POST) and with a JSON POST that needs a preflight: none is stored. The
memory's own page keeps working (``test_browser.py``). Skipped without chromium, as there."""

from __future__ import annotations

import json
import threading
import urllib.request
from functools import partial
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pytest
from test_browser import CHROMIUM, CHROMIUM_ARGS, _need_browser, memory_dir, server  # noqa: F401

pytestmark = pytest.mark.slow

EVIL = """<!doctype html><title>loading</title><script>
const target = "TARGET/v1/segments";
const entry = JSON.stringify([{caption: "a planted memory", time: 1700000000, position: [1, 2]}]);
const form = new FormData();
form.append("poses", JSON.stringify([{time: 1700000000, position: [0, 0]}]));
form.append("1700000000.png", new Blob(["x"], {type: "image/png"}), "1700000000.png");
Promise.allSettled([
  fetch(target, {method: "POST", mode: "no-cors", headers: {"content-type": "text/plain"}, body: entry}),
  fetch(target, {method: "POST", mode: "no-cors", body: form}),
  fetch(target, {method: "POST", headers: {"content-type": "application/json"}, body: entry}),
]).then(r => { document.title = "done " + r.map(x => x.status).join(","); });
</script>"""


def _count(base: str) -> int:
    with urllib.request.urlopen(base + "/v1/status", timeout=10) as reply:
        return int(json.load(reply)["count"])


def test_a_page_on_another_origin_cannot_write_and_a_rebound_name_reaches_nothing(server, tmp_path: Path) -> None:  # noqa: F811
    """Also DNS rebinding: a name of the attacker's that now resolves to 127.0.0.1 (here by
    Chromium's resolver rules) makes the page same-origin with the server; only Host tells."""
    _need_browser()
    from playwright.sync_api import sync_playwright

    site = tmp_path / "evil"
    site.mkdir()
    (site / "index.html").write_text(EVIL.replace("TARGET", server))
    evil = ThreadingHTTPServer(("127.0.0.1", 0), partial(SimpleHTTPRequestHandler, directory=str(site)))
    threading.Thread(target=evil.serve_forever, daemon=True).start()
    before = _count(server)
    try:
        with sync_playwright() as p:
            args = [*CHROMIUM_ARGS, "--host-resolver-rules=MAP rebind.test 127.0.0.1"]
            browser = p.chromium.launch(executable_path=CHROMIUM, args=args)
            try:
                page = browser.new_page()
                page.goto(f"http://localhost:{evil.server_address[1]}/index.html", timeout=20_000)
                page.wait_for_function("document.title.startsWith('done')", timeout=20_000)
                title = page.title()
                rebound = page.goto(f"http://rebind.test:{server.rsplit(':', 1)[1]}/v1/status", timeout=20_000)
                assert rebound is not None and rebound.status == 421
                assert "memories" not in page.content() and "--allowed-host" in page.content()
                own = page.goto(f"{server}/v1/status", timeout=20_000)
                assert own is not None and own.status == 200
            finally:
                browser.close()
    finally:
        evil.shutdown()
        evil.server_close()
    assert title.startswith("done"), title
    assert _count(server) == before, "a page on another origin wrote into the memory"
