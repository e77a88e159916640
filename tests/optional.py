"""Optional test dependencies imported on first use, so that a missing one skips only the tests that need it
(the analytic tests of a module keep running without scipy)."""
from __future__ import annotations

import pytest


class LazyModule:
    """``integrate = LazyModule("scipy.integrate")``; ``integrate.quad(...)`` imports it then, or skips the test."""

    def __init__(self, name: str):
        self._name = name

    def __getattr__(self, attr):
        if attr.startswith("__"):  # pytest's collection probes module globals for dunders: not a use
            raise AttributeError(attr)
        return getattr(pytest.importorskip(self._name), attr)
