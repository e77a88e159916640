"""Discovery: find where simulation and measurement disagree, name the missing effect, add it, repeat.

Steps (``rcast discover``):

a. numerics first: at the base fit, predictions with the production quadrature order are compared with
   64 nodes per panel (over 5x finer), and the steady-state load balance residual is checked; both are reported relative to
   the measurement noise, so numerical error is never mistaken for missing physics;
b. fit the base model (multi-start Levenberg-Marquardt from starts spread around the initial soil);
c. residual diagnostics: standardised residuals against slip, load, grouser count and sinkage (slope
   tests), and a lack-of-fit F test per quantity (scatter of the slip-level means about the model against
   the trial scatter within levels: the measured noise model);
d. every candidate effect of the registry is refitted with the current model and scored by
   cross-validation that holds out whole slip levels (or loads, or wheels) and by BIC;
e. a candidate is accepted only if (1) its held-out improvement is significant (one-sided paired test over the
   held-out levels, Wilcoxon's signed-rank by default, p < ``p_value``) and at least ``min_gain`` relative, (2) BIC
   drops by more than ``bic_drop``, (3) its parameters are physically plausible (inside their ranges, not on a limit) and
   identifiable (a finite standard error and a variance inflation below 1e4, i.e. not a combination of the
   other free parameters; the 95 % intervals are reported); a refused candidate with some (not all) of its
   parameters on a limit is refitted with those held at 0 (their base-model value) and judged again, and is
   named with them held if it passes;
   of the accepted candidates the best is added, unless one with fewer parameters is not significantly worse
   held out (the same paired test): then the simpler (:func:`_parsimonious`); the loop repeats until nothing
   more is accepted. Forward selection is greedy: with ``branches`` > 1, the other candidates that passed in a
   round start search paths of their own (up to ``branches`` per data set), each continued by the same rules; a
   path replaces the main one only if its named model is significantly better held out (the paired test), and
   every path's effects and gap are noted. Candidate fits start from the current optimum (plus ``fit_starts - 1`` spread starts and
   ``fresh_starts`` from the base fit's start points, where asked for);
f. where the named effects leave a held-out gap above ``propose_above``, a **proposal**: correction terms
   (:mod:`rcast_jax.terramechanics.terms`, stress-level changes as functions of slip, sinkage, lug density and
   arc position) selected the same way and by the same tests, reported as an unnamed hypothesis with its
   formula, held-out gain and the named effect it most resembles (:mod:`rcast_jax.discovery.hypotheses`);
g. **rival hypotheses** (the named model with a selected effect swapped for one that scored as well, pairs of
   the best single effects, the proposal) scored on the same folds; where several fit as well, the **next
   measurement** (wheel, load, slip levels from a stated feasible set) that best separates them;
h. the gap before and after: the RMS standardised residual on held-out slip levels (1 = noise level), and a
   verdict that is never silent above 2 noise units.

Efficiency: every model in the loop is the full model (every candidate, base effect and correction term compiled
in) with those that are off held at their parameter value 0, which is exactly the base model (each vanishes with
its parameter, tested). So one compiled program fits the base model, every candidate, fold and data set and
predicts the next measurement: a batch of
Levenberg-Marquardt fits warm-started from the current optimum (vmapped), with per-fit masks, in chunks of
``chunk_size()`` fits (8 on a CPU, 128 on a GPU); the LM loop of a chunk stops as soon as all its fits have
converged, one forward-mode pass per iteration gives both residuals and Jacobian, and the Jacobian has a column
per free parameter of the fit only (K slots), not one per parameter of the full model. Timing: ``rcast bench
--suite discover`` (data sets end to end, cold and warm compilation cache; results/bench/).
"""
from __future__ import annotations

import dataclasses
import functools
import math
import time

import jax
import jax.numpy as jnp
import numpy as np

from rcast_jax.core.smath import Z975
from rcast_jax.discovery import hypotheses as hyp
from rcast_jax.discovery import stats
from rcast_jax.fitting import engine
from rcast_jax.fitting.api import DEFAULT_FREE
from rcast_jax.fitting.data import FitData, Levels, prepare
from rcast_jax.fitting.models import SteadyModel
from rcast_jax.fitting.space import Space
from rcast_jax.terramechanics import ModelSpec, Soil
from rcast_jax.terramechanics import effects as effects_lib
from rcast_jax.terramechanics import terms as terms_lib
from rcast_jax.wheeldata import MEASURED_COLUMNS, WheelDataset

QUANTITIES = MEASURED_COLUMNS


@dataclasses.dataclass(frozen=True)
class DiscoverySettings:
    base_free: tuple = DEFAULT_FREE
    cv_by: str = "slip"            # 'slip' | 'load' | 'wheel': what a fold holds out
    max_folds: int = 6
    lm_iters: int = 25            # warm-started fits converge in a few steps
    polish_iters: int = 60        # the accepted model and the base are converged further
    lm_ftol: float = 1e-8         # candidate and fold fits stop at a relative loss change below this (~1e-6 noise
    #                               units^2 on a loss of ~100: far below the held-out differences tested);
    #                               the base and accepted models are polished to POLISH_FTOL
    p_value: float = 0.05
    paired_test: str = "signed_rank"  # the one-sided paired test over held-out levels behind every "significantly
    #                                   better / worse" (acceptance, parsimony, search paths, rivals): Wilcoxon's
    #                                   signed-rank test ('signed_rank', stats.signed_rank_one_sided) or Student's t
    #                                   ('t'); see results/discovery/README.md for why the rank test
    min_gain: float = 0.05         # relative held-out improvement at least this
    bic_drop: float = 10.0         # "very strong" evidence (Kass & Raftery 1995)
    quad_check_order: int = 64
    exclude_effects: tuple = ()    # named effects left out of the candidate set (e.g. to test proposals)
    proposals: bool = True         # propose correction terms where the named effects leave a gap
    propose_above: float = 1.25    # ... of more than this held-out gap (noise units)
    max_terms: int = 2             # terms in a proposal at most
    hypotheses: bool = True        # rival explanations (swaps, pairs, the proposal) and the next measurement
    pair_top: int = 4              # pairs among this many best single effects of the first round
    next_loads: tuple | None = None  # feasible set of the next measurement (None: from the data, see hypotheses)
    next_slips: tuple | None = None
    next_trials: int = 3           # repeats planned at each slip level of the suggested measurement
    next_levels: int = 3           # slip levels of the suggested measurement (one wheel, one load)
    fit: engine.FitSettings = engine.FitSettings(starts=4)  # base fit: starts (at least 4), spread, seed
    fit_starts: int = 1            # starts of every candidate and fold fit: the warm start, plus fit_starts - 1
    #                                spread by fit.start_spread around it (seeded); the lowest training chi^2 wins
    #                                (real data, where a misspecified model has several optima)
    hold: tuple = ()               # ((name, value), ...): parameters of base effects held at these values in every
    #                                fit (published values; a cross-wheel fold cannot learn a parameter that only
    #                                the other wheel informs)
    fresh_starts: int = 0          # more starts of every candidate's all-rows fit away from the current model: the
    #                                first fresh_starts of the base fit's start points (the initial soil and its
    #                                spread), effect parameters at their theory defaults; an added effect can move
    #                                the soil to another basin that no small step from the warm start reaches
    branches: int = 1              # search paths per data set at most (1: plain forward selection). Where several
    #                                candidates pass in one round, the others than the one added start paths of
    #                                their own (best held-out gain first) until there are this many; each path
    #                                goes on by the same rules, and another path replaces the main one only if its
    #                                named model is significantly better held out (the paired test, p_value)


