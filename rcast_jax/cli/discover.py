"""``rcast discover``: name the physical effect the model is missing, add it, show the gap shrink."""
from __future__ import annotations

import argparse
import time

from rcast_jax.cli.common import enable_x64, out_dir, progress_enabled
from rcast_jax.cli.progress import Progress


def register(sub) -> None:
    p = sub.add_parser("discover", help="discovery workflow on single-wheel data")
    p.add_argument("data", help="CSV in the standard single-wheel format")
    p.add_argument("--soil-init", default="dry_sand")
    p.add_argument("--base-effects", default="", help="effects already in the base model")
    p.add_argument("--cv-by", choices=("slip", "load", "wheel"), default="slip")
    p.add_argument("--grouser-count", type=float, default=None)
    p.add_argument("--out", required=True)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    enable_x64(True)
    from rcast_jax.discovery import DiscoverySettings, discover
    from rcast_jax.discovery import report
    from rcast_jax.io import provenance
    from rcast_jax.terramechanics import load_soil
    from rcast_jax.terramechanics.effects import check_names, effect_names
    from rcast_jax.wheeldata import read_csv

    ds = read_csv(args.data)
    soil = load_soil(args.soil_init)
    base = check_names([e for e in args.base_effects.split(",") if e], "--base-effects")
    settings = DiscoverySettings(cv_by=args.cv_by)
    out = out_dir(args.out)
    t0 = time.time()
    with Progress(len(effect_names()), "discover", enabled=progress_enabled()) as bar:
        res = discover(ds, soil, base, settings, grouser_count=args.grouser_count, progress=bar)
    meta = provenance(config={"data": str(args.data), "soil_init": soil.name, "base_effects": list(base)},
                      settings=settings)
    report.write(res, ds, out, meta)
    print(f"discover: {len(ds)} trials, {time.time() - t0:.0f} s; named and added: "
          f"{', '.join(res.selected_effects) or 'nothing'}; held-out gap {res.gap_before:.3g} -> {res.gap_after:.3g} "
          f"(1 = noise level)")
    print(f"discover: {res.verdict}")
    print(f"wrote {out / 'discovery.json'}, {out / 'report.html'}, {out / 'report.md'}")
    return 0
