"""POST /v1/ask with "map": true returns the last cognitive map MI drew (what `ask --map` writes),
and the web page asks for it and shows it under the answer."""

from __future__ import annotations

import base64
import io
from pathlib import Path

ROUTE_QUESTION = "Where is the nearest red chair on the way from the gym to the library?"


def test_ask_with_map_returns_the_cognitive_map_as_a_png_data_url(client):
    from PIL import Image

    reply = client.post("/v1/ask", json={"question": ROUTE_QUESTION, "map": True})
    assert reply.status_code == 200, reply.text
    url = reply.json()["cognitive_map"]
    prefix = "data:image/png;base64,"
    assert url.startswith(prefix)
    with Image.open(io.BytesIO(base64.b64decode(url[len(prefix):]))) as im:
        assert im.format == "PNG" and im.size[0] > 50 and im.size[1] > 50


def test_ask_without_map_or_without_mi_has_no_map(client):
    plain = client.post("/v1/ask", json={"question": ROUTE_QUESTION}).json()
    assert "cognitive_map" not in plain  # exactly what `ask --json` prints
    found = client.post("/v1/ask", json={"question": "Where is the red vending machine?", "map": True}).json()
    assert found["answer"] is not None and found["cognitive_map"] is None  # MI was not used


def test_ask_map_must_be_a_boolean(client):
    from serve_helpers import assert_error

    assert_error(client.post("/v1/ask", json={"question": ROUTE_QUESTION, "map": "yes please"}), 422, "invalid_request", "map")


def test_the_page_asks_for_the_map_and_has_a_place_for_it():
    static = Path(__import__("metamemory.webmap", fromlist=["x"]).__file__).parent / "static"
    assert '<img id="cognitive-map"' in (static / "index.html").read_text()
    script = (static / "app.js").read_text()
    assert "map: true" in script and "cognitive_map" in script and "cognitive-map" in script