def _model_effects(base_effects=()) -> tuple[str, ...]:
    """The effects compiled into the discovery's full model, in ModelSpec order: the candidates, the base effects
    and the correction terms (a registry effect that is neither a candidate nor a base effect would only cost time)."""
    use = set(effects_lib.candidate_names()) | set(base_effects) | set(terms_lib.term_names())
    return tuple(n for n in effects_lib.all_names() if n in use)


def _all_effect_params(effects):
    names, owner = [], {}
    for n in effects:  # named effects, then the correction terms
        for p in effects_lib.get(n).params:
            names.append(p.name)
            owner[p.name] = n
    return names, owner


@dataclasses.dataclass(frozen=True)
class _Problem:
    """Static description shared by every fit of one discovery run."""

    model: SteadyModel
    space: Space
    owner: tuple  # per parameter: effect name or '' for base parameters


def make_problem(base_free, base_effects=()) -> _Problem:
    effects = _model_effects(base_effects)
    eff_names, owner = _all_effect_params(effects)
    names = tuple(base_free) + tuple(eff_names)
    return _Problem(model=SteadyModel(ModelSpec(effects=effects)), space=Space(names),
                    owner=tuple(owner.get(n, "") for n in names))


def _physical(problem: _Problem, u, mask, fixed):
    phys = problem.space.to_physical(u)
    return {n: jnp.where(mask[i] > 0, phys[n], fixed[i]) for i, n in enumerate(problem.space.names)}


def _scaled(y, data: FitData):
    w = data.mask * data.row_mask[:, None]
    return ((y - data.meas) / data.scale[None, :]) * w


@functools.partial(jax.jit, static_argnames=("problem",))
def _lm_batch(problem, iters, ftol, base, data_b, u0_b, idx_b, valid_b, fixed_b):
    """B warm-started LM fits, each with its own training rows and free parameters; ``iters`` is traced, so
    the candidate refits and the longer polish share one compiled program (``ftol`` too).

    A fit moves only its free parameters, given as K slots (``idx``: indices into u, padded with the dummy
    index p; ``valid``: 1 for a real slot): the forward-mode Jacobian has K columns instead of one per
    parameter of the full model (all effects and correction terms: ~25), which is most of an LM step's cost.
    Returns u, loss, converged, the Fisher information J^T J scattered to (p, p), chi^2 on the training rows
    and the model's predictions on every row (held-out rows too)."""
    p = len(problem.space.names)

    def one(data, u0, idx, valid, fixed):
        mask = jnp.zeros(p + 1).at[idx].max(valid)[:p]
        u0e = jnp.concatenate([u0, jnp.zeros(1)])
        full = lambda v: u0e.at[idx].set(v)[:p]  # noqa: E731
        def res(v):  # residuals on the training rows, and predictions on every row (held-out rows too)
            y = problem.model(_physical(problem, full(v), mask, fixed), data, base)
            return _scaled(y, data).reshape(-1), y

        lm = engine.levenberg_marquardt(res, u0e[idx], iters, free_mask=valid, has_aux=True, ftol=ftol)
        u = full(lm.u)
        fisher = jnp.zeros((p + 1, p + 1)).at[idx[:, None], idx[None, :]].set(lm.jacobian.T @ lm.jacobian)
        return u, lm.loss, lm.converged, fisher[:p, :p], jnp.sum(lm.residuals ** 2), lm.aux, lm.jacobian

    args = (data_b, u0_b, idx_b, valid_b, fixed_b)
    if u0_b.shape[0] == 1:  # one fit a call (the CPU default): no vmap of the LM while loop, whose batching
        #                     rule re-traces the model's jaxpr (seconds of tracing, and a larger program)
        out = one(*jax.tree_util.tree_map(lambda x: x[0], args))
        return jax.tree_util.tree_map(lambda x: x[None], out)
    return jax.vmap(one)(*args)


CHUNK_CPU = 1    # fits per compiled call on a CPU: one, because a vmapped LM loop runs every lane until the batch's
#                  slowest fit ends (on two cores lanes are not free: 8 lanes cost ~8 fits) and batching the loop
#                  costs seconds of tracing; the model still vectorises over the data's rows
CHUNK_GPU = 128  # on an accelerator a whole round (candidates x folds x data sets) is one call: lanes are cheap


def chunk_size() -> int:
    """Fits per compiled call on the default device (``RCAST_DISCOVER_CHUNK`` overrides)."""
    import os
    env = os.environ.get("RCAST_DISCOVER_CHUNK")
    if env:
        return max(int(env), 1)
    return CHUNK_CPU if jax.default_backend() == "cpu" else CHUNK_GPU


SLOTS_EXTRA = 8  # free-parameter slots of a fit beyond the base parameters (one compiled shape while the
#                  active effects, the candidate and any correction terms have at most this many parameters)


def _slots(problem, masks) -> int:
    base = sum(1 for o in problem.owner if o == "")
    need = max(int(np.sum(m > 0)) for m in masks)
    k = base + SLOTS_EXTRA
    while k < need:
        k += 4
    return k


POLISH_FTOL = 1e-10


def _run_chunks(problem, iters, base, items, fixed, jacobians=False, ftol=POLISH_FTOL):
    """Run LM fits for ``items`` = [(FitData, u0, mask)] in fixed-size chunks (the last one padded). Returns
    per fit: u, chi^2, Fisher information, converged, standardised residuals and predictions on every row
    (R, 3); with ``jacobians`` also the residual Jacobians (R*3, K) in slot order (the free parameters in index
    order)."""
    p = len(problem.space.names)
    k = _slots(problem, [it[2] for it in items])
    us, chis, fishers, dones, res, ys, jacs = [], [], [], [], [], [], []
    size = chunk_size()
    for c0 in range(0, len(items), size):
        chunk = items[c0:c0 + size]
        n = len(chunk)
        chunk = chunk + [chunk[-1]] * (size - n)
        data_b = jax.tree_util.tree_map(lambda *x: jnp.stack(x), *[it[0] for it in chunk])
        u0_b = jnp.asarray(np.stack([it[1] for it in chunk]))
        idx = np.full((size, k), p, dtype=np.int32)
        valid = np.zeros((size, k))
        for i, it in enumerate(chunk):
            free = np.flatnonzero(np.asarray(it[2]) > 0)
            idx[i, :len(free)], valid[i, :len(free)] = free, 1.0
        fixed_b = jnp.asarray(np.tile(fixed, (size, 1)))
        u, f, done, fisher, chi2, y, jac = _lm_batch(problem, jnp.asarray(iters), jnp.asarray(ftol, dtype=float), base,
                                                     data_b, u0_b, jnp.asarray(idx), jnp.asarray(valid), fixed_b)
        meas, scale, m = (np.asarray(x) for x in (data_b.meas, data_b.scale, data_b.mask))
        r_all = (np.asarray(y) - meas) / scale[:, None, :] * m
        us.append(np.asarray(u)[:n])
        chis.append(np.asarray(chi2)[:n])
        fishers.append(np.asarray(fisher)[:n])
        dones.append(np.asarray(done)[:n])
        res.append(r_all[:n])
        ys.append(np.asarray(y)[:n])
        if jacobians:
            jacs.append(np.asarray(jac)[:n])
    out = (np.concatenate(us), np.concatenate(chis), np.concatenate(fishers), np.concatenate(dones),
           np.concatenate(res), np.concatenate(ys))
    return out + (np.concatenate(jacs),) if jacobians else out


