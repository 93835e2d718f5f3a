//! Fuzzing the radio side: XBee frame decoding, the MP1 line protocol, the link codec at both
//! ends, and the setpoint clamps. Any bytes in: no panic, nothing unclamped out.
//! Cases per property: `PROPTEST_CASES` (300 by default here; CI runs the default).

use myopilot::control::{HeliLimits, HeliSetpoint};
use myopilot::platform::link::{Incoming, LinkCodec, Side, TxFrame};
use myopilot::platform::protocol::{parse_line, LineDecoder, Message};
use myopilot::platform::xbee::{envelope, ApiFrame, ApiMode, FrameDecoder};
use proptest::prelude::*;

fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(300)
}

fn mode() -> impl Strategy<Value = ApiMode> {
    prop_oneof![
        Just(ApiMode::Transparent),
        Just(ApiMode::Api),
        Just(ApiMode::Escaped)
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), ..ProptestConfig::default() })]

    #[test]
    fn frame_decoder_survives_noise_and_finds_frames_after_it(
        noise in prop::collection::vec(any::<u8>(), 0..400),
        payload in prop::collection::vec(any::<u8>(), 0..120),
        chunk in 1usize..64,
        escaped in any::<bool>(),
    ) {
        let mode = if escaped { ApiMode::Escaped } else { ApiMode::Api };
        let frame = ApiFrame::Receive { src64: 1, src16: 2, options: 1, data: payload };
        let good = envelope(&frame.to_frame_data(), mode);
        let mut d = FrameDecoder::new(mode);
        let mut stream = noise.clone();
        stream.extend(&good);
        // The good frame repeated: whatever the noise left half-open, a later copy decodes.
        stream.extend(&good);
        stream.extend(&good);
        let mut got = Vec::new();
        for c in stream.chunks(chunk) {
            got.extend(d.push(c));
        }
        prop_assert!(got.contains(&frame));
    }

    #[test]
    fn line_parser_never_panics(bytes in prop::collection::vec(any::<u8>(), 0..200)) {
        let _ = parse_line(&bytes);
        let mut d = LineDecoder::new();
        let _ = d.push(&bytes);
    }

    #[test]
    fn mutated_setpoint_lines_are_rejected_or_finite(
        travel in -1e6f64..1e6, elev in -1e6f64..1e6, pitch in -1e6f64..1e6,
        flips in prop::collection::vec((0usize..64, any::<u8>()), 0..4),
    ) {
        let sp = HeliSetpoint { travel_deg: travel, elevation_deg: elev, pitch_deg: pitch, ..Default::default() };
        let mut line = Message::Setpoint { seq: 7, setpoint: sp }.encode();
        for (i, b) in flips {
            let n = line.len();
            line[i % n] = b;
        }
        let mut d = LineDecoder::new();
        for m in d.push(&line) {
            if let Message::Setpoint { setpoint, .. } = m {
                let c = setpoint.clamped(&HeliLimits::default());
                let l = HeliLimits::default();
                prop_assert!(c.travel_deg.abs() <= l.travel_deg);
                prop_assert!(c.elevation_deg >= l.elevation_min_deg && c.elevation_deg <= l.elevation_max_deg);
                prop_assert!(c.pitch_deg.abs() <= l.pitch_deg);
            }
        }
    }

    #[test]
    fn link_codecs_never_panic_on_hostile_bytes(
        bytes in prop::collection::vec(any::<u8>(), 0..600),
        mode in mode(),
        tx64 in any::<bool>(),
    ) {
        let frame = if tx64 { TxFrame::Tx64 } else { TxFrame::Transmit };
        for side in [Side::Console, Side::Helicopter] {
            let mut c = LinkCodec::new(side, mode, frame, 0);
            for i in c.feed(&bytes) {
                if let Incoming::Message(Message::Setpoint { setpoint, .. }) = i {
                    prop_assert!(setpoint.travel_deg.is_finite());
                }
            }
            let _ = c.take_replies();
        }
    }
}
