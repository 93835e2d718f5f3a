#!/usr/bin/env python3
"""LDA on MAV / ZC / SSC / WL window features, per participant, classification only (a diagnostic).

The data README's reference for ../shared/data/myo-readings is LDA on these four features of the
same 300-point windows (stride 40) with the mode post-processing: 71.9 % classification. This
script redoes it with numpy so that the features can be taken apart (`--features`):

  * window label: the sample's gesture when more than half of the window's points are in its
    groundTruth, noGesture otherwise (noGesture samples: every window noGesture);
  * features per pod: MAV (mean |x|), RMS (root mean square), ZC (zero crossings / 300), SSC (slope sign changes / 300),
    WL (sum |x[t+1] - x[t]| / 300), raw signal (EMG / 128 as stored);
  * LDA with the pooled within-class covariance and class priors from the training windows;
  * sample class = the mode of the non-noGesture window labels, noGesture if none (EPN's rule).

Its full-feature figure (73.6 %) is 1.7 points above the README's 71.9 %: the reference's window
labelling is not stated, so this script's is not claimed to be the same. What it is for is the
comparison between feature sets on the same split (README -> Recognition, "What LDA has").

With `--levels N0`, each test window's pods are first scaled so that the test session's mean
log window energy per pod, over the windows seen so far (the current one included, shrunk
towards no correction by N0 windows' weight), matches the training sessions': the causal
per-pod level correction `cargo run --release --example pod_levels` measures for the network,
given to LDA alike (README -> Recognition, "Per-pod levels").

With `--within-session K`, the on-site flow of `myopilot eval --within-session K`: for each
recording session (from `<folder>.recording-sessions.json` beside the data folder; a file it does
not cover is its own session: the first K trainingSamples of each gesture calibrate, every
testingSample is scored), LDA is fitted on the first K takes of each gesture (and K rest chunks)
and scores the rest of that session: the same takes as the Rust command. It also reports EPN's
recognition: labels post-processed by the mode rule, each window's label at its first point
(`--time-point first`, the Rust default), EPN's validity rule, Dice overlap with groundTruth
>= 0.25, noGesture takes left out; per-participant figures pool the participant's sessions, and
the std is over participants with N - 1, as the Rust table's.

Usage: python3 tools/lda_features.py [--features mav,zc,ssc,wl] [--levels N0] [DIR_OR_FILES...]
       python3 tools/lda_features.py --within-session K [--features ...] [DIR_OR_FILES...]
       (any comma-separated subset of mav, rms, zc, ssc, wl)
Needs numpy.
"""
import argparse
import glob
import json
import os

import numpy as np

GESTURES = ["noGesture", "waveIn", "waveOut", "fist", "open", "pinch"]
WINDOW, STRIDE = 300, 40


def window_features(emg, names):
    rows = []
    for start in range(0, emg.shape[1] - WINDOW + 1, STRIDE):
        x = emg[:, start:start + WINDOW]
        d = np.diff(x, axis=1)
        every = {
            "mav": np.abs(x).mean(axis=1),
            "rms": np.sqrt((x ** 2).mean(axis=1)),
            "zc": ((x[:, :-1] * x[:, 1:]) < 0).sum(axis=1) / WINDOW,
            "ssc": ((d[:, :-1] * d[:, 1:]) < 0).sum(axis=1) / WINDOW,
            "wl": np.abs(d).sum(axis=1) / WINDOW,
        }
        rows.append(np.concatenate([every[n] for n in names]))
    return np.array(rows)


def window_labels(sample, count):
    if sample["gestureName"] == "noGesture" or "groundTruth" not in sample:
        return [0] * count
    gt = np.array(sample["groundTruth"], dtype=float)
    g = GESTURES.index(sample["gestureName"])
    return [g if gt[s:s + WINDOW].mean() > 0.5 else 0 for s in range(0, count * STRIDE, STRIDE)]


def emg_of(sample):
    return np.array([sample["emg"]["ch%d" % i] for i in range(1, 9)], dtype=float)


def log_energy(emg):
    """ln of each pod's energy (sum of squares) per window: windows x 8."""
    starts = range(0, emg.shape[1] - WINDOW + 1, STRIDE)
    rows = [np.log((emg[:, s:s + WINDOW] ** 2).sum(axis=1) + 1e-6) for s in starts]
    return np.array(rows).reshape(-1, emg.shape[0])


def amplitude_gains(emg, reference, running, n0):
    """Per-window, per-pod amplitude gains of the causal level correction (updates `running`)."""
    gains = []
    for row in log_energy(emg):
        running[0] += row
        running[1] += 1
        w = running[1] / (running[1] + n0)
        gains.append(np.exp(0.5 * w * (reference - running[0] / running[1])))
    return np.array(gains)


