"""Shared test setup.

Hypothesis runs derandomized: every run draws the same examples, so a failure seen once
is seen again. Set HYPOTHESIS_PROFILE=explore to search with fresh random examples.
"""

from __future__ import annotations

import os

import pytest
from hypothesis import settings

settings.register_profile("armjog", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("explore", deadline=None, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "armjog"))

#: The browser and server tests' fixtures (browser, server, pages).
pytest_plugins = ["browser_fixtures"]


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Tests that use headless Chromium (the ``browser`` fixture) are marked ``browser``,
    so ``-m "not browser"`` runs the rest."""
    for item in items:
        if "browser" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.browser)
