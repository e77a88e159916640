"""``rcast`` command line: one sub-command module per job; they call the same library functions as
the GUI and the tests (no second implementation)."""
from __future__ import annotations

import argparse
import sys

from rcast_jax.core.errors import ConfigError, DataError



def build_parser() -> argparse.ArgumentParser:
    from rcast_jax.cli import bench, data, demo, discover, fit, gui, optimize, sweep, testbed, validate

    p = argparse.ArgumentParser(prog="rcast", description="rcast-jax: rover mobility simulation (MJX + JAX)")
    p.add_argument("--no-compile-cache", action="store_true",
                   help="do not use JAX's persistent compilation cache (default: on, in ~/.cache/rcast-jax/jax; "
                        "RCAST_COMPILE_CACHE=0 also turns it off, a path chooses the folder)")
    sub = p.add_subparsers(dest="command", required=True)
    for mod in (demo, validate, testbed, fit, data, discover, sweep, optimize, gui, bench):
        mod.register(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from rcast_jax.cli.common import compile_cache
    # benchmarks measure compilation: they never read programs from the cache
    compile_cache(enabled=not args.no_compile_cache and args.command != "bench")
    try:
        return int(args.func(args) or 0)
    except (ConfigError, DataError) as exc:
        print(f"rcast: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
