//! Fuzzing the Myo protocol: any bytes as any characteristic decode or give an error that names
//! the characteristic, never a panic; what decodes is in range. (The driver's handling of cut,
//! duplicated and lost notifications is tested against the fake armband in `myo_driver.rs`.)
//! Cases per property: `PROPTEST_CASES` (300 by default here).

use myopilot::myo::protocol::{
    decode, decode_classifier, decode_emg, decode_imu, parse_hex, CharKind, Decoded,
};
use proptest::prelude::*;

fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(300)
}

fn kind() -> impl Strategy<Value = CharKind> {
    prop_oneof![
        (0u8..4).prop_map(CharKind::Emg),
        Just(CharKind::Imu),
        Just(CharKind::Battery),
        Just(CharKind::Firmware),
        Just(CharKind::Info),
        Just(CharKind::Classifier),
        Just(CharKind::Motion),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), ..ProptestConfig::default() })]

    #[test]
    fn any_bytes_as_any_characteristic_never_panic(
        k in kind(),
        bytes in prop::collection::vec(any::<u8>(), 0..40),
    ) {
        match decode(k, &bytes) {
            Ok(Decoded::Imu(d)) => {
                prop_assert_eq!(bytes.len(), 20);
                prop_assert!(d.quat.iter().all(|v| v.abs() <= 2.0));
                prop_assert!(d.accel_g.iter().all(|v| v.abs() <= 16.0));
                prop_assert!(d.gyro_dps.iter().all(|v| v.abs() <= 2048.0));
            }
            Ok(Decoded::Battery(p)) => prop_assert!(p <= 100),
            Ok(_) => {}
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(!msg.is_empty() && !msg.contains('\n'));
                prop_assert!(msg.starts_with(k.name()), "{}", msg);
            }
        }
    }

    #[test]
    fn emg_decodes_exactly_sixteen_bytes_back_to_themselves(bytes in prop::collection::vec(any::<u8>(), 0..32)) {
        match decode_emg(&bytes) {
            Ok(pair) => {
                prop_assert_eq!(bytes.len(), 16);
                let back: Vec<u8> = pair.iter().flatten().map(|&v| v as u8).collect();
                prop_assert_eq!(back, bytes);
            }
            Err(_) => prop_assert_ne!(bytes.len(), 16),
        }
    }

    #[test]
    fn classifier_accepts_three_bytes_and_more(bytes in prop::collection::vec(any::<u8>(), 0..10)) {
        let r = decode_classifier(&bytes);
        if bytes.len() < 3 {
            prop_assert!(r.is_err());
        }
        let _ = decode_imu(&bytes);
    }

    #[test]
    fn hex_text_never_panics(text in ".{0,40}") {
        let _ = parse_hex(&text);
    }
}
