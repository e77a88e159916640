"""Beyond one named answer: proposals of correction terms, rival hypotheses, the next measurement.

* **Proposal** (an unnamed hypothesis): where the named effects leave a held-out gap, the workflow adds
  correction terms (:mod:`rcast_jax.terramechanics.terms`) by the same forward selection and acceptance tests
  as the named effects (held-out gain, BIC, plausibility, identifiability), fitted jointly with the soil. It is
  reported with its formula, held-out gain and the named effect it most resembles: the correlation of their
  residual signatures, i.e. of the changes each makes to the standardised residuals of the named model on the
  measured points (both fitted to the same data).
* **Rivals**: the named model, the same model with one selected effect swapped for a candidate that scored
  as well in its round, pairs of the best single candidates of the first round (each with a held-out gain of at
  least ``min_gain`` on its own), and the proposal are refitted
  and scored on the same held-out folds. Every hypothesis that is not significantly worse than the best one
  (one-sided paired test over the held-out levels, ``DiscoverySettings.paired_test``, p >= ``p_value``) and leaves
  a held-out gap of at most ``FITS_GAP`` noise units fits the data as well: all of them are reported; one that only adds effects to a
  simpler one that fits as well, without a significant held-out gain over it, is marked redundant (not a
  rival). Models a registry round already fitted are reused, not refitted.
* **Next measurement**: for two or more such hypotheses, every point of a stated feasible set (the data's
  wheels x loads x slips) is predicted by each fitted hypothesis with its parameter uncertainty (delta method:
  var y = J Cov J^T, Cov the Laplace covariance of the fit with a weak prior of sd ``PRIOR_U`` in u, so that a
  parameter the data do not inform carries a wide spread, not none). The predicted disagreement of hypotheses
  a and b at a point is max over quantities of |y_a - y_b| / sqrt(sigma^2 / T + var_a + var_b), sigma the noise
  of one trial and T the planned repeats; a point scores the smallest disagreement of the best-scoring
  hypothesis with any rival (a measurement that separates the leader from every rival refutes it or confirms
  it; rivals that agree with each other need not be told apart). A measurement is one wheel and load with its
  ``next_levels`` best slip levels, scored by their mean (several levels, so that cross-validation holding
  one out still sees the new condition); the suggested one scores highest.
"""
from __future__ import annotations

import itertools
import math

import jax.numpy as jnp
import numpy as np

from rcast_jax.discovery import stats
from rcast_jax.terramechanics import terms as terms_lib

PRIOR_U = 2.0  # sd of the weak prior on each free parameter in u (the logit maps span about +-4 over their range)
GAP_SAY = 2.0  # noise units: a held-out gap above this is a misfit (workflow.GAP_SAY is this value)
FITS_GAP = 1.5  # noise units: a hypothesis with a held-out gap at most this "fits the data within noise"


def _corr(a: np.ndarray, b: np.ndarray) -> float:
    a, b = a - a.mean(), b - b.mean()
    den = float(np.linalg.norm(a) * np.linalg.norm(b))
    return float(a @ b / den) if den > 1e-12 else float("nan")


def resemblance(r, ev) -> list:
    """Named effects ranked by the |correlation| of their residual signature with ``ev``'s, both relative to
    the named model, over the measured points; from the last round of named candidates (each fitted as the
    named model plus that effect)."""
    n = len(r.ds)
    meas = np.asarray(r.data.mask)[:n].astype(bool)
    ref = r.named["residuals"]
    sig = (ev["residuals"] - ref)[meas]
    rounds = [k for (st, k) in r.round_evals if st == "registry"]
    if not rounds:
        return []
    last = r.round_evals[("registry", max(rounds))]
    out = []
    for name, (_cand, ev_e) in last.items():
        c = _corr(sig, (ev_e["residuals"] - ref)[meas])
        if np.isfinite(c):
            out.append({"effect": name, "correlation": c})
    out.sort(key=lambda d: -abs(d["correlation"]))
    return out


