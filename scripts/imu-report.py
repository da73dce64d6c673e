#!/usr/bin/env python3
"""imu-report.py - the virtual IMU on real clips, raw derivatives against the default
estimator (docs/IMU.md, "Derivatives of measured motion").

Runs `mdc imu` twice per clip (--imu-raw and the default), prints one markdown table of the
median and 99th percentile of |a| (m/s^2) and |w| (rad/s) per sensor, and writes an SVG of the
acceleration power spectrum of one clip (raw against default, per sensor).

  python3 scripts/imu-report.py --mdc build/clients/mdc --data ../shared/data \
      --svg docs/img/imu_spectrum.svg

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


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mdc", default="build/clients/mdc")
    ap.add_argument("--data", default="../shared/data")
    ap.add_argument("--rate", type=float, default=100.0)
    ap.add_argument("--svg", default=None)
    a = ap.parse_args()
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
