"""The HTTP API: each endpoint's happy path, its 4xx cases in the one error shape, the token, the
body limit, CORS, path traversal, JSON 500s and secrets."""

from __future__ import annotations

import json
import logging

import pytest
from serve_helpers import SECRET, TOKEN, assert_error, entry, make_client

AUTH = {"Authorization": f"Bearer {TOKEN}"}


# ---- happy paths ----------------------------------------------------------------------------


def test_ask_replies_with_the_services_json(client, service):
    reply = client.post("/v1/ask", json={"question": "Where is the red vending machine?", "at": [0, 0]})
    assert reply.status_code == 200, reply.text
    body = reply.json()
    assert body["answer"] == {"x": 10.0, "y": 0.0}
    assert list(body) == [
        "question", "kind", "answer", "seen_from", "localization", "sighting", "reason", "not_seen", "reasoning", "evidence",
        "route", "trace",
    ]
    assert body["evidence"][0]["id"] == "main-000005"
    assert body["route"]["start"] == {"x": 0.0, "y": 0.0, "source": "at"}


def test_a_thing_never_seen_is_answered_not_seen_not_an_error(client):
    reply = client.post("/v1/ask", json={"question": "Where is the harp?"})
    assert reply.status_code == 200, reply.text
    body = reply.json()
    assert body["answer"] is None and body["not_seen"] is True and body["reason"] == "not seen"
    assert body["reasoning"].startswith("I saw no harp")


def test_route_memories_status_and_healthz(client):
    route = client.get("/v1/route", params={"from": "0,0", "to": "100,50"})
    assert route.status_code == 200 and set(route.json()) == {"waypoints", "length"}
    listing = client.get("/v1/memories", params={"box": "0,-1,20,1", "limit": 3, "offset": 1})
    assert listing.status_code == 200
    assert listing.json()["total"] == 11 and [m["x"] for m in listing.json()["items"]] == [2.0, 4.0, 6.0]
    text = client.get("/v1/memories", params={"q": "refrigerator"}).json()
    assert text["total"] == 2 and all("refrigerator" in m["caption"] for m in text["items"])
    one = client.get("/v1/memories/main-000005")
    assert one.status_code == 200 and one.json()["caption"].startswith("a red vending machine")
    status = client.get("/v1/status").json()
    assert status["count"] == 96 and status["embedder"]["name"] == "fake:hash-64"
    assert status["extent"] == {"x_min": 0.0, "y_min": -40.0, "x_max": 100.0, "y_max": 50.0}
    assert client.get("/healthz").json() == {"status": "ok"}


def test_segments_are_stored_once_as_a_list_or_an_object(client):
    first = client.post("/v1/segments", json=[entry(1), entry(2)])
    assert first.status_code == 200, first.text
    assert len(first.json()["added"]) == 2 and first.json()["count"] == 98
    again = client.post("/v1/segments", json={"segments": [entry(1), entry(2), entry(3)]})
    assert len(again.json()["added"]) == 1 and sorted(again.json()["already_stored"]) == sorted(
        first.json()["added"]
    )
    listed = client.get("/v1/memories", params={"q": "numbered"}).json()
    assert listed["total"] == 3


def test_image_is_served_as_jpeg(client, service):
    from dataclasses import replace

    from PIL import Image

    root = service.opened.root
    (root / "images").mkdir(exist_ok=True)
    Image.new("RGB", (8, 8), (200, 10, 10)).save(root / "images" / "tile-1.jpg", "JPEG")
    store = service.opened.store
    store.add([replace(store.get(["main-000005"])[0], id="tile-1", image_path="images/tile-1.jpg")])
    got = client.get("/v1/memories/tile-1")
    assert got.json()["image"] == "/v1/memories/tile-1/image"
    image = client.get(got.json()["image"])
    assert image.status_code == 200 and image.headers["content-type"] == "image/jpeg"
    assert image.content[:2] == b"\xff\xd8"
    assert_error(client.get("/v1/memories/main-000005/image"), 404, "no_image")


def test_openapi_documents_v1_and_leaves_root_and_mcp_free(client):
    doc = client.get("/openapi.json").json()
    paths = set(doc["paths"])
    assert {
        "/v1/ask",
        "/v1/route",
        "/v1/memories",
        "/v1/memories/{memory_id}",
        "/v1/memories/{memory_id}/image",
        "/v1/segments",
        "/v1/status",
        "/healthz",
    } <= paths
    assert "/" not in paths and not any(p.startswith("/mcp") for p in paths)


# ---- bad requests: 4xx JSON naming the field ---------------------------------------------------


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({}, "question"),
        ({"question": ""}, "question"),
        ({"question": "x" * 2001}, "question"),
        ({"question": 42}, "question"),
        ({"question": "Where?", "at": [1]}, "at"),
        ({"question": "Where?", "at": ["a", "b"]}, "at[0]"),
        ({"question": "Where?", "at": [1, 2, 3, 4]}, "at"),
        ({"question": "Where?", "planner": "llm"}, "planner"),
        ({"question": "Where?", "at": [1e9, 0]}, "at"),
        (["Where?"], "body"),
    ],
)
def test_ask_bad_bodies(client, body, field):
    assert_error(client.post("/v1/ask", json=body), 422, "invalid_request", field)


