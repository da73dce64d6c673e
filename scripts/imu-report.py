#!/usr/bin/env python3
"""imu-report.py - the virtual IMU on real clips, raw derivatives against the default
estimator (docs/IMU.md, "Derivatives of measured motion").

Runs `mdc imu` twice per clip (--imu-raw and the default), prints one markdown table of the
median and 99th percentile of |a| (m/s^2) and |w| (rad/s) per sensor, and writes an SVG of the
acceleration power spectrum of one clip (raw against default, per sensor).

  python3 scripts/imu-report.py --mdc build/clients/mdc --data ../shared/data \
      --svg docs/img/imu_spectrum.svg
  python3 scripts/imu-report.py --mdc build/clients/mdc --compose A.bvh B.bvh \
      --model models/default.safetensors [--gap 90] [--imu-raw]

With --compose: `mdc compose A --gap N B` with the same sensors, then per part (clip A,
generated, clip B) the median / p99 of |a| and |w| and the acceleration and angular-rate power
in frequency bands up to the model's band limit and above, so the parts can be compared
(docs/IMU.md, "Seams").

  python3 scripts/imu-report.py --mdc build/clients/mdc --generated --data ../shared/data \
      --model models/default.safetensors [--gap 90] [--no-blend] [--no-foot-fix] [--max-clips N]

With --generated: on the validation clips of `mdc eval --list` (5 s or longer at the model
rate), the middle `gap` frames of each clip are generated (`mdc compose CLIP --trim :S --gap N
CLIP --trim S+N: --place none`), and the IMU of the generated frames is compared with the IMU
of the real frames at the same instants (the clip at the model rate, same estimator): pooled
median / p90 / p99 of |a| and |w| per sensor, and the acceleration power above 2 Hz; then
|w| split into the rate about the segment's y axis (twist, for a limb decided by its hinge)
and across it (swing of the bone); and the DCT-II energy of the model's window per band of
coefficients, generated against real (the model keeps k < 20).

Plain Python (no numpy): percentiles by sorting, the spectrum by averaged DFT periodograms
(Hann windows of 256 samples, half overlap) of the three accelerometer axes summed.
"""
import argparse
import math
import os
import subprocess
import sys
import tempfile

CLIPS = [
    ("cmu/train/07/07_01.bvh", "CMU 07_01 walk (120 fps)"),
    ("cmu/train/09/09_01.bvh", "CMU 09_01 run (120 fps)"),
    ("cmu/train/05/05_01.bvh", "CMU 05_01 walk, subject 5 (120 fps)"),
    ("cmu/train/14/14_07.bvh", "CMU 14_07 jump up, reach, tiptoe (120 fps)"),
    ("bandai/Bandai-Namco-Research-Motiondataset-1/data/dataset-1_walk_normal_001.bvh",
     "Bandai walk_normal_001 (30 fps)"),
]
SENSORS = ["pelvis", "head", "l_wrist", "r_ankle"]
SPECTRUM_CLIP = 3  # 14_07: the longest clip (18 s)


def run_imu(mdc, path, rate, raw, out):
    cmd = [mdc, "imu", "--in", path, "--rate", str(rate), "--quiet", "--out", out]
    for s in SENSORS:
        cmd += ["--sensor", s]
    if raw:
        cmd.append("--imu-raw")
    subprocess.run(cmd, check=True)
    rows = [l for l in open(out) if not l.startswith("#")]
    head = rows[0].strip().split(",")
    data = [[float(x) for x in r.split(",")] for r in rows[1:]]
    res = {}
    for s in SENSORS:
        ia, ig = head.index(s + "_ax"), head.index(s + "_gx")
        res[s] = ([r[ia:ia + 3] for r in data], [r[ig:ig + 3] for r in data])
    return res


def pct(v, q):
    v = sorted(v)
    i = q * (len(v) - 1)
    lo = int(math.floor(i))
    hi = min(lo + 1, len(v) - 1)
    return v[lo] + (v[hi] - v[lo]) * (i - lo)


