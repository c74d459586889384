"""Test-session settings shared by every test folder."""

from __future__ import annotations

import os
import tempfile


def pytest_configure() -> None:
    """Point the dataset cache at a fresh directory of this session.

    No test may read or fill the user's real cache: a library left there by an older version
    (or by hand) must not decide whether the suite passes. Tests that need the built-in
    libraries build them once per session (``tests/experiments/_closed_loop.py``).
    """
    os.environ["INTERPNAV_CACHE"] = tempfile.mkdtemp(prefix="interpnav-test-cache-")
