"""A toy controller term, registered from this one file: a linear drag ``-0.5 p`` on every agent.

Loaded by a scenario with ``plugins = ["<this file>"]`` and ``control.terms = ["toy_drag"]``.
"""

from pinswarm.components.terms import CONTROLLER_TERMS, ControllerTerm


def drag(sense, assignment, params):
    return -0.5 * sense.p


CONTROLLER_TERMS.register(ControllerTerm("toy_drag", drag, "linear drag -0.5 p"))
