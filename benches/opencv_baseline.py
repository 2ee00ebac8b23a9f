#!/usr/bin/env python3
"""OpenCV baseline for the still analyser's speed (benches/analysis.rs).

Times the same stage list as `elumination::analysis::analyse`, at the same resolutions, on the
same pixels (the JPEGs the criterion bench writes to target/analysis-bench/), written the way an
OpenCV user would write it (vectorised OpenCV/numpy, no Python loops over pixels):

  decode JPEG | sRGB -> linear float32 (LUT) | INTER_AREA resize so the longest side is 512 |
  Y = 0.2126 R + 0.7152 G + 0.0722 B | GaussianBlur of that one plane (sigma = 0.003 x longest
  input side, in working pixels; ksize 2*ceil(3 sigma)+1, replicated border), quantised to 8
  bits | 256-bin
  histogram + Otsu + stencil | theta (3x3 bright-minus-dark centres of mass via filter2D, 3x3
  erosion of the stencil, normalised, averaged) | beta (warpAffine to the light axis, runs of
  >= 9 foreground samples, centre-of-mass offsets) | entropy | HSV, chromatic mask, linear mean
  colour, 360-bin circular hue histogram and peaks.

Usage: python3 benches/opencv_baseline.py [DIR] [--reps N]
Requires: pip install opencv-python-headless numpy
"""

import math
import os
import sys
import time

import cv2
import numpy as np

WORKING_SIDE = 512
SIGMA_FRACTION = 0.003
MIN_RUN = 9

LUT_LINEAR = np.array(
    [((c / 255 + 0.055) / 1.055) ** 2.4 if c / 255 > 0.04045 else (c / 255) / 12.92 for c in range(256)],
    dtype=np.float32,
)


LUT_CV = LUT_LINEAR.reshape(1, 256)


def linearise(bgr8):
    rgb8 = cv2.cvtColor(bgr8, cv2.COLOR_BGR2RGB)
    return cv2.LUT(rgb8, LUT_CV)


def to_working(lin):
    h, w = lin.shape[:2]
    longest = max(w, h)
    if longest <= WORKING_SIDE:
        return lin, 1.0
    scale = longest / WORKING_SIDE
    ww, wh = max(1, round(w / scale)), max(1, round(h / scale))
    return cv2.resize(lin, (ww, wh), interpolation=cv2.INTER_AREA), w / ww


def blur(img, sigma):
    if sigma < 0.1:
        return img
    k = 2 * math.ceil(3 * sigma) + 1
    return cv2.GaussianBlur(img, (k, k), sigma, borderType=cv2.BORDER_REPLICATE)


def y_plane(rgb):
    return rgb[:, :, 0] * 0.2126 + rgb[:, :, 1] * 0.7152 + rgb[:, :, 2] * 0.0722


def quantise(y):
    return np.clip(y * 255.0 + 0.5, 0, 255).astype(np.uint8)


def luminance(rgb):
    # Stage 3 as the Rust bench times it: Y of the working image, quantised.
    y = y_plane(rgb)
    return y, quantise(y)


