#!/usr/bin/env python3
"""Compare our KLT tracker with OpenCV's on the same frames and the same initial points.

Usage: scripts/compare_opencv.sh [--reps N] [--markdown] [--photo PATH] [--keep]

What it does:
  1. Creates a virtual environment under target/opencv-venv (first run only) with
     opencv-python-headless, numpy and matplotlib (matplotlib only for the real photograph it ships,
     Grace Hopper's portrait, used when --photo is not given), and re-runs itself there.
  2. Builds our side, `cargo build --release -p articulate-track --example compare`.
  3. Makes two 640x480, 60-frame grey sequences with known motion under target/compare/:
     - "sim-scissors": the simulator's scissors push (seed 0), truth from its ground truth (links'
       poses, occlusion by the manipulator and the other blade; a corner on a link's outline or
       drop shadow moves with that link: `compare truth --object`, examples/compare.rs);
     - "photo-affine": a real photograph warped with a known affine motion (turning 0.15 deg, growing
       0.1 % and moving (0.6, -0.4) px per frame), grey-level noise sigma 1.5.
  4. Detects the initial points with OpenCV (goodFeaturesToTrack: 500 corners, quality 0.01, min
     distance 7, block 3) and gives the same points to both trackers.
  5. Tracks them frame to frame with both, alternately, --reps times (OpenCV: calcOpticalFlowPyrLK,
     window 21, maxLevel 3, 30 iterations, eps 0.01, minEigThreshold 1e-4, one thread via
     cv2.setNumThreads(1); ours: the default TrackerParams on one rayon thread and on rayon's
     default pool, and on one thread the work OpenCV does, without the forward-backward check and
     the rigid refinement), and times detection the same way.
  6. Prints the time ratios, the accuracy of both against the truth and the machine.

Timing: frames are decoded before timing. Times are CPU time of the calling thread (so other
processes on the machine do not inflate them), except ours with several threads (wall time). A
frame's time is, for us, `Tracker::step` (pyramid of the new frame included); for OpenCV, calcOpticalFlowPyrLK on the two images ("plain", it builds both
pyramids each call) and, as an estimate of what keeping the previous frame's pyramid would give (as
we do; OpenCV's Python binding takes no pyramids), that time less one buildOpticalFlowPyramid with
derivatives. Figures are medians over frames and repetitions; tracking ratios are ours / the faster
OpenCV figure.

Accuracy (per sequence; a point counts only if its truth is seen in frame 0):
  - one step: every point seen in frame k-1 is placed at its true position there and tracked to
    frame k, for every k; endpoint error median and p95 of those reported tracked and seen in k;
  - 60 frames: endpoint error median and p95 in the last frame of the points reported tracked there
    (tracked through the whole sequence) and seen there;
  - kept: fraction of the points seen in the last frame that are still tracked there, and
    "kept within 5 px": those also within 5 px of their truth there (a tracker that never drops
    a point keeps everything, right or wrong);
  - gross: points reported tracked in some frame while more than 5 px from their truth;
  - hidden: points reported tracked in some frame where their truth is not seen (left the view or
    covered).
"""

import argparse
import json
import os
import platform
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
VENV = os.path.join(ROOT, "target", "opencv-venv")
WORK = os.path.join(ROOT, "target", "compare")
REQUIREMENTS = ["opencv-python-headless>=4.8,<5", "numpy", "matplotlib"]

W, H, FRAMES = 640, 480, 60
WINDOW, MAX_LEVEL, ITERATIONS, EPS = 21, 3, 30, 0.01
MAX_CORNERS, QUALITY, MIN_DISTANCE, BLOCK = 500, 0.01, 7, 3
GROSS_PX = 5.0
# Photo sequence: turn per frame (degrees), growth per frame, shift per frame (px), initial scale
# (the photograph, 512x600 turned to 600x512, must cover every frame), noise sigma (grey levels).
PHOTO_TURN_DEG, PHOTO_GROWTH, PHOTO_SHIFT, PHOTO_SCALE, PHOTO_NOISE = 0.15, 0.001, (0.6, -0.4), 1.35, 1.5


