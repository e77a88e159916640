"""``rcast`` command line: one sub-command module per job; they call the same library functions as
the GUI and the tests (no second implementation)."""
from __future__ import annotations

import argparse
import sys

from rcast_jax.core.errors import ConfigError, DataError



def build_parser() -> argparse.ArgumentParser:
    from rcast_jax.cli import bench, data, demo, discover, fit, gui, optimize, sweep, testbed, validate

    p = argparse.ArgumentParser(prog="rcast", description="rcast-jax: rover mobility simulation (MJX + JAX)")
    sub = p.add_subparsers(dest="command", required=True)
    for mod in (demo, validate, testbed, fit, data, discover, sweep, optimize, gui, bench):
        mod.register(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ConfigError, DataError) as exc:
        print(f"rcast: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
