"""``rcast discover``: name the physical effect the model is missing, add it, show the gap shrink."""
from __future__ import annotations

import argparse
import time

from rcast_jax.cli.common import enable_x64, out_dir, progress_enabled
from rcast_jax.cli.progress import Progress
from rcast_jax.discovery.stats import PAIRED_TESTS


def register(sub) -> None:
    p = sub.add_parser("discover", help="discovery workflow on single-wheel data")
    p.add_argument("data", help="CSV in the standard single-wheel format")
    p.add_argument("--soil-init", default="dry_sand")
    p.add_argument("--base-effects", default="", help="effects already in the base model")
    p.add_argument("--hold", default="", help="NAME=VALUE,...: parameters of --base-effects held at these values "
                   "(e.g. published interface values) instead of fitted")
    p.add_argument("--cv-by", choices=("slip", "load", "wheel"), default="slip")
    p.add_argument("--grouser-count", type=float, default=None)
    p.add_argument("--exclude-effects", default="", help="named effects left out of the candidate set")
    p.add_argument("--no-proposals", action="store_true", help="do not propose correction terms")
    p.add_argument("--next-loads", default=None, help="feasible loads [N] of the next measurement, comma-separated "
                   "(default: the data's loads, half the smallest and 1.5 x the largest)")
    p.add_argument("--next-slips", default=None, help="feasible slips of the next measurement, comma-separated "
                   "(default: -0.6 to 0.9 in steps of 0.1; write --next-slips=-0.5,0.2 when the first is negative)")
    p.add_argument("--next-trials", type=int, default=3, help="repeats planned at each level of the next measurement")
    p.add_argument("--next-levels", type=int, default=3, help="slip levels of the next measurement")
    p.add_argument("--fit-starts", type=int, default=1,
                   help="starts of every candidate and fold fit (1: warm start only; more: also spread starts, the "
                        "best training chi^2 wins; for real data with several optima)")
    p.add_argument("--fresh-starts", type=int, default=0,
                   help="more starts of every candidate fit from the base fit's start points (the initial soil and "
                        "its spread, effect parameters at their theory values): an added effect can move the soil "
                        "to another optimum that no step from the current model reaches")
    p.add_argument("--branches", type=int, default=1,
                   help="search paths at most (1: plain forward selection); where several candidates pass in one "
                        "round, the others start paths of their own, and one replaces the main path only if its "
                        "named model is significantly better held out")
    p.add_argument("--paired-test", choices=PAIRED_TESTS, default=PAIRED_TESTS[0],
                   help="one-sided paired test over held-out levels behind every significance decision: Wilcoxon's "
                        "signed-rank (default) or Student's t (the test before 2026-12-17)")
    p.add_argument("--seed", type=int, default=0, help="seed of the base fit's starts and of --fit-starts")
    p.add_argument("--out", required=True)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    enable_x64(True)
    from rcast_jax.core.errors import ConfigError
    from rcast_jax.discovery import DiscoverySettings, discover
    from rcast_jax.fitting import FitSettings
    from rcast_jax.discovery import report
    from rcast_jax.io import provenance
    from rcast_jax.terramechanics import load_soil
    from rcast_jax.terramechanics.effects import candidate_names, check_held, check_names
    from rcast_jax.wheeldata import read_csv

    ds = read_csv(args.data)
    soil = load_soil(args.soil_init)
    base = check_names([e for e in args.base_effects.split(",") if e], "--base-effects")
    excl = check_names([e for e in args.exclude_effects.split(",") if e], "--exclude-effects")
    hold = check_held(args.hold, base, "--hold")
    if args.fit_starts < 1:
        raise ConfigError("<command line>", "--fit-starts", f"= {args.fit_starts} is out of range", ">= 1")
    if args.fresh_starts < 0:
        raise ConfigError("<command line>", "--fresh-starts", f"= {args.fresh_starts} is out of range", ">= 0")
    if not 1 <= args.branches <= 8:
        raise ConfigError("<command line>", "--branches", f"= {args.branches} is out of range", "1 to 8")
    settings = DiscoverySettings(cv_by=args.cv_by, exclude_effects=excl, proposals=not args.no_proposals,
                                 fit_starts=args.fit_starts, fresh_starts=args.fresh_starts,
                                 branches=args.branches, hold=tuple(hold.items()), paired_test=args.paired_test,
                                 fit=FitSettings(starts=4, seed=args.seed),
                                 next_loads=_numbers(args.next_loads, "--next-loads", 0.0, None),
                                 next_slips=_numbers(args.next_slips, "--next-slips", -1.0, 1.0),
                                 next_trials=args.next_trials, next_levels=args.next_levels)
    out = out_dir(args.out)
    t0 = time.time()
    with Progress(len(candidate_names()), "discover", enabled=progress_enabled()) as bar:
        res = discover(ds, soil, base, settings, grouser_count=args.grouser_count, progress=bar)
    meta = provenance(config={"data": str(args.data), "soil_init": soil.name, "base_effects": list(base),
                              "hold": hold},
                      settings=settings)
    report.write(res, ds, out, meta)
    print(f"discover: {len(ds)} trials, {time.time() - t0:.0f} s; named and added: "
          f"{', '.join(res.selected_effects) or 'nothing'}; held-out gap {res.gap_before:.3g} -> {res.gap_after:.3g} "
          f"(1 = noise level)")
    print(f"discover: {res.verdict}")
    print(f"wrote {out / 'discovery.json'}, {out / 'report.html'}, {out / 'report.md'}")
    return 0


def _numbers(text, option, lo, hi):
    """A comma-separated list of numbers in (lo, hi] / [lo, hi] for an option, or None when not given."""
    from rcast_jax.core.errors import ConfigError
    if text is None:
        return None
    try:
        vals = tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise ConfigError("<command line>", option, f"= {text!r} is not a comma-separated list of numbers") from None
    rng = f"> {lo:g}" if hi is None else f"in [{lo:g}, {hi:g}]"
    if not vals or any(v <= lo if hi is None else not lo <= v <= hi for v in vals):
        raise ConfigError("<command line>", option, f"= {text!r} is out of range", rng)
    return vals