def in_venv():
    return os.path.realpath(sys.prefix) == os.path.realpath(VENV)


def ensure_venv():
    """Create the venv on first use and re-run this script with its interpreter."""
    if in_venv():
        return
    py = os.path.join(VENV, "bin", "python")
    marker = os.path.join(VENV, ".compare-requirements")
    want = "\n".join(REQUIREMENTS)
    have = open(marker).read() if os.path.exists(marker) else None
    if not os.path.exists(py) or have != want:
        print(f"setting up {VENV} ({', '.join(REQUIREMENTS)})", flush=True)
        subprocess.run([sys.executable, "-m", "venv", VENV], check=True)
        subprocess.run([py, "-m", "pip", "install", "-q", *REQUIREMENTS], check=True)
        with open(marker, "w") as f:
            f.write(want)
    os.execv(py, [py, os.path.abspath(__file__), *sys.argv[1:]])


def machine():
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} logical cores, {platform.system()} {platform.release()}"


def run(cmd, **kw):
    r = subprocess.run(cmd, capture_output=True, text=True, **kw)
    if r.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{r.stdout}\n{r.stderr}")
    return r.stdout


def build():
    run(["cargo", "build", "--release", "-q", "-p", "articulate-track", "--example", "compare"], cwd=ROOT)
    exe = os.path.join(ROOT, "target", "release", "examples", "compare")
    if not os.path.exists(exe):
        sys.exit(f"{exe} not built")
    return exe


def write_gray(frames, out):
    import cv2

    os.makedirs(out, exist_ok=True)
    for k, g in enumerate(frames):
        cv2.imwrite(os.path.join(out, f"frame_{k:04d}.png"), g)


def sim_sequence(exe, name, seed):
    import cv2

    d = os.path.join(WORK, f"sim-{name}")
    rgb = os.path.join(d, "rgb")
    if not os.path.exists(os.path.join(rgb, "truth.json")):
        run([exe, "sim", "--object", name, "--seed", str(seed), "--out", rgb])
    files = sorted(f for f in os.listdir(rgb) if f.endswith(".png"))
    # One grey conversion (OpenCV's BT.601 weights, rounded to 8 bits) for both trackers.
    gray = [cv2.cvtColor(cv2.imread(os.path.join(rgb, f)), cv2.COLOR_BGR2GRAY) for f in files]
    write_gray(gray, os.path.join(d, "gray"))
    return d, gray


def photo_path(arg):
    if arg:
        return arg
    import matplotlib

    p = os.path.join(matplotlib.get_data_path(), "sample_data", "grace_hopper.jpg")
    if not os.path.exists(p):
        sys.exit("no photograph: pass --photo PATH")
    return p


def photo_motion(k):
    """2x3 affine map from photograph to frame k."""
    import numpy as np

    th = np.deg2rad(PHOTO_TURN_DEG * k)
    s = PHOTO_SCALE * (1.0 + PHOTO_GROWTH * k)
    c, sn = np.cos(th), np.sin(th)
    a = s * np.array([[c, -sn], [sn, c]])
    return a


def photo_sequence(path):
    import cv2
    import numpy as np

    d = os.path.join(WORK, "photo-affine")
    img = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
    if img is None:
        sys.exit(f"cannot read {path}")
    if img.shape[0] > img.shape[1]:
        img = cv2.rotate(img, cv2.ROTATE_90_CLOCKWISE)
    ph, pw = img.shape
    cp = np.array([(pw - 1) / 2.0, (ph - 1) / 2.0])
    cf = np.array([(W - 1) / 2.0, (H - 1) / 2.0])
    src = img.astype(np.float32)
    rng = np.random.default_rng(0)
    maps, frames = [], []
    for k in range(FRAMES):
        a = photo_motion(k)
        t = cf + np.array(PHOTO_SHIFT) * k - a @ cp
        m = np.hstack([a, t[:, None]])
        maps.append(m)
        # Every frame pixel must come from inside the photograph.
        inv = cv2.invertAffineTransform(m)
        for x, y in [(0, 0), (W - 1, 0), (0, H - 1), (W - 1, H - 1)]:
            u = inv @ np.array([x, y, 1.0])
            if not (0 <= u[0] <= pw - 1 and 0 <= u[1] <= ph - 1):
                sys.exit(f"photograph {pw}x{ph} does not cover frame {k}")
        f = cv2.warpAffine(src, m, (W, H), flags=cv2.INTER_CUBIC, borderMode=cv2.BORDER_REFLECT101)
        f = f + rng.normal(0.0, PHOTO_NOISE, f.shape)
        frames.append(np.clip(np.rint(f), 0, 255).astype(np.uint8))
    write_gray(frames, os.path.join(d, "gray"))
    return d, frames, maps


