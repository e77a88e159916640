"""Gradient-based chassis optimisation: ``rcast optimize FILE.toml --out DIR``.

A sweep file's parameter space, soils and scenarios plus an ``[optimize]`` table
(:class:`rcast_jax.design.sweepfile.OptimizeSpec`): maximise J = sum(weight * column) subject to
``column <= bound`` / ``column >= bound``, where the columns are the sweep's metric columns (soil
scenarios: the mean over the file's soils) computed by the very array-built programs the sweep runs
(:func:`rcast_jax.scenarios.arrays.run_stage`), here differentiated with respect to the parameter row.

Which objectives carry trustworthy gradients (the file loader refuses the others):

- ``drawbar_pull.*``, ``flat_drive.*`` (drawbar pull, speed, slip, sinkage, power, cost of transport):
  rollouts on soft soil. The wheel-soil forces are smooth functions of sinkage, slip and the wheel
  geometry (Bekker / Wong-Reece / Janosi stress integrals) and the rollout is explicit, so the metric is
  a smooth function of the design for the duration simulated; the gradient is exact for the simulated
  rollout (checked against central differences in float64, ``tests/test_optimize.py``). Long, chaotic
  rollouts would make it noisy; a drawbar-pull or drive test settles to a steady state, which keeps it
  well behaved. A diverged environment gives NaN, its gradient is dropped (zero) for that step.
- ``step_quasistatic.mu_needed``: the quasi-static friction needed to climb a step
  (:mod:`rcast_jax.analysis.quasistatic_xp`), smooth in the geometry except where the critical point
  of the climb changes (a kink); gradients by the implicit function theorem.
- ``tipover.*`` (static tip-over angles, COM height; ground clearance, wheelbase, track, stowed envelope)
  and ``mass_kg``: forward kinematics of the flat pose, smooth except where the limiting support edge or
  the extreme point changes (min / max: kinks).
- not differentiated: ``step_climb.*`` (rigid impacts, a bisection of success/failure) and
  ``slope_climb.*`` (the largest angle of a grid): step functions of the design. They are re-run on the
  final designs as checks (every scenario of the file is).

Method: the parameters are mapped to the unit cube; ``starts`` points (the first valid Sobol points, or
the best of ``screen`` Sobol points evaluated forward) are optimised at once, one batched
``value_and_grad`` per step, with optax (Adam or SGD; the step size is in units of each parameter's
range); bounds by projection (clipping); a step that lands on impossible geometry is halved back towards
the previous point until valid. Constraints: augmented Lagrangian (PHR) on constraints scaled by their
bounds, multipliers updated every step. Integer fields (the grouser count) are relaxed to real numbers
while optimising; the reported designs are rounded and evaluated again with the exact model.

Cost: every evaluation is counted in simulated env-steps; a gradient pass counts as its measured cost
(wall time of a compiled ``value_and_grad`` over that of a compiled forward pass on the same batch, in
this run) times the forward env-steps. A state file written after every step makes runs resumable.
"""
from __future__ import annotations

import dataclasses
import json
import os
import time
from pathlib import Path

import numpy as np

from rcast_jax.core.errors import ConfigError
from rcast_jax.design import sampling
from rcast_jax.design.sweepfile import SweepSpec

# Whether and why each differentiable scenario's gradient is trustworthy (written into optimize.json and the report
# for the columns a run uses; tests/test_optimize.py checks each against central differences in float64).
GRADIENT_TRUST = {
    "drawbar_pull": "smooth: soft-soil stress integrals of sinkage, slip and wheel geometry in an explicit rollout "
                    "that settles to a steady pull at the imposed slip; exact for the simulated rollout",
    "flat_drive": "smooth: soft-soil stress integrals in an explicit rollout; the torque limit (a clip) makes it "
                  "piecewise smooth where a motor saturates; exact for the simulated rollout, noisy if it is long "
                  "and chaotic",
    "tipover": "smooth except where the limiting support edge or the min of the two angles switches (a kink); "
               "clearance, wheelbase, track and envelope are piecewise linear (min / max over points)",
    "step_quasistatic": "implicit-function gradient of the quasi-static root; a kink where the critical point of "
                        "the climb changes",
    "mass_kg": "linear in the masses",
}
BACKTRACK = 8  # halvings of a step that lands on impossible geometry
FORWARD_TIMINGS = 3  # timed forward calls for the gradient's cost ratio


