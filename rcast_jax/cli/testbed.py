"""``rcast testbed``: the single-wheel testbed (steady-state or dynamic MJX path)."""
from __future__ import annotations

import argparse
import time

from rcast_jax.cli.common import enable_x64, out_dir, positive, progress_enabled
from rcast_jax.cli.progress import Progress
from rcast_jax.core.errors import ConfigError


def float_list(name: str, lo: float | None = None, hi: float | None = None, hi_open: bool = False):
    def parse(text: str) -> list[float]:
        try:
            vals = [float(v) for v in text.split(",") if v.strip()]
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} = {text!r} is not a comma-separated list of numbers") from None
        rng = (f"[{lo:g}, " if lo is not None else "(-inf, ") + (f"{hi:g}{')' if hi_open else ']'}" if hi is not None
                                                                  else "inf)")
        for v in vals:
            if (lo is not None and v < lo) or (hi is not None and (v >= hi if hi_open else v > hi)):
                raise argparse.ArgumentTypeError(f"{name}: {v:g} is out of range; allowed: {rng}")
        if not vals:
            raise argparse.ArgumentTypeError(f"{name} is empty")
        return vals
    return parse


def parse_sets(items) -> dict[str, float]:
    out = {}
    for it in items or ():
        key, sep, val = it.partition("=")
        if not sep:
            raise ConfigError("--set", it, "is not KEY=VALUE", "e.g. --set k_phi=1.2e6")
        try:
            out[key.strip()] = float(val)
        except ValueError:
            raise ConfigError("--set", key.strip(), f"= {val!r} is not a number", "a number") from None
    return out


def add_wheel_args(p) -> None:
    p.add_argument("--radius", type=positive("--radius", "[m]"), required=True, help="wheel radius r [m]")
    p.add_argument("--width", type=positive("--width", "[m]"), required=True, help="wheel width b [m]")
    p.add_argument("--grousers", type=int, default=0, help="grouser count (0 = smooth)")
    p.add_argument("--grouser-height", type=float, default=0.0, help="grouser height [m]")
    p.add_argument("--grouser-angle", type=float, default=0.0, help="grouser angle to the axle [deg]")
    p.add_argument("--rim", choices=("cylindrical", "semi_spherical"), default="cylindrical")


def register(sub) -> None:
    p = sub.add_parser("testbed", help="single-wheel testbed: drawbar pull, torque, sinkage against slip")
    p.add_argument("--soil", required=True, help="library soil name or soil TOML file")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a soil key (repeatable)")
    add_wheel_args(p)
    p.add_argument("--load", type=positive("--load", "[N]"), required=True, help="vertical load W [N]")
    p.add_argument("--slips", type=float_list("--slips", -1.0, 1.0, hi_open=True), required=True,
                   help="comma-separated slips in [-1, 1) (negative first value: --slips=-0.5,0.2)")
    p.add_argument("--mode", choices=("steady", "dynamic"), default="steady")
    p.add_argument("--effects", default="", help="comma-separated named effects (default: base model)")
    p.add_argument("--trials", type=int, default=3)
    p.add_argument("--variability", type=float, default=0.03, help="trial-to-trial soil variability (rel. std)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--float32", action="store_true")
    p.add_argument("--out", required=True)
    p.set_defaults(func=run)


def make_wheel_from_args(args):
    from rcast_jax.terramechanics import make_wheel
    return make_wheel(args.radius, args.width, args.grousers, args.grouser_height, args.grouser_angle, args.rim,
                      source="<command line>")


def run(args: argparse.Namespace) -> int:
    enable_x64(not args.float32)
    from rcast_jax.io import provenance
    from rcast_jax.reports import figures
    from rcast_jax.scenarios import testbed
    from rcast_jax.terramechanics import ModelSpec, load_soil
    from rcast_jax.terramechanics.effects import check_names
    from rcast_jax.terramechanics.params import with_overrides
    from rcast_jax.wheeldata import write_csv

    if args.trials < 1:
        raise ConfigError("<command line>", "--trials", f"= {args.trials} is out of range", ">= 1")
    soil = load_soil(args.soil)
    sets = parse_sets(args.set)
    if sets:
        soil = with_overrides(soil, sets)
    wheel = make_wheel_from_args(args)
    effects = check_names([e.strip() for e in args.effects.split(",") if e.strip()])
    spec = ModelSpec(effects=effects)
    settings = testbed.TestbedSettings(trials=args.trials, variability=args.variability, seed=args.seed)
    out = out_dir(args.out)
    wheel_id = f"r{args.radius:g}_b{args.width:g}_g{args.grousers}"
    t0 = time.time()
    with Progress(1 if args.mode == "steady" else settings.chunks, f"testbed ({args.mode})",
                  enabled=progress_enabled()) as bar:
        ds = testbed.run([soil], [soil.name], [wheel], [wheel_id], [args.load], args.slips, args.mode, spec,
                         settings, progress=bar)
    meta = provenance(config={"soil": soil.as_dict(), "soil_name": soil.name, "wheel": vars_wheel(wheel),
                              "load_N": args.load, "effects": list(effects), "mode": args.mode},
                      settings=settings, seed=args.seed)
    write_csv(out / "testbed.csv", ds, meta={k: v for k, v in meta.items()})
    figures.single_wheel({wheel_id: ds.summary()}, out / "testbed.png",
                         title=f"{soil.name}, W = {args.load:g} N, {args.mode} ({'+'.join(effects) or 'base'})",
                         meta=meta)
    sm = ds.summary()
    print(f"testbed: {len(ds)} trials in {time.time() - t0:.1f} s ({args.mode}); wrote {out / 'testbed.csv'}, "
          f"{out / 'testbed.png'}")
    print("   slip   DP [N]  torque [N m]  sinkage [mm]")
    for i in range(len(sm["slip"])):
        print(f"  {sm['slip'][i]:5.2f}  {sm['drawbar_pull_N_mean'][i]:7.2f}  {sm['torque_Nm_mean'][i]:8.3f}  "
              f"{sm['sinkage_m_mean'][i] * 1e3:10.2f}")
    return 0


def vars_wheel(w) -> dict:
    return {"radius_m": float(w.radius), "width_m": float(w.width), "grouser_count": float(w.grouser_count),
            "grouser_height_m": float(w.grouser_height), "grouser_angle_deg": float(w.grouser_angle_deg),
            "rim_profile": w.rim_profile}
