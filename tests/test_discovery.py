"""Discovery on data where an effect is hidden: every registry effect alone, none, two together, and data
from model forms different from ours (tests/alt_models.py: CI one set of noise seeds, extended another).
All data sets of a test go through one batched discovery."""
from __future__ import annotations

import json
import re

import pytest

from rcast_jax.cli.main import main as rcast
from rcast_jax.discovery.workflow import discover_many
from rcast_jax.fitting import synthetic
from rcast_jax.terramechanics import ModelSpec, load_soil, make_wheel
from rcast_jax.terramechanics.effects import candidate_names
from rcast_jax.wheeldata import write_csv
from tests import alt_models

WHEELS = [("smooth", make_wheel(0.1, 0.06)), ("g12", make_wheel(0.1, 0.06, 12, 0.008))]
LOADS, SLIPS = [30.0, 70.0], [-0.8, -0.4, 0.1, 0.25, 0.45, 0.7]
SOILS = ("lete_sand", "hit_lss1", "dry_sand")
CASES = [(e,) for e in candidate_names()] + [(), ("slip_sinkage", "bulldozing")]


def _hidden(seed):
    out = []
    for i, case in enumerate(CASES):
        true = load_soil(SOILS[(i + seed) % len(SOILS)])
        out.append(synthetic.make_dataset(true, WHEELS, LOADS, SLIPS, trials=2, seed=100 * seed + i,
                                          spec=ModelSpec(effects=case)))
    return out


def _other_forms(seed0=7):
    """Data from Coulomb's lug pressure, Pavlov's bulldozing form and shear at the lug tips, all with the
    trapezoid rule; and the trapezoid rule alone (another quadrature, no effect). ``seed0``: noise seeds."""
    wheels = [("smooth", 0.1, 0.06, 0, 0.0), ("g12", 0.1, 0.06, 12, 0.008)]
    noise = synthetic.DEFAULT_NOISE
    return [(("grouser_thrust",), alt_models.dataset(load_soil("lete_sand"), wheels, LOADS, SLIPS, 2, seed0, noise,
                                                     coulomb_lugs=True)),
            (("bulldozing",), alt_models.dataset(load_soil("hit_lss1"), wheels, LOADS, SLIPS, 2, seed0 + 1, noise,
                                                 bulldozing=True)),
            ((), alt_models.dataset(load_soil("dry_sand"), wheels, LOADS, SLIPS, 2, seed0 + 2, noise)),
            (("lug_tip_shear",), alt_models.dataset(load_soil("lete_sand"), wheels, LOADS, SLIPS, 2, seed0 + 3, noise,
                                                    lug_tip_shear=True))]


def _check_hidden(res):
    for case, r in zip(CASES, res):
        assert set(r.selected_effects) == set(case), (case, r.selected_effects,
                                                      [(c["name"], c["reasons"]) for c in r.candidates])
        if case:
            assert r.gap_after < r.gap_before
        assert r.numerics["ok"], (case, r.numerics)
        assert r.verdict and ("remains" in r.verdict) == (r.gap_after > 2.0), r.verdict


@pytest.mark.slow
def test_hidden_effects_are_named_exactly_and_reported(tmp_path):
    """Seed 0 (CI): each effect alone -> exactly that effect; base only -> none; two effects -> both (random
    soils; all 8 data sets in one batched discovery). Then ``rcast discover`` on the base-only data set
    (same shapes, so the compiled fits are reused) writes the report. Seeds 1 and 2: the extended tests."""
    sets = _hidden(0)
    _check_hidden(discover_many(sets, load_soil("dry_sand")))

    csv = write_csv(tmp_path / "d.csv", sets[CASES.index(())])
    out = tmp_path / "disc"
    assert rcast(["discover", str(csv), "--soil-init", "dry_sand", "--out", str(out)]) == 0
    rep = json.loads((out / "discovery.json").read_text())
    for k in ("selected_effects", "gap_before", "gap_after", "gap_metric", "candidates", "numerics", "verdict",
              "worst_groups", "worst_held_out"):
        assert k in rep
    assert rep["selected_effects"] == [] and len(rep["candidates"]) == len(candidate_names())
    assert all({"name", "cv_gain", "accepted", "params", "iteration"} <= set(c) for c in rep["candidates"])
    html = (out / "report.html").read_text()
    assert "data:image/png;base64," in html and "Discovery report" in html
    assert (out / "report.md").exists()


