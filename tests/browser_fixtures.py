"""Fixtures the browser and server test modules share (registered in conftest.py).

``browser`` is one headless Chromium per module (Debian's, by path; see
:func:`browser_support.require_chromium`), ``server`` a fresh armjog server on loopback
per test (a module may define its own instead), ``pages`` the pages a test opens, none
of which may log an unexpected error.
Without Playwright the browser tests are skipped, unless ARMJOG_REQUIRE_BROWSER is set
(as in CI), where that is an error.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Iterator
from typing import Any

import pytest

from armjog.server.runner import BackgroundServer
from browser_support import BrowserPage, chromium_session, collected_pages, running_server


def playwright_sync_api() -> Any:
    """``playwright.sync_api``, or a skip (an error when the browser is required)."""
    try:
        return importlib.import_module("playwright.sync_api")
    except ImportError:  # pragma: no cover - the test extra installs it
        if os.environ.get("ARMJOG_REQUIRE_BROWSER"):
            raise
        pytest.skip("playwright is not installed (pip install -e '.[test]')")


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    yield from chromium_session(playwright_sync_api())


@pytest.fixture
def server() -> Iterator[BackgroundServer]:
    with running_server() as s:
        yield s


@pytest.fixture
def pages(browser: Any) -> Iterator[list[BrowserPage]]:
    """Opened pages; each test's pages must not log unexpected errors."""
    yield from collected_pages()
