"""Import ``mujoco.mjx`` once, quietly: without the optional Warp backend it prints "Failed to import
warp" to stdout, which is harmless (MJX notes) but would pollute every command's output."""
from __future__ import annotations

import contextlib
import io

with contextlib.redirect_stdout(io.StringIO()):
    from mujoco import mjx  # noqa: E402

__all__ = ["mjx"]
