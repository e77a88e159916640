"""Import ``mujoco.mjx`` once, quietly: without the optional Warp backend it prints "Failed to import
warp" to stdout, which is harmless (MJX notes) but would pollute every command's output."""
from __future__ import annotations

import contextlib
import io

with contextlib.redirect_stdout(io.StringIO()):
    from mujoco import mjx  # noqa: E402

__all__ = ["make_data", "mjx", "put_model"]


def put_model(m):
    """``mjx.put_model`` on this process's first device (MJX's default, ``jax.devices()[0]``, belongs to
    process 0 when several processes share a run: ``rcast sweep --distributed``)."""
    import jax
    return mjx.put_model(m, device=jax.local_devices()[0])


def make_data(mx):
    """``mjx.make_data`` on this process's first device (see :func:`put_model`)."""
    import jax
    return mjx.make_data(mx, device=jax.local_devices()[0])