@dataclasses.dataclass(frozen=True)
class Problem:
    """The static part of the objective (hashable: jitted code is specialised on it)."""

    plans: tuple        # arrays.Plan of every scenario the objective and constraints read
    objective: tuple    # ((column, weight), ...)
    constraints: tuple  # ((column, op, bound, scale), ...)

    @property
    def space(self):
        return self.plans[0].space

    def steps_per_row(self, n_soils: int) -> int:
        return sum(p.steps_per_variant(n_soils) for p in self.plans)


def make_problem(spec: SweepSpec, relax: bool, base=None) -> Problem:
    from rcast_jax.chassis import load_chassis
    from rcast_jax.chassis.variants import VariantSpace
    from rcast_jax.scenarios.arrays import Plan
    o = spec.optimize
    space = VariantSpace(base or load_chassis(spec.chassis), tuple(p[0] for p in spec.parameters), relax_integers=relax)
    scen = o.scenarios() or (spec.scenarios[0],)  # mass alone still needs the variant batch (any stage gives it)
    try:
        plans = tuple(Plan.make(space, sc, spec.scenario_params[sc]) for sc in scen)
    except ValueError as exc:
        raise ConfigError(spec.source, "optimize", str(exc)) from None
    return Problem(plans=plans, objective=o.objective, constraints=o.constraints)


def columns(problem: Problem, rows, soils) -> dict:
    """The metric columns the problem reads, (N,) each (soil scenarios: mean over the soils), and ``code``."""
    import jax.numpy as jnp

    from rcast_jax.scenarios.arrays import run_stage
    out = {}
    for plan in problem.plans:
        m = run_stage(plan, rows, soils if plan.needs_soil else None)
        for k, v in m.items():
            if k in ("code", "mass_kg", "flag"):
                continue
            out[f"{plan.scenario}.{k}"] = jnp.mean(v, axis=-1) if v.ndim == 2 else v
        out["mass_kg"], out["code"] = m["mass_kg"], m["code"]
    return out


def terms(problem: Problem, rows, soils):
    """(J (N,), G (N, K) scaled constraint values (<= 0: satisfied), columns)."""
    import jax.numpy as jnp
    cols = columns(problem, rows, soils)
    return (*objective_terms(cols, problem.objective, problem.constraints, jnp), cols)


def objective_terms(cols: dict, objective, constraints, xp):
    """(J, G) from metric columns: J = sum(weight * column), G[..., k] the k-th constraint scaled by its
    bound (<= 0: satisfied); ``xp`` = jax.numpy in the optimiser, numpy for a finished sweep's table."""
    j = sum(w * cols[c] for c, w in objective)
    g = [((cols[c] - b) if op == "<=" else (b - cols[c])) / s for c, op, b, s in constraints]
    return j, (xp.stack(g, axis=-1) if g else xp.zeros(j.shape + (0,), j.dtype))


def _loss(problem, u, lam, rho, jscale, lo, hi, soils):
    """Augmented Lagrangian (PHR) summed over the starts, with per-start terms as aux."""
    import jax.numpy as jnp
    rows = lo[None, :] + (hi - lo)[None, :] * u
    j, g, cols = terms(problem, rows, soils)
    pen = jnp.sum((jnp.maximum(0.0, lam + rho * g) ** 2 - lam ** 2) / (2.0 * rho), axis=-1)  # PHR
    per = -j / jscale + pen
    return jnp.sum(jnp.where(jnp.isfinite(per), per, 0.0)), (j, g, cols, per)


def _programs(problem_relaxed: Problem, problem_exact: Problem):
    """Jitted programs (built once per problem: module-level cache keyed on the hashable problems)."""
    return _PROGRAMS.get((problem_relaxed, problem_exact)) or _build_programs(problem_relaxed, problem_exact)


_PROGRAMS: dict = {}


