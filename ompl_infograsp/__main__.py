"""``python -m ompl_infograsp`` = the ``ompl-infograsp`` command."""

from .cli import entry

entry()