def stencil(y8):
    hist = cv2.calcHist([y8], [0], None, [256], [0, 256]).ravel()
    t, fg = cv2.threshold(y8, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    return hist, int(t), fg > 0


KX = np.array([[-1, 0, 1]] * 3, dtype=np.float32)
KY = np.array([[1, 1, 1], [0, 0, 0], [-1, -1, -1]], dtype=np.float32)  # y up
KS = np.ones((3, 3), dtype=np.float32)


def theta(y, fg):
    v = np.clip(y, 0.0, 1.0).astype(np.float32)
    sv = cv2.filter2D(v, -1, KS, borderType=cv2.BORDER_REPLICATE)
    svx = cv2.filter2D(v, -1, KX, borderType=cv2.BORDER_REPLICATE)
    svy = cv2.filter2D(v, -1, KY, borderType=cv2.BORDER_REPLICATE)
    sd = 9.0 - sv
    with np.errstate(divide="ignore", invalid="ignore"):
        vx = np.where(sv > 0, svx / sv, 0) + np.where(sd > 0, svx / sd, 0)
        vy = np.where(sv > 0, svy / sv, 0) + np.where(sd > 0, svy / sd, 0)
    inner = cv2.erode(fg.astype(np.uint8), np.ones((3, 3), np.uint8), borderType=cv2.BORDER_CONSTANT, borderValue=0) > 0
    length = np.hypot(vx, vy)
    ok = inner & (length >= 1e-4)
    n = int(ok.sum())
    if n == 0:
        return 0.0, 0.0, 0
    mx = float((vx[ok] / length[ok]).sum() / n)
    my = float((vy[ok] / length[ok]).sum() / n)
    return math.degrees(math.atan2(my, mx)) % 360.0, math.hypot(mx, my), n


def beta_raw(y, fg, theta_deg):
    h, w = y.shape
    diag = int(math.ceil(math.hypot(w, h)))
    # Rotate so the light axis x' runs along +x of the output rows (nearest sampling).
    m = cv2.getRotationMatrix2D((w / 2, h / 2), -theta_deg, 1.0)
    m[0, 2] += diag / 2 - w / 2
    m[1, 2] += diag / 2 - h / 2
    yr = cv2.warpAffine(y.astype(np.float32), m, (diag, diag), flags=cv2.INTER_NEAREST)
    fr = cv2.warpAffine(fg.astype(np.uint8), m, (diag, diag), flags=cv2.INTER_NEAREST, borderValue=0) > 0
    # Rotation by -theta maps the direction theta (y up) onto +x... up to the sign convention
    # of getRotationMatrix2D (positive = counter-clockwise on screen), see above.
    padded = np.zeros((diag, diag + 2), dtype=bool)
    padded[:, 1:-1] = fr
    d = np.diff(padded.astype(np.int8), axis=1)
    rows_s, starts = np.nonzero(d == 1)
    rows_e, ends = np.nonzero(d == -1)
    lengths = ends - starts
    keep = lengths >= MIN_RUN
    if not keep.any():
        return 0.0, 0
    v = np.where(fr, np.clip(yr, 0, 1), 0).astype(np.float64)
    j = np.arange(diag, dtype=np.float64)
    cs = np.concatenate([np.zeros((diag, 1)), np.cumsum(v, axis=1)], axis=1)
    cj = np.concatenate([np.zeros((diag, 1)), np.cumsum(v * j, axis=1)], axis=1)
    r, s, e = rows_s[keep], starts[keep], ends[keep]
    tot = cs[r, e] - cs[r, s]
    mom = cj[r, e] - cj[r, s]
    ok = tot > 0
    com = mom[ok] / tot[ok] - s[ok]
    half = (e[ok] - s[ok] - 1) / 2.0
    off = np.clip((com - half) / half, -1, 1)
    return float(off.mean()) if off.size else 0.0, int(off.size)


def entropy(hist):
    p = hist[hist > 0] / hist.sum()
    return float(-(p * np.log(p)).sum() / math.log(256))


def colour(lin):
    enc = np.where(lin > 0.0031308, 1.055 * np.power(np.clip(lin, 0, 1), 1 / 2.4) - 0.055, 12.92 * lin).astype(np.float32)
    hsv = cv2.cvtColor(enc, cv2.COLOR_RGB2HSV)
    mask = (hsv[:, :, 1] > 0.15) & (hsv[:, :, 2] > 0.1)
    n = int(mask.sum())
    if n == 0:
        return None, []
    mean = lin[mask].mean(axis=0)
    hist = np.bincount(np.minimum(hsv[:, :, 0][mask].astype(np.int32), 359), minlength=360).astype(np.float64)
    k = np.exp(-np.arange(-6, 7) ** 2 / 8.0)
    smooth = np.convolve(np.concatenate([hist[-6:], hist, hist[:6]]), k, mode="valid")
    peaks = [i for i in range(360) if smooth[i] > 0 and smooth[i] > smooth[i - 1] and smooth[i] >= smooth[(i + 1) % 360]]
    peaks.sort(key=lambda i: -smooth[i])
    claimed = np.zeros(360, dtype=bool)
    chosen, out = [], []
    for p in peaks:
        if len(out) >= 5:
            break
        if any(min(abs(p - c), 360 - abs(p - c)) <= 20 for c in chosen):
            continue
        chosen.append(p)
        idx = np.arange(p - 20, p + 21) % 360
        mine = idx[~claimed[idx]]
        claimed[mine] = True
        wgt = hist[mine].sum() / n
        if wgt >= 0.01:
            a = np.radians(mine + 0.5)
            out.append((math.degrees(math.atan2((hist[mine] * np.sin(a)).sum(), (hist[mine] * np.cos(a)).sum())) % 360, wgt))
    out.sort(key=lambda t: -t[1])
    return mean, out


def analyse(bgr8):
    h, w = bgr8.shape[:2]
    lin = linearise(bgr8)
    work, scale = to_working(lin)
    # As the Rust pipeline: Y first, then the blur of that one plane (the blur is linear, so
    # this is the blurred image's Y, at a third of the work of blurring R, G and B).
    y = blur(y_plane(work), SIGMA_FRACTION * max(w, h) / scale)
    y8 = quantise(y)
    hist, t, fg = stencil(y8)
    th, conf, _ = theta(y, fg)
    br, _ = beta_raw(y, fg, th)
    e = entropy(hist)
    avg, hues = colour(work)
    return th, conf, br, e, t, avg, hues


def timeit(fn, reps):
    fn()
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    times.sort()
    return times[len(times) // 2]


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    reps = 50
    if "--reps" in sys.argv:
        reps = int(sys.argv[sys.argv.index("--reps") + 1])
        args = [a for a in args if a != str(reps)]
    d = args[0] if args else os.path.join(os.path.dirname(__file__), "..", "target", "analysis-bench")
    print(f"OpenCV {cv2.__version__}, numpy {np.__version__}, OpenCV threads {cv2.getNumThreads()}, median of {reps} runs")
    for name in ["still-1080p.jpg", "still-2160p.jpg"]:
        data = np.fromfile(os.path.join(d, name), dtype=np.uint8)
        bgr8 = cv2.imdecode(data, cv2.IMREAD_COLOR)
        h, w = bgr8.shape[:2]
        th, conf, br, e, t, avg, hues = analyse(bgr8)
        print(f"{name}: {w}x{h} theta {th:.2f} confidence {conf:.3f} beta_raw {br:.4f} entropy {e:.4f} otsu {t} hues {[(round(a, 1), round(b, 3)) for a, b in hues]}")
        rows = [("decode_jpeg", lambda: cv2.imdecode(data, cv2.IMREAD_COLOR)), ("analyse (decoded)", lambda: analyse(bgr8))]
        if h == 1080:
            lin = linearise(bgr8)
            work, scale = to_working(lin)
            sigma = SIGMA_FRACTION * max(w, h) / scale
            unblurred = y_plane(work)
            y = blur(unblurred, sigma)
            y8 = quantise(y)
            hist, t, fg = stencil(y8)
            th, _, _ = theta(y, fg)
            rows += [
                ("1_linearise_rgb8", lambda: linearise(bgr8)),
                ("2a_area_downscale", lambda: to_working(lin)),
                ("2b_blur_working", lambda: blur(unblurred, sigma)),
                ("3_luminance_quantise", lambda: luminance(work)),
                ("4_histogram_otsu_stencil", lambda: stencil(y8)),
                ("5a_theta", lambda: theta(y, fg)),
                ("5b_beta", lambda: beta_raw(y, fg, th)),
                ("6_entropy", lambda: entropy(hist)),
                ("7_8_colour_and_hues", lambda: colour(work)),
                ("blur_full_resolution_rgb", lambda: blur(lin, SIGMA_FRACTION * max(w, h))),
            ]
        for label, fn in rows:
            print(f"  {label:28s} {timeit(fn, reps) * 1e3:9.3f} ms")


if __name__ == "__main__":
    main()