def _build_programs(pr: Problem, pe: Problem):
    import jax

    def codes(rows):
        return jax.vmap(pr.space.reason_code)(rows)

    progs = {"grad": jax.jit(jax.value_and_grad(lambda *a: _loss(pr, *a), argnums=0, has_aux=True)),
             "forward": jax.jit(lambda rows, soils: terms(pe, rows, soils)),
             "codes": jax.jit(codes)}
    _PROGRAMS[(pr, pe)] = progs
    return progs


def starting_points(spec: SweepSpec, problem: Problem, lo, hi, n: int, codes) -> np.ndarray:
    """The first ``n`` valid points of the file's scrambled-free Sobol sequence (unit cube)."""
    p = len(spec.parameters)
    have, m = np.zeros((0, p)), max(4 * n, 64)
    while len(have) < n:
        u = sampling.sample("sobol", m, p, spec.seed)
        ok = np.asarray(codes(_dev(lo + (hi - lo) * u))) == 0
        have = u[ok]
        if m > 64 * max(n, 1_000):
            raise ConfigError(spec.source, "parameters", f"only {len(have)} of {m} Sobol points of the space are "
                              "valid designs", f"a space with at least {n} valid designs")
        m *= 4
    return have[:n]


def _dev(x):
    import jax
    import jax.numpy as jnp
    return jax.device_put(np.asarray(x, dtype=np.dtype(jnp.asarray(0.0).dtype)))


def _round_integers(space, rows: np.ndarray) -> np.ndarray:
    rows = np.array(rows, dtype=float)
    for k, s in enumerate(space.setters):
        if s.integer:
            rows[:, k] = np.round(rows[:, k])
    return rows


def _feasible(j, g, code) -> np.ndarray:
    return (np.asarray(code) == 0) & np.isfinite(j) & np.all(np.isfinite(g) & (g <= 0.0), axis=-1)


class _State:
    """Optimiser state on disk (``state.npz``, atomic): resumable after a kill at any point."""

    def __init__(self, path: Path):
        self.path = path

    def load(self, key: str):
        if not self.path.exists():
            return None
        z = np.load(self.path, allow_pickle=False)
        if str(z["key"]) != key:
            raise ConfigError(self.path.parent, None, "holds another optimisation (config hash differs); use a new "
                              "--out directory", "an empty or matching directory")
        return {k: z[k] for k in z.files}

    def save(self, **arrays) -> None:
        tmp = self.path.with_name(f"state.{os.getpid()}.tmp.npz")
        np.savez(tmp, **arrays)
        os.replace(tmp, self.path)


