"""Issue 15 examples, end to end through ``rcast discover`` (seeded synthetic data made here with lete_sand):

1. proposal/:   slip_sinkage hidden, and removed from the candidate set (--exclude-effects slip_sinkage): the
                registry has no answer; the workflow proposes correction terms;
2. ambiguous/:  slip_sinkage + bulldozing hidden in driving data of a smooth wheel at 30 and 60 N: two
                explanations fit as well; the report suggests the next measurement (feasible set below);
3. after_next/: the suggested measurement generated with the true model (3 trials at each suggested slip)
                and added: the workflow names the true pair.

    python results/discovery/beyond_registry/make.py        # ~10 min on 2 CPU cores
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

from rcast_jax.fitting import synthetic  # noqa: E402
from rcast_jax.terramechanics import ModelSpec, load_soil, make_wheel  # noqa: E402
from rcast_jax.wheeldata import write_csv  # noqa: E402
from rcast_jax.wheeldata.format import concat  # noqa: E402

HERE = Path(__file__).resolve().parent
NEXT = ["--next-loads=20,30,60,90", "--next-slips=-0.6,-0.3,0.1,0.3,0.5,0.7,0.9"]


def discover(csv, out, *extra):
    cmd = [sys.executable, "-m", "rcast_jax.cli.main", "discover", str(csv), "--out", str(HERE / out), *extra]
    print("$", " ".join(cmd[2:]), flush=True)
    subprocess.run(cmd, check=True)
    return json.loads((HERE / out / "discovery.json").read_text())


def main():
    soil = load_soil("lete_sand")
    wheels = [("smooth", make_wheel(0.1, 0.06)), ("g12", make_wheel(0.1, 0.06, 12, 0.008))]
    ds = synthetic.make_dataset(soil, wheels, [30.0, 70.0], [-0.4, 0.1, 0.25, 0.45, 0.7], trials=2, seed=31,
                                spec=ModelSpec(effects=("slip_sinkage",)))
    discover(write_csv(HERE / "proposal.csv", ds), "proposal", "--exclude-effects", "slip_sinkage")

    spec = ModelSpec(effects=("slip_sinkage", "bulldozing"))
    smooth = [("smooth", make_wheel(0.1, 0.06))]
    first = synthetic.make_dataset(soil, smooth, [30.0, 60.0], [0.1, 0.2, 0.3, 0.4, 0.5], trials=3, seed=2, spec=spec)
    rep = discover(write_csv(HERE / "ambiguous.csv", first), "ambiguous", *NEXT)
    sug = rep["next_measurement"]["suggested"]
    extra = synthetic.make_dataset(soil, smooth, [sug["load_N"]], sug["slips"], trials=rep["next_measurement"]["trials"],
                                   seed=3, spec=spec)
    discover(write_csv(HERE / "after_next.csv", concat([first, extra])), "after_next", *NEXT)


if __name__ == "__main__":
    main()
