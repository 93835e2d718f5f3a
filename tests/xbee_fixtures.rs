//! XBee frames checked byte for byte against Digi's digi-xbee (tests/fixtures/xbee.json, made by
//! tools/gen_xbee_fixtures.py): our encoder gives digi's bytes in API modes 1 and 2, and our
//! decoder reads digi's bytes back to the same fields, whole or a byte at a time.

use myopilot::platform::xbee::{envelope, ApiFrame, ApiMode, FrameDecoder};
use serde_json::Value;

fn hex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).expect("hex"))
        .collect()
}

fn field(f: &Value, k: &str) -> u64 {
    f[k].as_u64().unwrap_or_else(|| panic!("field {k}"))
}

fn frame_of(kind: &str, f: &Value) -> ApiFrame {
    let data = hex(f["data"].as_str().unwrap_or(""));
    match kind {
        "tx" => ApiFrame::TransmitRequest {
            frame_id: field(f, "frame_id") as u8,
            dest64: field(f, "dest64"),
            dest16: field(f, "dest16") as u16,
            radius: field(f, "radius") as u8,
            options: field(f, "options") as u8,
            data,
        },
        "tx64" => ApiFrame::Tx64Request {
            frame_id: field(f, "frame_id") as u8,
            dest64: field(f, "dest64"),
            options: field(f, "options") as u8,
            data,
        },
        "receive" => ApiFrame::Receive {
            src64: field(f, "src64"),
            src16: field(f, "src16") as u16,
            options: field(f, "options") as u8,
            data,
        },
        "rx64" => ApiFrame::Rx64 {
            src64: field(f, "src64"),
            rssi: field(f, "rssi") as u8,
            options: field(f, "options") as u8,
            data,
        },
        "tx_status" => ApiFrame::TxStatus {
            frame_id: field(f, "frame_id") as u8,
            status: field(f, "status") as u8,
        },
        "transmit_status" => ApiFrame::TransmitStatus {
            frame_id: field(f, "frame_id") as u8,
            dest16: field(f, "dest16") as u16,
            retries: field(f, "retries") as u8,
            delivery: field(f, "delivery") as u8,
            discovery: field(f, "discovery") as u8,
        },
        other => panic!("unknown kind {other}"),
    }
}

#[test]
fn frames_match_digi_xbee_byte_for_byte() {
    let text = include_str!("fixtures/xbee.json");
    let fixture: Value = serde_json::from_str(text).expect("fixture JSON");
    let cases = fixture["cases"].as_array().expect("cases");
    assert!(cases.len() >= 60);
    let mut escaped_differs = 0;
    for case in cases {
        let kind = case["kind"].as_str().expect("kind");
        let frame = frame_of(kind, &case["fields"]);
        for (mode, key) in [(ApiMode::Api, "api1"), (ApiMode::Escaped, "api2")] {
            let digi = hex(case[key].as_str().expect("bytes"));
            let ours = envelope(&frame.to_frame_data(), mode);
            assert_eq!(ours, digi, "{kind} {key}: {:?}", case["fields"]);
            let mut whole = FrameDecoder::new(mode);
            assert_eq!(whole.push(&digi), vec![frame.clone()], "{kind} {key}");
            let mut bytewise = FrameDecoder::new(mode);
            let got: Vec<ApiFrame> = digi
                .iter()
                .flat_map(|b| bytewise.push(std::slice::from_ref(b)))
                .collect();
            assert_eq!(got, vec![frame.clone()], "{kind} {key} byte at a time");
        }
        if case["api1"] != case["api2"] {
            escaped_differs += 1;
        }
    }
    assert!(escaped_differs > 10, "the fixture exercises escaping");
}