def fold_start(u_full, mask, jac_full, train, u_reset) -> tuple[np.ndarray, np.ndarray]:
    """A fold's start: the all-rows optimum ``u_full``, except that a free parameter which only the fold's
    held-out rows inform -- its column of the all-rows residual Jacobian ``jac_full`` ((rows x quantities, free
    slots), slots in index order) is zero on the training rows ``train`` but not on all rows, e.g. a lug parameter
    when the training rows are a smooth wheel's -- starts from ``u_reset`` (its default) instead. Without this it
    would carry the value learned from the held-out rows into their prediction (the fold fit cannot move it).
    Returns the start and the boolean mask of the reset slots (extra starts must not move them either: the
    training chi^2 cannot tell their values apart, so the winning start would pick one at random)."""
    u0 = np.array(u_full, dtype=float)
    reset = np.zeros(len(u0), dtype=bool)
    free = np.flatnonzero(np.asarray(mask) > 0)
    j = np.asarray(jac_full).reshape(len(train), -1, np.asarray(jac_full).shape[-1])  # (rows, quantities, slots)
    rows = np.asarray(train) > 0
    for k, i in enumerate(free):
        if np.any(j[:, :, k] != 0.0) and not np.any(j[rows, :, k] != 0.0):
            u0[i] = u_reset[i]
            reset[i] = True
    return u0, reset


def _run_best_of(problem, iters, base, items, fixed, ftol, starts: int, spread: float, rng, jacobians=False,
                 keep=None, extra=None):
    """:func:`_run_chunks` with ``starts`` fits per item: the item's own start, and ``starts - 1`` more with the
    free parameters (its mask) moved by ``spread`` x N(0, 1) in the unconstrained space (``rng``: seeded); per
    item the fit with the lowest chi^2 on its training rows is returned. ``keep``: per item, a boolean mask of
    free slots the extra starts leave at the item's start (see :func:`fold_start`). ``extra``: per item, an
    array (m, parameters) of further starts (fresh starts). ``starts = 1`` and no extra: exactly _run_chunks."""
    if not items or (starts <= 1 and not (extra is not None and any(len(e) for e in extra))):
        return _run_chunks(problem, iters, base, items, fixed, jacobians=jacobians, ftol=ftol)
    many, first = [], []  # every item's starts are contiguous in ``many``, from index first[k]
    for k, (data, u0, m) in enumerate(items):
        offsets = np.zeros((1, len(u0)))
        if starts > 1:
            move = np.asarray(m) > 0
            if keep is not None:
                move = move & ~np.asarray(keep[k], dtype=bool)
            offsets = rng.standard_normal((starts, len(u0))) * spread * move
            offsets[0] = 0.0
        us = [np.asarray(u0, dtype=float) + o for o in offsets]
        if extra is not None:
            us += [np.asarray(e, dtype=float) for e in extra[k]]
        first.append(len(many))
        many.extend((data, u, m) for u in us)
    out = _run_chunks(problem, iters, base, many, fixed, jacobians=jacobians, ftol=ftol)
    chi2 = np.where(np.isfinite(out[1]), out[1], np.inf)
    bounds = first + [len(many)]
    pick = np.array([a + int(np.argmin(chi2[a:b])) for a, b in zip(bounds[:-1], bounds[1:])])
    return tuple(x[pick] for x in out)


@dataclasses.dataclass
class Candidate:
    iteration: int
    name: str
    cv_score: float          # mean held-out standardised squared residual
    cv_gain: float           # relative improvement over the current model
    p_value: float
    delta_bic: float
    params: dict
    intervals: dict
    plausible: bool
    identifiable: bool
    accepted: bool
    reasons: list
    stage: str = "registry"  # 'registry' (named effects) or 'proposal' (correction terms)
    held: list = dataclasses.field(default_factory=list)  # its parameters held at 0 (their base-model value)


@dataclasses.dataclass
class DiscoveryResult:
    selected_effects: list
    gap_before: float
    gap_after: float
    gap_metric: str
    gap_before_by_quantity: dict
    gap_after_by_quantity: dict
    candidates: list
    numerics: dict
    diagnostics_before: dict
    diagnostics_after: dict
    params_before: dict
    params_after: dict
    folds: int
    cv_by: str
    wall_time_s: float
    notes: list
    verdict: str = ""          # never empty: what was named, or what still fails and where (a plain statement)
    worst_groups: list = dataclasses.field(default_factory=list)  # where the final model misses most (all rows)
    worst_held_out: list = dataclasses.field(default_factory=list)  # where its fold predictions miss most: what
    #                                                                  the held-out gap is made of
    proposal: dict | None = None   # correction terms proposed where the named effects leave a gap (hypotheses.py)
    hypotheses: list = dataclasses.field(default_factory=list)  # rival explanations with held-out scores
    next_measurement: dict | None = None  # where several fit as well: the point that best separates them
    residuals_before: np.ndarray = dataclasses.field(repr=False, default=None)
    residuals_after: np.ndarray = dataclasses.field(repr=False, default=None)
    soil_before: Soil = dataclasses.field(repr=False, default=None)
    soil_after: Soil = dataclasses.field(repr=False, default=None)
    curves: list = dataclasses.field(default_factory=list)  # per wheel and load group: the models along slip

    def to_json(self) -> dict:
        d = {k: v for k, v in dataclasses.asdict(self).items()
             if k not in ("residuals_before", "residuals_after", "soil_before", "soil_after")}
        return d


def _folds(ds: WheelDataset, levels: Levels, by: str, max_folds: int) -> list[np.ndarray]:
    """Row masks of the training sets; each fold holds out whole slip levels / load groups / wheels."""
    if by == "slip":
        keys = np.arange(len(levels))
        order = np.argsort(levels.slip)
        groups = [keys[order[i::min(max_folds, len(keys))]] for i in range(min(max_folds, len(keys)))]
        held = [np.isin(levels.index, g) for g in groups]
    elif by == "load":
        gs = np.unique(levels.group_of)
        held = [np.isin(levels.index, np.flatnonzero(levels.group_of == g)) for g in gs]
    elif by == "wheel":
        held = [ds.wheel_id == w for w in np.unique(ds.wheel_id)]
    else:
        raise ValueError(f"cv_by must be slip, load or wheel, not {by!r}")
    if len(held) < 2:
        raise ValueError(f"cross-validation by {by} needs at least two groups; the data have {len(held)}")
    return [~h for h in held]


@functools.lru_cache(maxsize=16)
def _numerics_program(spec, order: int):
    """Production vs reference-order steady state per data row, jitted once per (spec, order)."""
    from rcast_jax.terramechanics import Wheel, forces_at_slip, steady_state
    fine = dataclasses.replace(spec, quad_order=order)

    def row(soil, r, b, gc, gh, w, s):
        wheel = Wheel(radius=r, width=b, grouser_count=gc, grouser_height=gh)
        a = steady_state(soil, wheel, w, s, 0.0, spec)
        f = forces_at_slip(soil, wheel, a.sinkage, s, 0.0, fine)
        y_a = jnp.stack([a.drawbar_pull, a.torque, a.sinkage])
        b_ = steady_state(soil, wheel, w, s, 0.0, fine)
        y_b = jnp.stack([b_.drawbar_pull, b_.torque, b_.sinkage])
        return y_a, y_b, jnp.abs(a.vertical_force - w) / w, jnp.abs(f.vertical_force - w) / w

    return jax.jit(jax.vmap(row, in_axes=(None, 0, 0, 0, 0, 0, 0)))


