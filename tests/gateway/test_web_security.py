"""The web page and the gateway's HTTP surface under attack: stored XSS, framing, sniffing, DNS rebinding,
tokens in logged URLs. A real gateway (uvicorn on loopback) and real Chromium."""

from __future__ import annotations

import json
import re
from pathlib import Path

import httpx
import pytest

from pinswarm.cli import serve_cmd

from .conftest import ADMIN, ALLOWED_HOST, CHROMIUM, WAIT_SCALE

STATIC = Path(__file__).resolve().parents[2] / "services" / "pinswarm" / "gateway" / "static"
PAYLOADS = [
    '<img src=x onerror="window.__xss=1">',
    "<script>window.__xss=2</script>",
    '"><svg onload="window.__xss=3">',
]
needs_chromium = pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian's chromium is not installed")


def csp_directives(header: str) -> dict[str, list[str]]:
    out = {}
    for part in header.split(";"):
        words = part.split()
        if words:
            out[words[0]] = words[1:]
    return out


def assert_hardened(r: httpx.Response) -> None:
    h = r.headers
    csp = csp_directives(h["content-security-policy"])
    assert csp["script-src"] == ["'self'"], csp
    assert csp["frame-ancestors"] == ["'none'"] and csp["object-src"] == ["'none'"], csp
    assert h["x-content-type-options"] == "nosniff"
    assert h["x-frame-options"] == "DENY"
    assert h["referrer-policy"] == "no-referrer"


# ----------------------------------------------------------------------------- headers
def test_every_answer_carries_the_security_headers(gateway, mission):
    for path in (
        "/",
        "/static/app.js",
        "/static/style.css",
        "/api/v1/missions",
        "/api/v1/missions/nope",
        "/healthz",
        "/openapi.json",
        "/no-such-page",
    ):
        r = httpx.get(gateway.url + path)
        assert_hardened(r)
        if path == "/":
            style = csp_directives(r.headers["content-security-policy"])["style-src"]
            assert style == ["'self'"]  # the page has no inline style either
    with httpx.stream("GET", f"{gateway.url}/api/v1/missions/main/stream", params={"limit": 1}) as r:
        assert r.status_code == 200
        assert_hardened(r)
    # The docs pages: still only the gateway's own scripts.
    r = httpx.get(gateway.url + "/docs")
    assert_hardened(r)
    assert "'unsafe-inline'" not in csp_directives(r.headers["content-security-policy"])["script-src"]


def test_the_page_has_no_inline_code_and_never_parses_data_as_html():
    html = (STATIC / "index.html").read_text()
    assert not re.search(r"<script(?![^>]*\bsrc=)[^>]*>", html), "inline <script>"
    assert not re.search(r"<style", html) and not re.search(r"\sstyle=", html), "inline style"
    assert not re.search(r"\son[a-z]+=", html), "inline event handler"
    for js in STATIC.glob("*.js"):
        text = js.read_text()
        for sink in (
            "innerHTML",
            "outerHTML",
            "insertAdjacentHTML",
            "document.write",
            "eval(",
            "new Function",
        ):
            assert sink not in text, f"{js.name} uses {sink}"


# ----------------------------------------------------------------------------- Host allow-list
def test_a_foreign_host_header_is_refused(gateway, logged_gateway):
    port = gateway.port
    for host in ("evil.example", f"evil.example:{port}", "127.0.0.1.evil.example", "localhost.evil", "[::2]"):
        r = httpx.get(f"{gateway.url}/api/v1/missions", headers={"Host": host})
        assert r.status_code == 400, host
        assert "is not allowed" in r.json()["detail"] and "--allowed-host" in r.json()["detail"]
        assert_hardened(r)
    # Writes are refused before auth or the body is read.
    r = httpx.post(
        f"{gateway.url}/api/v1/missions",
        headers={"Host": "evil.example", "Authorization": f"Bearer {ADMIN}"},
        json={"scenario": "paper-navigation"},
    )
    assert r.status_code == 400
    for host in (f"127.0.0.1:{port}", f"localhost:{port}", f"LOCALHOST:{port}", f"[::1]:{port}", "localhost"):
        assert httpx.get(f"{gateway.url}/api/v1/missions", headers={"Host": host}).status_code == 200, host
    # --allowed-host adds a name; only on the gateway that was given it.
    lg = logged_gateway
    assert httpx.get(f"{lg.url}/healthz", headers={"Host": f"{ALLOWED_HOST}:{lg.port}"}).status_code == 200
    assert httpx.get(f"{lg.url}/healthz", headers={"Host": "other.test"}).status_code == 400
    assert httpx.get(f"{gateway.url}/healthz", headers={"Host": ALLOWED_HOST}).status_code == 400


def test_serve_refuses_a_malformed_allowed_host(tmp_path, capsys):
    for bad in ("a b", "http://x", "x/y", "-", ""):
        assert serve_cmd.main(["--allowed-host", bad, "--data-dir", str(tmp_path / "d")]) == 2, bad
        assert "--allowed-host" in capsys.readouterr().err


# ----------------------------------------------------------------------------- stored XSS, in Chromium
def hostile_events(real: dict) -> dict:
    nxt = real["next"]
    evil = [
        ("plan", {"operator": 0, "group": 0, "waypoints": [], "status": PAYLOADS[0]}),
        ("claim", {"group": 0, "operator": 0, "claimant": PAYLOADS[1]}),
        ("pin_change", {"group": 0, "old": 0, "new": 1, "reason": PAYLOADS[2]}),
        ("split", {"group": PAYLOADS[0], "members": [], "new_members": [], "new_group": PAYLOADS[1]}),
        (PAYLOADS[1], {"note": PAYLOADS[2]}),
        ("stuck", {"group": 0, "reason": PAYLOADS[0]}),
    ]
    extra = [
        {"seq": nxt + i, "tick": 1, "kind": kind, "source": PAYLOADS[2], "data": data}
        for i, (kind, data) in enumerate(evil)
    ]
    return {"events": real["events"] + extra, "next": nxt + len(extra)}