def proposal_summary(r) -> dict:
    """The accepted correction terms of the proposal stage as one hypothesis (or what was tried)."""
    accepted = [(k, name) for st, k, name in r.accepted_rounds if st == "proposal"]
    tried = [c for c in r.candidates if c.stage == "proposal"]
    if not accepted:
        best = max((c for c in tried if np.isfinite(c.cv_gain)), key=lambda c: c.cv_gain, default=None)
        return {"proposed": False, "terms_tried": len({c.name for c in tried}),
                "best_refused": None if best is None else {"terms": [best.name], "cv_gain": best.cv_gain,
                                                           "reasons": best.reasons}}
    lib = terms_lib.terms()
    cands = {(c.iteration, c.name): c for c in tried}
    parts, params, intervals = [], {}, {}
    for k, name in accepted:
        c = cands[(k, name)]
        (pn, v), = c.params.items()
        lo, hi = c.intervals[pn]
        params[pn], intervals[pn] = v, [lo, hi]
        parts.append(f"{lib[name].equation} with a = {v:.3g} (95 % [{lo:.3g}, {hi:.3g}])")
    ev = r.current
    gap_b, gap_a = math.sqrt(r.named["cv"]), math.sqrt(ev["cv"])
    if not gap_a < gap_b:  # accepted on its round's scores, but the polished model's folds do not confirm it
        return {"proposed": False, "terms_tried": len({c.name for c in tried}),
                "best_refused": {"terms": [n for _, n in accepted], "cv_gain": 1.0 - ev["cv"] / r.named["cv"],
                                 "reasons": [f"accepted in its round, but refitted after polishing its held-out gap "
                                             f"is {gap_b:.3g} -> {gap_a:.3g}: not confirmed"]}}
    return {"proposed": True, "terms": [n for _, n in accepted], "formula": "; ".join(parts),
            "summaries": [lib[n].summary for _, n in accepted], "params": params, "intervals": intervals,
            "gap_before": gap_b, "gap_after": gap_a, "cv_gain": 1.0 - ev["cv"] / r.named["cv"],
            "gap_by_quantity": ev["cv_rms_by_quantity"], "resembles": resemblance(r, ev), "_eval": ev}


def _key(active, base):
    return tuple(sorted(set(active) - set(base)))