def mag(rows):
    return [math.sqrt(x * x + y * y + z * z) for x, y, z in rows]


def psd(rows, rate, nseg=256):
    """Averaged periodogram of the three axes summed, (m/s^2)^2/Hz, for f = k rate / nseg."""
    n = len(rows)
    win = [0.5 - 0.5 * math.cos(2 * math.pi * i / nseg) for i in range(nseg)]
    wss = sum(w * w for w in win)
    acc = [0.0] * (nseg // 2 + 1)
    count = 0
    for start in range(0, n - nseg + 1, nseg // 2):
        for ax in range(3):
            seg = [rows[start + i][ax] for i in range(nseg)]
            m = sum(seg) / nseg
            seg = [(x - m) * w for x, w in zip(seg, win)]
            for k in range(nseg // 2 + 1):
                re = im = 0.0
                for i, x in enumerate(seg):
                    a = 2 * math.pi * k * i / nseg
                    re += x * math.cos(a)
                    im -= x * math.sin(a)
                acc[k] += (re * re + im * im) / (wss * rate) * (1 if k in (0, nseg // 2) else 2)
        count += 1
    return [(k * rate / nseg, acc[k] / count) for k in range(1, nseg // 2 + 1)]


def svg_spectrum(series, path, title):
    W, H, L, R, T, B = 760, 420, 70, 170, 40, 50
    fmin, fmax, pmin, pmax = 0.5, 60.0, 1e-6, 1e3
    def X(f):
        return L + (math.log10(f) - math.log10(fmin)) / (math.log10(fmax) - math.log10(fmin)) * (W - L - R)
    def Y(p):
        p = min(max(p, pmin), pmax)
        return T + (math.log10(pmax) - math.log10(p)) / (math.log10(pmax) - math.log10(pmin)) * (H - T - B)
    o = ['<svg xmlns="http://www.w3.org/2000/svg" width="%d" height="%d" font-family="sans-serif" font-size="12">' % (W, H),
         '<rect width="100%" height="100%" fill="white"/>',
         '<text x="%d" y="22" font-size="14">%s</text>' % (L, title)]
    for e in range(-6, 4):
        y = Y(10.0 ** e)
        o.append('<line x1="%d" x2="%d" y1="%.1f" y2="%.1f" stroke="#ddd"/>' % (L, W - R, y, y))
        o.append('<text x="%d" y="%.1f" text-anchor="end">1e%d</text>' % (L - 5, y + 4, e))
    for f in (0.5, 1, 2, 3.8, 6, 10, 20, 40, 60):
        x = X(f)
        o.append('<line x1="%.1f" x2="%.1f" y1="%d" y2="%d" stroke="#ddd"/>' % (x, x, T, H - B))
        o.append('<text x="%.1f" y="%d" text-anchor="middle">%g</text>' % (x, H - B + 16, f))
    o.append('<text x="%d" y="%d" text-anchor="middle">frequency (Hz); 6 Hz: default cut-off, 3.8 Hz: band limit of generated frames</text>' % ((L + W - R) / 2, H - 12))
    o.append('<text x="16" y="%d" transform="rotate(-90 16 %d)" text-anchor="middle">acceleration PSD ((m/s²)²/Hz), 3 axes summed</text>' % ((T + H - B) / 2, (T + H - B) / 2))
    for i, (label, color, dash, pts) in enumerate(series):
        inside = [(f, p) for f, p in pts if fmin <= f <= fmax]
        d = " ".join("%s%.1f,%.1f" % ("M" if j == 0 else "L", X(f), Y(p)) for j, (f, p) in enumerate(inside))
        o.append('<path d="%s" fill="none" stroke="%s" stroke-width="1.6"%s/>' % (d, color, ' stroke-dasharray="5,3"' if dash else ""))
        y = T + 14 + 18 * i
        o.append('<line x1="%d" x2="%d" y1="%d" y2="%d" stroke="%s" stroke-width="2"%s/>' % (W - R + 10, W - R + 34, y, y, color, ' stroke-dasharray="5,3"' if dash else ""))
        o.append('<text x="%d" y="%d">%s</text>' % (W - R + 40, y + 4, label))
    o.append("</svg>")
    with open(path + ".tmp", "w") as f:
        f.write("\n".join(o) + "\n")
    os.replace(path + ".tmp", path)


BANDS = [(0.0, 1.0), (1.0, 2.0), (2.0, 3.8), (3.8, 6.0), (6.0, 12.0)]


def band_power(rows, rate, lo, hi, nseg):
    pts = psd(rows, rate, nseg)
    df = rate / nseg
    return sum(p * df for f, p in pts if lo <= f < hi)


def compose_report(a):
    tmp = tempfile.mkdtemp()
    out = os.path.join(tmp, "c.csv")
    cmd = [a.mdc, "compose", "--model", a.model, a.compose[0], "--gap", str(a.gap), a.compose[1],
           "--out", out, "--imu-rate", str(a.rate), "--seed", str(a.seed)]
    for s in SENSORS:
        cmd += ["--sensor", s]
    if a.imu_raw:
        cmd.append("--imu-raw")
    txt = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    layout = [int(x) for x in next(l for l in txt.splitlines() if l.startswith("layout ")).split()[1].split(",")]
    rows = [l for l in open(os.path.join(tmp, "c_imu.csv")) if not l.startswith("#")]
    head = rows[0].strip().split(",")
    data = [[float(x) for x in r.split(",")] for r in rows[1:]]
    mrate = 50.0  # the model rate of the composition (frames in `layout`)
    t = [0]
    for n in layout:
        t.append(t[-1] + n / mrate)
    parts = [("clip A", t[0], t[1]), ("generated", t[1], t[2]), ("clip B", t[2], t[3])]
    print("mdc compose %s --gap %d %s (layout %s frames at 50 Hz), IMU %s at %g Hz" %
          (os.path.basename(a.compose[0]), a.gap, os.path.basename(a.compose[1]),
           ",".join(map(str, layout)), "raw" if a.imu_raw else "default estimator", a.rate))
    print()
    hdr = " | ".join("%g-%g Hz" % b for b in BANDS)
    print("| sensor | part | s | |a| median / p99 | |w| median / p99 | accel power %s | gyro power %s |" % (hdr, hdr))
    print("|---|---|---|---|---|" + "---|" * (2 * len(BANDS)))
    for s in SENSORS:
        ia, ig = head.index(s + "_ax"), head.index(s + "_gx")
        for name, t0, t1 in parts:
            seg = [r for r in data if t0 <= r[0] < t1]
            acc = [r[ia:ia + 3] for r in seg]
            gyr = [r[ig:ig + 3] for r in seg]
            nseg = 128 if len(seg) >= 128 else 64
            pa = ["%.3g" % (band_power(acc, a.rate, lo, hi, nseg)) for lo, hi in BANDS]
            pg = ["%.3g" % (band_power(gyr, a.rate, lo, hi, nseg)) for lo, hi in BANDS]
            va, vg = mag(acc), mag(gyr)
            print("| %s | %s | %.2f | %.1f / %.1f | %.2f / %.2f | %s | %s |" %
                  (s if name == "clip A" else "", name, t1 - t0, pct(va, 0.5), pct(va, 0.99),
                   pct(vg, 0.5), pct(vg, 0.99), " | ".join(pa), " | ".join(pg)))
    return 0


GEN_SENSORS = ["pelvis", "l_wrist", "r_wrist", "l_ankle", "r_ankle"]


def read_imu(path, sensors):
    rows = [l for l in open(path) if not l.startswith("#")]
    head = rows[0].strip().split(",")
    data = [[float(x) for x in r.split(",")] for r in rows[1:]]
    out = {}
    for s in sensors:
        ia, ig = head.index(s + "_ax"), head.index(s + "_gx")
        out[s] = ([r[ia:ia + 3] for r in data], [r[ig:ig + 3] for r in data])
    return out


def find_clip(root, key):
    for d, _, files in os.walk(root):
        if key + ".bvh" in files:
            return os.path.join(d, key + ".bvh")
    return None


DCT_JOINTS = ["pelvis", "l_knee", "r_knee", "l_ankle", "r_ankle"]
DCT_BANDS = [(1, 4), (5, 9), (10, 14), (15, 19), (20, 39)]


def dct_window(path, s0, gap, acc, W=125, his=20):
    """Adds the DCT-II energy per band of the window [s0 - his, s0 - his + W) of a motion CSV."""
    rows = [l for l in open(path) if not l.startswith("#")]
    head = rows[0].strip().split(",")
    data = [[float(x) for x in r.split(",")] for r in rows[1:]]
    f0 = s0 - his
    ip = head.index("pelvis_x")
    for j in DCT_JOINTS:
        ij = head.index(j + "_x")
        for ax in range(3):
            x = [data[f][ij + ax] - (0.0 if j == "pelvis" else data[f][ip + ax])
                 for f in range(f0, f0 + W)]
            for bi, (k0, k1) in enumerate(DCT_BANDS):
                for k in range(k0, k1 + 1):
                    c = sum(v * math.cos(math.pi * (i + 0.5) * k / W) for i, v in enumerate(x))
                    acc[j][bi] += 2.0 / W * c * c * 1e4


def legs_window(path, s0, gap, imu, acc):
    """Adds the legs' joint speeds and the ankle sensors' twist, binned by the knee bend's sine,
    over the generated frames [s0, s0 + gap) of a motion CSV at 50 Hz (imu at 100 Hz)."""
    rows = [l for l in open(path) if not l.startswith("#")]
    head = rows[0].strip().split(",")
    data = [[float(x) for x in r.split(",")] for r in rows[1:]]

    def J(f, name):
        i = head.index(name + "_x")
        return data[f][i:i + 3]

    for side in "lr":
        L = acc[side]
        gyr = imu[side + "_ankle"][1]
        for f in range(s0, s0 + gap):
            for j in ("hip", "knee", "ankle"):
                d = [x - y for x, y in zip(J(f + 1, side + "_" + j), J(f - 1, side + "_" + j))]
                L.setdefault(j, []).append(math.sqrt(sum(x * x for x in d)) * 25.0)
            u = [x - y for x, y in zip(J(f, side + "_knee"), J(f, side + "_hip"))]
            v = [x - y for x, y in zip(J(f, side + "_ankle"), J(f, side + "_knee"))]
            c = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
            sn = mag([c])[0] / (mag([u])[0] * mag([v])[0])
            if 2 * f < len(gyr):
                L.setdefault("bin%d" % min(int(sn * 10), 7), []).append(abs(gyr[2 * f][1]))


def generated_report(a):
    tmp = tempfile.mkdtemp()
    lst = subprocess.run([a.mdc, "eval", "--model", a.model, "--data", a.data, "--list"],
                         check=True, capture_output=True, text=True).stdout.split("\n")
    # columns: split, clip, frames (older mdc) or split, stratum, clip, key, frames, gaps
    rows = [l.split("\t") for l in lst if l.startswith("val\t")]
    clips = [(f[2], int(f[4])) if len(f) >= 6 else (f[1], int(f[2])) for f in rows]
    clips = [c for c in clips if c[1] >= 250][: a.max_clips]
    pool = {k: {s: ([], [], [], [], []) for s in GEN_SENSORS} for k in ("real", "gen")}
    dct = {k: {j: [0.0] * len(DCT_BANDS) for j in DCT_JOINTS} for k in ("real", "gen")}
    legs = {k: {side: {} for side in "lr"} for k in ("real", "gen")}
    used = 0
    for key, n in clips:
        path = find_clip(a.data, key)
        if not path:
            continue
        s0 = n // 2 - a.gap // 2
        cpath, ipath = os.path.join(tmp, "c.csv"), os.path.join(tmp, "c_imu.csv")
        cmd = [a.mdc, "compose", "--model", a.model, path, "--trim", ":%d" % s0, "--gap", str(a.gap),
               path, "--trim", "%d:" % (s0 + a.gap), "--place", "none", "--out", cpath,
               "--imu-rate", "100", "--seed", str(a.seed), "--quiet"]
        for s in GEN_SENSORS:
            cmd += ["--sensor", s]
        if a.no_blend:
            cmd.append("--no-blend")
        if a.no_foot_fix:
            cmd.append("--no-foot-fix")
        if subprocess.run(cmd, capture_output=True).returncode != 0:
            continue
        gen = read_imu(ipath, GEN_SENSORS)
        dct_window(cpath, s0, a.gap, dct["gen"])
        legs_window(cpath, s0, a.gap, gen, legs["gen"])
        rpath = os.path.join(tmp, "r.csv")
        subprocess.run([a.mdc, "convert", path, "--rate", "50", "--out", rpath], check=True,
                       capture_output=True)
        icmd = [a.mdc, "imu", "--in", rpath, "--rate", "100", "--quiet", "--out", os.path.join(tmp, "ri.csv")]
        for s in GEN_SENSORS:
            icmd += ["--sensor", s]
        subprocess.run(icmd, check=True)
        real = read_imu(os.path.join(tmp, "ri.csv"), GEN_SENSORS)
        dct_window(rpath, s0, a.gap, dct["real"])
        legs_window(rpath, s0, a.gap, real, legs["real"])
        k0, k1 = int(round(s0 / 50.0 * 100)), int(round((s0 + a.gap) / 50.0 * 100))
        for s in GEN_SENSORS:
            for name, src in (("real", real), ("gen", gen)):
                acc = src[s][0][k0:k1]
                gyr = src[s][1][k0:k1]
                pool[name][s][0].extend(mag(acc))
                pool[name][s][1].extend(mag(gyr))
                pool[name][s][2].append(sum(p * 100.0 / 64 for f, p in psd(acc, 100.0, 64) if f >= 2.0))
                # the rate about the segment's own y axis (the bone: twist) and across it (swing)
                pool[name][s][3].extend(abs(r[1]) for r in gyr)
                pool[name][s][4].extend(math.hypot(r[0], r[2]) for r in gyr)
        used += 1
    print("%d validation clips (>= 5 s), middle %d frames generated (%s), IMU with the default "
          "estimator at 100 Hz" % (used, a.gap, "no seam blend" if a.no_blend else "seam blend on") + (", no foot solve" if a.no_foot_fix else ""))
    print()
    print("| sensor | |a| median / p90 / p99 real | generated | |w| median / p90 / p99 real | generated | accel power >= 2 Hz real | generated |")
    print("|---|---|---|---|---|---|---|")
    for s in GEN_SENSORS:
        cells = []
        for g in (0, 1):
            for name in ("real", "gen"):
                v = pool[name][s][g]
                f = "%.2f / %.2f / %.2f" if g else "%.1f / %.1f / %.1f"
                cells.append(f % (pct(v, 0.5), pct(v, 0.9), pct(v, 0.99)))
        for name in ("real", "gen"):
            v = pool[name][s][2]
            cells.append("%.2f" % (sorted(v)[len(v) // 2]))
        print("| %s | %s |" % (s, " | ".join(cells)))
    print()
    print("|w| split: about the segment's y axis (the bone; for a limb, the twist that the hinge "
          "decides) and across it (the bone's own swing), median / p90 / p99, rad/s")
    print()
    print("| sensor | twist real | twist generated | swing real | swing generated |")
    print("|---|---|---|---|---|")
    for s in GEN_SENSORS:
        cells = []
        for g in (3, 4):
            for name in ("real", "gen"):
                v = pool[name][s][g]
                cells.append("%.2f / %.2f / %.2f" % (pct(v, 0.5), pct(v, 0.9), pct(v, 0.99)))
        print("| %s | %s |" % (s, " | ".join(cells)))
    print()
    print("Legs over the generated frames: median speed of hip, knee and ankle (m/s, central "
          "differences at 50 Hz), and the ankle sensor's twist median (rad/s) by the knee "
          "bend's sine (bins of 0.1, frames in brackets)")
    print()
    print("| leg | hip / knee / ankle speed real | generated | twist by bend real | generated |")
    print("|---|---|---|---|---|")
    for side in "lr":
        cells = []
        for name in ("real", "gen"):
            L = legs[name][side]
            cells.append(" / ".join("%.3f" % pct(L.get(j, [0]), 0.5) for j in ("hip", "knee", "ankle")))
        for name in ("real", "gen"):
            L = legs[name][side]
            cells.append(", ".join("%.1f: %.2f (%d)" % (b / 10, pct(L["bin%d" % b], 0.5), len(L["bin%d" % b]))
                                   for b in range(8) if L.get("bin%d" % b)))
        print("| %s | %s |" % (side, " | ".join(cells)))
    print()
    print("DCT-II energy of the model's 125-frame window (20 known + %d generated + 15 known "
          "frames; pelvis in the world, the others relative to the pelvis), summed over axes, "
          "mean over clips, cm^2, generated / real" % a.gap)
    print()
    print("| joint | " + " | ".join("k %d-%d" % b for b in DCT_BANDS) + " |")
    print("|---|" + "---|" * len(DCT_BANDS))
    for j in DCT_JOINTS:
        print("| %s | %s |" % (j, " | ".join("%.3g / %.3g" % (dct["gen"][j][i] / max(used, 1),
                                                                dct["real"][j][i] / max(used, 1))
                                             for i in range(len(DCT_BANDS)))))
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--generated", action="store_true")
    ap.add_argument("--no-blend", action="store_true")
    ap.add_argument("--no-foot-fix", action="store_true")
    ap.add_argument("--max-clips", type=int, default=40)
    ap.add_argument("--compose", nargs=2, metavar=("A", "B"))
    ap.add_argument("--model", default="models/default.safetensors")
    ap.add_argument("--gap", type=int, default=90)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--imu-raw", action="store_true")
    ap.add_argument("--mdc", default="build/clients/mdc")
    ap.add_argument("--data", default="../shared/data")
    ap.add_argument("--rate", type=float, default=100.0)
    ap.add_argument("--svg", default=None)
    a = ap.parse_args()
    if a.compose:
        return compose_report(a)
    if a.generated:
        return generated_report(a)
    tmp = tempfile.mkdtemp()
    print("| clip | sensor | raw |a| median / p99 | default |a| median / p99 | raw |w| median / p99 | default |w| median / p99 |")
    print("|---|---|---|---|---|---|")
    keep = None
    for ci, (rel, label) in enumerate(CLIPS):
        path = os.path.join(a.data, rel)
        if not os.path.exists(path):
            print("missing %s" % path, file=sys.stderr)
            return 1
        r = run_imu(a.mdc, path, a.rate, True, os.path.join(tmp, "r.csv"))
        d = run_imu(a.mdc, path, a.rate, False, os.path.join(tmp, "d.csv"))
        for s in SENSORS:
            cells = []
            for g in (0, 1):
                for res in (r, d):
                    v = mag(res[s][g])
                    fmt = "%.2f / %.2f" if g else "%.1f / %.1f"
                    cells.append(fmt % (pct(v, 0.5), pct(v, 0.99)))
            print("| %s | %s | %s |" % (label if s == SENSORS[0] else "", s, " | ".join(cells)))
        if ci == SPECTRUM_CLIP:
            keep = (label, path, r, d)
    if a.svg and keep:
        label, path, r, d = keep
        # at the capture rate, so the raw spectrum shows everything up to 60 Hz
        r = run_imu(a.mdc, path, 120.0, True, os.path.join(tmp, "r.csv"))
        d = run_imu(a.mdc, path, 120.0, False, os.path.join(tmp, "d.csv"))
        series = []
        for s, color in (("pelvis", "#1f77b4"), ("l_wrist", "#d62728")):
            series.append((s + " raw", color, True, psd(r[s][0], 120.0)))
            series.append((s + " default", color, False, psd(d[s][0], 120.0)))
        svg_spectrum(series, a.svg, "Acceleration spectrum, %s, at 120 Hz" % label)
        print("wrote %s" % a.svg, file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
