"""Python client of the pinswarm mission-control API: :class:`PinswarmClient` (httpx) and the typed models.

The ``pinswarm mission ...`` CLI (``pinswarm.cli.mission_cmd``) is built on it.
"""

from pinswarm.client.api import ApiError, PinswarmClient

__all__ = ["ApiError", "PinswarmClient"]
