//! The console's helicopter link against the helicopter side (`heli-sim`'s code) over a real
//! pseudo-terminal pair, in every radio mode: setpoints arrive, telemetry returns, and a cut link
//! puts the helicopter side into its safe hold. Also: a missing port is a status, not a panic.

use myopilot::control::{HeliMode, HeliSetpoint};
use myopilot::platform::heli::{ControllerConfig, HeliParams, HeliSim};
use myopilot::platform::link::{
    serve_helicopter, BoardConfig, HeliLink, LinkConfig, LinkState, TxFrame,
};
use myopilot::platform::xbee::ApiMode;
use serialport::{SerialPort, TTYPort};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

fn wait_for(limit_s: f64, mut f: impl FnMut() -> bool) -> bool {
    let end = Instant::now() + Duration::from_secs_f64(limit_s);
    while Instant::now() < end {
        if f() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    false
}

fn fly(mode: ApiMode, frame: TxFrame) {
    let (mut master, slave) = TTYPort::pair().expect("a pseudo-terminal pair");
    let path = slave.name().expect("slave path");
    let stop = Arc::new(AtomicBool::new(false));
    let board_stop = stop.clone();
    let board = std::thread::spawn(move || {
        let sim = HeliSim::new(HeliParams::default(), ControllerConfig::default());
        let config = BoardConfig {
            mode,
            frame,
            ..BoardConfig::default()
        };
        serve_helicopter(&mut master, config, sim, &board_stop, |_| {})
    });
    let mut config = LinkConfig::new(&path);
    config.mode = mode;
    config.frame = frame;
    config.dest64 = 0x0013_A200_4000_0001;
    let link = HeliLink::start(
        config,
        Some(HeliSetpoint {
            mode: HeliMode::Gesture,
            travel_deg: 30.0,
            elevation_deg: 5.0,
            pitch_deg: 0.0,
        }),
    );
    let moving = wait_for(5.0, || {
        let s = link.status();
        s.state == LinkState::Connected
            && s.telemetry
                .is_some_and(|t| t.angles.travel_deg > 0.5 && !t.safe_hold)
    });
    let status = link.status();
    assert!(moving, "{mode:?} {frame:?}: {status:?}");
    assert!(status.sent > 0 && status.received > 0);
    if mode != ApiMode::Transparent {
        assert!(
            status.delivered.0 > 0,
            "status frames come back: {status:?}"
        );
    }
    assert_eq!(status.frames.bad_checksum + status.lines.checksum, 0);
    // Cut the link: the helicopter side must enter its safe hold.
    drop(link);
    std::thread::sleep(Duration::from_millis(900));
    stop.store(true, Ordering::Relaxed);
    let stats = board.join().expect("board thread").expect("board ran");
    assert!(stats.setpoints > 0);
    assert!(stats.in_hold && stats.holds >= 1, "{stats:?}");
    assert!(stats.last.safe_hold);
    drop(slave);
}

#[test]
fn transparent_mode() {
    fly(ApiMode::Transparent, TxFrame::Transmit);
}

#[test]
fn api_mode_1_transmit_request() {
    fly(ApiMode::Api, TxFrame::Transmit);
}

#[test]
fn api_mode_2_escaped_transmit_request() {
    fly(ApiMode::Escaped, TxFrame::Transmit);
}

#[test]
fn api_mode_2_legacy_tx64() {
    fly(ApiMode::Escaped, TxFrame::Tx64);
}

#[test]
fn a_missing_port_is_a_status_not_a_panic() {
    let link = HeliLink::start(
        LinkConfig::new("/dev/myopilot-no-such-port"),
        Some(HeliSetpoint::default()),
    );
    assert!(wait_for(2.0, || link.status().state == LinkState::Down));
    let s = link.status();
    assert!(s.error.unwrap().contains("/dev/myopilot-no-such-port"));
}