def run_optimize(spec: SweepSpec, out: Path, progress=None, log=None, sweep_dir: str | Path | None = None,
                 initial: np.ndarray | None = None, max_steps: int | None = None) -> dict:
    """Run (or resume) the optimisation of ``spec.optimize``; writes ``optimize.json``, ``designs/*.toml``
    and the report under ``out``; returns the summary (the content of optimize.json).

    ``initial``: (starts, parameters) starting points in the unit cube instead of the Sobol points (no
    screen); ``max_steps``: stop after this many steps of this call (the state is kept: run again to
    resume); the summary then says ``complete: False``."""
    import jax
    import optax

    from rcast_jax.scenarios.arrays import soil_table
    from rcast_jax.terramechanics import load_soil

    if spec.optimize is None:
        raise ConfigError(spec.source, "optimize", "is missing", "an [optimize] table (see rcast_jax.design.sweepfile)")
    o = spec.optimize
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.time()
    pr, pe = make_problem(spec, relax=True), make_problem(spec, relax=False)
    space = pe.space
    lo = np.array([p[1] for p in spec.parameters], dtype=float)
    hi = np.array([p[2] for p in spec.parameters], dtype=float)
    lo_d, hi_d = _dev(lo), _dev(hi)
    n_soils = len(spec.soils)
    soils = soil_table([load_soil(n) for n in spec.soils]) if spec.soils else None
    progs = _programs(pr, pe)
    _check_columns(spec, pe, soils)
    fwd_steps = pe.steps_per_row(n_soils)
    cost = {"forward_rows": 0, "gradient_rows": 0}

    def forward(rows: np.ndarray):
        j, g, cols = jax.device_get(progs["forward"](_dev(rows), soils))
        cost["forward_rows"] += len(rows)
        return np.asarray(j, float), np.asarray(g, float), {k: np.asarray(v) for k, v in cols.items()}

    key = spec.optimize_hash()
    state = _State(out / "state.npz")
    saved = state.load(key)
    lr = o.learning_rate if o.schedule == "constant" else optax.cosine_decay_schedule(o.learning_rate, o.steps)
    opt = optax.adam(lr) if o.optimizer == "adam" else optax.sgd(lr)
    n_c = len(o.constraints)
    if saved is None:
        if o.screen:
            cand = starting_points(spec, pe, lo, hi, o.screen, progs["codes"])
            j0, g0, _ = forward(lo + (hi - lo) * cand)
            score = np.where(np.isfinite(j0), j0, -np.inf) / max(np.nanmean(np.abs(j0)), 1e-12) - o.penalty * np.sum(
                np.maximum(np.nan_to_num(g0, nan=1e3), 0.0) ** 2, axis=-1)
            pick = np.argsort(-score, kind="stable")[: o.starts]
            u, jscale = cand[pick], _scale(j0[pick])
        else:
            u = initial if initial is not None else starting_points(spec, pe, lo, hi, o.starts, progs["codes"])
            jscale = None  # from the first gradient evaluation (1 for that step)
        lam = np.zeros((o.starts, n_c))
        hist = {k: np.zeros((0, o.starts)) for k in ("j", "violation", "grad_norm", "loss")}
        best_j, best_u = np.full(o.starts, -np.inf), u.copy()
        step0, leaves = 0, None
        t_grad = []
        screen_rows = cost["forward_rows"]
    else:
        u, lam, jscale = saved["u"], saved["lam"], saved["jscale"]
        hist = {k: saved[f"hist_{k}"] for k in ("j", "violation", "grad_norm", "loss")}
        best_j, best_u, step0 = saved["best_j"], saved["best_u"], int(saved["step"])
        leaves = [saved[f"opt_{i}"] for i in range(int(saved["n_leaves"]))]
        t_grad = list(saved["t_grad"])
        cost.update(forward_rows=int(saved["forward_rows"]), gradient_rows=int(saved["gradient_rows"]))
        screen_rows = int(saved["screen_rows"])
        if log:
            log(f"resuming at step {step0} of {o.steps}")
    u_d = _dev(u)
    opt_state = opt.init(u_d)
    if leaves is not None:
        opt_state = jax.tree_util.tree_unflatten(jax.tree_util.tree_structure(opt_state), [_dev(x) for x in leaves])
    stop = o.steps if max_steps is None else min(o.steps, step0 + max_steps)
    for k in range(step0, stop):
        t0 = time.time()
        sc = np.ones(o.starts) if jscale is None else jscale
        (_, (j, g, cols, per)), grad = progs["grad"](u_d, _dev(lam), o.penalty, _dev(sc), lo_d, hi_d, soils)
        j, g, code, per, grad = (np.asarray(x) for x in jax.device_get((j, g, cols["code"], per, grad)))
        t_grad.append(time.time() - t0)
        cost["gradient_rows"] += o.starts
        if jscale is None:  # each start's objective scale, fixed from its first evaluation
            jscale = _scale(j)
        grad = np.where(np.isfinite(grad), grad, 0.0)
        viol = np.max(np.maximum(g, 0.0), axis=-1) if n_c else np.zeros(o.starts)
        feas = _feasible(j, g, code)
        better = feas & (j > best_j)
        best_j = np.where(better, j, best_j)
        best_u = np.where(better[:, None], u, best_u)
        hist = {"j": np.vstack([hist["j"], j]), "violation": np.vstack([hist["violation"], viol]),
                "grad_norm": np.vstack([hist["grad_norm"], np.linalg.norm(grad, axis=-1)]),
                "loss": np.vstack([hist["loss"], per])}
        updates, opt_state = opt.update(_dev(grad), opt_state, u_d)
        u_new = np.clip(u + np.asarray(updates), 0.0, 1.0)
        u = _backtrack(u, u_new, lo, hi, progs["codes"])
        u_d = _dev(u)
        if n_c:
            lam = np.maximum(0.0, lam + o.penalty * np.nan_to_num(g, nan=0.0))
        state.save(key=key, u=u, lam=lam, jscale=jscale, best_j=best_j, best_u=best_u, step=k + 1,
                   n_leaves=len(jax.tree_util.tree_leaves(opt_state)), t_grad=np.asarray(t_grad),
                   forward_rows=cost["forward_rows"], gradient_rows=cost["gradient_rows"], screen_rows=screen_rows,
                   **{f"opt_{i}": np.asarray(x) for i, x in enumerate(jax.tree_util.tree_leaves(opt_state))},
                   **{f"hist_{n}": v for n, v in hist.items()})
        if progress is not None:
            progress(k + 1, o.steps)
        if log is not None:
            bj = f"{np.max(best_j):.5g}" if np.isfinite(best_j).any() else "none feasible yet"
            log(f"step {k + 1}/{o.steps}: J mean {np.nanmean(j):.5g}, best feasible {bj}, "
                f"max violation {np.max(viol):.3g}, {t_grad[-1]:.2f} s")
    if stop < o.steps:
        return {"complete": False, "step": stop}
    # final designs: each start's best feasible iterate (or its first point) and its last point (after the
    # last update, not yet evaluated), rounded and evaluated exactly
    first = np.where(np.isfinite(best_j)[:, None], best_u, u)
    rows = _round_integers(space, lo + (hi - lo) * np.concatenate([first, u]))
    j_ex, g_ex, cols_ex = forward(rows)
    # the forward pass's compiled cost on the gradient's batch shape (starts x parameters): median of
    # FORWARD_TIMINGS calls after one untimed (compiling) call, each counted
    t_fwd = []
    for _ in range(FORWARD_TIMINGS + 1):
        t0 = time.time()
        jax.block_until_ready(progs["forward"](_dev(rows[: o.starts]), soils))
        t_fwd.append(time.time() - t0)
        cost["forward_rows"] += o.starts
    t_fwd = float(np.median(t_fwd[1:]))
    feas = _feasible(j_ex, g_ex, cols_ex["code"])
    order = np.lexsort((-np.nan_to_num(j_ex, nan=-np.inf), ~feas))
    _, uniq = np.unique(np.round(rows[order], 12), axis=0, return_index=True)
    order = order[np.sort(uniq)][: o.keep]
    t_g = float(np.median(t_grad[1:])) if len(t_grad) > 1 else float("nan")
    ratio = t_g / t_fwd if t_fwd > 0 else float("nan")
    env = {"forward_env_steps_per_design": fwd_steps, "forward_rows": cost["forward_rows"],
           "gradient_rows": cost["gradient_rows"], "screen_rows": screen_rows,
           "gradient_cost_ratio": ratio, "gradient_seconds_median": t_g, "forward_seconds": t_fwd,
           "env_steps": fwd_steps * (cost["forward_rows"] + ratio * cost["gradient_rows"])}
    designs = _designs(spec, space, rows, order, j_ex, g_ex, cols_ex, feas, out)
    sweep_cmp = compare_with_sweep(spec, sweep_dir, designs, env["env_steps"]) \
        if sweep_dir is not None else None
    check_rows = rows[order]
    if sweep_cmp and "best_params" in sweep_cmp:  # the sweep's best design checked alongside (last column)
        check_rows = np.vstack([check_rows, [sweep_cmp["best_params"][n] for n in space.names]])
    checks = _checks(spec, space, check_rows, soils)
    checks["designs"] = [f"optimised #{d['rank']}" for d in designs] + (["sweep best"] if len(check_rows) > len(designs)
                                                                       else [])
    from rcast_jax.io import provenance
    trust = {c: GRADIENT_TRUST[c.split(".")[0] if "." in c else c] for c in o.columns()}
    summary = {"name": spec.name, "complete": True, "config_hash": key, "optimize": spec.optimize_json(),
               "gradient_trust": trust,
               "objective": [list(x) for x in o.objective], "constraints": [list(x) for x in o.constraints],
               "best": designs, "checks": checks, "cost": env,
               "history": {k: v.tolist() for k, v in hist.items()}, "wall_s": time.time() - t_start,
               "device": str(jax.devices()[0].device_kind), "provenance": provenance(seed=spec.seed)}
    if sweep_cmp is not None:
        summary["sweep"] = sweep_cmp
    from rcast_jax.design.sweep import _write_json
    _write_json(out / "optimize.json", summary, default=_json_default)
    from rcast_jax.design.optreport import write_report
    summary["report"] = [str(p) for p in write_report(spec, summary, out, sweep_dir)]
    return summary