@pytest.mark.slow
def test_other_authors_forms_name_the_right_effect_and_base_only_names_none():
    """CI: data not made by our force code (tests/alt_models.py, numpy, trapezoid rule): Coulomb's lug
    pressure -> grouser_thrust, Pavlov's bulldozing -> bulldozing, shear at the lug tips -> lug_tip_shear,
    and the base model alone in the other quadrature -> nothing. Noise seeds other than the extended
    test's; 4 data sets in one batch (~2.5 minutes on one core)."""
    other = _other_forms(107)
    res = discover_many([d for _, d in other], load_soil("dry_sand"))
    for (case, _), r in zip(other, res):
        assert r.selected_effects == list(case), (case, [(c["name"], c["reasons"]) for c in r.candidates])
        if case:
            assert r.gap_after < r.gap_before, (case, r.gap_before, r.gap_after)
        assert r.numerics["ok"], (case, r.numerics)


@pytest.mark.extended
def test_other_model_forms_still_name_the_right_effect():
    """Other authors' forms of the same physics still name our effect, and the trapezoid rule alone is not
    mistaken for missing physics (4 data sets, one batch; ~2 minutes on 2 cores)."""
    other = _other_forms()
    res = discover_many([d for _, d in other], load_soil("dry_sand"))
    for (case, _), r in zip(other, res):
        assert r.selected_effects == list(case), (case, [(c["name"], c["reasons"]) for c in r.candidates])


@pytest.mark.extended
@pytest.mark.parametrize("seed", [1, 2])
def test_hidden_effects_are_named_exactly_other_seeds(seed):
    """More seeds (other soils per case, other noise): ~2-3 minutes each on 2 cores."""
    _check_hidden(discover_many(_hidden(seed), load_soil("dry_sand")))


@pytest.mark.slow
def test_near_degenerate_and_undetermined_parameters_resolve_to_the_true_effect():
    """Two hidden-effect data sets where the plain best-score choice names the wrong effect or none: lug thrust (one
    parameter; extended seed 1) is matched as well by a weaker bare-rim interface (three), so the simpler effect must
    be chosen when the other is not significantly better held out; and rim_interface with its adhesion intact
    (e_a = 0, the base model's value, on hit_lss1's 250 Pa cohesion): the fitted adhesion deficit runs to that range
    limit, and the effect must be named with that parameter held at 0 rather than refused."""
    import jax.numpy as jnp

    sets = _hidden(1)
    pick = [CASES.index(("grouser_thrust",)), CASES.index(("rim_interface",))]
    true = load_soil("hit_lss1").set(rim_adhesion_deficit=jnp.asarray(0.0))
    assert float(true.cohesion) == 250.0
    rim_set = synthetic.make_dataset(true, WHEELS, LOADS, SLIPS, trials=2, seed=100 + pick[1],
                                     spec=ModelSpec(effects=("rim_interface",)))
    lug, rim = discover_many([sets[pick[0]], rim_set], load_soil("dry_sand"))
    assert lug.selected_effects == ["grouser_thrust"], [(c["name"], c["reasons"]) for c in lug.candidates]
    assert rim.selected_effects == ["rim_interface"], [(c["name"], c["reasons"]) for c in rim.candidates]
    named = [c for c in rim.candidates if c["name"] == "rim_interface" and c["accepted"]]
    assert named and named[0]["held"] == ["rim_adhesion_deficit"]
    assert "rim_adhesion_deficit" not in rim.params_after and "rim_friction_deficit" in rim.params_after
    assert any("held at 0" in n for n in rim.notes)
    assert rim.gap_after < rim.gap_before and lug.gap_after < lug.gap_before