def numerics_check(problem: _Problem, base: Soil, data: FitData, u, mask, fixed, order: int, effects=()) -> dict:
    """Quadrature and steady-state convergence at the fitted parameters, relative to the noise scale. Only the
    ``effects`` that are on are compiled in (the others are 0 at the base fit: exactly the base model), which
    keeps this check's two compiled programs small."""
    phys = _physical(problem, jnp.asarray(u), jnp.asarray(mask), jnp.asarray(fixed))
    soil = base.set(**phys)
    spec = dataclasses.replace(problem.model.spec, effects=tuple(effects))
    ya, yb, bal, bal_fine = _numerics_program(spec, order)(soil, data.radius, data.width, data.grouser_count,
                                                          data.grouser_height, data.load, data.slip)
    err = np.max(np.abs(np.asarray(ya) - np.asarray(yb)), axis=0) / np.asarray(data.scale)
    return {"quadrature_order": spec.quad_order, "reference_order": order,
            "quadrature_error_over_noise": dict(zip(QUANTITIES, map(float, err))),
            "load_balance_residual_max": float(np.max(np.asarray(bal))),
            "load_balance_residual_at_reference_quadrature": float(np.max(np.asarray(bal_fine))),
            "ok": bool(np.all(err < 1e-3) and float(np.max(np.asarray(bal))) < 1e-6)}


def diagnostics(ds: WheelDataset, levels: Levels, r: np.ndarray, n_params: int, y_model: np.ndarray) -> dict:
    """Residual structure: lack-of-fit F test per quantity and slope tests against slip, load, grousers,
    sinkage. ``r``: (R, 3) standardised residuals (model - data)/sigma, NaN where not measured."""
    out = {}
    covariates = {"slip": ds.slip, "load": ds.vertical_load_N, "grouser_count": np.nan_to_num(ds.grouser_count),
                  "sinkage": y_model[:, 2]}
    for qi, q in enumerate(QUANTITIES):
        rq = r[:, qi]
        ok = ~np.isnan(rq)
        if ok.sum() < 3:
            out[q] = None
            continue
        ss_lof = ss_pe = 0.0
        n_lev = n_rep = 0
        for li in range(len(levels)):
            x = rq[(levels.index == li) & ok]
            if len(x) == 0:
                continue
            n_lev += 1
            ss_lof += len(x) * float(np.mean(x)) ** 2
            ss_pe += float(np.sum((x - np.mean(x)) ** 2))
            n_rep += len(x) - 1
        d1 = max(n_lev - n_params / len(QUANTITIES), 1.0)
        entry = {"rms": float(np.sqrt(np.mean(rq[ok] ** 2))), "levels": n_lev}
        if n_rep > 0 and ss_pe > 0:
            f = (ss_lof / d1) / (ss_pe / n_rep)
            entry.update(lack_of_fit_F=float(f), lack_of_fit_p=stats.f_sf(f, d1, n_rep))
        trends = {}
        for name, xcov in covariates.items():
            b, p = stats.slope_test(np.asarray(xcov)[ok], rq[ok])
            trends[name] = {"slope": b, "p": p}
        entry["trends"] = trends
        out[q] = entry
    return out


def _standardised(ds, data: FitData, r_scaled: np.ndarray) -> np.ndarray:
    n = len(ds)  # data sets of different sizes share one padded batch: the first n rows are this set's
    m = np.asarray(data.mask)[:n].astype(bool)
    return np.where(m, np.asarray(r_scaled)[:n], np.nan)


@dataclasses.dataclass
class _Run:
    """State of one data set's discovery."""

    ds: WheelDataset
    data: FitData
    levels: Levels
    folds: list
    notes: list
    active: list
    base_effects: tuple
    held: frozenset = frozenset()       # parameters of accepted effects held at 0 (their base-model value)
    current: dict | None = None
    before: dict | None = None
    numerics: dict | None = None
    candidates: list = dataclasses.field(default_factory=list)
    done: bool = False
    rounds: dict = dataclasses.field(default_factory=dict)        # stage -> rounds run
    round_evals: dict = dataclasses.field(default_factory=dict)   # (stage, round) -> {name: (Candidate, eval)}
    accepted_rounds: list = dataclasses.field(default_factory=list)  # (stage, round, name)
    named: dict | None = None           # the evaluation of the model of named effects
    named_active: list | None = None
    proposal: dict | None = None        # the unnamed hypothesis (correction terms), if one was found
    hypotheses: list = dataclasses.field(default_factory=list)   # rival explanations and their scores
    next_measurement: dict | None = None
    family: int = 0                     # the data set (index) this search path belongs to
    path: int = 0                       # 0: the main forward-selection path; > 0: a branch (DiscoverySettings.branches)


def _branch(r: _Run, path: int) -> _Run:
    """A copy of a run's state that a search path can extend on its own (lists and dicts copied)."""
    return dataclasses.replace(r, notes=list(r.notes), active=list(r.active), candidates=list(r.candidates),
                               rounds=dict(r.rounds), round_evals=dict(r.round_evals),
                               accepted_rounds=list(r.accepted_rounds), path=path)


def _pick_paths(runs: list, settings: DiscoverySettings, log) -> list:
    """One run per data set out of its search paths: the main path unless another one's named model is
    significantly better held out (one-sided paired test over the held-out levels); every path is noted."""
    out = []
    for fam in sorted({r.family for r in runs}):
        paths = sorted((r for r in runs if r.family == fam), key=lambda r: r.path)
        main = paths[0]
        pick = main
        if len(paths) > 1:
            best = min(paths, key=lambda r: r.current["cv"])
            if best is not main:
                _, p = stats.paired_one_sided(main.current["cv_per_level"] - best.current["cv_per_level"],
                                              settings.paired_test)
                if p < settings.p_value:
                    pick = best
            lines = []
            for r in paths:
                added = [n for n in r.active if n not in r.base_effects]
                lines.append(f"path {r.path} ({' -> '.join(added) or 'nothing'}): held-out gap "
                             f"{math.sqrt(r.current['cv']):.2f}" + (" (chosen)" if r is pick else ""))
            note = ("search paths (several candidates passed in one round; another path replaces the main one only if "
                    "significantly better held out): " + "; ".join(lines))
            pick.notes.append(note)
            log(note)
        out.append(pick)
    return out


def discover(ds: WheelDataset, soil_init: Soil, base_effects=(), settings: DiscoverySettings = DiscoverySettings(),
             grouser_count=None, progress=None, log=None) -> DiscoveryResult:
    """The discovery workflow on one data set (see the module docstring)."""
    return discover_many([ds], soil_init, base_effects, settings, grouser_count, progress, log)[0]


