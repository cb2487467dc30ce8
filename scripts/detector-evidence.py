#!/usr/bin/env python3
"""Turns the published figures of docs/detector-model.md into the detector model's units, fits
the model's noise and miss terms to them, and writes the tables between the evidence markers
of that file (so no number there is typed by hand). Usage: scripts/detector-evidence.py
(standard library only, seeded: same output every run; running it on the committed doc leaves
the doc unchanged).

Conversions and assumptions (each stated, with its effect, in docs/detector-model.md):
- COCO annotates keypoints only on people whose segment area is at least 32^2 px^2; a walking
  person's box is about 0.4 as wide as tall and their segment is taken as 0.53 of the box
  (CrowdPose's evaluation constant), so keypoint figures exist only for people of about 69 px
  and more.
- A top-down pose network sees the person box grown by 1.25 and fitted to its input, so an
  input H px tall holds a person of H / 1.25 px: people taller than that are downsampled to
  it, shorter ones upsampled (and keep their own resolution). Each row covers the heights of
  its COCO subset in the image, seen at min(height, H / 1.25) px.
- OKS of one person from per-joint errors: Gaussian per axis with standard deviation
  sqrt((c (1 + r(h)) 2 k_j s)^2 + floor^2) (the model's form; s the square root of the box
  area, r(h) = (30 / h)^2 its size term), and, with probability g per joint, a gross error
  displaced by 0.05 to 0.3 of the height (the model's confident wrong guesses). AP is the mean
  over thresholds 0.50..0.95 of the share of people at or above the threshold.
- MPII's PCKh at 0.5 and 0.1 head lengths give, per joint, a Gaussian core and a gross share
  beyond half a head length (errors beyond it counted as misses of both thresholds).
- Miss rates: log-average miss rates (MR^-2, FPPI 1e-2..1e0) read as the miss rate at a
  working threshold; CityPersons' people of 50 px and more taken as distributed as
  h^-alpha up to 400 px (alpha 1.5 to 2.5); a size-independent floor (occlusion up to 35 %,
  false positives) shared by the subsets.
"""

import math
import pathlib
import random
import re

# COCO sigmas of the 14 evaluated joints (shoulders, elbows, wrists, hips, knees, ankles, eyes).
COCO_SIGMAS = [0.079, 0.079, 0.072, 0.072, 0.062, 0.062, 0.107, 0.107, 0.087, 0.087,
               0.089, 0.089, 0.025, 0.025]
CROP_PADDING = 1.25
BOX_ASPECT = 0.4
SEGMENT_SHARE_OF_BOX = 0.53
COCO_MIN_SEGMENT_SIDE = 32
COCO_LARGE_SEGMENT_SIDE = 96
# The model's size term r(h) = (SIZE_REFERENCE_PX / h)^SIZE_EXPONENT (DetectorConfig).
SIZE_REFERENCE_PX, SIZE_EXPONENT = 30.0, 2.0
# The model's confident wrong guesses: displaced by this share of the height (range).
OUTLIER_DISPLACEMENT = (0.05, 0.3)
# The model's left/right swap probability per joint pair (the starting value of docs/paper.md,
# kept).
SWAP_PROBABILITY = 0.03
# MPII's head length (0.6 of the head box diagonal) as a share of the person's height: an
# assumption, used only to compare MPII's Gaussian core with the COCO fit.
HEAD_SHARE_OF_HEIGHT = 0.10


def height_of_side(side):
    """Person height whose segment area is side^2."""
    return side / math.sqrt(SEGMENT_SHARE_OF_BOX * BOX_ASPECT)


COCO_MIN_H = height_of_side(COCO_MIN_SEGMENT_SIDE)
COCO_LARGE_H = height_of_side(COCO_LARGE_SEGMENT_SIDE)
SUBSETS = {"AP": (COCO_MIN_H, None), "AP_M": (COCO_MIN_H, COCO_LARGE_H), "AP_L": (COCO_LARGE_H, None)}