def rivals(runs, evaluate, problem, soil_init, fixed, settings, log, run_chunks):
    """Score the rival hypotheses of every run (one batch) and, where several fit as well, the next
    measurement. Sets ``r.hypotheses`` and ``r.next_measurement``."""
    jobs, owners = [], []
    for r in runs:
        base = r.base_effects
        named = list(r.named_active)
        prop = r.proposal if r.proposal and r.proposal.get("proposed") else None
        if named == list(base) and prop is None:
            continue  # nothing was named or proposed: the base model is the only hypothesis
        have = {_key(named, base): ("named effects", r.named)}
        # models the registry rounds already fitted (round k: the effects accepted before it + one candidate)
        known = {}
        for (st, k), rnd in r.round_evals.items():
            if st != "registry":
                continue
            prior = [e for s_, kk, e in r.accepted_rounds if s_ == "registry" and kk < k]
            for c, (cand, ev_c) in rnd.items():
                if np.isfinite(cand.cv_score):
                    known[_key(list(base) + prior + [c], base)] = ev_c
        if prop is not None:
            have[_key(named + prop["terms"], base)] = ("proposal", prop["_eval"])
        want = []
        for st, k, e in r.accepted_rounds:
            if st != "registry":
                continue
            rnd = r.round_evals[(st, k)]
            ev_e = rnd[e][1]
            for c, (cand, ev_c) in rnd.items():
                if c == e or not np.isfinite(cand.cv_score):
                    continue
                _, p_worse = stats.paired_one_sided(ev_c["cv_per_level"] - ev_e["cv_per_level"],
                                                    settings.paired_test)
                if p_worse >= settings.p_value:
                    want.append([x for x in named if x != e] + [c])
        first = r.round_evals.get(("registry", 1), {})
        # pairs of the best single effects of round 1 that each improved the held-out score by >= min_gain
        top = sorted((c for c, (cand, _) in first.items() if np.isfinite(cand.cv_score)
                      and cand.cv_gain >= settings.min_gain), key=lambda c: first[c][0].cv_score)[: settings.pair_top]
        want += [list(base) + list(pair) for pair in itertools.combinations(top, 2)]
        queued = set(have)
        for act in want:
            key = _key(act, base)
            if key in queued:
                continue
            queued.add(key)
            if key in known:  # fitted in a registry round already: no refit
                have[key] = (_kind(key), known[key])
            else:
                jobs.append((r, list(base) + list(key), r.named["u"]))
                owners.append((r, key))
        r.hypotheses = [{"effects": list(k), "kind": kind, "_eval": ev} for k, (kind, ev) in have.items()]
    if jobs:
        log(f"rival hypotheses: {len(jobs)} models x folds in one batch")
        for (r, key), ev in zip(owners, evaluate(jobs, iters=settings.polish_iters)):
            r.hypotheses.append({"effects": list(key), "kind": _kind(key), "_eval": ev})
    for r in runs:
        if not r.hypotheses:
            continue
        best = min(r.hypotheses, key=lambda h: h["_eval"]["cv"])
        for h in r.hypotheses:
            ev = h["_eval"]
            gap = math.sqrt(ev["cv"])
            if h is best:
                p = 1.0
            else:
                _, p = stats.paired_one_sided(ev["cv_per_level"] - best["_eval"]["cv_per_level"],
                                              settings.paired_test)
            h.update(gap=gap, p_worse_than_best=float(p), best=h is best,
                     fits_as_well=bool(np.isfinite(gap) and gap <= FITS_GAP and (h is best or p >= settings.p_value)),
                     parameters=int(ev["mask"].sum()))
        r.hypotheses.sort(key=lambda h: h["_eval"]["cv"])
        # parsimony: a hypothesis that only adds effects to a simpler one that fits as well, without a significant
        # held-out gain over it, is not a rival explanation (it is the simpler one plus something idle)
        for h in r.hypotheses:
            h["redundant_with"] = None
            if not h["fits_as_well"]:
                continue
            for g in r.hypotheses:
                if g is h or not g["fits_as_well"] or not set(g["effects"]) < set(h["effects"]):
                    continue
                _, p_better = stats.paired_one_sided(g["_eval"]["cv_per_level"] - h["_eval"]["cv_per_level"],
                                                       settings.paired_test)
                if p_better >= settings.p_value:
                    h["redundant_with"] = list(g["effects"])
                    break
        amb = [h for h in r.hypotheses if h["fits_as_well"] and h["redundant_with"] is None]
        if len(amb) >= 2:
            r.next_measurement = next_measurement(r, amb, problem, soil_init, fixed, settings, run_chunks)


def _kind(key) -> str:
    if any(k.startswith("t_") for k in key):
        return "alternative"
    return "pair" if len(key) == 2 else "alternative"


def feasible_set(r, settings):
    """(wheel rows, loads, slips) of the next measurement: the data's wheels; loads ``settings.next_loads`` or the
    data's load-group means plus half the smallest and 1.5 x the largest; slips ``settings.next_slips`` or
    -0.6 ... 0.9 in steps of 0.1."""
    n = len(r.ds)
    geo = np.stack([np.asarray(x)[:n] for x in (r.data.radius, r.data.width, r.data.grouser_count,
                                                 r.data.grouser_height)], axis=1)
    _, first = np.unique(geo, axis=0, return_index=True)
    if settings.next_loads is not None:
        loads = np.asarray(settings.next_loads, dtype=float)
    else:
        g = np.asarray(r.levels.load)
        loads = np.unique(np.round(np.concatenate([g, [0.5 * g.min(), 1.5 * g.max()]]), 1))
    slips = (np.asarray(settings.next_slips, dtype=float) if settings.next_slips is not None
             else np.round(np.arange(-0.6, 0.9001, 0.1), 2))
    return np.sort(first), loads, slips