def photo_truth(points, maps):
    import cv2
    import numpy as np

    inv0 = cv2.invertAffineTransform(maps[0])
    out = []
    for p in points:
        u = inv0 @ np.array([p[0], p[1], 1.0])
        row = []
        for m in maps:
            q = m @ np.array([u[0], u[1], 1.0])
            seen = 0 <= q[0] <= W - 1 and 0 <= q[1] <= H - 1
            row.append([float(q[0]), float(q[1]), 1.0 if seen else 0.0])
        out.append(row)
    return out


def cv_detect(g):
    import cv2

    c = cv2.goodFeaturesToTrack(g, MAX_CORNERS, QUALITY, MIN_DISTANCE, blockSize=BLOCK)
    return c.reshape(-1, 2).astype("float32")


def lk_args():
    import cv2

    return dict(
        winSize=(WINDOW, WINDOW),
        maxLevel=MAX_LEVEL,
        criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, ITERATIONS, EPS),
    )


def cv_track(frames, points):
    """Track frame to frame; a lost point stays lost. Returns per-frame [x, y, status] and times."""
    import cv2
    import numpy as np

    n = len(points)
    state = np.zeros((n, 3), np.float32)
    state[:, :2] = points
    alive = np.arange(n)
    cur = points.reshape(-1, 1, 2).astype(np.float32)
    record, times = [state.copy()], []
    args = lk_args()
    for k in range(1, len(frames)):
        t0 = time.thread_time()
        new, st, _ = cv2.calcOpticalFlowPyrLK(frames[k - 1], frames[k], cur, None, **args)
        times.append(time.thread_time() - t0)
        st = st.reshape(-1).astype(bool)
        lost = alive[~st]
        state[lost, 2] = 1.0
        alive = alive[st]
        cur = new[st].reshape(-1, 1, 2)
        state[alive, :2] = cur.reshape(-1, 2)
        record.append(state.copy())
    return record, times


def cv_pyramid_times(frames):
    """Times of buildOpticalFlowPyramid (with derivatives) of each frame: what a caller keeping the
    previous frame's pyramid would save per calcOpticalFlowPyrLK call (OpenCV's Python binding
    takes no pyramids, so that variant is estimated as plain less this)."""
    import cv2

    times = []
    for f in frames[1:]:
        t0 = time.thread_time()
        cv2.buildOpticalFlowPyramid(f, (WINDOW, WINDOW), MAX_LEVEL, withDerivatives=True)
        times.append(time.thread_time() - t0)
    return times


def cv_pairs(frames, truth):
    import cv2
    import numpy as np

    tr = np.array(truth, dtype=float)  # point, frame, 3
    args = lk_args()
    out = []
    for k in range(1, len(frames)):
        row = np.full((len(truth), 3), [np.nan, np.nan, 5.0], np.float32)
        prev = tr[:, k - 1]
        idx = np.where((prev[:, 2] > 0.5) & (prev[:, 0] >= 0) & (prev[:, 1] >= 0)
                       & (prev[:, 0] <= W - 1) & (prev[:, 1] <= H - 1))[0]
        if len(idx):
            p = prev[idx, :2].astype(np.float32).reshape(-1, 1, 2)
            new, st, _ = cv2.calcOpticalFlowPyrLK(frames[k - 1], frames[k], p, None, **args)
            row[idx, :2] = new.reshape(-1, 2)
            row[idx, 2] = np.where(st.reshape(-1) == 1, 0.0, 1.0)
        out.append(row)
    return out


