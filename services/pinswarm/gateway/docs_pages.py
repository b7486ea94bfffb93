"""The API documentation pages, /docs (Swagger UI) and /redoc (ReDoc), served with no network access.

FastAPI's own pages load their scripts from a CDN and start them with an inline script; both fail on a
machine without internet access and under the gateway's Content-Security-Policy. These pages load the
Swagger UI and ReDoc bundles that the ``fastapi-offline`` package ships (mounted at ``/static/vendor``) and
start them from ``/static/docs/*.js``: nothing inline, nothing from another host.
"""

from __future__ import annotations

from html import escape
from importlib.resources import files

from fastapi import FastAPI
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles

VENDOR_URL = "/static/vendor"
DOCS_URL = "/static/docs"


def vendor_dir() -> str:
    """The folder of the Swagger UI and ReDoc bundles (swagger-ui-bundle.js, swagger-ui.css,
    redoc.standalone.js) in the installed ``fastapi-offline`` package."""
    return str(files("fastapi_offline") / "static")


def _page(title: str, head: str, body: str) -> str:
    return (
        '<!doctype html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        f"<title>{escape(title)}</title>\n"
        f'<link rel="icon" href="{VENDOR_URL}/favicon.png">\n{head}</head>\n<body>\n{body}</body>\n</html>\n'
    )


def mount_docs(app: FastAPI) -> None:
    """Add ``/docs`` and ``/redoc`` (not in the schema) and the static folder of their assets."""
    title = app.title
    app.mount(VENDOR_URL, StaticFiles(directory=vendor_dir()), name="vendor")
    swagger = _page(
        f"{title} - Swagger UI",
        f'<link rel="stylesheet" href="{VENDOR_URL}/swagger-ui.css">\n',
        f'<div id="swagger-ui" data-spec-url="{escape(app.openapi_url)}"></div>\n'
        f'<script src="{VENDOR_URL}/swagger-ui-bundle.js"></script>\n'
        f'<script src="{DOCS_URL}/swagger-init.js"></script>\n',
    )
    redoc = _page(
        f"{title} - ReDoc",
        f'<link rel="stylesheet" href="{DOCS_URL}/redoc.css">\n',
        f'<div id="redoc" data-spec-url="{escape(app.openapi_url)}"></div>\n'
        f'<script src="{VENDOR_URL}/redoc.standalone.js"></script>\n'
        f'<script src="{DOCS_URL}/redoc-init.js"></script>\n',
    )

    @app.get("/docs", include_in_schema=False)
    async def swagger_ui() -> HTMLResponse:
        return HTMLResponse(swagger)

    @app.get("/redoc", include_in_schema=False)
    async def redoc_ui() -> HTMLResponse:
        return HTMLResponse(redoc)
