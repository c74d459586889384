"""interpnav: a robot that reaches its goal among people without interfering with their paths.

It implements local decision trees that predict, explain and correct interference (Peddi and
Bezzo, "Interpretable Run-Time Prediction and Planning in Co-Robotic Environments"), a ghost
target tracked by pure pursuit, and a dataset that learns at run time.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__: str = version("interpnav")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
