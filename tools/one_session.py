#!/usr/bin/env python3
"""Writes participants' files cut down to one recording session, for short within-session runs.

`myopilot eval --within-session K` trains and scores a model per recording session; a DQN run
over all of a participant's sessions takes tens of minutes on one core, so the DQN's choices
(docs/results.md -> "The paper's DQN, within-session") are screened on one session of each of a
few participants. This writes, for each named participant, `OUT/readings/user-ID.json` holding
only the samples of session SESSION (the other split emptied when the session lies in one
split), and `OUT/readings.recording-sessions.json`, the index `eval` reads beside the folder.
Standard library only; the data's licence (../shared/data/myo-readings/LICENSE) applies to the
copies, which stay outside the repository.

    python3 tools/one_session.py --out /tmp/s3 --session 3 10000 10101 21547 22222
    target/debug/myopilot eval --train-each /tmp/s3/readings/*.json --within-session 4 --preset dqn
"""

import argparse
import json
import os
import sys


def load_json(path):
    """The JSON value in `path`, or None after printing a one-line error naming it."""
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError) as e:
        print(f"error: {path}: {e}", file=sys.stderr)
        return None


def main() -> int:
    here = os.path.dirname(os.path.abspath(__file__))
    default_data = os.path.join(here, "..", "..", "shared", "data", "myo-readings")
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("participants", nargs="+", help="participant ids, e.g. 10000")
    p.add_argument("--data", default=default_data, help="folder of user-ID.json files")
    p.add_argument("--session", type=int, default=3, help="recording session to keep (1-based)")
    p.add_argument("--out", required=True, help="folder to write (created)")
    a = p.parse_args()

    index_path = os.path.normpath(a.data) + ".recording-sessions.json"
    index = load_json(index_path)
    if index is None:
        return 1
    os.makedirs(os.path.join(a.out, "readings"), exist_ok=True)
    out_index = {}
    for uid in a.participants:
        src = os.path.join(a.data, f"user-{uid}.json")
        if uid not in index:
            print(f"error: {index_path} has no participant {uid}", file=sys.stderr)
            return 1
        user = load_json(src)
        if user is None:
            return 1
        kept_index = {}
        for split, key in (("training", "trainingSamples"), ("testing", "testingSamples")):
            sessions = index[uid].get(split, {})
            keep = {k for k, s in sessions.items() if s == a.session}
            user[key] = {k: v for k, v in user.get(key, {}).items() if k in keep}
            kept_index[split] = {k: a.session for k in sorted(keep)}
        kept = len(user["trainingSamples"]) + len(user["testingSamples"])
        if kept == 0:
            print(f"error: participant {uid} has no session {a.session}", file=sys.stderr)
            return 1
        dst = os.path.join(a.out, "readings", f"user-{uid}.json")
        tmp = dst + ".part"
        with open(tmp, "w") as f:
            json.dump(user, f)
        os.replace(tmp, dst)
        out_index[uid] = kept_index
        print(f"{dst}: {kept} samples of session {a.session}")
    dst = os.path.join(a.out, "readings.recording-sessions.json")
    with open(dst + ".part", "w") as f:
        json.dump(out_index, f)
    os.replace(dst + ".part", dst)
    return 0


if __name__ == "__main__":
    sys.exit(main())
