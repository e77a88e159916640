"""Look for the CMU grousered wheel's lug count in the testbed's raw speed logs (a scratch check, not a test).

A wheel with N lugs loads its drive N times a revolution, so a line at N rotation orders should show in the
measured rim speed (and perhaps in the carriage speed and height) of the grousered wheel and not of the smooth one.
The logs are the per-trial text files of the source repository (not in ../shared/data: PROVENANCE.txt lists them as
not copied), columns X [mm], Vx [mm/s], Vry [mm/s], slip angle, Z [mm], arduino time [ms], system time [s]
(`raw-data-processing/read_speed_data.m`). Fetch them from https://github.com/robomechanics/3d-terramechanics at
commit d8192d413780f585431ae686f4cd377dbbb66717 and name them WHEEL_VRY_BETA_TRIAL.txt in one folder:

    raw-data-processing/gr630_grouser/3-16-21/10_100_0_1.txt  -> grouser_100_0_1.txt
    raw-data-processing/gr630_grouser/3-16-21/10_40_0_1.txt   -> grouser_40_0_1.txt
    raw-data-processing/gr810_grouser/3-3-21/10_10_0_1.txt    -> grouser_10_0_1.txt
    raw-data-processing/gr810_vx_10/12-7-20/10_10_0_1.txt     -> smooth_10_0_1.txt
    raw-data-processing/gr630_vx_10/12-3-20/10_100_0_1.txt    -> smooth_100_0_1.txt
    raw-data-processing/gr810_grouser/3-3-21/10_8_0_1.txt     -> grouser_8_0_1.txt
    raw-data-processing/gr810_grouser/12-14-20/10_10_0_1.txt  -> grouser_10_0_d121420.txt  (another test day)
    raw-data-processing/gr810_vx_10/12-5-20/10_10_0_1.txt     -> smooth_10_0_d120520.txt
    raw-data-processing/gr630_vx_10/11-19-20/10_40_0_1.txt    -> smooth_40_0_1.txt
    raw-data-processing/gr630_grouser/3-16-21/10_40_0_2.txt   -> grouser_40_0_2.txt
    raw-data-processing/gr630_grouser/3-16-21/10_40_0_3.txt   -> grouser_40_0_3.txt
    raw-data-processing/gr810_grouser/3-2-21/10_20_0_1.txt    -> grouser_20_0_1.txt
    raw-data-processing/gr810_vx_10/12-5-20/10_20_0_1.txt     -> smooth_20_0_1.txt

    .venv/bin/python results/discovery/lug_count_sensitivity/raw_log_spectra.py FOLDER

For each log it takes the steady part (the last 40 s, where Z has settled and Vry is at its set point), removes a
cubic trend, and prints the strongest spectral lines of Vry, Vx and Z between 5 and 60 rotation orders
(f / (Vry / (2 pi r)), r = 58 mm as in set_rover_params.m; Vry is the rim speed the authors log) with their power
over the median of that band (for Vry also the strongest power within 0.7 orders of each candidate count; for Vx
also the carriage-travel period Vx / f [mm]). A lug line must sit at the same order at every rim speed, in the
grousered wheel only. Hann window, 8x zero padding, 70 Hz resampling (the logs run at about 77 Hz).

Then a table: for every order band n +- 0.5 (n = 10 ... 40) the amplitude [um/s] of the strongest rim-speed line,
per log, the line in band 23 in each 20 s half (steadiness) and in the carriage speed, and, for the logs with at
least 4 revolutions, the strongest rim-speed lines near 1 and 2 orders (a once-per-revolution load: where the true
rotation rate sits against w = Vry / r; linear detrend, 16x padding) and the band-23 line over the drive line.
The rotation rate is the authors' own, w = Vry / r with r = 58 mm
(`terramechanics/run_model.m`: params.state.w = Vry / 1000 / r)."""
import sys
from pathlib import Path

import numpy as np
from scipy.signal import find_peaks

RADIUS_MM = 58.0
FS = 70.0
STEADY_S = 40.0
CANDIDATES = (12, 18, 24, 30, 36)  # lug counts with tip area ratio 0.1 for tip widths 3, 2, 1.5, 1.2, 1 mm


def load(path):
    a = np.loadtxt(path, delimiter=",", usecols=range(7))
    return a[:, 6] - a[0, 6], a


def rotation_hz(vry):
    """the authors' rotation rate w / 2 pi = Vry / (2 pi r)"""
    return vry.mean() / (2 * np.pi * RADIUS_MM)


def spectrum(t, y, frot, detrend=3, pad=8):
    """Resample to FS, remove a polynomial trend, Hann window, zero padding: (order, f [Hz], power, amplitude)."""
    tu = np.arange(t[0], t[-1], 1.0 / FS)
    yu = np.interp(tu, t, y)
    yu = yu - np.polyval(np.polyfit(tu, yu, detrend), tu)
    w = np.hanning(len(yu))
    s = np.abs(np.fft.rfft(yu * w, pad * len(yu)))
    f = np.fft.rfftfreq(pad * len(yu), 1.0 / FS)
    return f / frot, f, s ** 2, s * 2.0 / w.sum()


