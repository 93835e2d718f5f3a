//! UR5 forward kinematics and Jacobian against roboticstoolbox-python (tests/fixtures/ur5.json,
//! made by tools/gen_ur5_fixtures.py with UR's DH table); and the 0.3 mm by which RTB's own UR5
//! model (d1 = 0.089459) differs from UR's table.

use myopilot::platform::ur5::kinematics::{forward, jacobian, UR5_DH};
use serde_json::Value;

#[test]
fn fk_and_jacobian_match_roboticstoolbox() {
    let fixture: Value = serde_json::from_str(include_str!("fixtures/ur5.json")).expect("json");
    let cases = fixture["cases"].as_array().expect("cases");
    assert!(cases.len() >= 20);
    let num = |v: &Value| v.as_f64().expect("number");
    let mut worst_t: f64 = 0.0;
    let mut worst_j: f64 = 0.0;
    for c in cases {
        let q: Vec<f64> = c["q"].as_array().expect("q").iter().map(num).collect();
        let q: [f64; 6] = q.try_into().expect("6 joints");
        let t = forward(&q);
        let j = jacobian(&q);
        for r in 0..4 {
            for k in 0..4 {
                worst_t = worst_t.max((t[(r, k)] - num(&c["T"][r][k])).abs());
            }
        }
        for r in 0..6 {
            for k in 0..6 {
                worst_j = worst_j.max((j[(r, k)] - num(&c["J"][r][k])).abs());
            }
        }
    }
    assert!(worst_t < 1e-12, "worst pose difference {worst_t:e}");
    assert!(worst_j < 1e-12, "worst Jacobian difference {worst_j:e}");
}

#[test]
fn roboticstoolbox_model_d1_differs_from_urs_table_by_0_3_mm() {
    let fixture: Value = serde_json::from_str(include_str!("fixtures/ur5.json")).expect("json");
    let rtb_d1 = fixture["rtb_model_d1"].as_f64().expect("d1");
    assert!((rtb_d1 - UR5_DH[0].d - 0.0003).abs() < 1e-9);
    let z_rtb = fixture["rtb_model_flange_z_at_zero"].as_f64().expect("z");
    let z_ours = forward(&[0.0; 6])[(2, 3)];
    assert!((z_rtb - z_ours - 0.0003).abs() < 1e-9);
}