def discover_many(datasets, soil_init: Soil, base_effects=(), settings: DiscoverySettings = DiscoverySettings(),
                  grouser_count=None, progress=None, log=None) -> list[DiscoveryResult]:
    """Discovery on several data sets at once: every fit of an iteration (data set x model x fold) is one
    batched, compiled call; each data set keeps its own accepted effects."""
    from rcast_jax.fitting.data import distinct, n_distinct, pad

    t0 = time.time()
    log = log or (lambda *_: None)
    base_effects = tuple(effects_lib.check_names(base_effects, "--base-effects"))
    problem = make_problem(settings.base_free, base_effects)
    names = problem.space.names
    p = len(names)
    effect_defaults = {prm.name: prm.default for e in effects_lib.all_effects().values() for prm in e.params}
    soil_init = terms_lib.with_term_params(soil_init)
    fixed = np.zeros(p)  # effects that are off sit at 0 (exactly the base model)
    held_base = []  # --hold: parameters of base effects at given values, never free
    for name, value in settings.hold:
        if name not in names or problem.owner[names.index(name)] not in base_effects:
            raise ValueError(f"hold: {name} is not a parameter of a base effect ({', '.join(base_effects) or 'none'})")
        fixed[names.index(name)] = value
        held_base.append(names.index(name))

    def mask_for(active):
        m = np.array([1.0 if (o == "" or o in active) else 0.0 for o in problem.owner])
        m[held_base] = 0.0
        return m

    prepared = [prepare(ds, grouser_count) for ds in datasets]
    rows = max(fd.radius.shape[0] for fd, _, _ in prepared)
    padded = [pad(fd, rows) for fd, _, _ in prepared]
    n_cond = max(n_distinct(fd) for fd in padded)  # repeated trials share one model evaluation
    runs = []
    for ds, fd, (_, lv, notes) in zip(datasets, padded, prepared):
        folds = _folds(ds, lv, settings.cv_by, settings.max_folds)
        runs.append(_Run(ds=ds, data=distinct(fd, n_cond), levels=lv, folds=folds, notes=list(notes),
                         active=list(base_effects), base_effects=base_effects, family=len(runs)))

    # b. base fits: multi-start Levenberg-Marquardt (starts spread around the initial soil; the best chi^2 wins),
    #    all data sets and starts in one batch, in the same compiled program as every later fit
    base_space = Space(tuple(n for n, o in zip(names, problem.owner) if o == "" or o in base_effects))
    u0 = base_space.from_physical({n: float(soil_init.get(n)) if n in settings.base_free else effect_defaults[n]
                                   for n in base_space.names})
    log(f"fitting the base model to {len(runs)} data set(s)")
    n_starts = settings.fit.starts
    # the start points as full parameter vectors (effect parameters at their theory defaults); the first
    # fresh_starts of them (the same seed: the base's own first) are also the candidates' fresh starts
    pts = np.asarray(engine.start_points(base_space, u0, dataclasses.replace(
        settings.fit, starts=max(n_starts, settings.fresh_starts))))
    start_full = [np.array([su[base_space.names.index(n)] if n in base_space.names else
                            problem.space.transforms[i].inverse(effect_defaults[n]) for i, n in enumerate(names)])
                  for su in pts]
    fresh_u = start_full[: settings.fresh_starts]
    items = [(r.data, u, mask_for(r.active)) for r in runs for u in start_full[:n_starts]]
    u_fit, chi2_fit, *_ = _run_chunks(problem, settings.polish_iters, soil_init, items, fixed)
    chi2_fit = np.where(np.isfinite(chi2_fit), chi2_fit, np.inf).reshape(len(runs), n_starts)
    u_base = [u_fit[k * n_starts + int(np.argmin(chi2_fit[k]))] for k in range(len(runs))]
    log(f"base fit done ({time.time() - t0:.1f} s)")
    start_u = []
    for r, u in zip(runs, u_base):
        start_u.append(u)
        # a. numerics (at the base fit)
        r.numerics = numerics_check(problem, soil_init, r.data, u, mask_for(r.active), fixed,
                                    settings.quad_check_order, r.active)
        if not r.numerics["ok"]:
            r.notes.append("numerical error is not negligible against the noise: " + str(r.numerics))
    log(f"numerics checked ({time.time() - t0:.1f} s)")

    rng = np.random.default_rng(settings.fit.seed + 1)  # extra starts of candidate / fold fits (fit_starts > 1)

    def fold_masks(r: _Run):
        """Row masks of the folds' training rows (padded to the batch's rows)."""
        rm = np.asarray(r.data.row_mask)
        out = []
        for f in r.folds:
            m = np.zeros_like(rm)
            m[: len(f)] = f
            out.append(m * rm)
        return out

    # a fold's start for parameters that only its held-out rows inform (fold_start): the theory value of an effect
    # parameter (its registry default), the initial soil for a base parameter
    u_reset = np.array([problem.space.transforms[i].inverse(float(soil_init.get(n)) if problem.owner[i] == ""
                                                           else effect_defaults[n]) for i, n in enumerate(names)])

    def evaluate(jobs, iters=None):
        """jobs: list of (run, active set, start u[, held]). ``held``: parameter indices held at 0, their base-model
        value (default: the run's). Returns one evaluation dict per job."""
        fulls, masks, fresh = [], [], []
        for job in jobs:
            r, act, u_start = job[:3]
            held = job[3] if len(job) > 3 else r.held
            m = mask_for(act)
            m[list(held)] = 0.0
            u0m = np.array(u_start, dtype=float).copy()
            prev = mask_for(r.active)
            for i, n in enumerate(names):
                t = problem.space.transforms[i]
                if m[i] > 0 and prev[i] == 0:
                    u0m[i] = t.inverse(effect_defaults[n])
                elif problem.owner[i] == "" and t.at_bound(u0m[i]):
                    # a base parameter stuck on a range limit (the map is flat there, no gradient): restart it
                    # from the initial soil so that the refit can leave the limit if the data allow
                    u0m[i] = t.inverse(float(soil_init.get(n)))
            fulls.append((r.data, u0m, m))  # all rows: row_mask of the data itself (padding rows 0)
            masks.append(m)
            fresh.append([np.where(m > 0, fu, u0m) for fu in fresh_u] if iters is None else [])
        # two passes: every model on all its training rows first, then its folds warm-started from that optimum
        # (a fold drops a sixth of the levels: its optimum is a few LM steps away, not a whole refit)
        u, chi2, fisher, done, r_full, y_all, jac = _run_best_of(
            problem, iters or settings.lm_iters, soil_init, fulls, fixed, POLISH_FTOL if iters else settings.lm_ftol,
            settings.fit_starts, settings.fit.start_spread, rng, jacobians=True, extra=fresh)
        fold_items, fold_keep = [], []
        for j, (r, *_) in enumerate(jobs):
            for f in fold_masks(r):
                u0f, reset = fold_start(u[j], masks[j], jac[j], f, u_reset)
                fold_items.append((r.data.replace(row_mask=jnp.asarray(f)), u0f, masks[j]))
                fold_keep.append(reset)
        r_folds = (_run_best_of(problem, settings.lm_iters, soil_init, fold_items, fixed, settings.lm_ftol,
                                settings.fit_starts, settings.fit.start_spread, rng, keep=fold_keep)[4]
                   if fold_items else [])
        out = []
        f0 = 0  # the first fold of job j in r_folds
        for j, (r, act, *_) in enumerate(jobs):
            n = len(r.ds)
            meas_mask = np.asarray(r.data.mask)[:n].astype(bool)
            # each row's standardised residual in the fold that held it out (folds hold out whole levels, each
            # row once); NaN where unmeasured
            held_out = np.full((n, 3), np.nan)
            was_held = np.zeros(n, dtype=bool)
            for fi, train in enumerate(r.folds):
                held = ~train
                held_out[held] = np.where(meas_mask, r_folds[f0 + fi][:n], np.nan)[held]
                was_held |= held
            f0 += len(r.folds)
            sq = held_out ** 2
            per_level = np.array([np.nanmean(sq[r.levels.index == li]) for li in np.unique(r.levels.index[was_held])])
            by_q = [sq[np.isfinite(sq[:, qi]), qi] for qi in range(3)]
            out.append({"active": act, "u": np.asarray(u[j]), "chi2": float(chi2[j]),
                        "fisher": np.asarray(fisher[j]), "mask": np.asarray(masks[j]),
                        "converged": bool(done[j]), "cv_per_level": per_level, "cv": float(np.mean(per_level)),
                        "cv_rms_by_quantity": {q: float(np.sqrt(np.mean(v))) if len(v) else float("nan")
                                               for q, v in zip(QUANTITIES, by_q)},
                        "residuals": r_full[j][:n], "y": y_all[j][:n], "held_out": held_out})
        return out

    for r, ev in zip(runs, evaluate([(r, r.active, u) for r, u in zip(runs, start_u)], iters=settings.polish_iters)):
        r.current = r.before = ev
    # per data set (its search paths share the count)
    n_obs = {r.family: float(np.sum(np.asarray(r.data.mask) * np.asarray(r.data.row_mask)[:, None])) for r in runs}
    registry_pool = [e for e in effects_lib.candidate_names() if e not in settings.exclude_effects]

    def stepwise(active_runs, pool, stage, rounds):
        """Forward selection: each round refits every remaining member of ``pool`` added to each run's current
        model (all runs, candidates and folds in one batch) and accepts the best that passes the tests."""
        for r in active_runs:
            r.done = False
        for _ in range(rounds):
            jobs, owners = [], []
            for r in active_runs:
                remaining = [e for e in pool if e not in r.active] if not r.done else []
                if not remaining:
                    r.done = True
                    continue
                r.rounds[stage] = r.rounds.get(stage, 0) + 1
                for e in remaining:
                    jobs.append((r, r.active + [e], r.current["u"]))
                    owners.append((r, e))
            if not jobs:
                break
            log(f"{stage}: {len(jobs)} candidate models x folds in one batch")
            evals = evaluate(jobs)
            judged = []
            for (r, e), ev in zip(owners, evals):
                cand = _judge(r.rounds[stage], e, ev, r.current, problem, n_obs[r.family], settings)
                cand.stage = stage
                judged.append([r, e, cand, ev])
            # a refused (identifiable) candidate with some, not all, of its parameters on a range limit: refit with
            # those held at 0, their base-model value (a nested form of the effect, e.g. rim_interface without its
            # adhesion deficit when the soil has almost no cohesion to tell it), judged by the same tests
            retry, retry_at = [], []
            for j, (r, e, cand, ev) in enumerate(judged):
                own = [i for i, o in enumerate(problem.owner) if o == e and ev["mask"][i] > 0]
                lim = [i for i in own if problem.space.transforms[i].at_bound(float(ev["u"][i]))]
                if not cand.accepted and lim and len(lim) < len(own) and cand.identifiable:
                    retry.append((r, r.active + [e], r.current["u"], r.held | frozenset(lim)))
                    retry_at.append((j, lim))
            if retry:
                log(f"{stage}: {len(retry)} candidates refitted with a parameter on a limit held at 0")
                for (j, lim), ev2 in zip(retry_at, evaluate(retry)):
                    r, e, cand, _ = judged[j]
                    cand2 = _judge(r.rounds[stage], e, ev2, r.current, problem, n_obs[r.family], settings)
                    cand2.stage = stage
                    cand2.held = [names[i] for i in lim]
                    if cand2.accepted:
                        judged[j][2:] = [cand2, ev2]
                    else:
                        cand.reasons.append(f"with {', '.join(cand2.held)} held at 0: "
                                            + "; ".join(cand2.reasons))
            passed: dict = {}
            for r, e, cand, ev in judged:
                r.candidates.append(cand)
                r.round_evals.setdefault((stage, cand.iteration), {})[e] = (cand, ev)
                if cand.accepted:
                    passed.setdefault(id(r), []).append((cand, ev))
            best = {key: _parsimonious(c, settings, log) for key, c in passed.items()}
            # other candidates that passed start search paths of their own (DiscoverySettings.branches)
            branches = []
            if stage == "registry" and settings.branches > 1:
                for r in list(active_runs):
                    if r.done or id(r) not in best:
                        continue
                    others = sorted((ce for ce in passed[id(r)] if ce[0].name != best[id(r)][0].name),
                                    key=lambda ce: -ce[0].cv_gain)
                    for ce in others:
                        n_paths = sum(1 for q in active_runs + branches if q.family == r.family)
                        if n_paths >= settings.branches:
                            break
                        b = _branch(r, n_paths)
                        best[id(b)] = ce
                        branches.append(b)
                        log(f"search path {b.path}: {ce[0].name} instead of {best[id(r)][0].name}")
            active_runs.extend(branches)
            polish = []
            for r in active_runs:
                if r.done:
                    continue
                if id(r) in best:
                    cand, ev = best[id(r)]
                    r.active = r.active + [cand.name]
                    if cand.held:
                        r.held = r.held | frozenset(names.index(n) for n in cand.held)
                        r.notes.append(f"{cand.name}: {', '.join(cand.held)} held at 0 (the base model's value): on a "
                                       f"range limit when free, and the effect passes every test without it")
                    r.accepted_rounds.append((stage, cand.iteration, cand.name))
                    r.current = ev
                    polish.append(r)
                    log(f"accepted {cand.name}: held-out gain {cand.cv_gain:.1%}, p = {cand.p_value:.2g}")
                else:
                    r.done = True
            if polish:  # converge the new current models further before they serve as the next baseline
                for r, ev in zip(polish, evaluate([(r, r.active, r.current["u"]) for r in polish],
                                                  iters=settings.polish_iters)):
                    if ev["chi2"] <= r.current["chi2"]:
                        r.current = ev
            if progress is not None and stage == "registry":
                progress(max(r.rounds.get(stage, 0) for r in active_runs), len(pool))

    # d./e. the registry's named effects, one at a time (with DiscoverySettings.branches > 1, along several paths)
    stepwise(runs, registry_pool, "registry", len(registry_pool))
    runs = _pick_paths(runs, settings, log)
    for r in runs:
        r.named = dict(r.current)
        r.named_active = list(r.active)
    # f. proposals: where the named effects leave a gap, a sparse combination of correction terms
    if settings.proposals:
        need = [r for r in runs if math.sqrt(r.current["cv"]) > settings.propose_above]
        if need:
            stepwise(need, list(terms_lib.term_names()), "proposal", settings.max_terms)
        for r in need:
            r.proposal = hyp.proposal_summary(r)
            r.active, r.current = list(r.named_active), r.named  # the named model stays the result
    # g. rival hypotheses that fit the held-out data as well, and the measurement that separates them
    if settings.hypotheses:
        hyp.rivals(runs, evaluate, problem, soil_init, fixed, settings, log, _run_chunks)
    wall = time.time() - t0
    return [_result(r, problem, soil_init, fixed, settings, wall) for r in runs]