# (source, network, input height px, subset, AP) — COCO val2017, person detector of 56.4 AP,
# flip test (sources 1-3 of docs/detector-model.md).
POSE_AP = [
    ("HRNet CVPR 2019", "HRNet-W32 384x288", 384, "AP_L", 0.827),
    ("HRNet CVPR 2019", "HRNet-W32 384x288", 384, "AP", 0.758),
    ("HRNet CVPR 2019", "HRNet-W32 384x288", 384, "AP_M", 0.720),
    ("HRNet CVPR 2019", "HRNet-W32 256x192", 256, "AP_L", 0.810),
    ("HRNet CVPR 2019", "HRNet-W32 256x192", 256, "AP", 0.744),
    ("HRNet CVPR 2019", "HRNet-W32 256x192", 256, "AP_M", 0.708),
    ("DARK CVPR 2020", "HRNet-W32 128x96", 128, "AP_L", 0.723),
    ("DARK CVPR 2020", "HRNet-W32 128x96", 128, "AP", 0.669),
    ("DARK CVPR 2020", "HRNet-W32 128x96", 128, "AP_M", 0.646),
    ("Low-res. HPE, PR 2022", "CAL HRNet-W32 64x48", 64, "AP", 0.584),
    ("Low-res. HPE, PR 2022", "UDP HRNet-W32 64x48", 64, "AP", 0.474),
    ("Low-res. HPE, PR 2022", "HRNet-W32 64x48", 64, "AP_L", 0.307),
    ("Low-res. HPE, PR 2022", "HRNet-W32 64x48", 64, "AP", 0.297),
    ("Low-res. HPE, PR 2022", "HRNet-W32 64x48", 64, "AP_M", 0.293),
]
# The rows the noise terms are fitted to: the same (large) people at three resolutions, so that
# only resolution changes between them. AP_M differs from AP_L by its people, not only by their
# size (more of them crowded and occluded); the 64x48 network's 16x12 heatmaps make its rows a
# pessimistic stand-in for 51 px people in a 256x192 pipeline. Both are shown, not fitted.
FIT_ROWS = [("HRNet-W32 384x288", "AP_L"), ("HRNet-W32 256x192", "AP_L"), ("HRNet-W32 128x96", "AP_L")]

# MPII val, HRNet-W32 at 256x256, flip test: PCKh@0.5 and PCKh@0.1 per joint (the HRNet and
# DARK READMEs), and which of the model's 14 joints each stands for (eyes: MPII's head).
MPII = [
    ("head", 97.1, 51.1, 2), ("shoulder", 95.9, 42.7, 2), ("elbow", 90.3, 42.0, 2),
    ("wrist", 86.5, 41.6, 2), ("hip", 89.1, 17.9, 2), ("knee", 87.1, 29.9, 2),
    ("ankle", 83.3, 31.0, 2),
]
MPII_MEAN = (90.3, 37.7)

# CityPersons val, detectors trained on CityPersons train, tested at full resolution
# (cvpods playground READMEs, res50 FPN, 1x): MR^-2 on Reasonable (height >= 50 px,
# visibility >= 0.65), Reasonable_small (50-75 px, visibility >= 0.65), All (>= 20 px,
# visibility >= 0.2).
CITYPERSONS = [
    ("Faster R-CNN", 0.133, 0.186, 0.374),
    ("RetinaNet", 0.156, 0.223, 0.421),
    ("FCOS", 0.153, 0.210, 0.400),
]
CITYPERSONS_MAX_H = 400.0
HEIGHT_ALPHAS = [1.5, 2.0, 2.5]

# TinyPerson test set, Faster R-CNN-FPN (the benchmark's README, updated evaluation): by
# sqrt(box area) px, AP50, and MR50 where published (over 2-20 px and at 20-32 px).
TINYPERSON_AP50 = [("tiny1", 2, 8, 0.3025), ("tiny2", 8, 12, 0.5158), ("tiny3", 12, 20, 0.5895),
                   ("small", 20, 32, 0.6318)]
