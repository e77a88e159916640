"""The report page of ``rcast optimize`` (HTML + Markdown): the optimised designs beside the sweep's designs
on the same axes, convergence curves, a side view of each best design (the GUI's drawing: bodies linked
to their parents, wheels as circles, from the flat-ground pose), the checks of every scenario."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from rcast_jax.reports import html as html_lib
from rcast_jax.reports.figures import _plt, save


def side_view_frames(cfg) -> dict:
    """Body positions of the flat-ground pose (C MuJoCo kinematics) in the GUI's frame format."""
    import mujoco

    from rcast_jax.chassis.model import build_rover
    from rcast_jax.scenarios.registry import frames_from_xpos
    from rcast_jax.scenarios.rover_runs import initial_pose
    from rcast_jax.terrain.profile import flat
    rover, m = build_rover(cfg)
    d = mujoco.MjData(m)
    d.qpos[:] = initial_pose(cfg, rover.layout, 0.0, 0.0)
    mujoco.mj_kinematics(m, d)
    return frames_from_xpos(rover.layout, m, d.xpos[None].copy(), np.zeros(1), cfg.wheel_radius, flat())


def _draw_side(ax, fr: dict, title: str):
    xyz = np.asarray(fr["body_xyz"])[0]
    for i, p in enumerate(fr["parents"]):
        if i == 0 or p == 0:
            continue
        ax.plot([xyz[p, 0], xyz[i, 0]], [xyz[p, 2], xyz[i, 2]], "-", color="0.25", lw=2)
    for w in fr["wheel_bodies"]:
        ax.add_patch(_plt().Circle((xyz[w, 0], xyz[w, 2]), fr["wheel_radius"], fill=False, color="tab:blue", lw=1.5))
    ax.axhline(0.0, color="peru", lw=1.5)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=8)
    ax.set_xlabel("x [m]")
    ax.grid(alpha=0.3)


def _side_views(cfgs, titles, path, meta):
    plt = _plt()
    n = len(cfgs)
    fig, axes = plt.subplots(1, n, figsize=(3.6 * n, 2.6), squeeze=False)
    for ax, cfg, t in zip(axes[0], cfgs, titles):
        _draw_side(ax, side_view_frames(cfg), t)
    fig.tight_layout()
    return save(fig, path, meta)


def _convergence(summary, path, meta):
    plt = _plt()
    h = {k: np.asarray(v, dtype=float) for k, v in summary["history"].items()}
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.6))
    steps = np.arange(1, h["j"].shape[0] + 1)
    a1.plot(steps, h["j"], color="0.6", lw=0.8)
    feas = h["violation"] <= 0.0
    best = np.maximum.accumulate(np.where(feas & np.isfinite(h["j"]), h["j"], -np.inf).max(axis=1))
    a1.plot(steps, np.where(np.isfinite(best), best, np.nan), "-", color="tab:red", lw=2, label="best feasible so far")
    a1.set_xlabel("step")
    a1.set_ylabel("objective J (each start grey)")
    a1.legend(fontsize=7)
    a1.grid(alpha=0.3)
    a2.semilogy(steps, np.maximum(h["violation"], 1e-6), color="0.6", lw=0.8)
    a2.semilogy(steps, np.maximum(h["grad_norm"], 1e-12), color="tab:blue", lw=0.5, alpha=0.5)
    a2.set_xlabel("step")
    a2.set_ylabel("max scaled violation (grey), |grad| (blue)")
    a2.grid(alpha=0.3)
    fig.tight_layout()
    return save(fig, path, meta)


def _beside_sweep(spec, summary, sweep_dir, path, meta):
    """The sweep's designs (feasible / infeasible) and the optimised ones on the same axes: J against each
    constraint column (and mass when there is no constraint)."""
    from rcast_jax.design.optimize import sweep_table
    st = sweep_table(spec, sweep_dir)
    o = spec.optimize
    axes_cols = [c[0] for c in o.constraints] or ["mass_kg"]
    plt = _plt()
    fig, axes = plt.subplots(1, len(axes_cols), figsize=(4.4 * len(axes_cols), 3.8), squeeze=False)
    best = summary["best"]
    for ax, col in zip(axes[0], axes_cols):
        x = st["columns"].get(col)
        if x is None:
            continue
        f = st["feasible"]
        ax.scatter(x[~f], st["j"][~f], s=5, c="0.8", label="sweep, infeasible")
        ax.scatter(x[f], st["j"][f], s=7, c="0.45", label="sweep, feasible")
        if f.any():
            b = int(np.argmax(np.where(f, st["j"], -np.inf)))
            ax.scatter([x[b]], [st["j"][b]], s=60, marker="s", facecolor="none", edgecolor="k", label="best of sweep")
        ax.scatter([d["columns"][col] for d in best], [d["objective"] for d in best], s=90, marker="*",
                   c=["tab:red" if d["feasible"] else "tab:orange" for d in best], label="optimised")
        for c, op, bnd, _ in o.constraints:
            if c == col:
                ax.axvline(bnd, color="tab:red", ls="--", lw=0.8)
        ax.set_xlabel(col)
        ax.set_ylabel("objective J")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    return save(fig, path, meta)