def accuracy(truth, record, pairs):
    import numpy as np

    tr = np.array(truth, dtype=float)  # point, frame, [x, y, seen]
    rec = np.array(record, dtype=float)  # frame, point, [x, y, status]
    valid = tr[:, 0, 2] > 0.5
    last = len(rec) - 1
    seen_last = valid & (tr[:, last, 2] > 0.5)
    # Seen in every frame: a tracker without re-identification can keep these to the end.
    always = valid & np.all(tr[:, :, 2] > 0.5, axis=1)
    ok_last = rec[last, :, 2] == 0
    err_last = np.hypot(rec[last, :, 0] - tr[:, last, 0], rec[last, :, 1] - tr[:, last, 1])
    e60 = err_last[seen_last & ok_last]
    gross = hidden = 0
    for i in np.where(valid)[0]:
        ok = rec[1:, i, 2] == 0
        e = np.hypot(rec[1:, i, 0] - tr[i, 1:, 0], rec[1:, i, 1] - tr[i, 1:, 1])
        gross += bool(np.any(ok & (e > GROSS_PX)))
        hidden += bool(np.any(ok & (tr[i, 1:, 2] < 0.5)))
    one = []
    for k, row in enumerate(pairs, start=1):
        row = np.array(row, dtype=float)
        m = valid & (row[:, 2] == 0) & (tr[:, k, 2] > 0.5)
        one.extend(np.hypot(row[m, 0] - tr[m, k, 0], row[m, 1] - tr[m, k, 1]).tolist())
    q = lambda v, f: float(np.quantile(v, f)) if len(v) else float("nan")
    return {
        "points": int(valid.sum()),
        "one_med": q(one, 0.5),
        "one_p95": q(one, 0.95),
        "e60_med": q(e60, 0.5),
        "e60_p95": q(e60, 0.95),
        "kept": float(ok_last[seen_last].mean()) if seen_last.any() else float("nan"),
        "kept_good": float((ok_last & (err_last <= GROSS_PX))[seen_last].mean()) if seen_last.any() else float("nan"),
        "seen_last": int(seen_last.sum()),
        "always": int(always.sum()),
        "kept_always": float(ok_last[always].mean()) if always.any() else float("nan"),
        "kept_always_1px": float((ok_last & (err_last <= 1.0))[always].mean()) if always.any() else float("nan"),
        "kept_always_5px": float((ok_last & (err_last <= GROSS_PX))[always].mean()) if always.any() else float("nan"),
        "gross": int(gross),
        "hidden": int(hidden),
    }


def median(v):
    v = sorted(v)
    n = len(v)
    return float("nan") if n == 0 else (v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2]))


