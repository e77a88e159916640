"""Independent data generators whose model form differs from rcast-jax's (for the discovery tests).

Written from textbook equations in numpy, not calling the package's force code:
* quadrature: trapezoid rule with 61 nodes over [0, theta_f] (as in wmrde), not graded Gauss-Legendre;
* grousers: Coulomb's passive earth pressure with wall friction delta = 2 phi / 3 on each lug,
  K_p = cos^2 phi / (cos delta (1 - sqrt(sin(phi + delta) sin phi / cos delta))^2), no failure-wedge
  interference, mobilised at the lug tip (not Rankine's N_phi with wedge sharing); also available:
  "shear at the lug tips" (r_s = r + h_g, CMU set_rover_params / Wong 2008 statement; RoSE force
  integrals), a mechanism outside the registry;
* bulldozing: Pavlov's trench form (default) or Bekker's resistance with Terzaghi/Vesic factors,
  R_b = b (0.67 c h K_c + 0.5 rho g h^2 K_gamma), K_c = (N_c - tan phi) cos^2 phi,
  K_gamma = (2 N_gamma / tan phi + 1) cos^2 phi, N_q = exp(pi tan phi) tan^2(45 + phi/2),
  N_c = (N_q - 1) cot phi, N_gamma = 2 (N_q + 1) tan phi (Wong 2008 bulldozing resistance form),
  not the Ishigami/Hegedus D1, D2 form.
"""
from __future__ import annotations

import math

import numpy as np


def _forces(soil, r, b, h, s, r_shear, n_nodes=61):
    n, kc, kphi = soil["n"], soil["k_c"], soil["k_phi"]
    c, phi, K, c1 = soil["cohesion"], math.radians(soil["friction_angle_deg"]), soil["shear_modulus"], soil["theta_m_c1"]
    tf = math.acos(1 - h / r)
    tm = c1 * tf
    th = np.linspace(0.0, tf, n_nodes)
    te = np.where(th >= tm, th, tf - th * (tf - tm) / max(tm, 1e-12))
    sig = (kc / b + kphi) * r ** n * np.clip(np.cos(te) - math.cos(tf), 0, None) ** n
    kap = (1 - s) if s >= 0 else 1 / max(1 + s, 1e-2)
    j = r_shear * ((tf - th) - kap * (math.sin(tf) - np.sin(th)))
    tau = (c + sig * math.tan(phi)) * np.sign(j) * (1 - np.exp(-np.abs(j) / K))
    trap = np.trapezoid
    W = b * (r * trap(sig * np.cos(th), th) + r_shear * trap(tau * np.sin(th), th))
    DP = b * (r_shear * trap(tau * np.cos(th), th) - r * trap(sig * np.sin(th), th))
    T = r_shear ** 2 * b * trap(tau, th)
    return W, DP, T


def bekker_bulldozing(soil, b, h, g=9.81):
    phi = math.radians(soil["friction_angle_deg"])
    nq = math.exp(math.pi * math.tan(phi)) * math.tan(math.pi / 4 + phi / 2) ** 2
    nc = (nq - 1) / math.tan(phi)
    ng = 2 * (nq + 1) * math.tan(phi)
    kc = (nc - math.tan(phi)) * math.cos(phi) ** 2
    kg = (2 * ng / math.tan(phi) + 1) * math.cos(phi) ** 2
    return b * (0.67 * soil["cohesion"] * h * kc + 0.5 * soil["density"] * g * h * h * kg)