def _scale(j) -> np.ndarray:
    """Per-start objective scale |J| of the first evaluation (1 where it is not finite or ~0): the augmented
    Lagrangian weighs the constraints against J / scale, so starts are independent of each other."""
    a = np.abs(np.asarray(j, dtype=float))
    return np.where(np.isfinite(a) & (a > 1e-9), a, 1.0)


def _backtrack(u_old: np.ndarray, u_new: np.ndarray, lo, hi, codes) -> np.ndarray:
    """Each start's step halved back towards its previous point until the geometry is valid (else kept)."""
    fr = 0.5 ** np.arange(BACKTRACK + 1)
    cand = u_old[None] + fr[:, None, None] * (u_new - u_old)[None]  # (B+1, S, P)
    c = np.asarray(codes(_dev((lo + (hi - lo) * cand).reshape(-1, u_old.shape[1])))).reshape(cand.shape[:2])
    ok = c == 0
    first = np.argmax(ok, axis=0)
    take = ok.any(axis=0)
    pick = cand[first, np.arange(u_old.shape[0])]
    return np.where(take[:, None], pick, u_old)


def _check_columns(spec: SweepSpec, problem: Problem, soils) -> None:
    """Every column of the objective and constraints exists (shapes only: nothing is computed)."""
    import jax
    import jax.numpy as jnp
    row = jax.ShapeDtypeStruct((1, len(spec.parameters)), jnp.asarray(0.0).dtype)
    have = set(jax.eval_shape(lambda r: columns(problem, r, soils), row)) - {"code"}
    for col, key in [(c, "optimize.objective") for c, _ in problem.objective] + \
                    [(c[0], "optimize.constraints") for c in problem.constraints]:
        if col not in have:
            raise ConfigError(spec.source, key, f"column {col!r} is not a metric of the file's scenarios",
                              ", ".join(sorted(have)))