def strongest(order, values, lo, hi):
    """(order, value) of the largest value with lo < order <= hi"""
    i = np.argmax(np.where((order > lo) & (order <= hi), values, 0.0))
    return order[i], values[i]


def lines(t, y, frot, lo=5.0, hi=60.0, keep=5):
    order, f, power, _ = spectrum(t, y, frot)
    band = (order > lo) & (order < hi)
    peaks, _ = find_peaks(np.where(band, power, 0.0))
    peaks = peaks[np.argsort(power[peaks])[::-1][:keep]]
    med = np.median(power[band])
    at = {n: power[(order > n - 0.7) & (order < n + 0.7)].max() / med for n in CANDIDATES}
    return [(order[p], f[p], power[p] / med) for p in peaks], (t[-1] - t[0]) * frot, at


def band_amplitudes(t, y, frot, orders):
    order, _, _, amp = spectrum(t, y, frot)
    return {n: strongest(order, amp, n - 0.5, n + 0.5) for n in orders}


def main(folder):
    orders = range(10, 41)
    logs = {p.name: load(p) for p in sorted(Path(folder).glob("*_*_*_*.txt"))}
    amps = {}
    for fname, (t, a) in logs.items():
        vx, vry, z = a[:, 1], a[:, 2], a[:, 4]
        steady = t > t[-1] - STEADY_S
        frot = rotation_hz(vry[steady])
        print(f"{fname}: last {STEADY_S:.0f} s, Vry {vry[steady].mean():.1f} mm/s, Vx {vx[steady].mean():.2f} mm/s, "
              f"rotation {frot:.4f} Hz")
        for name, sig in (("Vry", vry), ("Vx", vx), ("Z", z)):
            found, revs, at = lines(t[steady], sig[steady], frot)
            desc = ", ".join(f"{o:.2f} ({p:.0f}x" + (f", {vx[steady].mean() / f:.2f} mm of travel)" if name == "Vx" else ")")
                             for o, f, p in found)
            print(f"  {name:3s} ({revs:.1f} rev): {desc}")
            if name == "Vry":
                amps[fname] = band_amplitudes(t[steady], sig[steady], frot, orders)
                print("      at candidate counts (+-0.7 orders, power/median): "
                      + ", ".join(f"{n}: {v:.1f}x" for n, v in at.items()))

    names = sorted(amps, key=lambda k: (k.split("_")[0], float(k.split("_")[1]), k))
    print("\nrim-speed line amplitude [um/s] (strongest within each order band n +- 0.5), last 40 s:")
    print("band " + " ".join(f"{k.replace('_0_', '_').replace('.txt', ''):>16s}" for k in names))
    for n in orders:
        print(f"{n:4d} " + " ".join(f"{1e3 * amps[k][n][1]:16.0f}" for k in names))
    print("\nline in band 23, each 20 s half of the last 40 s (order, um/s), and the carriage speed's:")
    for k in names:
        t, a = logs[k]
        steady = t > t[-1] - STEADY_S
        half = t[-1] - STEADY_S / 2
        out = []
        for sel in (steady & (t <= half), t > half):
            o, v = band_amplitudes(t[sel], a[sel, 2], rotation_hz(a[sel, 2]), [23])[23]
            out.append(f"{o:.2f} {1e3 * v:.0f}")
        oc, vc = band_amplitudes(t[steady], a[steady, 1], rotation_hz(a[steady, 2]), [23])[23]
        print(f"  {k}: " + " | ".join(out) + f"; carriage speed in band 23 (last 40 s): {oc:.2f} {1e3 * vc:.0f}")

    print("\nthe rotation rate itself: the strongest lines near 1 and 2 orders (a once-per-revolution load) in the logs"
          " with >= 4 revolutions, and the band-23 line over the drive line (38-39 orders):")
    for k in names:
        t, a = logs[k]
        steady = t > t[-1] - STEADY_S
        frot = rotation_hz(a[steady, 2])
        if (t[steady][-1] - t[steady][0]) * frot < 4.0:
            continue
        order, _, _, amp = spectrum(t[steady], a[steady, 2], frot, detrend=1, pad=16)
        near = [strongest(order, amp, lo, hi) for lo, hi in ((0.6, 1.4), (1.6, 2.4))]
        b = band_amplitudes(t[steady], a[steady, 2], frot, [23, 38, 39])
        drive = max((b[38], b[39]), key=lambda x: x[1])[0]
        print(f"  {k}: near 1: {near[0][0]:.3f} ({1e3 * near[0][1]:.0f} um/s), near 2: {near[1][0]:.3f} "
              f"({1e3 * near[1][1]:.0f} um/s); band 23 / drive line = {b[23][0]:.2f} / {drive:.2f}"
              f" = {b[23][0] / drive:.3f}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "/tmp/cmu_raw_logs")
