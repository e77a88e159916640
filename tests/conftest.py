"""Strict test configuration (after equinox/diffrax): float64 on, rank promotion raises, warnings are
errors unless named in pyproject's filterwarnings.

Rank promotion raises for our own code; MJX itself relies on implicit rank promotion internally, so
a test module that steps MJX sets ``RANK_PROMOTION = "allow"``.
"""
from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("RCAST_PROGRESS", "0")
os.environ.setdefault("RCAST_COMPILE_CACHE", "0")  # tests count compilations: no persistent cache

import jax  # noqa: E402
import pytest  # noqa: E402

jax.config.update("jax_enable_x64", True)

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = (REPO.parent / "shared" / "data") if (REPO.parent / "shared" / "data").exists() else Path(
    os.environ.get("RCAST_SHARED_DATA", "/nonexistent"))


@pytest.fixture(scope="session")
def rb_val():
    from rcast_jax.chassis import load_chassis
    return load_chassis("rb_val")


@pytest.fixture(scope="session")
def shared_data() -> Path:
    if not SHARED_DATA.exists():
        pytest.skip("../shared/data is absent (real single-wheel measurements)")
    return SHARED_DATA


@pytest.fixture(autouse=True)
def _rank_promotion(request):
    mode = getattr(request.module, "RANK_PROMOTION", "raise")
    with jax.numpy_rank_promotion(mode):
        yield


def pytest_collection_modifyitems(config, items):
    """Tests marked ``extended`` (extra seeds of the slowest studies) run only when asked for with
    ``-m extended``; otherwise they are reported as skipped, never silently dropped."""
    if "extended" in (config.option.markexpr or ""):
        return
    skip = pytest.mark.skip(reason="extended study: run with pytest -m extended")
    for item in items:
        if "extended" in item.keywords:
            item.add_marker(skip)
