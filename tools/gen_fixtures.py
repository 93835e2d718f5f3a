#!/usr/bin/env python3
"""Write the signal-pipeline fixtures that `cargo test` checks the Rust code against.

The independent implementation is scipy/numpy:
  * filter design: scipy.signal.butter(N, fc, fs=200, output="sos");
  * filtering: scipy.signal.sosfilt (causal, from rest) of |x|;
  * spectrogram: scipy.signal.spectrogram with a symmetric 24-point Hamming window, 12-point
    overlap, nfft 200, no detrending, un-scaled (|STFT|^2), bins 0..12 (0..12 Hz) — what MATLAB's
    spectrogram(x, 24, 12, 0:12, 200) computes in EPN's code.

Input: real EMG from the committed excerpt tests/data/myo-readings/user-12345-excerpt.json (MIT),
plus a deterministic smooth quaternion trajectory (the myo-readings data has no IMU) so that all
12 channels are exercised. Windows follow the Rust Featurizer: window k covers filtered points
[40k, 40k + 300); the stream continues with zero frames past the end (EPN's padding to
ceil(N/40) windows).

Run once from the repository root (pip install scipy numpy); the output is committed:
    python3 tools/gen_fixtures.py
"""
import json, os, sys
import numpy as np
import scipy
from scipy import signal

EXCERPT = os.path.join("tests", "data", "myo-readings", "user-12345-excerpt.json")
OUT = os.path.join("tests", "fixtures", "signal.json")
W, STRIDE = 300, 40


def quaternion_track(n):
    """A smooth unit-quaternion path (rotation about a slowly turning axis), float32."""
    t = np.arange(n) / 200.0
    angle = 0.8 * np.sin(2 * np.pi * 0.3 * t)
    axis = np.stack([np.cos(0.5 * t), np.sin(0.5 * t), 0.3 * np.ones(n)], axis=1)
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    q = np.concatenate([np.cos(angle / 2)[:, None], axis * np.sin(angle / 2)[:, None]], axis=1)
    return q.astype(np.float32).astype(np.float64)


def frames_of(sample):
    emg = np.array([sample["emg"][f"ch{c}"] for c in range(1, 9)], dtype=np.float64).T
    emg = emg.astype(np.float32).astype(np.float64)  # the Rust frame holds f32, exact for raw/128
    return np.concatenate([emg, quaternion_track(len(emg))], axis=1)


def power_spectrogram(x):
    win = signal.windows.hamming(24, sym=True)
    _, _, s = signal.spectrogram(x, fs=200.0, window=win, nperseg=24, noverlap=12, nfft=200,
                                 detrend=False, return_onesided=True, scaling="spectrum",
                                 mode="complex")
    s = s * win.sum()  # undo scipy's 'spectrum' scaling: raw STFT
    return (np.abs(s[:13, :]) ** 2)  # (13 bins, 24 frames)


def observation(y, k):
    seg = y[k * STRIDE:k * STRIDE + W, :]
    return np.stack([power_spectrogram(seg[:, c]) for c in range(seg.shape[1])], axis=0)  # (C,13,24)


def main():
    with open(EXCERPT) as f:
        user = json.load(f)
    designs = []
    for order, fc in [(4, 15.0), (2, 5.0), (6, 30.0), (5, 10.0)]:
        sos = signal.butter(order, fc, btype="low", fs=200.0, output="sos")
        designs.append({"order": order, "cutoff_hz": fc, "fs_hz": 200.0, "sos": sos.tolist()})
    sos = signal.butter(4, 15.0, btype="low", fs=200.0, output="sos")
    cases = []
    for split, key, windows in [("trainingSamples", "idx_19", [0, 5, 17, 24]),
                                ("testingSamples", "idx_7", [3, 10])]:
        x = frames_of(user[split][key])
        n_windows = -(-len(x) // STRIDE)
        padded = np.concatenate([x, np.zeros(((n_windows - 1) * STRIDE + W - len(x), x.shape[1]))])
        y = signal.sosfilt(sos, np.abs(padded), axis=0)
        cases.append({
            "split": split, "sample": key, "points": len(x), "windows_total": n_windows,
            "quaternions": x[:, 8:].tolist(),
            "filtered": y.tolist(),
            "observations": {str(k): observation(y, k).tolist() for k in windows},
        })
    fixture = {
        "generator": "tools/gen_fixtures.py",
        "scipy": scipy.__version__, "numpy": np.__version__,
        "quaternion_track": "w=cos(a/2), xyz=axis*sin(a/2), a=0.8 sin(2pi 0.3 t), axis ~ (cos 0.5t, sin 0.5t, 0.3), float32",
        "layout": "observations[k][channel][bin][frame]",
        "designs": designs, "cases": cases,
    }
    with open(OUT, "w") as f:
        json.dump(fixture, f)
    print("wrote", OUT, os.path.getsize(OUT), "bytes")


if __name__ == "__main__":
    sys.exit(main())