def predict(r, points, models, problem, soil_init, fixed, run_chunks, jacobians=False):
    """Predictions of ``models`` = [(u, mask)] at ``points`` = [(row of a wheel in r.data, load, slip)], through
    the fits' own compiled program (no new trace or compile): (H, M, 3) drawbar pull, torque, sinkage and, with
    ``jacobians``, the residual Jacobians (H, M, 3, K) in slot order (residual = (y - 0) / scale).

    The points go in blocks of the batch's shapes: B points a block, B = the number of model evaluations of a
    fit (its U distinct conditions, or its R rows); rows past a block's points repeat its last point."""
    R = int(r.data.radius.shape[0])
    B = R if r.data.unique is None else int(r.data.unique.shape[0])
    blocks = [points[i:i + B] for i in range(0, len(points), B)]
    block_data = []
    for blk in blocks:
        pts = list(blk) + [blk[-1]] * (R - len(blk))
        idx = np.array([w for w, _, _ in pts])
        take = lambda x: jnp.asarray(np.asarray(x)[idx])  # noqa: E731
        fd = r.data.replace(
            radius=take(r.data.radius), width=take(r.data.width), grouser_count=take(r.data.grouser_count),
            grouser_height=take(r.data.grouser_height), load=jnp.asarray([float(ld) for _, ld, _ in pts]),
            slip=jnp.asarray([float(sl) for _, _, sl in pts]), meas=jnp.zeros((R, 3)), mask=jnp.ones((R, 3)),
            row_mask=jnp.ones(R))
        if r.data.unique is not None:
            fd = fd.replace(unique=jnp.arange(B, dtype=jnp.int32),
                            inverse=jnp.minimum(jnp.arange(R, dtype=jnp.int32), B - 1))
        block_data.append(fd)
    items = [(fd, u, m) for u, m in models for fd in block_data]
    out = run_chunks(problem, 0, soil_init, items, fixed, jacobians=jacobians)
    nb = len(blocks)
    y = np.stack([np.concatenate([out[5][h * nb + b][: len(blk)] for b, blk in enumerate(blocks)])
                  for h in range(len(models))])
    if not jacobians:
        return y
    jac = np.stack([np.concatenate([out[6][h * nb + b].reshape(R, 3, -1)[: len(blk)] for b, blk in enumerate(blocks)])
                    for h in range(len(models))])
    return y, jac


