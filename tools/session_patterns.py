#!/usr/bin/env python3
"""Per-session gesture patterns of the shared myo-readings participants (a diagnostic).

For every participant file, split each of trainingSamples / testingSamples back into the
recording sessions it was converted from (../shared/tools/myo_readings_to_epn.py writes each
session as its rest chunks first, then the gesture takes, so a noGesture sample that follows a
gesture sample starts the next session), and print:

  * each session's pattern per gesture: the RMS amplitude of every pod over the takes' labelled
    (groundTruth) part, x100, averaged over the session's takes of that gesture;
  * the whole-pod turn of every later session against session 1, from waveOut (the sync
    gesture) and from waveIn and fist, with the correlation at that turn;
  * for every later session, turned back by its waveOut turn: which gesture of the earlier
    sessions (also turned back) each of its gestures' patterns correlates with best, and its
    best correlation with its own gesture. A gesture whose best match is another gesture is
    flagged: a changed pattern, or takes performed as another gesture.

This is how README -> Recognition / Adaptation found that participant 22222's second
training session has open and pinch the other way round from the test session (its first
session agrees with the test session on pinch), and that 45678 and 64917 turned the armband
between their two training sessions. Correlations of eight mean amplitudes are a coarse
measure: read the flags of participants whose patterns are weak (45678, 64917) with care.

Usage: python3 tools/session_patterns.py [DIR_OR_FILES...]   (default ../shared/data/myo-readings)
Needs numpy.
"""
import glob
import json
import os
import sys

import numpy as np

GESTURES = ["noGesture", "waveIn", "waveOut", "fist", "open", "pinch"]


def sessions(samples):
    keys = sorted(samples, key=lambda k: int(k.split("_")[1]))
    out, cur, prev = [], [], None
    for k in keys:
        s = samples[k]
        if s["gestureName"] == "noGesture" and prev not in (None, "noGesture"):
            out.append(cur)
            cur = []
        cur.append(s)
        prev = s["gestureName"]
    if cur:
        out.append(cur)
    return out


def pattern(takes, gesture):
    rows = []
    for s in takes:
        if s["gestureName"] != gesture:
            continue
        emg = np.array([s["emg"]["ch%d" % i] for i in range(1, 9)], dtype=float)
        gt = np.array(s.get("groundTruth", [1] * emg.shape[1]), dtype=bool)
        if gt.sum() == 0:
            continue
        rows.append(np.sqrt((emg[:, gt] ** 2).mean(axis=1)))
    return np.mean(rows, axis=0) if rows else None


def best_turn(ref, pat):
    corr = [np.corrcoef(ref, np.roll(pat, -k))[0, 1] for k in range(8)]
    k = int(np.argmax(corr))
    return (k + 4) % 8 - 4, corr[k]


def report(path):
    doc = json.load(open(path))
    name = doc["userInfo"]["name"]
    train = sessions(doc["trainingSamples"])
    test = sessions(doc["testingSamples"])
    every = train + test
    labels = ["train %d" % (i + 1) for i in range(len(train))] + ["test"]
    print("== %s: %d training session(s), %d test session(s)" % (name, len(train), len(test)))
    for label, takes in zip(labels, every):
        cells = []
        for g in GESTURES:
            p = pattern(takes, g)
            cells.append("%s [%s]" % (g, " ".join("%3.0f" % v for v in p * 100) if p is not None else "-"))
        print("  %-8s %s" % (label, "  ".join(cells)))
    for g in ("waveOut", "waveIn", "fist"):
        ref = pattern(every[0], g)
        turns = []
        for label, takes in zip(labels[1:], every[1:]):
            p = pattern(takes, g)
            if ref is None or p is None:
                continue
            k, c = best_turn(ref, p)
            turns.append("%s %+d (%.2f)" % (label, k, c))
        print("  turn against train 1 from %-7s: %s" % (g, ", ".join(turns)))
    # Every later session turned back by its waveOut turn, then each gesture's pattern matched
    # against the earlier sessions' (also turned back) patterns of every gesture.
    ref = pattern(every[0], "waveOut")
    aligned = []
    for j, takes in enumerate(every):
        k = 0
        if j > 0 and ref is not None and pattern(takes, "waveOut") is not None:
            k, _ = best_turn(ref, pattern(takes, "waveOut"))
        aligned.append({g: (None if pattern(takes, g) is None else np.roll(pattern(takes, g), -k))
                        for g in GESTURES[1:]})
    for j in range(1, len(every)):
        for g in GESTURES[1:]:
            p = aligned[j][g]
            if p is None:
                continue
            scores = [(np.corrcoef(p, aligned[i][h])[0, 1], i, h)
                      for i in range(j) for h in GESTURES[1:] if aligned[i][h] is not None]
            best = max(scores)
            own = max((sc for sc in scores if sc[2] == g), default=None)
            flag = "" if best[2] == g else "   <- looks like %s" % best[2]
            print("  %-8s %-7s best match: %s %-7s %.2f; own gesture: %s%s"
                  % (labels[j], g, labels[best[1]], best[2], best[0],
                     "-" if own is None else "%s %.2f" % (labels[own[1]], own[0]), flag))


def main():
    args = sys.argv[1:] or ["../shared/data/myo-readings"]
    files = []
    for a in args:
        files += sorted(glob.glob(os.path.join(a, "*.json"))) if os.path.isdir(a) else [a]
    for f in files:
        report(f)


if __name__ == "__main__":
    main()