def write_report(spec, summary: dict, out: Path, sweep_dir=None):
    from rcast_jax.chassis import chassis_from_dict
    out = Path(out)
    meta = {"config_hash": summary["config_hash"], "provenance": summary.get("provenance")}
    o = spec.optimize
    obj = " + ".join(f"{w:g} x {c}" for c, w in o.objective)
    cons = "; ".join(f"{c} {op} {b:g}" for c, op, b, _ in o.constraints) or "none"
    cost = summary["cost"]
    blocks = [("h1", f"rcast optimize: {spec.name}"),
              ("p", f"Maximise J = {obj} subject to {cons}; {o.starts} starts x {o.steps} steps ({o.optimizer}, "
                    f"step {o.learning_rate:g} of each range), soils {', '.join(spec.soils) or '-'}, device "
                    f"{summary['device']}, wall time {summary['wall_s']:.1f} s."),
              ("p", f"Simulated cost: {cost['env_steps']:.4g} env-steps ({cost['forward_rows']} forward evaluations, "
                    f"{cost['gradient_rows']} gradient evaluations at {cost['gradient_cost_ratio']:.3g} x a forward "
                    f"pass, measured in this run; {cost['forward_env_steps_per_design']} env-steps per forward "
                    "evaluation).")]
    blocks += [("table", (["column", "gradient"], [[c, t] for c, t in summary.get("gradient_trust", {}).items()]))]
    sw = summary.get("sweep")
    if sw:
        rows = [["sweep (best feasible)", sw.get("best_objective", float("nan")), sw["variants"], sw["env_steps"], 1.0],
                ["optimiser (best feasible)", next((d["objective"] for d in summary["best"] if d["feasible"]),
                                                   float("nan")), "-", cost["env_steps"], sw["env_steps_ratio"]]]
        blocks += [("h2", "Against the sweep of the same space and objective"),
                   ("table", (["", "objective J", "designs", "env-steps", "env-steps / sweep's"], rows)),
                   ("p", f"{sw['feasible']} of {sw['variants']} sweep designs are feasible; the optimised design "
                         f"{'beats' if sw.get('optimised_beats_sweep') else 'does not beat'} the sweep's best "
                         f"(gain {sw.get('objective_gain', float('nan')):.4g})."),
                   ("img", _beside_sweep(spec, summary, sw["dir"], out / "beside_sweep.png", meta))]
    blocks += [("h2", "Convergence"), ("img", _convergence(summary, out / "convergence.png", meta))]
    names = list(summary["best"][0]["params"]) if summary["best"] else []
    header = ["rank", "J", "feasible"] + [f"margin {k}" for k in summary["best"][0]["margins"]] + names \
        if summary["best"] else []
    trows = [[d["rank"], d["objective"], "yes" if d["feasible"] else "no"] + list(d["margins"].values())
             + [d["params"][n] for n in names] for d in summary["best"]]
    blocks += [("h2", "Best designs (rounded, evaluated again with the exact model)"), ("table", (header, trows))]
    import tomllib
    cfgs, titles = [], []
    for d in summary["best"][:4]:
        if "toml" in d:
            cfgs.append(chassis_from_dict(tomllib.loads((out / d["toml"]).read_text())))
            titles.append(f"#{d['rank']}: J = {d['objective']:.4g}")
    if cfgs:
        blocks += [("h2", "Side views (flat-ground pose)"), ("img", _side_views(cfgs, titles, out / "side_views.png", meta))]
    ch = summary["checks"]
    crow = []
    for sc in [k for k in ch if k not in ("soils", "designs")]:
        for k, v in ch[sc].items():
            if k in ("flag", "env_steps", "bracket_over_diameter"):
                continue
            arr = np.asarray(v, dtype=float)
            vals = arr.mean(axis=-1) if arr.ndim == 2 else arr
            crow.append([f"{sc}.{k}" + (" (mean over soils)" if arr.ndim == 2 else "")] + [float(x) for x in vals])
    blocks += [("h2", "Every scenario of the file and the checks re-run on the best designs (and the sweep's best)"),
               ("table", (["metric"] + ch["designs"], crow))]
    for d in summary["best"][:3]:
        if "toml" in d:
            blocks.append(("pre", (out / d["toml"]).read_text()))
    return html_lib.write(out, "report", f"rcast optimize: {spec.name}", blocks)
