"""What `metamemory serve` runs: the API, the MCP server at /mcp and the web map at /, one app.
The page is public, the API and MCP keep the token; the MCP session manager runs with the app."""

from __future__ import annotations

from fastapi.testclient import TestClient
from serve_helpers import TOKEN

from metamemory.serve.assemble import service_app

INITIALIZE = {
    "jsonrpc": "2.0",
    "id": 1,
    "method": "initialize",
    "params": {"protocolVersion": "2025-06-18", "capabilities": {}, "clientInfo": {"name": "t", "version": "0"}},
}
MCP_HEADERS = {"Accept": "application/json, text/event-stream", "Content-Type": "application/json"}


def test_page_is_public_while_api_and_mcp_need_the_token(service):
    # a local Host header: the MCP transport refuses others (DNS-rebinding protection)
    app = service_app(service, token=TOKEN)
    with TestClient(app, base_url="http://127.0.0.1:8765") as client:  # runs the lifespan (MCP's manager)
        page = client.get("/")
        assert page.status_code == 200 and "text/html" in page.headers["content-type"]
        assert "web/app.js" in page.text
        assert client.get("/web/app.js").status_code == 200
        assert client.get("/v1/status").status_code == 401
        assert client.post("/mcp", json=INITIALIZE, headers=MCP_HEADERS).status_code == 401
        auth = {"Authorization": f"Bearer {TOKEN}"}
        assert client.get("/v1/status", headers=auth).json()["count"] == 96
        reply = client.post("/mcp", json=INITIALIZE, headers={**MCP_HEADERS, **auth})
        assert reply.status_code == 200, reply.text
        assert '"serverInfo"' in reply.text and "metamemory" in reply.text
        foreign = client.post("/mcp", json=INITIALIZE, headers={**MCP_HEADERS, **auth, "Host": "evil.example"})
        assert foreign.status_code == 421


def test_without_mcp_and_web_only_the_api_is_served(service):
    with TestClient(service_app(service, mcp=False, web=False), base_url="http://127.0.0.1:8765") as client:
        assert client.get("/").status_code == 404
        assert client.post("/mcp", json=INITIALIZE, headers=MCP_HEADERS).status_code == 404
        assert client.get("/v1/status").status_code == 200