def _designs(spec, space, rows, order, j, g, cols, feas, out: Path) -> list:
    from rcast_jax.chassis.tomlio import config_toml
    (out / "designs").mkdir(exist_ok=True)
    o = spec.optimize
    res = []
    for rank, i in enumerate(order):
        d = {"rank": rank + 1, "objective": float(j[i]), "feasible": bool(feas[i]),
             "params": {n: float(v) for n, v in zip(space.names, rows[i])},
             "margins": {f"{c} {op} {b:g}": float((b - cols[c][i]) if op == "<=" else (cols[c][i] - b))
                         for c, op, b, _ in o.constraints},
             "columns": {c: float(cols[c][i]) for c in o.columns()}}
        code = int(cols["code"][i])
        if code == 0:
            cfg = space.config(rows[i]).replace(name=f"{spec.name}_opt{rank + 1}")
            path = out / "designs" / f"{spec.name}_opt{rank + 1}.toml"
            path.write_text(config_toml(cfg, f"design {rank + 1} of rcast optimize {spec.name} (base {spec.chassis}); "
                                        f"objective {float(j[i]):.6g}; SI units"))
            d["toml"] = str(path.relative_to(out))
        else:
            d["invalid_reason"] = space.reasons[code]
        res.append(d)
    return res


def _checks(spec: SweepSpec, space, rows: np.ndarray, soils) -> dict:
    """Every scenario of the file re-run on the final designs (the sweep's programs, forward): the dynamic
    step climb and the slope grid included. Metrics per design (soil scenarios: per soil)."""
    import jax

    from rcast_jax.scenarios.arrays import Plan, stage
    out = {}
    params = {**spec.scenario_params, **spec.optimize.check_params}
    for sc in tuple(spec.scenarios) + tuple(c for c in spec.optimize.checks if c not in spec.scenarios):
        plan = Plan.make(space, sc, params[sc])
        res = jax.device_get(stage(plan, _dev(rows), soils if plan.needs_soil else None))
        out[sc] = {k: np.asarray(v).tolist() for k, v in res.items() if k not in ("code", "mass_kg")}
        out[sc]["env_steps"] = plan.steps_per_variant(len(spec.soils)) * len(rows)
    out["soils"] = list(spec.soils)
    return out