CURVE_POINTS = 40


def _curves(r: _Run, problem: _Problem, soil_init: Soil, fixed) -> list:
    """The models before and after along slip, per (wheel, load group) of the data (for the report), through the
    fits' own compiled program: [{wheel_id, load, rows (the group's trials), slip, before, after}] with before /
    after (CURVE_POINTS, 3) drawbar pull [N], torque [N m], sinkage [m]."""
    lv = r.levels
    groups, points = [], []
    for g in sorted(set(lv.group_of)):
        rows = np.flatnonzero(np.isin(lv.index, np.flatnonzero(lv.group_of == g)))
        load = float(np.mean(r.ds.vertical_load_N[rows]))
        slips = np.linspace(float(r.ds.slip[rows].min()), min(float(r.ds.slip[rows].max()), 0.999), CURVE_POINTS)
        groups.append((str(r.ds.wheel_id[rows[0]]), load, slips, rows))
        points += [(int(rows[0]), load, s) for s in slips]
    y = hyp.predict(r, points, [(r.before["u"], r.before["mask"]), (r.current["u"], r.current["mask"])], problem,
                    soil_init, fixed, _run_chunks)
    out = []
    for k, (wid, load, slips, rows) in enumerate(groups):
        sl = slice(k * CURVE_POINTS, (k + 1) * CURVE_POINTS)
        out.append({"wheel_id": wid, "load": load, "rows": rows.tolist(), "slip": slips.tolist(),
                    "before": y[0, sl].tolist(), "after": y[1, sl].tolist()})
    return out