def test_ask_non_json_and_nan(client):
    assert_error(
        client.post("/v1/ask", content=b"{not json", headers={"content-type": "application/json"}),
        400,
        "invalid_json",
    )
    nan = b'{"question": "Where?", "at": [NaN, 1]}'
    assert_error(
        client.post("/v1/ask", content=nan, headers={"content-type": "application/json"}), 422, field="at[0]"
    )


@pytest.mark.parametrize(
    ("params", "field"),
    [
        ({"from": "0,0"}, "to"),
        ({"to": "0,0"}, "from"),
        ({"from": "a,b", "to": "1,1"}, "from"),
        ({"from": "0,0", "to": "1"}, "to"),
        ({"from": "0,0", "to": "inf,1"}, "to"),
        ({"from": "1e308,0", "to": "0,0"}, "from"),
    ],
)
def test_route_bad_points(client, params, field):
    assert_error(client.get("/v1/route", params=params), 422, "invalid_request", field)


def test_route_without_a_path_is_404(client):
    client.post(
        "/v1/segments",
        json=[entry(i, "an island hut", position=[900.0 + i, 900.0], recording="isle") for i in range(2)],
    )
    assert_error(client.get("/v1/route", params={"from": "0,0", "to": "900,900"}), 404, "no_route")


@pytest.mark.parametrize(
    ("params", "field"),
    [
        ({"limit": 0}, "limit"),
        ({"limit": 501}, "limit"),
        ({"offset": -1}, "offset"),
        ({"box": "1,2,3"}, "box"),
        ({"box": "5,0,1,1"}, "box"),
        ({"time_min": "soon"}, "time_min"),
        ({"time_min": 10, "time_max": 5}, "time_min"),
        ({"q": "x" * 501}, "q"),
        ({"q": "vending\x00machine"}, "q"),
    ],
)
def test_memories_bad_filters(client, params, field):
    assert_error(client.get("/v1/memories", params=params), 422, "invalid_request", field)


def test_unknown_memory_is_404(client):
    assert_error(client.get("/v1/memories/main-999999"), 404, "unknown_memory", "id")


@pytest.mark.parametrize(
    "path",
    [
        "/v1/memories/..%2F..%2Fetc%2Fpasswd/image",
        "/v1/memories/%2Fetc%2Fpasswd/image",
        "/v1/memories/..%5C..%5Cetc%5Cpasswd/image",
        "/v1/memories/%2E%2E/image",
        "/v1/memories/.hidden/image",
        "/v1/memories/..",
        "/v1/memories/a%00b/image",
    ],
)
def test_path_traversal_in_image_ids_is_refused(client, path):
    reply = client.get(path)
    assert 400 <= reply.status_code < 500, (path, reply.status_code)
    assert reply.headers["content-type"].startswith("application/json")
    assert "root:" not in reply.text  # never the file


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ([], "segments"),
        ({"items": []}, "segments"),
        ({"segments": "nope"}, "segments"),
        ([{"caption": "x", "time": 1}], "segments[0]"),
        ([entry(0), {"caption": "", "time": 1, "position": [0, 0]}], "segments[1]"),
        ([entry(0, extra_field=1)], "segments[0].extra_field"),
        ([entry(0, recording="")], "segments[0].recording"),
        ("just text", "body"),
    ],
)
def test_segments_bad_bodies_store_nothing(client, body, field):
    assert_error(client.post("/v1/segments", json=body), 422, "invalid_request", field)
    assert client.get("/v1/status").json()["count"] == 96


def test_unknown_routes_and_methods_are_json(client):
    assert_error(client.get("/v1/nothing"), 404, "not_found")
    assert_error(client.delete("/v1/status"), 405, "method_not_allowed")


def test_body_over_the_limit_is_413(service):
    with make_client(service, max_body_bytes=2000) as small:
        big = [entry(i) for i in range(100)]
        assert_error(small.post("/v1/segments", json=big), 413, "body_too_large")

        def chunks():  # no Content-Length: counted while it streams in
            yield json.dumps(big).encode()

        assert_error(
            small.post("/v1/segments", content=chunks(), headers={"content-type": "application/json"}), 413
        )
        assert small.post("/v1/segments", json=big[:2]).status_code == 200


# ---- failures on our side: JSON, logged, secret-free -------------------------------------------


