"""/docs (Swagger UI) and /redoc (ReDoc) with no network: Chromium may reach the gateway and nothing else."""

from __future__ import annotations

from pathlib import Path

import pytest

from .conftest import CHROMIUM, WAIT_SCALE

pytestmark = pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian's chromium is not installed")


@pytest.fixture
def offline_page(gateway, browser):
    """A page whose every request to another host is refused (and recorded); CSP violations recorded."""
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    page = context.new_page()
    page.blocked = []
    page.errors = []

    def only_the_gateway(route):
        if route.request.url.startswith(gateway.url + "/"):
            route.continue_()
        else:
            page.blocked.append(route.request.url)
            route.abort("internetdisconnected")

    context.route("**/*", only_the_gateway)
    page.add_init_script(
        "window.__csp = []; document.addEventListener('securitypolicyviolation',"
        " (e) => window.__csp.push(e.violatedDirective + ' ' + e.blockedURI));"
    )
    page.on("pageerror", lambda e: page.errors.append(str(e)))
    yield page
    context.unroute_all(behavior="ignoreErrors")
    context.close()


def test_swagger_ui_renders_the_operations_offline(gateway, offline_page):
    page = offline_page
    page.goto(f"{gateway.url}/docs")
    page.wait_for_function(
        "() => document.querySelectorAll('.opblock').length >= 20", timeout=30_000 * WAIT_SCALE
    )
    summaries = page.locator(".opblock-summary-path").all_inner_texts()
    assert any(
        s.replace("\u200b", "") == "/api/v1/missions/{mission_id}/groups/{gid}/goal" for s in summaries
    )
    assert page.locator(".information-container .title").inner_text().startswith("pinswarm mission control")
    assert page.blocked == [] and page.evaluate("window.__csp") == [] and page.errors == []


def test_redoc_renders_the_operations_offline(gateway, offline_page):
    page = offline_page
    page.goto(f"{gateway.url}/redoc")
    page.wait_for_function(
        "() => document.querySelectorAll('[data-section-id^=\"operation/\"]').length >= 20", timeout=30_000
    )
    assert "Create Mission" in page.locator("#redoc").inner_text()
    assert page.blocked == [] and page.errors == []
    # ReDoc's menu footer always shows its maker's logo from a CDN: the policy stops it before any request
    # (the image then hides itself); nothing else is refused.
    assert set(page.evaluate("window.__csp")) <= {"img-src https://cdn.redoc.ly/redoc/logo-mini.svg"}
