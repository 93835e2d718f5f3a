#!/usr/bin/env python3
"""Generate tests/fixtures/ur5.json with roboticstoolbox-python (the independent implementation).

    pip install roboticstoolbox-python==1.5.0
    python3 tools/gen_ur5_fixtures.py

The robot is built from RevoluteDH links with Universal Robots' published DH table (d1 =
0.089159): roboticstoolbox's own models.DH.UR5 uses d1 = 0.089459, 0.3 mm off UR's table, so the
fixture also records that model's flange height at q = 0 to document the difference. For each
joint vector: fkine(q).A (4x4) and jacob0(q) (6x6, rows vx vy vz wx wy wz). Run once; the JSON
is committed and `cargo test --test ur5_fixtures` needs no Python.
"""
import json
import numpy as np
import roboticstoolbox as rtb
from roboticstoolbox import DHRobot, RevoluteDH

a = [0, -0.42500, -0.39225, 0, 0, 0]
d = [0.089159, 0, 0, 0.10915, 0.09465, 0.0823]
alpha = [np.pi / 2, 0, 0, np.pi / 2, -np.pi / 2, 0]
robot = DHRobot([RevoluteDH(d=d[i], a=a[i], alpha=alpha[i]) for i in range(6)], name="UR5 (UR table)")

rng = np.random.default_rng(20261213)
qs = [np.zeros(6), np.radians([180, 0, 0, 0, 90, 0]), np.array([0.0, -1.2, 1.5, -1.87, -1.57, 0.0])]
qs += [rng.uniform(-np.pi, np.pi, 6) for _ in range(20)]
cases = []
for q in qs:
    cases.append({
        "q": [float(v) for v in q],
        "T": robot.fkine(q).A.tolist(),
        "J": robot.jacob0(q).tolist(),
    })
rtb_model = rtb.models.DH.UR5()
out = {
    "generator": "tools/gen_ur5_fixtures.py",
    "tool": "roboticstoolbox-python " + rtb.__version__,
    "rtb_model_d1": float(rtb_model.links[0].d),
    "rtb_model_flange_z_at_zero": float(rtb_model.fkine(np.zeros(6)).A[2, 3]),
    "cases": cases,
}
with open("tests/fixtures/ur5.json", "w") as f:
    json.dump(out, f, indent=1)
print(len(cases), "cases")