def coulomb_lugs(soil, r, b, h, s, hg, count, g=9.81, n_nodes=61):
    """(dW, dDP, dT) of Coulomb passive pressure on the engaged lugs (trapezoid rule)."""
    if count == 0 or hg == 0:
        return 0.0, 0.0, 0.0
    phi = math.radians(soil["friction_angle_deg"])
    delta = 2.0 * phi / 3.0
    kp = math.cos(phi) ** 2 / (math.cos(delta) * (1 - math.sqrt(math.sin(phi + delta) * math.sin(phi)
                                                                 / math.cos(delta))) ** 2)
    gam = soil["density"] * g
    t_tip = math.acos(min((r - h) / (r + hg), 1.0))
    th = np.linspace(0.0, t_tip, n_nodes)
    z_tip = np.maximum((r + hg) * np.cos(th) - (r - h), 0.0)
    z_top = np.minimum(np.maximum(r * np.cos(th) - (r - h), 0.0), z_tip)
    force = b * (0.5 * gam * kp * (z_tip ** 2 - z_top ** 2) + 2 * soil["cohesion"] * math.sqrt(kp) * (z_tip - z_top))
    kap = (1 - s) if s >= 0 else 1 / max(1 + s, 1e-2)
    j = (r + hg) * ((t_tip - th) - kap * (math.sin(t_tip) - np.sin(th)))
    f = count / (2 * math.pi) * force * np.sign(j) * (1 - np.exp(-np.abs(j) / soil["shear_modulus"]))
    trap = np.trapezoid
    return trap(f * np.sin(th), th), trap(f * np.cos(th), th), (r + 0.5 * hg) * trap(f, th)


def pavlov_bulldozing(soil, b, h, g=9.81):
    """Pavlov's trench form (gz-terramechanics "Pavlov"): R_b = b [rho g/2 h^2 cot^2 X (1 + cot X tan phi / 2)
    + 2 h c cot X], X = 45 deg - phi/2 (with the trench depth taken as the sinkage h)."""
    phi = math.radians(soil["friction_angle_deg"])
    cx = 1.0 / math.tan(math.pi / 4 - phi / 2)
    return b * (0.5 * soil["density"] * g * h * h * cx * cx * (1 + 0.5 * cx * math.tan(phi)) + 2 * h * soil["cohesion"] * cx)


def steady(soil, r, b, load, s, grouser_height=0.0, lug_tip_shear=False, bulldozing=False, coulomb_lug_count=0):
    """(DP, T, sinkage) at the load balance W(h) = load (bisection)."""
    rs = r + grouser_height if lug_tip_shear else r

    def total(hh):
        W, DP, T = _forces(soil, r, b, hh, s, rs)
        dW, dDP, dT = coulomb_lugs(soil, r, b, hh, s, grouser_height, coulomb_lug_count)
        return W + dW, DP + dDP, T + dT

    lo, hi = 1e-7, 0.999 * r
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if total(mid)[0] < load:
            lo = mid
        else:
            hi = mid
    h = 0.5 * (lo + hi)
    W, DP, T = total(h)
    if bulldozing == "bekker":
        DP -= bekker_bulldozing(soil, b, h)
    elif bulldozing:
        DP -= pavlov_bulldozing(soil, b, h)
    return DP, T, h


def dataset(soil_obj, wheels, loads, slips, trials, seed, noise, **kw):
    """Standard-format WheelDataset from the alternative model plus Gaussian noise."""
    from rcast_jax.wheeldata import WheelDataset
    soil = soil_obj.as_dict()
    rng = np.random.default_rng(seed)
    cols = {k: [] for k in ("wheel_id", "radius_m", "width_m", "grouser_count", "grouser_height_m", "vertical_load_N",
                            "slip", "trial", "drawbar_pull_N", "torque_Nm", "sinkage_m")}
    for wid, r, b, ng, hg in wheels:
        for W in loads:
            for s in slips:
                extra = dict(kw)
                if extra.pop("coulomb_lugs", False):
                    extra["coulomb_lug_count"] = ng
                dp, t, h = steady(soil, r, b, W, s, grouser_height=hg if ng else 0.0, **extra)
                for k in range(trials):
                    vals = dict(wheel_id=wid, radius_m=r, width_m=b, grouser_count=float(ng), grouser_height_m=hg,
                                vertical_load_N=W, slip=s, trial=k,
                                drawbar_pull_N=dp + rng.normal(0, noise[0]), torque_Nm=t + rng.normal(0, noise[1]),
                                sinkage_m=h + rng.normal(0, noise[2]))
                    for key, v in vals.items():
                        cols[key].append(v)
    cols = {k: np.asarray(v) for k, v in cols.items()}
    cols["trial"] = cols["trial"].astype(int)
    return WheelDataset.from_columns(cols, source="alternative model form")