TINYPERSON_MR50 = [("tiny", 2, 20, 0.8831), ("small", 20, 32, 0.7307)]

# The calibration bands (perception::calibration::HEIGHT_BANDS) and the heights each spans
# there: the model's smallest detectable box (12 px) and about the tallest its cameras see.
BANDS = [("<32", 12.0, 32.0), ("32-64", 32.0, 64.0), ("64-128", 64.0, 128.0), (">128", 128.0, 240.0)]

random.seed(12)
N_PEOPLE = 1500
NORMALS = [[(random.gauss(0, 1), random.gauss(0, 1)) for _ in COCO_SIGMAS] for _ in range(N_PEOPLE)]
GROSS = [[(random.random(), random.uniform(*OUTLIER_DISPLACEMENT)) for _ in COCO_SIGMAS]
         for _ in range(N_PEOPLE)]


def log_grid(lo, hi, n):
    if hi <= lo * 1.0001:
        return [lo]
    return [math.exp(math.log(lo) + (math.log(hi) - math.log(lo)) * (i + 0.5) / n) for i in range(n)]


def covered_heights(input_px, subset):
    """Heights in the image and at the network's input (px) of a row's people."""
    lo, hi = SUBSETS[subset]
    cap = input_px / CROP_PADDING
    seen_hi = cap if hi is None else min(hi, cap)
    return (lo, hi), (min(lo, cap), seen_hi)