def next_measurement(r, hyps, problem, soil_init, fixed, settings, run_chunks) -> dict:
    rows, loads, slips = feasible_set(r, settings)
    n = len(r.ds)
    grid = [(w, ld, sl) for w in rows for ld in loads for sl in slips]
    scale = np.asarray(r.data.scale)
    T = max(int(settings.next_trials), 1)
    y_hm, jac_hm = predict(r, grid, [(h["_eval"]["u"], h["_eval"]["mask"]) for h in hyps], problem, soil_init,
                           fixed, run_chunks, jacobians=True)
    preds, sds = [], []
    for hi, h in enumerate(hyps):
        ev = h["_eval"]
        free = np.flatnonzero(ev["mask"] > 0)
        n_obs = float(np.sum(np.asarray(r.data.mask)[:n]))
        s2 = ev["chi2"] / max(n_obs - len(free), 1.0)
        # Laplace covariance with a weak prior in u (sd PRIOR_U): a direction the data do not inform (e.g. the
        # skid branch of an effect fitted to driving data only) keeps a wide spread instead of pinv's zero
        info = ev["fisher"][np.ix_(free, free)] / s2 + np.eye(len(free)) / PRIOR_U ** 2
        cov = np.linalg.inv(info)
        J = jac_hm[hi][:, :, : len(free)] * scale[None, :, None]
        preds.append(y_hm[hi])
        sds.append(np.sqrt(np.maximum(np.einsum("mqk,kl,mql->mq", J, cov, J), 0.0)))
    preds, sds = np.stack(preds), np.stack(sds)  # (H, M, 3)
    ok = np.all(np.isfinite(preds), axis=(0, 2)) & np.all(np.isfinite(sds), axis=(0, 2))
    # the pairs that matter: the best-scoring hypothesis (hyps[0]) against each rival -- a measurement that
    # separates the leader from every rival either refutes it or leaves it alone (rivals that agree with each
    # other need not be told apart)
    pairs = [(0, b) for b in range(1, len(hyps))]
    d = np.stack([np.max(np.abs(preds[a] - preds[b]) / np.sqrt(scale ** 2 / T + sds[a] ** 2 + sds[b] ** 2), axis=1)
                  for a, b in pairs])  # (pairs, M)
    score = np.where(ok, d.min(axis=0), -np.inf)  # per point: the rival closest to the leader
    wheel_ids = np.asarray(r.ds.wheel_id).astype(str)
    names = [" + ".join(h["effects"]) or "base model" for h in hyps]
    k = max(int(settings.next_levels), 1)
    # a measurement = one wheel and load with the k slip levels that separate best; scored by their mean
    # (several levels, so that held-out cross-validation still sees the new condition when one is held out)
    options = []
    for w in rows:
        for ld in loads:
            ms = [m for m, (ww, ll, _) in enumerate(grid) if ww == w and ll == ld and np.isfinite(score[m])]
            if len(ms) < k:
                continue
            best = sorted(ms, key=lambda m: -score[m])[:k]
            best.sort(key=lambda m: grid[m][2])
            options.append({"wheel": wheel_ids[w], "load_N": float(ld), "slips": [float(grid[m][2]) for m in best],
                            "disagreement": [float(score[m]) for m in best],
                            "min_disagreement": float(np.mean(score[best])), "_w": int(w)})
    options.sort(key=lambda o: -o["min_disagreement"])
    best_pairs = [{"a": names[a], "b": names[b], "max_disagreement": float(np.max(np.where(ok, d[pi], -np.inf))),
                   "at_slip": float(grid[int(np.argmax(np.where(ok, d[pi], -np.inf)))][2])}
                  for pi, (a, b) in enumerate(pairs)]
    curve = None
    if options:  # every hypothesis along the slips of the suggested wheel and load (the report's figure)
        w0, l0 = options[0]["_w"], options[0]["load_N"]
        sel = [m for m, (w, ld, _) in enumerate(grid) if w == w0 and ld == l0 and ok[m]]
        curve = {"wheel": wheel_ids[w0], "load_N": float(l0), "slips": [float(grid[m][2]) for m in sel],
                 "noise": (scale / math.sqrt(T)).tolist(),
                 "predictions": {names[hi]: preds[hi, sel].tolist() for hi in range(len(hyps))},
                 "sd": {names[hi]: sds[hi, sel].tolist() for hi in range(len(hyps))}}
    top = [{kk: v for kk, v in o.items() if kk != "_w"} for o in options[:5]]
    return {"hypotheses": names, "feasible_set": {"wheels": [wheel_ids[w] for w in rows], "loads_N": loads.tolist(),
                                                  "slips": slips.tolist()},
            "trials": T, "levels": k, "suggested": top[0] if top else None, "top": top, "pairs": best_pairs,
            "curve": curve,
            "metric": ("per slip level: max over drawbar pull, torque and sinkage of |y_a - y_b| / sqrt(sigma^2/T + "
                       "var_a + var_b), the smallest over all pairs of hypotheses (sigma the noise of one trial, var the "
                       "parameter uncertainty of each fitted hypothesis, delta method); a measurement (wheel, load, "
                       "its best k slip levels) scores the mean over its levels")}