def score_user(doc, names, levels=None):
    xs, ys = [], []
    for s in doc["trainingSamples"].values():
        f = window_features(emg_of(s), names)
        xs.append(f)
        ys += window_labels(s, len(f))
    if levels is not None:
        train = doc["trainingSamples"].values()
        reference = np.vstack([log_energy(emg_of(s)) for s in train]).mean(axis=0)
        running = [np.zeros(8), 0]
        # Features that scale with the amplitude (ZC and SSC do not).
        scaled = [i for i, n in enumerate(names) if n in ("mav", "rms", "wl")]
    x, y = np.vstack(xs), np.array(ys)
    means = np.array([x[y == k].mean(axis=0) for k in range(6)])
    within = sum((x[y == k] - means[k]).T @ (x[y == k] - means[k]) for k in range(6))
    inv = np.linalg.pinv(within / (len(x) - 6))
    priors = np.log(np.array([np.mean(y == k) for k in range(6)]))
    confusion = np.zeros((6, 6), dtype=int)
    tests = doc["testingSamples"]
    for key in sorted(tests, key=lambda k: int(k.split("_")[1])):
        s = tests[key]
        emg = emg_of(s)
        f = window_features(emg, names)
        if levels is not None and len(f):
            g = amplitude_gains(emg, reference, running, levels)
            for i in scaled:
                f[:, 8 * i:8 * (i + 1)] *= g
        scores = f @ inv @ means.T - 0.5 * np.sum(means @ inv * means, axis=1) + priors
        labels = scores.argmax(axis=1)
        gestures = labels[labels > 0]
        cls = int(np.bincount(gestures, minlength=6).argmax()) if len(gestures) else 0
        confusion[GESTURES.index(s["gestureName"]), cls] += 1
    return np.trace(confusion) / confusion.sum(), confusion


def fit(samples, names):
    """LDA (pooled covariance, priors from the windows) on the windows of `samples`."""
    xs, ys = [], []
    for s in samples:
        f = window_features(emg_of(s), names)
        xs.append(f)
        ys += window_labels(s, len(f))
    x, y = np.vstack(xs), np.array(ys)
    present = [k for k in range(6) if np.any(y == k)]
    means = np.array([x[y == k].mean(axis=0) if k in present else np.zeros(x.shape[1])
                      for k in range(6)])
    within = sum((x[y == k] - means[k]).T @ (x[y == k] - means[k]) for k in present)
    inv = np.linalg.pinv(within / max(len(x) - len(present), 1))
    with np.errstate(divide="ignore"):
        priors = np.log(np.array([np.mean(y == k) for k in range(6)]))
    return means, inv, priors


def predict(model, f):
    means, inv, priors = model
    scores = f @ inv @ means.T - 0.5 * np.sum(means @ inv * means, axis=1) + priors
    return scores.argmax(axis=1)


def is_valid(labels):
    runs = [labels[0]] + [b for a, b in zip(labels, labels[1:]) if a != b] if len(labels) else []
    if len(runs) == 1:
        return True
    if len(runs) == 2:
        return (runs[0] == 0) != (runs[1] == 0)
    if len(runs) == 3:
        return runs[0] == 0 and runs[1] != 0 and runs[2] == 0
    return False


def verdict(sample, labels):
    """(classified, recognised or None for noGesture) of one take, EPN's rules."""
    truth = GESTURES.index(sample["gestureName"])
    gestures = labels[labels > 0]
    cls = int(np.bincount(gestures, minlength=6).argmax()) if len(gestures) else 0
    if truth == 0:
        return cls == truth, None
    post = np.where(labels > 0, cls, 0)
    if cls != truth or not is_valid(list(post)):
        return False, False
    points = len(sample["emg"]["ch1"])
    time_points = np.arange(len(post)) * STRIDE + 1  # each window's first point, 1-based
    # Point k takes the first label whose time point is >= k; points past the last, the last.
    idx = np.minimum(np.searchsorted(time_points, np.arange(1, points + 1)), len(post) - 1)
    eq = post[idx] == truth
    gt = np.array(sample.get("groundTruth", [0] * points), dtype=bool)[:points]
    a, b, ab = gt.sum(), eq.sum(), (gt & eq).sum()
    overlap = 2.0 * ab / (a + b) if a + b else 0.0
    return True, overlap >= 0.25


def key_number(key):
    return int(key.split("_")[1])