def sweep_table(spec: SweepSpec, sweep_dir) -> dict:
    """Per variant of a finished sweep of the same space: the objective J, scaled constraints G, feasibility
    and the columns (soil columns: mean over the sweep's soils, as the optimiser computes them)."""
    import pyarrow.parquet as pq
    sweep_dir = Path(sweep_dir)
    man = json.loads((sweep_dir / "manifest.json").read_text())
    t = pq.read_table(sweep_dir / "results.parquet").to_pydict()
    o = spec.optimize
    if [p[0] for p in man["sweep"]["parameters"]] != [p[0] for p in spec.parameters]:
        raise ConfigError(sweep_dir, "manifest.json", "sweeps another parameter space",
                          ", ".join(p[0] for p in spec.parameters))
    vid = np.asarray(t["variant_id"])
    n = int(vid.max()) + 1
    cnt = np.bincount(vid, minlength=n)

    def per_variant(col):
        x = np.asarray(t[col], dtype=float)
        return np.bincount(vid, weights=x, minlength=n) / cnt  # NaN propagates (a NaN soil NaNs the mean)

    cols = {c: per_variant(c) for c in o.columns()}
    valid = np.bincount(vid, weights=np.asarray(t["valid"], dtype=float), minlength=n) == cnt
    j, g = objective_terms(cols, o.objective, o.constraints, np)
    params = {p[0]: per_variant(p[0]) for p in spec.parameters}
    from rcast_jax.design.sweep import plans_for
    plans = {p.scenario: p for p in plans_for(spec)[1]}
    steps = sum(plans[sc].steps_per_variant(len(spec.soils)) for sc in man["sweep"]["scenarios"]) * n
    return {"j": j, "g": g, "feasible": _feasible(j, g, np.where(valid, 0, 1)), "columns": cols, "params": params,
            "n": n, "env_steps": steps, "scenarios": man["sweep"]["scenarios"], "hash": man.get("config_hash"),
            "wall_s": _sweep_wall(sweep_dir)}


def _sweep_wall(sweep_dir: Path):
    p = sweep_dir / "timing.json"
    if not p.exists():
        return None
    return float(sum(r["wall_s"] for r in json.loads(p.read_text())["runs"]))


def compare_with_sweep(spec: SweepSpec, sweep_dir, designs: list, env_steps: float) -> dict:
    """The optimised designs against the best feasible design of a sweep of the same space and objective."""
    st = sweep_table(spec, sweep_dir)
    feas = st["feasible"]
    best = int(np.argmax(np.where(feas, st["j"], -np.inf))) if feas.any() else None
    opt_best = next((d for d in designs if d["feasible"]), None)
    res = {"dir": str(sweep_dir), "variants": st["n"], "feasible": int(feas.sum()), "env_steps": st["env_steps"],
           "wall_s": st["wall_s"], "scenarios": st["scenarios"]}
    if best is not None:
        res["best_variant"] = best
        res["best_objective"] = float(st["j"][best])
        res["best_params"] = {k: float(v[best]) for k, v in st["params"].items()}
    if opt_best is not None and best is not None:
        res["optimised_beats_sweep"] = bool(opt_best["objective"] > st["j"][best])
        res["objective_gain"] = float(opt_best["objective"] - st["j"][best])
    res["env_steps_ratio"] = float(env_steps / st["env_steps"]) if st["env_steps"] else None
    return res


def _json_default(x):
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    return str(x)
