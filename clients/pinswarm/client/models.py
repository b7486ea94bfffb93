"""The API's typed models. They are defined once, in :mod:`pinswarm.gateway.models` (pydantic only, no
server dependencies), and re-exported here for clients."""

from pinswarm.gateway.models import *  # noqa: F403
from pinswarm.gateway.models import __all__  # noqa: F401