def test_parsimony_prefers_fewer_parameters_unless_the_richer_effect_is_significantly_better():
    """_parsimonious: among candidates that passed, the one with fewer parameters is added when the best one is not
    significantly better on the held-out levels (one-sided paired test, p >= 0.05); otherwise the best."""
    import numpy as np

    from rcast_jax.discovery.workflow import Candidate, DiscoverySettings, _parsimonious

    def cand(name, k, cv):
        c = Candidate(iteration=1, name=name, cv_score=float(np.mean(cv)), cv_gain=1.0 - float(np.mean(cv)) / 10.0,
                      p_value=0.0, delta_bic=-50.0, params={}, intervals={}, plausible=True, identifiable=True,
                      accepted=True, reasons=[])
        return c, {"mask": np.ones(k), "cv_per_level": np.asarray(cv, dtype=float)}

    rich_cv = np.array([1.0, 1.2, 0.9, 1.1, 1.0, 0.8])
    noise = np.array([0.3, -0.2, 0.25, -0.3, 0.1, -0.05])   # mean 0.0167: no significant difference
    rich, close = cand("rich", 9, rich_cv), cand("simple", 8, rich_cv + noise)
    assert _parsimonious([rich, close], DiscoverySettings())[0].name == "simple"
    assert any("fewer parameters" in r for r in rich[0].reasons)
    worse = cand("simple", 8, rich_cv + 1.0 + 0.01 * noise)  # worse at every level: significant
    assert _parsimonious([cand("rich", 9, rich_cv), worse], DiscoverySettings())[0].name == "rich"
    same_k = cand("other", 9, rich_cv + noise)                # equal parameter count: the best score wins
    assert _parsimonious([cand("rich", 9, rich_cv), same_k], DiscoverySettings())[0].name == "rich"


def test_a_gap_above_two_noise_units_is_never_left_unsaid():
    """The verdict names what fails and where (quantity, wheel, load, slip; model above or below the data)
    when the held-out gap stays above 2 noise units, and says plainly when the model follows the data."""
    import types

    import numpy as np

    from rcast_jax.discovery.workflow import Candidate, verdict, worst_groups
    n = 12
    ds = types.SimpleNamespace(vertical_load_N=np.repeat([30.0, 70.0], 6), slip=np.tile([0.1, 0.5, 0.9], 4),
                               wheel_id=np.array(["smooth"] * 6 + ["g12"] * 6))
    rng = np.random.default_rng(0)
    r = rng.normal(0.0, 0.5, (n, 3))
    bad = (ds.wheel_id == "g12") & (ds.slip == 0.9)
    r[bad, 0] = -6.0  # the model's drawbar pull far below the data for the lugged wheel at slip 0.9
    worst = worst_groups(ds, r)
    assert (worst[0]["quantity"], worst[0]["wheel"], worst[0]["slip"], worst[0]["load_N"]) == \
        ("drawbar_pull_N", "g12", 0.9, 70.0)
    assert worst[0]["mean"] < 0 and worst[0]["rms"] == pytest.approx(6.0)
    refused = Candidate(iteration=1, name="bulldozing", cv_score=1.0, cv_gain=0.02, p_value=0.3, delta_bic=3.0,
                        params={}, intervals={}, plausible=True, identifiable=True, accepted=False,
                        reasons=["held-out gain 2.0% (p = 0.3) is not significant"])
    text = verdict([], 3.4, worst, [refused])
    assert "named nothing" in text and "3.40 noise units remains" in text
    assert "drawbar_pull_N of wheel g12 at 70 N, slip 0.9" in text and "model below the data" in text
    assert "bulldozing" in text and "not significant" in text
    assert "follows the data" in verdict([], 1.1, worst, [refused])
    # the fold predictions' misfits (what the held-out gap is made of) are named first where given
    r_ho = rng.normal(0.0, 0.5, (n, 3))
    r_ho[(ds.wheel_id == "smooth") & (ds.slip == 0.5), 2] = 9.0  # sinkage predicted far above for the smooth wheel
    text = verdict([], 3.4, worst, [refused], worst_held_out=worst_groups(ds, r_ho))
    ho, rows = text.split("Largest held-out misfits")[1].split("Largest misfits of the final model on all rows")
    assert "sinkage_m of wheel smooth at 30 N, slip 0.5" in ho and "model above the data" in ho
    assert "drawbar_pull_N of wheel g12 at 70 N, slip 0.9" in rows
    assert "named slip_sinkage" in verdict(["slip_sinkage"], 1.4, worst, [])