def _result(r: _Run, problem: _Problem, soil_init: Soil, fixed, settings: DiscoverySettings, wall) -> DiscoveryResult:
    names = problem.space.names

    def phys_of(ev):
        return _physical(problem, jnp.asarray(ev["u"]), jnp.asarray(ev["mask"]), jnp.asarray(fixed))

    def params_of(ev):
        ph = phys_of(ev)
        return {k: float(ph[k]) for i, k in enumerate(names) if ev["mask"][i] > 0}

    y_b, y_a = r.before["y"], r.current["y"]
    r_b = _standardised(r.ds, r.data, r.before["residuals"])
    r_a = _standardised(r.ds, r.data, r.current["residuals"])
    selected = [e for e in r.active if e not in r.base_effects]
    gap_after = float(math.sqrt(r.current["cv"]))
    worst = worst_groups(r.ds, r_a)
    worst_ho = worst_groups(r.ds, r.current["held_out"])
    public = lambda d: {k: v for k, v in d.items() if not k.startswith("_")}  # noqa: E731
    proposal = public(r.proposal) if r.proposal else None
    hyps = [public(h) for h in r.hypotheses]
    notes = list(r.notes)
    if settings.fit_starts == 1 and gap_after > 2.0:
        notes.append("candidate and fold fits ran from one (warm) start each; where a model does not follow the "
                     "data it may have several optima and the selection can change with them: compare a run with "
                     "--fit-starts 8 (results/discovery/README.md)")
    return DiscoveryResult(
        verdict=verdict(selected, gap_after, worst, r.candidates, proposal, hyps, r.next_measurement, worst_ho),
        worst_groups=worst, worst_held_out=worst_ho, proposal=proposal, hypotheses=hyps,
        next_measurement=r.next_measurement,
        selected_effects=selected, gap_before=float(math.sqrt(r.before["cv"])), gap_after=gap_after,
        gap_metric=(f"RMS standardised residual ((model - data) / noise scale) on held-out {settings.cv_by} "
                    f"groups, pooled over drawbar pull, torque and sinkage; {len(r.folds)} folds; 1.0 = noise level"),
        gap_before_by_quantity=r.before["cv_rms_by_quantity"], gap_after_by_quantity=r.current["cv_rms_by_quantity"],
        candidates=[dataclasses.asdict(c) for c in r.candidates], numerics=r.numerics,
        diagnostics_before=diagnostics(r.ds, r.levels, r_b, int(r.before["mask"].sum()), y_b),
        diagnostics_after=diagnostics(r.ds, r.levels, r_a, int(r.current["mask"].sum()), y_a),
        params_before=params_of(r.before), params_after=params_of(r.current), folds=len(r.folds),
        cv_by=settings.cv_by, wall_time_s=wall, notes=notes, residuals_before=r_b, residuals_after=r_a,
        soil_before=terms_lib.without_term_params(soil_init.set(**phys_of(r.before))),
        soil_after=terms_lib.without_term_params(soil_init.set(**phys_of(r.current))),
        curves=_curves(r, problem, soil_init, fixed))


GAP_SAY = hyp.GAP_SAY  # a held-out gap above this many noise units is never left without a statement


def worst_groups(ds: WheelDataset, r: np.ndarray, top: int = 5) -> list:
    """Where a model misses the data most: groups of rows by (quantity, wheel, load, slip level) ranked by
    the RMS of their standardised residuals (model - data) / noise; the sign of the mean says whether the
    model lies above (+) or below (-) the data. ``r``: (R, 3) standardised residuals, NaN where unmeasured."""
    load = np.round(np.asarray(ds.vertical_load_N, dtype=float), 0)
    slip = np.round(np.asarray(ds.slip, dtype=float), 2)
    wheel = np.asarray(ds.wheel_id).astype(str)
    keys = np.stack([wheel, load.astype(str), slip.astype(str)], axis=1)
    uniq, inv = np.unique(keys, axis=0, return_inverse=True)
    out = []
    for qi, q in enumerate(QUANTITIES):
        rq = r[:, qi]
        ok = np.isfinite(rq)
        if not ok.any():
            continue
        cnt = np.bincount(inv[ok], minlength=len(uniq))
        ss = np.bincount(inv[ok], weights=rq[ok] ** 2, minlength=len(uniq))
        sm = np.bincount(inv[ok], weights=rq[ok], minlength=len(uniq))
        for g in np.flatnonzero(cnt):
            out.append({"quantity": q, "wheel": str(uniq[g, 0]), "load_N": float(uniq[g, 1]), "slip": float(uniq[g, 2]),
                        "rows": int(cnt[g]), "rms": float(np.sqrt(ss[g] / cnt[g])), "mean": float(sm[g] / cnt[g])})
    out.sort(key=lambda d: -d["rms"])
    return out[:top]


