#!/usr/bin/env python3
"""Cut the small real excerpt the tests use from ../shared/data/myo-readings (MIT licence).

Writes tests/data/myo-readings/user-12345-excerpt.json: the first training and the first testing
sample of each of the six gestures of participant 12345, keys and values unchanged. Run once from
the repository root; the output is committed so `cargo test` works without ../shared.
"""
import json, os, sys

SRC = os.path.join("..", "shared", "data", "myo-readings", "user-12345.json")
OUT = os.path.join("tests", "data", "myo-readings", "user-12345-excerpt.json")

def main():
    with open(SRC) as f:
        d = json.load(f)
    out = {"generalInfo": dict(d["generalInfo"], excerpt="first sample of each gesture per split, by tools/make_excerpt.py"),
           "userInfo": d["userInfo"]}
    for split in ("trainingSamples", "testingSamples"):
        seen, part = set(), {}
        for key, s in d[split].items():
            if s["gestureName"] not in seen:
                seen.add(s["gestureName"])
                part[key] = s
        out[split] = part
    with open(OUT, "w") as f:
        json.dump(out, f, separators=(",", ":"))
    print("wrote", OUT, os.path.getsize(OUT), "bytes")

if __name__ == "__main__":
    sys.exit(main())