def test_signed_rank_test_is_exact_and_sees_gains_confined_to_a_few_levels():
    """stats.signed_rank_one_sided against a brute-force enumeration of all 2^n sign patterns (ties at their average
    rank, zeros dropped) and against scipy's exact Wilcoxon test where there are no ties; and the reason it is the
    discovery's default: a held-out gain confined to two of 24 levels (an effect acting only at high slip of one
    wheel) is significant by ranks while Student's t test, swamped by the two large differences, misses it."""
    import itertools

    import numpy as np

    from rcast_jax.discovery.stats import paired_one_sided, signed_rank_one_sided

    def brute(d):
        d = np.asarray([x for x in d if x != 0.0], dtype=float)
        a = np.abs(d)
        rank = np.array([1.0 + np.sum(a < x) + (np.sum(a == x) - 1) / 2.0 for x in a])
        t_obs = rank[d > 0].sum()
        t_all = [sum(r for r, sgn in zip(rank, signs) if sgn) for signs in itertools.product((0, 1), repeat=len(d))]
        return float(np.mean(np.asarray(t_all) >= t_obs - 1e-9))

    rng = np.random.default_rng(3)
    for n in range(1, 11):
        d = np.round(rng.normal(0.3, 1.0, n), 1)  # rounded: ties and zeros occur
        assert signed_rank_one_sided(d)[1] == pytest.approx(brute(d), abs=1e-12), d
    scipy_stats = pytest.importorskip("scipy.stats")
    for n in (5, 12, 20):
        d = rng.normal(0.4, 1.0, n)
        ref = scipy_stats.wilcoxon(d, alternative="greater", method="exact").pvalue
        assert signed_rank_one_sided(d)[1] == pytest.approx(ref, rel=1e-9)
    sparse = np.concatenate([[25.0, 31.0], rng.normal(0.2, 0.3, 22)])
    assert paired_one_sided(sparse, "t")[1] > 0.05 and paired_one_sided(sparse)[1] < 0.01
    assert signed_rank_one_sided(np.zeros(6))[1] == 1.0  # identical fits: no evidence either way
    with pytest.raises(ValueError, match="paired test"):
        paired_one_sided(sparse, "z")


def test_extra_starts_keep_the_fit_with_the_lowest_training_chi2():
    """``fit_starts`` (candidate and fold fits on real data): each item is fitted from its own start and from
    spread starts; the returned fit is the one of lowest chi^2 among them, so never worse than the single warm
    start, and one start is exactly the plain chunked fit."""
    import numpy as np

    from rcast_jax.discovery import workflow as wf
    from rcast_jax.fitting import DEFAULT_FREE
    from rcast_jax.fitting.data import prepare
    from rcast_jax.terramechanics import terms

    true = load_soil("lete_sand")
    ds = synthetic.make_dataset(true, [("g12", make_wheel(0.1, 0.06, 12, 0.008))], [30.0, 70.0], [0.1, 0.4, 0.7],
                                trials=2, seed=5, spec=ModelSpec(effects=("slip_sinkage",)))
    problem = wf.make_problem(DEFAULT_FREE)
    fd, _, _ = prepare(ds)
    init = terms.with_term_params(load_soil("dry_sand"))  # the discovery's soil carries the terms' parameters
    names = problem.space.names
    mask = np.array([1.0 if (o == "" or o == "slip_sinkage") else 0.0 for o in problem.owner])
    u0 = np.array([problem.space.transforms[i].inverse(float(init.get(n)) if o == "" else 0.3)
                   for i, (n, o) in enumerate(zip(names, problem.owner))])
    items = [(fd, u0, mask), (fd, u0 + 0.3 * mask, mask)]
    fixed = np.zeros(len(names))
    one = wf._run_chunks(problem, 25, init, items, fixed, ftol=1e-8)
    same = wf._run_best_of(problem, 25, init, items, fixed, 1e-8, 1, 0.5, np.random.default_rng(0))
    np.testing.assert_array_equal(one[1], same[1])
    best = wf._run_best_of(problem, 25, init, items, fixed, 1e-8, 3, 0.5, np.random.default_rng(0))
    rng = np.random.default_rng(0)  # the same offsets, fitted one by one
    for j, (d, u, m) in enumerate(items):
        off = rng.standard_normal((3, len(u))) * 0.5 * (m > 0)
        off[0] = 0.0
        each = wf._run_chunks(problem, 25, init, [(d, u + o, m) for o in off], fixed, ftol=1e-8)
        assert best[1][j] == pytest.approx(np.min(each[1]), rel=1e-10)
        assert best[1][j] <= one[1][j] * (1 + 1e-12)
        np.testing.assert_allclose(best[0][j], each[0][int(np.argmin(each[1]))], rtol=1e-10, atol=1e-12)
    # ``keep`` (a fold's reset slots): the extra starts leave those slots at the item's start, move the rest
    keep_slot = int(np.flatnonzero(mask)[-1])
    keep = [np.arange(len(names)) == keep_slot] * 2
    rng = np.random.default_rng(0)
    kept = wf._run_best_of(problem, 25, init, items, fixed, 1e-8, 3, 0.5, rng, keep=keep)
    rng = np.random.default_rng(0)
    for j, (d, u, m) in enumerate(items):
        off = rng.standard_normal((3, len(u))) * 0.5 * ((m > 0) & ~keep[j])
        off[0] = 0.0
        assert np.all(off[:, keep_slot] == 0.0) and np.any(off[1:] != 0.0)
        each = wf._run_chunks(problem, 25, init, [(d, u + o, m) for o in off], fixed, ftol=1e-8)
        assert kept[1][j] == pytest.approx(np.min(each[1]), rel=1e-10)
    # ``extra`` (fresh starts): further starts of an item; the lowest training chi^2 among all of them wins
    far = [[u0 - 0.4 * mask], [u0 + 0.6 * mask, u0 - 0.2 * mask]]
    fresh = wf._run_best_of(problem, 25, init, items, fixed, 1e-8, 1, 0.5, np.random.default_rng(0), extra=far)
    for j, (d, u, m) in enumerate(items):
        each = wf._run_chunks(problem, 25, init, [(d, u, m)] + [(d, e, m) for e in far[j]], fixed, ftol=1e-8)
        assert fresh[1][j] == pytest.approx(np.min(each[1]), rel=1e-10)
        np.testing.assert_allclose(fresh[0][j], each[0][int(np.argmin(each[1]))], rtol=1e-10, atol=1e-12)