def session_plans(doc, index, k):
    """[(session, calibration takes, scored takes)], as myopilot's study::within::plan."""
    name = doc["userInfo"]["name"]
    ordered = [(split, key, doc[split + "Samples"][key]) for split in ("training", "testing")
               for key in sorted(doc.get(split + "Samples", {}), key=key_number)]
    if index is not None and name in index:
        sessions = {}
        for split, key, s in ordered:
            sessions.setdefault(index[name][split][key], []).append(s)
        groups = [(str(n), sessions[n]) for n in sorted(sessions)]
        plans = []
        for n, takes in groups:
            seen, cal, rest = {}, [], []
            for s in takes:
                g = s["gestureName"]
                seen[g] = seen.get(g, 0) + 1
                (cal if seen[g] <= k else rest).append(s)
            plans.append((n, cal, rest))
    else:
        seen, cal = {}, []
        for split, key, s in ordered:
            if split == "training":
                g = s["gestureName"]
                seen[g] = seen.get(g, 0) + 1
                if seen[g] <= k:
                    cal.append(s)
        plans = [("file", cal, [s for split, _, s in ordered if split == "testing"])]
    return [p for p in plans if p[2]]


def new_session_plans(doc, k):
    """[("new", first K testing takes of each gesture, the rest)]: the takes myopilot's
    `eval --recalibrate K` adapts on and scores (the cross-session split's new session)."""
    seen, cal, rest = {}, [], []
    for key in sorted(doc.get("testingSamples", {}), key=key_number):
        s = doc["testingSamples"][key]
        g = s["gestureName"]
        seen[g] = seen.get(g, 0) + 1
        (cal if seen[g] <= k else rest).append(s)
    return [("new", cal, rest)] if rest else []


def within_session(files, names, k, new_session=False):
    cls_all, rec_all = [], []
    for f in files:
        doc = json.load(open(f))
        folder = os.path.dirname(os.path.abspath(f))
        index_path = folder + ".recording-sessions.json"
        index = json.load(open(index_path)) if os.path.isfile(index_path) else None
        classified, recognised, count = [], [], 0
        plans = new_session_plans(doc, k) if new_session else session_plans(doc, index, k)
        for _, cal, scored in plans:
            model = fit(cal, names)
            for s in scored:
                feats = window_features(emg_of(s), names)
                c, r = verdict(s, predict(model, feats)) if len(feats) else (False, False)
                classified.append(c)
                if r is not None:
                    recognised.append(r)
                count += 1
        cls_all.append(np.mean(classified))
        rec_all.append(np.mean(recognised) if recognised else 0.0)
        print("%-8s %4d %6.1f %6.1f" % (doc["userInfo"]["name"], count, 100 * cls_all[-1],
                                         100 * rec_all[-1]))
    sd = (lambda v: np.std(v, ddof=1)) if len(files) > 1 else (lambda v: 0.0)
    print("%s K = %d, LDA on %s: classification %.1f ± %.1f %%, recognition "
          "%.1f ± %.1f %% over %d participants"
          % ("new session (cross-session split)" if new_session else "within-session", k,
             "+".join(names), 100 * np.mean(cls_all), 100 * sd(cls_all),
             100 * np.mean(rec_all), 100 * sd(rec_all), len(files)))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--features", default="mav,zc,ssc,wl")
    ap.add_argument("--levels", type=float, default=None, metavar="N0")
    ap.add_argument("--within-session", type=int, default=None, metavar="K")
    ap.add_argument("--new-session", type=int, default=None, metavar="K",
                    help="LDA on the first K testing takes of each gesture, scored on the rest "
                         "(the takes of eval --recalibrate K)")
    ap.add_argument("paths", nargs="*", default=["../shared/data/myo-readings"])
    args = ap.parse_args()
    names = args.features.split(",")
    files = []
    for p in args.paths:
        files += sorted(glob.glob(os.path.join(p, "*.json"))) if os.path.isdir(p) else [p]
    if args.within_session is not None:
        within_session(files, names, args.within_session)
        return
    if args.new_session is not None:
        within_session(files, names, args.new_session, new_session=True)
        return
    accs = []
    for f in files:
        doc = json.load(open(f))
        acc, _ = score_user(doc, names, args.levels)
        accs.append(acc)
        print("%-8s %5.1f" % (doc["userInfo"]["name"], 100 * acc))
    print("features %s%s: classification %.1f ± %.1f %% over %d participants"
          % ("+".join(names), "" if args.levels is None else ", levels N0 = %g" % args.levels,
             100 * np.mean(accs), 100 * np.std(accs), len(accs)))


if __name__ == "__main__":
    main()
