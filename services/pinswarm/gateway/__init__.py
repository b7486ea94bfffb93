"""Mission-control gateway: a FastAPI app that is a zenoh client of the running services.

* :mod:`.app` — the FastAPI factory (routes, auth, errors, the web page).
* :mod:`.missions` — missions: one launcher per mission, its zenoh subscriptions and controls.
* :mod:`.snapshot` — pure: protocol messages -> the latest consistent state, metrics, event log.
* :mod:`.auth` — bearer tokens (admin, operators).
* :mod:`.models` — the pydantic request/response models (also used by ``pinswarm.client``).
* :mod:`.sse` — the Server-Sent Events stream.
* :mod:`.web_security` — security headers and the Host allow-list (an ASGI middleware).
* :mod:`.docs_pages` — /docs and /redoc from local assets.
* :mod:`.history` (pure) and :mod:`.history_api` — the sampled past of each mission, for the page.
* :mod:`.scenario_upload` — a scenario file's text -> the inline mapping of ``POST /missions``.

It never runs the model itself. Importing this package imports nothing heavy.
"""
