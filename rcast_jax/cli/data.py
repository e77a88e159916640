"""``rcast data convert``: real single-wheel measurements to the standard format."""
from __future__ import annotations

import argparse
import math


def register(sub) -> None:
    p = sub.add_parser("data", help="single-wheel data utilities")
    ds = p.add_subparsers(dest="data_cmd", required=True)
    c = ds.add_parser("convert", help="convert CMU testbed or roverdevkit digitised data to the standard CSV")
    c.add_argument("kind", choices=("cmu", "roverdevkit"))
    c.add_argument("src", nargs="?", default=None, help="source file (default: the copy under ../shared/data)")
    c.add_argument("--wheel", choices=("smooth", "grouser"), default="smooth", help="CMU wheel")
    c.add_argument("--all-slip-angles", action="store_true", help="CMU: keep beta != 0 rows too")
    c.add_argument("--grouser-count", type=float, default=None,
                   help="CMU grouser wheel: lug count (not in the data; 23-25 from the source's raw rim-speed logs)")
    c.add_argument("--source", default=None, help="roverdevkit: ding2011, wang_han, hurrell ...")
    c.add_argument("--out", required=True, help="output CSV")
    c.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rcast_jax.wheeldata import convert, default_paths

    paths = default_paths()
    if args.kind == "cmu":
        src = args.src or paths[f"cmu_{args.wheel}"]
        kw = dict(wheel=args.wheel, slip_angle_zero_only=not args.all_slip_angles)
        if args.grouser_count is not None and not math.isnan(args.grouser_count):
            kw["grouser_count"] = args.grouser_count
    else:
        src = args.src or paths["roverdevkit"]
        kw = {"source": args.source} if args.source else {}
    ds = convert(args.kind, src, args.out, **kw)
    print(f"wrote {args.out}: {len(ds)} trials from {src}")
    return 0