def verdict(selected: list, gap_after: float, worst: list, candidates: list, proposal: dict | None = None,
            hypotheses: list | None = None, next_measurement: dict | None = None,
            worst_held_out: list | None = None) -> str:
    """One plain statement of the outcome; above GAP_SAY noise units it says what fails and where, and it
    names a proposal, rival hypotheses that fit as well and the measurement that would separate them.
    ``worst``: the final model's largest misfits on all rows; ``worst_held_out``: its fold predictions' largest
    misfits on the rows each fold held out (what the held-out gap is made of), named first where given."""
    named = f"named {', '.join(selected)}" if selected else "named nothing"
    if gap_after <= GAP_SAY:
        out = (f"{named}; the held-out gap is {gap_after:.2f} noise units (<= {GAP_SAY:g}: the model follows the "
               "data to within the measured noise)" if selected else
               f"{named}: the base model follows the data (held-out gap {gap_after:.2f} noise units <= {GAP_SAY:g})")
    else:
        def where(groups):
            return "; ".join(f"{g['quantity']} of wheel {g['wheel']} at {g['load_N']:g} N, slip {g['slip']:g} "
                             f"(RMS {g['rms']:.2g} noise units, model {'above' if g['mean'] > 0 else 'below'} the "
                             "data)" for g in groups[:3])
        reg = [c for c in candidates if getattr(c, "stage", "registry") == "registry"]
        last = [c for c in reg if c.iteration == max((c.iteration for c in reg), default=0)]
        best = max((c for c in last if np.isfinite(c.cv_gain)), key=lambda c: c.cv_gain, default=None)
        why = (f"; the best remaining candidate, {best.name} (held-out gain {best.cv_gain:.1%}), was refused: "
               f"{'; '.join(best.reasons) or 'no reason recorded'}") if best is not None and not best.accepted else ""
        out = (f"{named}, but a held-out gap of {gap_after:.2f} noise units remains (> {GAP_SAY:g}): no registry "
               f"candidate closes it{why}. "
               + (f"Largest held-out misfits (each fold's prediction of the rows it held out): "
                  f"{where(worst_held_out)}. Largest misfits of the final model on all rows: {where(worst)}"
                  if worst_held_out else f"Largest misfits: {where(worst)}"))
    if proposal and proposal.get("proposed"):
        like = proposal["resembles"][0] if proposal.get("resembles") else None
        out += (f". Proposed (unnamed hypothesis): {proposal['formula']}; held-out gap {proposal['gap_before']:.2f} -> "
                f"{proposal['gap_after']:.2f} noise units"
                + (f"; most like {like['effect']} (residual-signature correlation {like['correlation']:+.2f})"
                   if like else ""))
    amb = [h for h in (hypotheses or []) if h.get("fits_as_well") and not h.get("redundant_with")]
    if len(amb) >= 2:
        out += (". These fit the held-out data equally well: " + "; ".join(
            f"{' + '.join(h['effects']) or 'base model'} (gap {h['gap']:.2f})" for h in amb))
        sug = (next_measurement or {}).get("suggested")
        if sug and sug["min_disagreement"] < GAP_SAY:
            out += (f". No measurement of the feasible set separates them by more than {GAP_SAY:g} noise units (best: "
                    f"wheel {sug['wheel']} at {sug['load_N']:g} N, slips {', '.join(f'{x:g}' for x in sug['slips'])}, "
                    f"{sug['min_disagreement']:.1f} noise units): they are equivalent for these conditions")
        elif sug:
            out += (f". Next measurement to separate them: wheel {sug['wheel']} at {sug['load_N']:g} N, slips "
                    f"{', '.join(f'{x:g}' for x in sug['slips'])} ({next_measurement['trials']} trials each; predicted "
                    f"disagreement {sug['min_disagreement']:.1f} noise units)")
    return out


def _parsimonious(passed, s: DiscoverySettings, log=None):
    """The candidate to accept among those that passed the tests in one round: the best held-out score, unless one
    with fewer parameters does not score significantly worse (one-sided paired test on the held-out levels,
    ``s.p_value``; Occam's razor, as in the one-standard-error rule of model selection: Breiman et al. 1984,
    Hastie et al. 2009 sec. 7.10). Near-degenerate effects (a lug thrust and a weaker bare-rim interface both make
    a lugged wheel pull more than a smooth one) then resolve to the simpler explanation."""
    top = max(passed, key=lambda ce: ce[0].cv_gain)
    k_top = int(top[1]["mask"].sum())
    simpler = []
    for cand, ev in passed:
        if int(ev["mask"].sum()) < k_top:
            _, p = stats.paired_one_sided(ev["cv_per_level"] - top[1]["cv_per_level"], s.paired_test)
            if not p < s.p_value:
                simpler.append((cand, ev))
    if not simpler:
        return top
    k_min = min(int(ev["mask"].sum()) for _, ev in simpler)
    pick = max((ce for ce in simpler if int(ce[1]["mask"].sum()) == k_min), key=lambda ce: ce[0].cv_gain)
    top[0].reasons.append(f"passed, but {pick[0].name} (held-out gain {pick[0].cv_gain:.1%}) has fewer parameters "
                          f"and is not significantly worse held out: the simpler one was added")
    if log is not None:
        log(f"{pick[0].name} chosen over {top[0].name}: fewer parameters, not significantly worse held out")
    return pick


def _judge(iteration, name, ev, current, problem: _Problem, n_obs, s: DiscoverySettings) -> Candidate:
    reasons = []
    if not (np.all(np.isfinite(ev["fisher"])) and np.isfinite(ev["chi2"]) and np.all(np.isfinite(ev["cv_per_level"]))):
        return Candidate(iteration=iteration, name=name, cv_score=float("nan"), cv_gain=float("nan"),
                         p_value=float("nan"), delta_bic=float("nan"), params={}, intervals={}, plausible=False,
                         identifiable=False, accepted=False, reasons=["the refit did not converge to finite values"])
    d = current["cv_per_level"] - ev["cv_per_level"]
    gain_mean, p = stats.paired_one_sided(d, s.paired_test)
    gain = 1.0 - ev["cv"] / current["cv"] if current["cv"] > 0 else 0.0
    k_new = int(ev["mask"].sum()) - int(current["mask"].sum())
    dbic = (ev["chi2"] - current["chi2"]) + k_new * math.log(max(n_obs, 2.0))
    idx = [i for i, o in enumerate(problem.owner) if o == name and ev["mask"][i] > 0]  # held ones are at 0
    at_bound = [problem.space.transforms[i].at_bound(float(ev["u"][i])) for i in range(len(problem.owner))]
    # the Laplace covariance needs an interior optimum: parameters on a range limit are held fixed
    free = np.array([i for i in np.flatnonzero(ev["mask"] > 0) if not at_bound[i] or i in idx])
    fisher = ev["fisher"][np.ix_(free, free)]
    dof = max(n_obs - len(free), 1.0)
    s2 = ev["chi2"] / dof
    cov = np.zeros_like(ev["fisher"])
    cov[np.ix_(free, free)] = s2 * np.linalg.pinv(fisher, rcond=1e-12)
    params, intervals = {}, {}
    plausible = identifiable = True
    for i in idx:
        t = problem.space.transforms[i]
        u = float(ev["u"][i])
        x = float(t.forward(jnp.asarray(u)))
        slope = float(jax.grad(t.forward)(jnp.asarray(u)))
        sd = abs(slope) * math.sqrt(max(cov[i, i], 0.0))
        n = problem.space.names[i]
        params[n] = x
        intervals[n] = [x - Z975 * sd, x + Z975 * sd]
        if t.at_bound(u):
            plausible = False
            reasons.append(f"{n} = {x:.4g} sits on a limit of its physical range")
        if not np.isfinite(sd):
            identifiable = False
            reasons.append(f"{n} has no finite standard error")
    # separability: the variance inflation of the effect parameter (marginal variance x its own Fisher
    # information; 1 when orthogonal to the others, 1e4 ~ a correlation of 0.99995 with some combination).
    # Unlike pairwise correlations it is not fooled by another parameter that carries no information.
    for i in idx:
        vif = cov[i, i] * ev["fisher"][i, i] / max(s2, 1e-300)
        if not np.isfinite(vif) or vif > 1e4:
            identifiable = False
            reasons.append(f"{problem.space.names[i]} is not separable from the other parameters "
                           f"(variance inflation {vif:.3g})")
    significant = (p < s.p_value) and gain >= s.min_gain
    if not significant:
        reasons.append(f"held-out gain {gain:.1%} (p = {p:.2g}) is not significant")
    if not dbic < -s.bic_drop:
        reasons.append(f"BIC change {dbic:+.1f} is not below -{s.bic_drop:g}")
    accepted = significant and dbic < -s.bic_drop and plausible and identifiable
    return Candidate(iteration=iteration, name=name, cv_score=float(ev["cv"]), cv_gain=float(gain), p_value=float(p),
                     delta_bic=float(dbic), params=params, intervals=intervals, plausible=plausible,
                     identifiable=identifiable, accepted=bool(accepted), reasons=reasons)
