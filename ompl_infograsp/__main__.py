"""``python -m ompl_infograsp`` = the ``ompl-infograsp`` command."""

from .console import entry

entry()