def keypoint_ap(heights, c, floor, gross, size_term=True):
    """AP of people at `heights` (px, pooled) under the model's noise and gross errors."""
    oks = []
    per_height = max(1, N_PEOPLE // len(heights))
    for n, h in enumerate(heights):
        r = (SIZE_REFERENCE_PX / h) ** SIZE_EXPONENT if size_term else 0.0
        s = math.sqrt(BOX_ASPECT) * h
        area = SEGMENT_SHARE_OF_BOX * BOX_ASPECT * h * h
        for i in range(n * per_height, min((n + 1) * per_height, N_PEOPLE)):
            total = 0.0
            for k, (zx, zy), (u, shift) in zip(COCO_SIGMAS, NORMALS[i], GROSS[i]):
                if u < gross:
                    d2 = (shift * h) ** 2
                else:
                    sd2 = (c * (1 + r) * 2 * k * s) ** 2 + floor ** 2
                    d2 = sd2 * (zx * zx + zy * zy)
                total += math.exp(-d2 / (2 * area * (2 * k) ** 2))
            oks.append(total / len(COCO_SIGMAS))
    thresholds = [0.5 + 0.05 * k for k in range(10)]
    return sum(sum(o >= t for o in oks) / len(oks) for t in thresholds) / len(thresholds)


def solve_c(target, gross):
    """Relative noise c (no floor, no size term) that gives AP `target` with gross share."""
    lo, hi = 0.0, 2.0
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        if keypoint_ap([200.0], mid, 0.0, gross, size_term=False) > target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def mpii_split(pck50, pck10):
    """Gross share g and Gaussian core s (head lengths) from PCKh at 0.5 and 0.1."""
    ratio = pck10 / pck50
    lo, hi = 1e-3, 1.0
    for _ in range(60):
        s = 0.5 * (lo + hi)
        r = (1 - math.exp(-0.01 / (2 * s * s))) / (1 - math.exp(-0.25 / (2 * s * s)))
        if r > ratio:
            lo = s
        else:
            hi = s
    s = 0.5 * (lo + hi)
    gross = 1 - pck50 / (1 - math.exp(-0.25 / (2 * s * s)))
    return max(gross, 0.0), s


def mpii_table():
    rows = [
        "| MPII joint | PCKh@0.5 | PCKh@0.1 | gross share (beyond 0.5 head) | Gaussian core sd per axis (head lengths) | core sd / height (head = 0.10 of height) |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    weighted, count = 0.0, 0
    for name, p50, p10, joints in MPII:
        g, s = mpii_split(p50 / 100, p10 / 100)
        weighted += g * joints
        count += joints
        rows.append(f"| {name} | {p50:.1f} | {p10:.1f} | {g:.3f} | {s:.3f} | {s * HEAD_SHARE_OF_HEIGHT:.4f} |")
    gross = weighted / count
    g, s = mpii_split(MPII_MEAN[0] / 100, MPII_MEAN[1] / 100)
    rows.append(f"| mean | {MPII_MEAN[0]:.1f} | {MPII_MEAN[1]:.1f} | {g:.3f} | {s:.3f} | {s * HEAD_SHARE_OF_HEIGHT:.4f} |")
    return "\n".join(rows), gross


def pose_rows(gross):
    rows = [
        "| source | network, input | subset | person height in the image (px) | height at the input (px) | AP | c, Gaussian only | sd / height, Gaussian only | core c with MPII's tail | core sd / height |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    k_mean = sum(COCO_SIGMAS) / len(COCO_SIGMAS)
    for source, network, input_px, subset, ap in POSE_AP:
        (lo, hi), (seen_lo, seen_hi) = covered_heights(input_px, subset)
        image = f"{lo:.0f}-{hi:.0f}" if hi else f"{lo:.0f} and up"
        seen = f"{seen_lo:.0f}" if seen_hi - seen_lo < 1 else f"{seen_lo:.0f}-{seen_hi:.0f}"
        c0, cg = solve_c(ap, 0.0), solve_c(ap, gross)
        share = lambda c: c * 2 * k_mean * math.sqrt(BOX_ASPECT)
        rows.append(f"| {source} | {network} | {subset} | {image} | {seen} | {ap:.3f} | {c0:.3f} | "
                    f"{share(c0):.4f} | {cg:.3f} | {share(cg):.4f} |")
    return "\n".join(rows)


def model_pckh(c, floor, gross, h=200.0):
    """The model's PCKh@0.5 and @0.1 (mean over its 14 joints) for a person h px tall."""
    head = HEAD_SHARE_OF_HEIGHT * h
    r = (SIZE_REFERENCE_PX / h) ** SIZE_EXPONENT
    s = math.sqrt(BOX_ASPECT) * h
    out = []
    for t in (0.5, 0.1):
        total = 0.0
        for k in COCO_SIGMAS:
            sd2 = (c * (1 + r) * 2 * k * s) ** 2 + floor ** 2
            total += (1 - gross) * (1 - math.exp(-(t * head) ** 2 / (2 * sd2)))
        out.append(100 * total / len(COCO_SIGMAS))
    return out


def coco_bands():
    rows = [
        "| COCO area range (segment area, px^2) | person height (px) | keypoints |",
        "|---|---:|---|",
        f"| small: < {COCO_MIN_SEGMENT_SIDE}^2 | < {COCO_MIN_H:.0f} | none annotated (num_keypoints = 0; the evaluation skips them) |",
        f"| medium: {COCO_MIN_SEGMENT_SIDE}^2-{COCO_LARGE_SEGMENT_SIDE}^2 | {COCO_MIN_H:.0f}-{COCO_LARGE_H:.0f} | AP_M |",
        f"| large: > {COCO_LARGE_SEGMENT_SIDE}^2 | > {COCO_LARGE_H:.0f} | AP_L |",
    ]
    return "\n".join(rows)


def miss(h, h50, slope):
    return 1.0 / (1.0 + (h / h50) ** slope)


def mean_miss(lo, hi, alpha, h50, slope, n=200):
    hs = log_grid(lo, hi, n)
    weights = [h ** (1 - alpha) for h in hs]  # h^-alpha dh = h^(1 - alpha) d(log h)
    return sum(w * miss(h, h50, slope) for w, h in zip(weights, hs)) / sum(weights)


def solve_citypersons(reasonable, small, slope, alpha):
    """Half height and size-independent floor that give both subsets' miss rates."""
    target = (1 - small) / (1 - reasonable)
    lo, hi = 0.05, 400.0
    for _ in range(60):
        mid = math.sqrt(lo * hi)
        ratio = (1 - mean_miss(50, 75, alpha, mid, slope)) / (1 - mean_miss(50, CITYPERSONS_MAX_H, alpha, mid, slope))
        if ratio > target:
            lo = mid
        else:
            hi = mid
    h50 = math.sqrt(lo * hi)
    floor = 1 - (1 - reasonable) / (1 - mean_miss(50, CITYPERSONS_MAX_H, alpha, h50, slope))
    return h50, floor


def miss_fit():
    """The slopes CityPersons allows (a floor between 0 and half its Reasonable miss rate for
    every detector, alpha = 2), the curves of every detector and alpha at those slopes, and the
    default: the middle slope and the median half height there."""
    slopes = [0.5 + 0.05 * i for i in range(71)]
    allowed = [k for k in slopes
               if all(0 <= solve_citypersons(r, s, k, 2.0)[1] <= r / 2 for _, r, s, _ in CITYPERSONS)]
    k_lo, k_hi = min(allowed), max(allowed)
    slope = round(2 * 0.5 * (k_lo + k_hi), 0) / 2  # to the nearest 0.5
    curves = [(solve_citypersons(r, s, k, a)[0], k) for _, r, s, _ in CITYPERSONS for a in HEIGHT_ALPHAS
              for k in allowed]
    h50s = sorted(solve_citypersons(r, s, slope, a)[0] for _, r, s, _ in CITYPERSONS for a in HEIGHT_ALPHAS)
    h50 = round(h50s[len(h50s) // 2])
    return (k_lo, k_hi), curves, h50, slope


def tinyperson_slope():
    (_, a, b, m1), (_, c, d, m2) = TINYPERSON_MR50
    logit = lambda p: math.log(p / (1 - p))
    return (logit(m1) - logit(m2)) / (math.log(math.sqrt(c * d)) - math.log(math.sqrt(max(a, 1) * b)))


def citypersons_table():
    rows = [
        "| detector (CityPersons val) | Reasonable: >= 50 px, visible >= 0.65 | small: 50-75 px, visible >= 0.65 | All: >= 20 px, visible >= 0.2 |",
        "|---|---:|---:|---:|",
    ]
    for name, r, s, a in CITYPERSONS:
        rows.append(f"| {name} R50-FPN | {r:.3f} | {s:.3f} | {a:.3f} |")
    return "\n".join(rows)


def tinyperson_table():
    rows = [
        "| TinyPerson class | sqrt(box area) (px) | height if standing, aspect 0.4 (px) | height at aspect 1 (lying, swimming) (px) | AP50 | MR50 |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    mr = {name: m for name, _, _, m in TINYPERSON_MR50}
    for name, lo, hi, ap50 in TINYPERSON_AP50:
        h = lambda side: side / math.sqrt(BOX_ASPECT)
        note = f"{mr['small']:.3f}" if name == "small" else ""
        rows.append(f"| {name} | {lo}-{hi} | {h(lo):.0f}-{h(hi):.0f} | {lo}-{hi} | {ap50:.3f} | {note} |")
    lo, hi = TINYPERSON_MR50[0][1:3]
    rows.append(f"| tiny (1-3 together) | {lo}-{hi} | {lo / math.sqrt(BOX_ASPECT):.0f}-{hi / math.sqrt(BOX_ASPECT):.0f} | "
                f"{lo}-{hi} | | {TINYPERSON_MR50[0][3]:.3f} |")
    return "\n".join(rows)


def miss_table(curves, h50, slope, old):
    rows = [
        f"| band (px) | issue 12 (half {old[0]:.0f} px, slope {old[1]:.0f}) | refit (half {h50:.0f} px, slope {slope:.1f}) | spread of the fitted curves | bound |",
        "|---|---:|---:|---:|---|",
    ]
    spreads = []
    for label, lo, hi in BANDS:
        values = [mean_miss(lo, hi, 1.0, a, k) for a, k in curves]
        spreads.append((min(values), max(values)))
        bound = ""
        if label == "<32":
            bound = f"TinyPerson MR50 {TINYPERSON_MR50[1][3]:.2f}-{TINYPERSON_MR50[0][3]:.2f}"
        if label == "32-64":
            bound = f"TinyPerson MR50 {TINYPERSON_MR50[1][3]:.2f} (20-32 px sqrt area)"
        rows.append(f"| {label} | {mean_miss(lo, hi, 1.0, *old):.3f} | {mean_miss(lo, hi, 1.0, h50, slope):.3f} | "
                    f"{min(values):.2f}-{max(values):.2f} | {bound} |")
    return "\n".join(rows), spreads


def main():
    doc = pathlib.Path(__file__).resolve().parent.parent / "docs" / "detector-model.md"
    text = doc.read_text()
    mpii, gross = mpii_table()
    outlier = gross - SWAP_PROBABILITY
    (k_lo, k_hi), curves, h50, slope = miss_fit()
    misses, spreads = miss_table(curves, h50, slope, (26.0, 3.0))
    block = "\n\n".join([
        "COCO's size ranges as person heights (segment area 0.53 of a box 0.4 as wide as tall):",
        coco_bands(),
        "Pose accuracy and the people each figure covers. *c, Gaussian only*: the relative noise "
        "(per-axis sd over 2 k s, no pixel floor) that alone gives the AP; *core c with MPII's "
        f"tail*: the same with a gross error on {gross:.3f} of the joints (the MPII table below):",
        pose_rows(gross),
        "The tail of the 2D error: HRNet-W32 on MPII val (256x256), per joint, split into a "
        "Gaussian core and a gross share:",
        mpii,
        f"MPII's gross share over the model's 14 joints (eyes as MPII's head): {gross:.3f}; less "
        f"the left/right swaps ({SWAP_PROBABILITY:.2f} of the joints), {outlier:.3f} of visible "
        f"joints are confident wrong guesses (`visible_outlier_probability` {outlier:.2f}).",
        "Person-detector misses by height: CityPersons (MR^-2):",
        citypersons_table(),
        "TinyPerson, by the square root of the box area (its own size measure) and what that is "
        "in height for two aspect ratios (AP50 is not a miss rate; shown for the sizes only):",
        tinyperson_table(),
        f"The miss curve `1 / (1 + (h / miss_half_height_px)^miss_slope)` fitted to CityPersons' "
        f"two subsets with a shared size-independent floor: slopes {k_lo:.2f}-{k_hi:.2f} keep "
        f"that floor between 0 and half the Reasonable miss rate for all three detectors "
        f"(alpha 2); TinyPerson's two MR50 points alone give slope {tinyperson_slope():.2f}. "
        f"Refit: slope {slope:.1f} (the middle of that range), half height {h50:.0f} px (the "
        f"median over detectors and alpha 1.5-2.5 at that slope). The model's miss rate on "
        f"clean views per calibration band (heights log-uniform in the band), with the spread "
        f"of every detector, alpha and allowed slope (the bands' published miss ranges):",
        misses,
    ])
    text = re.sub(r"<!-- evidence:start -->.*?<!-- evidence:end -->",
                  lambda _: "<!-- evidence:start -->\n" + block + "\n<!-- evidence:end -->",
                  text, flags=re.S)
    doc.write_text(text)
    print(f"wrote {doc}")
    print("band miss ranges (perception::calibration::MISS_*): " +
          ", ".join(f"{label} [{lo:.2f}, {hi:.2f}]" for (label, _, _), (lo, hi) in zip(BANDS, spreads)))


if __name__ == "__main__":
    main()
