"""The run directory's records, kept here for the imports that name this module.

They live in :mod:`interpnav.io.run_dir`, the one reader and writer of a run directory; every
name of its ``__all__`` is importable from here too.
"""

from interpnav.io.run_dir import *  # noqa: F403
from interpnav.io.run_dir import __all__ as __all__