def test_an_unexpected_error_is_a_json_500_logged_without_secrets(client, service, monkeypatch, caplog):
    from metamemory.redact import forget_secrets, register_secret

    register_secret(SECRET)

    def boom() -> dict:
        raise RuntimeError(f"internal failure with {SECRET}")

    monkeypatch.setattr(service, "status", boom)
    try:
        with caplog.at_level(logging.ERROR, logger="metamemory.serve"):
            reply = client.get("/v1/status")
        body = assert_error(reply, 500, "internal_error")
        assert SECRET not in reply.text and "internal failure" not in body["detail"]
        assert "internal failure with ***" in caplog.text and SECRET not in caplog.text
        assert client.get("/healthz").status_code == 200  # the server goes on
    finally:
        forget_secrets()


def test_a_failed_ask_is_502_with_the_answer_shaped_result_and_no_secret(client, monkeypatch):
    import metamemory.agent.ask
    from metamemory.errors import EndpointUnreachableError
    from metamemory.redact import forget_secrets, register_secret

    register_secret(SECRET)

    def fails(*args, **kwargs):
        raise EndpointUnreachableError(f"the endpoint echoed Authorization: Bearer {SECRET}")

    monkeypatch.setattr(metamemory.agent.ask, "answer_question", fails)
    try:
        reply = client.post("/v1/ask", json={"question": "Where is the gym?"})
        body = assert_error(reply, 502, "ask_failed")
        assert body["result"]["answer"] is None and body["result"]["reason"].startswith("the endpoint echoed")
        assert SECRET not in reply.text
    finally:
        forget_secrets()


def test_settings_and_keys_never_reach_a_reply(client):
    from metamemory.config import load_settings
    from metamemory.redact import forget_secrets

    load_settings(api_key=SECRET, base_url="http://user:pw@llm.example/v1")  # registers the key
    try:
        for reply in (
            client.get("/v1/status"),
            client.post("/v1/ask", json={"question": f"Where is {SECRET}?"}),
            client.get("/v1/memories", params={"q": SECRET}),
        ):
            assert SECRET not in reply.text and "user:pw" not in reply.text
    finally:
        forget_secrets()


# ---- the token, CORS and the mount hook --------------------------------------------------------


def test_token_guards_every_v1_route_but_not_healthz(token_client):
    for method, path in (
        ("get", "/v1/status"),
        ("get", "/v1/memories"),
        ("post", "/v1/ask"),
        ("post", "/v1/segments"),
    ):
        reply = getattr(token_client, method)(path)
        assert_error(reply, 401, "unauthorized")
        assert reply.headers["www-authenticate"].startswith("Bearer")
    assert_error(
        token_client.get("/v1/status", headers={"Authorization": "Bearer wrong-token-0123456789"}), 401
    )
    assert_error(token_client.get("/v1/status", headers={"Authorization": f"Basic {TOKEN}"}), 401)
    assert_error(token_client.get("/v1/status", headers={"Authorization": f"Bearer {TOKEN}x"}), 401)
    assert token_client.get("/v1/status", headers=AUTH).status_code == 200
    ok = token_client.post("/v1/ask", json={"question": "Where is the gym?"}, headers=AUTH)
    assert ok.status_code == 200 and ok.json()["answer"] == {"x": 0.0, "y": 0.0}
    assert token_client.get("/healthz").status_code == 200
    # unauthenticated bodies are not even parsed: the token comes first
    assert_error(token_client.post("/v1/ask", content=b"{bad"), 401)


def test_mounted_apps_are_behind_the_token_unless_public(service):
    from starlette.responses import PlainTextResponse

    from metamemory.serve.app import MCP_PATH, WEB_PATH, mount

    async def mcp(scope, receive, send):
        await PlainTextResponse("mcp")(scope, receive, send)

    async def page(scope, receive, send):
        await PlainTextResponse("page")(scope, receive, send)

    with make_client(service, token=TOKEN) as c:
        mount(c.app, MCP_PATH, mcp)
        mount(c.app, WEB_PATH, page, public=True)
        assert_error(c.get("/mcp/"), 401)
        assert c.get("/mcp/", headers=AUTH).text == "mcp"
        assert c.get("/").text == "page" and c.get("/app.js").text == "page"
        assert_error(c.get("/v1/status"), 401)  # a public page at / does not open the API
        assert c.get("/v1/status", headers=AUTH).status_code == 200


def test_cors_is_off_unless_an_origin_is_given(client, service):
    origin = {"Origin": "http://localhost:3000"}
    assert "access-control-allow-origin" not in client.get("/v1/status", headers=origin).headers
    with make_client(service, cors_origins=["http://localhost:3000"], token=TOKEN) as c:
        assert (
            c.get("/v1/status", headers={**origin, **AUTH}).headers["access-control-allow-origin"]
            == origin["Origin"]
        )
        preflight = c.options(
            "/v1/ask",
            headers={
                **origin,
                "Access-Control-Request-Method": "POST",
                "Access-Control-Request-Headers": "authorization",
            },
        )
        assert preflight.status_code == 200
        other = c.get("/v1/status", headers={"Origin": "http://evil.example", **AUTH})
        assert "access-control-allow-origin" not in other.headers