def table(md, header, rows):
    """Print rows (lists of strings) as Markdown or as aligned text."""
    if md:
        print("| " + " | ".join(header) + " |")
        print("|" + "|".join("---" if i == 0 else "---:" for i in range(len(header))) + "|")
        for r in rows:
            print("| " + " | ".join(r) + " |")
        return
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    for r in [header, *rows]:
        print("  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths))))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reps", type=int, default=5, help="timed repetitions of each tracker (default 5)")
    ap.add_argument("--detect-reps", type=int, default=20, help="timed detections per repetition")
    ap.add_argument("--photo", help="photograph for the affine sequence (default: matplotlib's)")
    ap.add_argument("--markdown", action="store_true", help="print the tables as Markdown")
    ap.add_argument("--exe", help="our side's binary (default: build examples/compare of this checkout)")
    args = ap.parse_args()
    ensure_venv()
    import cv2
    import numpy as np

    cv2.setNumThreads(1)
    os.makedirs(WORK, exist_ok=True)
    print(f"machine: {machine()}")
    print(f"OpenCV {cv2.__version__} (threads {cv2.getNumThreads()}), numpy {np.__version__}", flush=True)
    exe = args.exe or build()

    seqs = []
    d, g = sim_sequence(exe, "scissors", 0)
    seqs.append(("sim-scissors", d, g, None))
    d, g, maps = photo_sequence(photo_path(args.photo))
    seqs.append(("photo-affine", d, g, maps))

    keys = ["ours1", "ours_cvwork", "ours_monitor", "ours_nopredict", "oursN", "cv_plain", "cv_pyr", "det_ours", "det_cv"]
    ms, acc, ratios = {}, {}, {}
    threads_n = None
    for name, d, frames, maps in seqs:
        gray = os.path.join(d, "gray")
        pts = cv_detect(frames[0])
        pfile = os.path.join(d, "points.json")
        with open(pfile, "w") as f:
            json.dump(pts.tolist(), f)
        tfile = os.path.join(d, "truth-points.json")
        if maps is None:
            # --object: the simulator's drop shadows of that object (see `compare truth`).
            run([exe, "truth", "--truth", os.path.join(d, "rgb", "truth.json"), "--points", pfile, "--out", tfile,
                 "--object", name.removeprefix("sim-")])
            with open(tfile) as f:
                truth = json.load(f)
        else:
            truth = photo_truth(pts, maps)
            with open(tfile, "w") as f:
                json.dump(truth, f)
        print(f"{name}: {len(frames)} frames, {len(pts)} points; timing x{args.reps} ...", flush=True)
        timing = {k: [] for k in keys}
        ours_rec = cv_rec = mon_rec = None

        def ours(config, threads):
            out = os.path.join(d, f"ours-{config}-{threads}.json")
            run([exe, "track", "--frames", gray, "--points", pfile, "--out", out,
                 "--threads", str(threads), "--config", config])
            with open(out) as f:
                return json.load(f)

        # Alternately, so that a change of the machine's load touches both sides alike; each
        # repetition's medians are kept too, for its own ratios.
        per_rep = {k: [] for k in keys}
        for rep in range(args.reps):
            seen = {k: len(v) for k, v in timing.items()}
            o = ours("default", 1)
            timing["ours1"] += o["step_cpu_s"][0]
            ours_rec = o["frames"]
            rec, t = cv_track(frames, pts)
            timing["cv_plain"] += t
            cv_rec = rec
            timing["cv_pyr"] += cv_pyramid_times(frames)
            timing["ours_cvwork"] += ours("opencv", 1)["step_cpu_s"][0]
            mon = ours("nomonitor", 1)
            timing["ours_monitor"] += mon["step_cpu_s"][0]
            timing["ours_nopredict"] += ours("nopredict", 1)["step_cpu_s"][0]
            mon_rec = mon["frames"]
            on = ours("default", 0)
            timing["oursN"] += on["step_s"][0]
            threads_n = on["threads"]
            if on["frames"] != o["frames"]:
                print(f"  warning: our output differs between 1 and {threads_n} threads")
            det = os.path.join(d, "detect.json")
            run([exe, "detect", "--frames", gray, "--out", det, "--reps", str(args.detect_reps)])
            with open(det) as f:
                timing["det_ours"] += json.load(f)["detect_cpu_s"]
            for _ in range(args.detect_reps):
                t0 = time.thread_time()
                cv_detect(frames[0])
                timing["det_cv"].append(time.thread_time() - t0)
            for k, v in timing.items():
                per_rep[k].append(median(v[seen[k]:]))
        ms[name] = {k: 1e3 * median(v) for k, v in timing.items()}
        # Ratios to the faster OpenCV figure, per repetition (both sides measured within seconds
        # of each other), then their median: steadier than the ratio of overall medians when the
        # machine's load changes during the run.
        cv_best = [min(a, a - b) for a, b in zip(per_rep["cv_plain"], per_rep["cv_pyr"])]
        ratios[name] = {k: median([x / c for x, c in zip(v, cv_best)]) for k, v in per_rep.items()
                        if k.startswith("ours")}
        ratios[name]["det_ours"] = median([a / b for a, b in zip(per_rep["det_ours"], per_rep["det_cv"])])
        ms[name]["cv_reuse"] = ms[name]["cv_plain"] - ms[name]["cv_pyr"]
        pout = os.path.join(d, "ours-pairs.json")
        run([exe, "pairs", "--frames", gray, "--truth", tfile, "--out", pout])
        with open(pout) as f:
            ours_pairs = json.load(f)["frames"]
        cv_p = cv_pairs(frames, truth)
        acc[name] = {
            "OpenCV": accuracy(truth, cv_rec, cv_p),
            "ours": accuracy(truth, ours_rec, ours_pairs),
            # The one-step pairs start afresh each frame, where monitoring never applies.
            "ours, no monitoring": accuracy(truth, mon_rec, ours_pairs),
        }

    md = args.markdown
    names = [n for n, *_ in seqs]
    print(f"\nmachine: {machine()}; OpenCV {cv2.__version__}, cv2.setNumThreads(1)\n")
    print("Time per frame, ms (median over frames and repetitions; CPU time of the thread, except "
          "the several-thread row: wall time). Ratios: ours / the faster OpenCV tracking figure (for "
          "detection, OpenCV's detection), taken in each repetition, median over repetitions.\n")
    lines = [
        ("OpenCV calcOpticalFlowPyrLK", "cv_plain", None),
        ("OpenCV, previous pyramid kept (estimate)", "cv_reuse", None),
        ("ours, default (FB check, rigid refinement), 1 thread", "ours1", "track"),
        ("ours, OpenCV's work (no FB check, no rigid refinement), 1 thread", "ours_cvwork", "track"),
        ("ours, default without appearance monitoring, 1 thread", "ours_monitor", "track"),
        ("ours, default without motion prediction, 1 thread", "ours_nopredict", "track"),
        (f"ours, default, {threads_n} threads (rayon)", "oursN", "track"),
        ("detection: OpenCV goodFeaturesToTrack", "det_cv", None),
        ("detection: ours detect_features, 1 thread", "det_ours", "detect"),
    ]
    rows = []
    for label, key, kind in lines:
        row = [label]
        for n in names:
            m = ms[n]
            v = m[key]
            if kind in ("track", "detect"):
                row.append(f"{v:.2f} ({ratios[n][key]:.2f}x)")
            else:
                row.append(f"{v:.2f}")
        rows.append(row)
    table(md, ["", *names], rows)
    print("\nAccuracy against the truth (a point counts when its truth is seen in frame 0):\n")
    hdr = ["sequence", "tracker", "1-step median", "1-step p95", "60-frame median", "60-frame p95",
           "kept", "kept within 5 px", "gross (> 5 px)", "tracked while hidden"]
    rows = []
    for name in acc:
        for who in ["OpenCV", "ours", "ours, no monitoring"]:
            a = acc[name][who]
            rows.append([name, who, f"{a['one_med']:.3f} px", f"{a['one_p95']:.3f} px",
                         f"{a['e60_med']:.3f} px", f"{a['e60_p95']:.3f} px",
                         f"{100 * a['kept']:.1f} %", f"{100 * a['kept_good']:.1f} %",
                         str(a["gross"]), str(a["hidden"])])
    table(md, hdr, rows)
    print(f"\n(kept: of the {', '.join(str(acc[n]['ours']['seen_last']) for n in names)} points seen in the last "
          "frame, those still tracked there; within 5 px: and no more than 5 px from their truth there)")
    print("\nPoints seen in every frame (nothing ever covered them), in the last frame:\n")
    hdr = ["sequence", "tracker", "points", "kept", "kept within 1 px", "kept within 5 px"]
    rows = []
    for name in acc:
        for who in ["OpenCV", "ours", "ours, no monitoring"]:
            a = acc[name][who]
            rows.append([name, who, str(a["always"]), f"{100 * a['kept_always']:.1f} %",
                         f"{100 * a['kept_always_1px']:.1f} %", f"{100 * a['kept_always_5px']:.1f} %"])
    table(md, hdr, rows)
    with open(os.path.join(WORK, "summary.json"), "w") as f:
        json.dump({"machine": machine(), "opencv": cv2.__version__, "ms": ms, "ratios": ratios,
                   "accuracy": acc}, f, indent=1)


if __name__ == "__main__":
    main()
