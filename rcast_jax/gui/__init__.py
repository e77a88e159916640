"""Local web front end (``rcast gui``): a standard-library HTTP server and one static page.

The server calls the same library functions as the CLI (scenario registry, testbed, chassis and soil
loaders); see :mod:`rcast_jax.gui.server`.
"""
from __future__ import annotations

__all__ = ["serve"]


def serve(host: str = "127.0.0.1", port: int = 8765, runs_dir=None) -> int:
    from rcast_jax.gui.server import serve as _serve
    return _serve(host, port, runs_dir)