def test_a_fold_does_not_inherit_a_parameter_only_its_held_out_rows_inform():
    """fold_start: a free parameter whose Jacobian column is zero on the fold's training rows but not on all rows
    (a lug parameter when only a smooth wheel is trained on) restarts from its default; one informed by the
    training rows, one informed by no row, and a parameter that is not free keep the all-rows value."""
    import numpy as np

    from rcast_jax.discovery.workflow import fold_start
    rows, q = 4, 3
    u_full, u_reset = np.array([0.1, 0.2, 0.3, 0.4]), np.array([9.0, 9.0, 9.0, 9.0])
    mask = np.array([1.0, 1.0, 1.0, 0.0])            # parameters 0, 1, 2 free (slots 0, 1, 2)
    jac = np.zeros((rows, q, 3))
    jac[:, :, 0] = 1.0                                # informed everywhere
    jac[2:, :, 1] = 1.0                               # informed by rows 2, 3 only
    train = np.array([1.0, 1.0, 0.0, 0.0])            # the fold trains on rows 0, 1
    out, reset = fold_start(u_full, mask, jac.reshape(rows * q, 3), train, u_reset)
    np.testing.assert_array_equal(out, [0.1, 9.0, 0.3, 0.4])
    np.testing.assert_array_equal(reset, [False, True, False, False])
    out, reset = fold_start(u_full, mask, jac.reshape(rows * q, 3), np.array([0.0, 0.0, 1.0, 1.0]), u_reset)
    np.testing.assert_array_equal(out, u_full)
    assert not reset.any()


@pytest.mark.slow
def test_search_paths_end_at_the_true_pair_and_are_noted():
    """``branches``: where several candidates pass in the first round (both hidden effects, slip_sinkage +
    bulldozing, among them), those not added start paths of their own (3 paths at most); the true pair is still
    named (the main path, or a path significantly better held out), and every path is noted with its effects and
    held-out gap. Run with Student's t test: by the signed-rank default slip_sinkage, which helps only some levels
    before bulldozing is in, does not pass round 1 (p = 0.20), so this design would not have both hidden effects
    among the first round's passes (paths and named pair are the same by either test, results/discovery/README.md)."""
    from rcast_jax.discovery import DiscoverySettings
    pair = _hidden(0)[CASES.index(("slip_sinkage", "bulldozing"))]
    r, = discover_many([pair], load_soil("dry_sand"), settings=DiscoverySettings(branches=3, paired_test="t"))
    assert set(r.selected_effects) == {"slip_sinkage", "bulldozing"}
    first = [c["name"] for c in r.candidates if c["iteration"] == 1 and c["accepted"]]
    assert {"slip_sinkage", "bulldozing"} <= set(first), first
    note = [n for n in r.notes if n.startswith("search paths")]
    assert len(note) == 1 and len(re.findall(r"path \d \(", note[0])) == min(len(first), 3) and "(chosen)" in note[0], note
    assert "path 0 (" + " -> ".join(r.selected_effects) + ")" in note[0]
