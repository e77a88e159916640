"""discovery.json, report.html (self-contained) and report.md with residual plots and the candidate ranking."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from rcast_jax.discovery.workflow import QUANTITIES, DiscoveryResult
from rcast_jax.io import write_json
from rcast_jax.reports import html as html_lib
from rcast_jax.reports.figures import _plt, save
from rcast_jax.wheeldata import WheelDataset

LABELS = {"drawbar_pull_N": "drawbar pull", "torque_Nm": "torque", "sinkage_m": "sinkage"}


def _residual_figure(ds: WheelDataset, res: DiscoveryResult, path: Path, meta):
    plt = _plt()
    fig, axes = plt.subplots(2, 3, figsize=(13, 6.4), sharex=True)
    wheels = sorted(set(ds.wheel_id))
    for row, (r, label) in enumerate(((res.residuals_before, "before"), (res.residuals_after, "after"))):
        for qi, q in enumerate(QUANTITIES):
            ax = axes[row, qi]
            for w in wheels:
                sel = ds.wheel_id == w
                ax.scatter(ds.slip[sel], r[sel, qi], s=12, label=w)
            ax.axhline(0, color="k", lw=0.8)
            for lim in (-2, 2):
                ax.axhline(lim, color="0.6", ls="--", lw=0.7)
            ax.set_title(f"{LABELS[q]} residuals, {label}")
            ax.grid(alpha=0.3)
            if qi == 0:
                ax.set_ylabel("(model - data) / noise scale")
            if row == 1:
                ax.set_xlabel("slip [-]")
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    return save(fig, path, meta)


def _ranking_figure(res: DiscoveryResult, path: Path, meta):
    plt = _plt()
    its = sorted({c["iteration"] for c in res.candidates if c.get("stage", "registry") == "registry"})
    fig, axes = plt.subplots(1, max(len(its), 1), figsize=(4.2 * max(len(its), 1), 3.4), squeeze=False)
    for ax, it in zip(axes[0], its):
        cs = [c for c in res.candidates if c["iteration"] == it and c.get("stage", "registry") == "registry"]
        cs.sort(key=lambda c: -c["cv_gain"])
        ax.barh([c["name"] for c in cs], [100 * c["cv_gain"] for c in cs],
                color=["tab:green" if c["accepted"] else "0.6" for c in cs])
        ax.axvline(0, color="k", lw=0.8)
        ax.invert_yaxis()
        ax.set_xlabel("held-out improvement [%]")
        ax.set_title(f"iteration {it}")
    fig.tight_layout()
    return save(fig, path, meta)


def _curves_figure(ds: WheelDataset, res: DiscoveryResult, path: Path, meta):
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for gi, cv in enumerate(res.curves):  # the workflow's models along slip, per wheel and load group
        c = colors[gi % len(colors)]
        for key, ls in (("before", ":"), ("after", "-")):
            y = np.asarray(cv[key]) * np.array([1.0, 1.0, 1e3])
            for qi, ax in enumerate(axes):
                ax.plot(cv["slip"], y[:, qi], ls, color=c)
        rows = np.asarray(cv["rows"], dtype=int)
        for ax, q, sc in zip(axes, QUANTITIES, (1, 1, 1e3)):
            ax.plot(ds.slip[rows], getattr(ds, q)[rows] * sc, "o", ms=3, color=c,
                    label=f"{cv['wheel_id']}, {cv['load']:.3g} N")
    for ax, yl in zip(axes, ("drawbar pull [N]", "torque [N m]", "sinkage [mm]")):
        ax.set_xlabel("slip [-]")
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, title="dotted: before, solid: after", title_fontsize=7)
    fig.tight_layout()
    return save(fig, path, meta)


def _next_figure(res: DiscoveryResult, path: Path, meta):
    """The hypotheses that fit as well, predicted along the slips of the suggested wheel and load (+-2 sd of
    their parameter uncertainty), with the suggested slip marked."""
    nm = res.next_measurement
    c = nm["curve"]
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    x = np.asarray(c["slips"])
    for name, y in c["predictions"].items():
        y, sd = np.asarray(y), np.asarray(c["sd"][name])
        for qi, (ax, sc) in enumerate(zip(axes, (1, 1, 1e3))):
            line, = ax.plot(x, y[:, qi] * sc, "-o", ms=3, label=name)
            ax.fill_between(x, (y[:, qi] - 2 * sd[:, qi]) * sc, (y[:, qi] + 2 * sd[:, qi]) * sc,
                            color=line.get_color(), alpha=0.2)
    for ax, yl in zip(axes, ("drawbar pull [N]", "torque [N m]", "sinkage [mm]")):
        for x0 in nm["suggested"]["slips"]:
            ax.axvline(x0, color="k", ls="--", lw=0.8)
        ax.set_xlabel("slip [-]")
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, title=f"wheel {c['wheel']}, {c['load_N']:g} N; dashed: suggested", title_fontsize=7)
    fig.tight_layout()
    return save(fig, path, meta)


def _hypothesis_blocks(res: DiscoveryResult, out: Path, meta) -> list:
    p = res.proposal
    blocks = [("h2", "5. Proposal beyond the registry")]
    if p is None:
        blocks.append(("p", "None sought: the named model leaves no held-out gap above the proposal threshold."))
    elif not p.get("proposed"):
        br = p.get("best_refused")
        blocks.append(("p", f"Correction terms were tried ({p['terms_tried']}) and none passed the acceptance tests"
                            + (f"; the best, {br['terms'][0]} (held-out gain {100 * br['cv_gain']:.1f} %), was refused: "
                               f"{'; '.join(br['reasons'])}" if br else "") + "."))
    else:
        blocks += [("p", f"Unnamed hypothesis: {p['formula']}. Held-out gap {p['gap_before']:.3g} -> "
                         f"{p['gap_after']:.3g} noise units (gain {100 * p['cv_gain']:.1f} %), fitted jointly with "
                         "the soil. It is a correction, not a named effect: the registry effect it most resembles is "
                         "listed by the correlation of the changes each makes to the residuals."),
                   ("table", (["named effect", "residual-signature correlation"],
                              [[d["effect"], d["correlation"]] for d in p["resembles"]]))]
    if res.hypotheses:
        blocks += [("h2", "6. Hypotheses and their scores"),
                   ("p", "Rival explanations refitted on the same held-out folds: 'fits as well' = not significantly "
                         "worse than the best (one-sided paired test over held-out levels, p >= 0.05) and a held-out "
                         "gap of at most 2 noise units."),
                   ("table", (["effects / terms", "kind", "held-out gap", "p (worse than best)", "parameters",
                               "fits as well"],
                              [[" + ".join(h["effects"]) or "base", h["kind"], h["gap"], h["p_worse_than_best"],
                                h["parameters"], ("redundant: adds to " + (" + ".join(h["redundant_with"]) or "base")
                                                  + " without a significant gain") if h.get("redundant_with") else
                                ("yes" if h["fits_as_well"] else "no")] for h in res.hypotheses]))]
    nm = res.next_measurement
    if nm and nm.get("suggested"):
        fs = nm["feasible_set"]
        blocks += [("h2", "7. The next measurement"),
                   ("p", f"Several hypotheses fit as well; the measurement that best separates them, from the feasible "
                         f"set wheels {', '.join(fs['wheels'])}, loads {', '.join(f'{x:g}' for x in fs['loads_N'])} N, "
                         f"slips {', '.join(f'{x:g}' for x in fs['slips'])}, with {nm['trials']} trials: wheel "
                         f"{nm['suggested']['wheel']} at {nm['suggested']['load_N']:g} N, slips "
                         f"{', '.join(f'{x:g}' for x in nm['suggested']['slips'])}. Score: {nm['metric']}."),
                   ("table", (["wheel", "load [N]", "slips", "predicted disagreement per slip [noise units]", "score"],
                              [[t["wheel"], t["load_N"], ", ".join(f"{x:g}" for x in t["slips"]),
                                ", ".join(f"{x:.2g}" for x in t["disagreement"]), t["min_disagreement"]]
                               for t in nm["top"]])),
                   ("img", _next_figure(res, out / "next_measurement.png", meta))]
    return blocks


def _misfit_table(title: str, groups: list) -> tuple:
    """A report table of misfit groups (workflow.worst_groups)."""
    return ("table", ([title, "wheel", "load [N]", "slip", "rows", "RMS / noise", "mean (model - data) / noise"],
                      [[LABELS[g["quantity"]], g["wheel"], g["load_N"], g["slip"], g["rows"], g["rms"], g["mean"]]
                       for g in groups]))


def write(res: DiscoveryResult, ds: WheelDataset, out: Path, meta: dict) -> None:
    out = Path(out)
    write_json(out / "discovery.json", res.to_json(), meta=meta)
    figs = {"residuals": _residual_figure(ds, res, out / "residuals.png", meta),
            "ranking": _ranking_figure(res, out / "candidates.png", meta),
            "curves": _curves_figure(ds, res, out / "curves.png", meta)}
    sel = ", ".join(res.selected_effects) or "none"
    blocks = [
        ("h1", "Discovery report"),
        ("p", f"Data: {ds.source} ({len(ds)} trials, wheels: {', '.join(sorted(set(ds.wheel_id)))}). "
              f"Effects named and added, in order: {sel}."),
        ("p", f"Verdict: {res.verdict}"),
        ("p", f"Gap on held-out conditions: {res.gap_before:.3g} before, {res.gap_after:.3g} after. "
              f"Metric: {res.gap_metric}."),
        ("table", (["quantity", "held-out RMS before", "held-out RMS after"],
                   [[LABELS[q], res.gap_before_by_quantity[q], res.gap_after_by_quantity[q]] for q in QUANTITIES])),
        _misfit_table("largest misfits of the final model", res.worst_groups),
        _misfit_table("largest held-out misfits (fold predictions)", res.worst_held_out),
        ("h2", "1. Numerics first"),
        ("p", "Predictions at the production quadrature order against a 4x finer one, and the steady-state load "
              "balance, at the base fit; errors are divided by the measurement noise scale. "
              + ("Numerical error is negligible: the gap is not numerics." if res.numerics["ok"]
                 else "WARNING: numerical error is not negligible.")),
        ("table", (["check", "value"], [[k, v] for k, v in _flat(res.numerics).items()])),
        ("h2", "2. Residual diagnostics (before / after)"),
        ("p", "Lack-of-fit F test: scatter of the slip-level means about the model against the trial scatter "
              "within levels (p < 0.01: structure beyond noise). Slope tests: residuals against slip, load, "
              "grouser count and sinkage (two-sided p)."),
        ("table", (["quantity", "F before", "p before", "F after", "p after", "worst trend before (p)"],
                   [_diag_row(q, res) for q in QUANTITIES])),
        ("img", figs["residuals"]),
        ("h2", "3. Candidates"),
        ("p", "Each candidate is refitted with the current model and scored on held-out slip levels; accepted "
              "only if the improvement is significant and at least 5 %, BIC drops by more than 10, and its "
              "parameters are plausible and identifiable; one with some parameters on a range limit is refitted "
              "with those held at 0 (their base-model value). Of the accepted ones, one with fewer parameters "
              "that is not significantly worse held out is added before the best."),
        ("table", (["stage", "round", "effect / term", "held-out gain", "p", "dBIC", "parameters", "accepted", "why not"],
                   [[c.get("stage", "registry"), c["iteration"], c["name"], f"{100 * c['cv_gain']:.1f} %", c["p_value"], c["delta_bic"],
                     ", ".join([f"{k} = {v:.3g}" for k, v in c["params"].items()]
                               + [f"{k} = 0 (held)" for k in c.get("held", [])]), "yes" if c["accepted"] else "no",
                     "; ".join(c["reasons"])] for c in res.candidates])),
        ("img", figs["ranking"]),
        ("h2", "4. Data and model, before and after"),
        ("img", figs["curves"]),
        ("table", (["parameter", "before", "after"],
                   [[k, res.params_before.get(k, float("nan")), v] for k, v in res.params_after.items()])),
    ] + _hypothesis_blocks(res, out, meta) + [
        ("p", "Notes: " + ("; ".join(res.notes) if res.notes else "none")),
    ]
    html_lib.write(out, "report", "rcast discovery report", blocks)


def _flat(d, prefix=""):
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _diag_row(q, res):
    b, a = res.diagnostics_before.get(q), res.diagnostics_after.get(q)
    if not b:
        return [LABELS[q], "-", "-", "-", "-", "not measured"]
    worst = min(b["trends"].items(), key=lambda kv: kv[1]["p"] if kv[1]["p"] == kv[1]["p"] else 1.0)
    return [LABELS[q], b.get("lack_of_fit_F", float("nan")), b.get("lack_of_fit_p", float("nan")),
            a.get("lack_of_fit_F", float("nan")) if a else "-", a.get("lack_of_fit_p", float("nan")) if a else "-",
            f"{worst[0]} ({worst[1]['p']:.2g})"]
