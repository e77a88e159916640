"""Counting compilations and host-device transfers (scaling tests and benchmarks count, they do not time).

``count_compiles``: XLA backend compilations, from ``jax.monitoring``'s compile-duration event.
``count_transfers``: every host-to-device transfer, explicit or implicit, from JAX's transfer-guard log.
"""
from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile

import jax

COMPILE_EVENT = "/jax/core/compile/backend_compile_duration"


@contextlib.contextmanager
def count_compiles():
    """``with count_compiles() as c: ...``; then ``c['n']`` is the number of XLA compilations."""
    c = {"n": 0}

    def listener(event, duration, **kwargs):
        if event == COMPILE_EVENT:
            c["n"] += 1

    jax.monitoring.register_event_duration_secs_listener(listener)
    try:
        yield c
    finally:
        jax.monitoring.unregister_event_duration_listener(listener)


@contextlib.contextmanager
def count_transfers():
    """``with count_transfers() as c: ...``; then ``c['n']`` is the number of host-to-device transfers made
    inside the block, explicit (``jax.device_put``) and implicit (``jnp.asarray`` of host data, host
    arguments to jitted functions) alike, and ``c['shapes']`` their shapes. JAX's transfer guard logs every
    transfer at level ``log_explicit`` (to file descriptor 2, from C++); the block's stderr is captured and
    the log lines counted, then the rest is written back to stderr."""
    c = {"n": 0, "shapes": []}
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            with jax.transfer_guard_host_to_device("log_explicit"):
                yield c
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            text = tmp.read().decode(errors="replace")
            for line in text.splitlines():
                m = _TRANSFER.search(line)
                if m:
                    c["n"] += 1
                    c["shapes"].append(m.group(1) or "?")
                else:
                    sys.stderr.write(line + "\n")


_TRANSFER = re.compile(r"host-to-device transfer:(?: aval=ShapedArray\(([^)]*)\))?")