@needs_chromium
def test_hostile_strings_are_shown_as_text_and_never_run(gateway, mission, browser):
    """Events, group status, claimant and scenario names carrying markup, as an attacker who can publish
    on the mission's keys would inject them: the real gateway's answers, rewritten in flight."""
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    page.add_init_script(
        "window.__csp = []; document.addEventListener('securitypolicyviolation',"
        " (e) => window.__csp.push(e.violatedDirective + ' ' + e.blockedURI));"
    )
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    injected = {"events": False}

    def rewriting(change):
        """A route handler: the real answer, changed by ``change(body)``; aborted if the fetch fails (the
        page retries, as it does for any network error)."""

        def handler(route):
            try:
                r = route.fetch()
                body = r.json() if r.status == 200 else None
            except Exception:
                route.abort()
                return
            route.fulfill(response=r, body=json.dumps(change(body)) if body is not None else None)

        return handler

    def events(body):
        if not injected["events"]:  # once: the page asks again with ?since=next
            body, injected["events"] = hostile_events(body), True
        return body

    def state(st):
        if st.get("groups"):
            st["groups"][0]["status"] = PAYLOADS[0]
            st["groups"][0]["claimed_by"] = PAYLOADS[1]
        return st

    def missions(body):
        for m in body.get("missions", []):
            m["scenario"], m["description"], m["pace"] = PAYLOADS[0], PAYLOADS[1], PAYLOADS[2]
        return body

    page.route(re.compile(r".*/api/v1/missions/main/events\?.*"), rewriting(events))
    page.route(re.compile(r".*/api/v1/missions/main/stream.*"), lambda route: route.abort())  # -> GET state
    page.route(re.compile(r".*/api/v1/missions/main/state$"), rewriting(state))
    page.route(re.compile(r".*/api/v1/missions$"), rewriting(missions))
    page.goto(f"{gateway.url}/?mission=main#token={ADMIN}")
    page.wait_for_function(
        "() => document.querySelector('#groups tbody tr')"
        " && document.getElementById('events').children.length >= 6",
        timeout=20_000 * WAIT_SCALE,
    )
    page.wait_for_timeout(1500)  # a few refreshes of every panel
    assert page.evaluate("window.__xss") is None
    assert (
        page.evaluate("document.querySelectorAll('body img, body svg, main script, aside script').length")
        == 0
    )
    events_text = page.locator("#events").inner_text()
    for p in PAYLOADS:
        assert p in events_text, p
    groups_text = page.locator("#groups").inner_text()
    assert f"held by {PAYLOADS[1]}" in groups_text
    assert PAYLOADS[0] in page.locator("#m-scenario").inner_text()
    assert PAYLOADS[0] in page.locator("#mission-picker").inner_text()
    # Nothing even tried to run inline code (the page builds text nodes, so CSP had nothing to block)...
    assert page.evaluate("window.__csp") == []
    # ...and had it done so, the policy would have stopped it: a control injection through innerHTML.
    page.evaluate("document.body.insertAdjacentHTML('beforeend', '<img src=x onerror=\"window.__xss=9\">')")
    page.wait_for_function("() => window.__csp.length > 0", timeout=5_000 * WAIT_SCALE)
    assert page.evaluate("window.__xss") is None
    assert any("script-src" in v for v in page.evaluate("window.__csp"))
    assert errors == []
    page.unroute_all(behavior="ignoreErrors")
    page.close()


# ----------------------------------------------------------------------------- tokens in logged URLs
@needs_chromium
def test_the_token_never_reaches_the_access_log(logged_gateway, browser):
    """The page gets the token from a #fragment and sends it only in headers, the stream included."""
    from .conftest import start_mission

    lg = logged_gateway
    start_mission(lg, scenario="paper-pin-selection", duration=120, pace="realtime", id="logged")
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    page.goto(f"{lg.url}/?mission=logged#token={ADMIN}")
    page.wait_for_function(
        "() => document.getElementById('map').dataset.agents === '9'", timeout=20_000 * WAIT_SCALE
    )
    assert page.evaluate("location.href") == f"{lg.url}/?mission=logged"  # the fragment is gone at once
    assert page.evaluate("localStorage.getItem('pinswarm.token')") == ADMIN
    page.click("#pause")  # a write: the token goes in the Authorization header
    page.wait_for_function(
        "() => document.getElementById('status').textContent === 'paused'", timeout=10_000 * WAIT_SCALE
    )
    page.click("#resume")
    page.wait_for_function(
        "() => document.getElementById('status').textContent === 'running'", timeout=10_000
    )
    page.close()
    log = lg.log_text()
    assert "GET /api/v1/missions/logged/stream?rate=15 HTTP/1.1" in log  # the access log is on
    assert "POST /api/v1/missions/logged/pause" in log
    assert ADMIN not in log and "token=" not in log


@needs_chromium
def test_another_page_cannot_frame_the_gateway(gateway, browser):
    page = browser.new_page()
    page.set_content(f'<iframe id="f" src="{gateway.url}/" width="800" height="600"></iframe>')
    page.wait_for_timeout(1500)
    child = [f for f in page.frames if f != page.main_frame]
    assert len(child) == 1
    # Refused by frame-ancestors 'none': the frame holds Chromium's error page, not the mission page.
    assert child[0].url.startswith("chrome-error://") and child[0].query_selector("#map") is None
    page.close()
