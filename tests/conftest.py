"""Test-session settings shared by every test folder."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator

import pytest


def pytest_configure() -> None:
    """Point the dataset cache at a fresh directory of this session.

    No test may read or fill the user's real cache: a library left there by an older version
    (or by hand) must not decide whether the suite passes. Tests that need the built-in
    libraries build them once per session (``tests/experiments/_closed_loop.py``).
    """
    os.environ["INTERPNAV_CACHE"] = tempfile.mkdtemp(prefix="interpnav-test-cache-")


@pytest.fixture
def without_numba() -> Iterator[None]:
    """The monitor's compiled path switched off for one test, everywhere at once (the CART,
    the index's walks, the helpers): what a machine without numba runs."""
    from interpnav.monitor import compiled

    with compiled.disabled():
        yield
