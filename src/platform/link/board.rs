//! The helicopter's side of the link, as `myopilot heli-sim` serves it over a real serial
//! device: its radio and board together, with the board's own hold. Re-exported from
//! [`super`].

use super::{Incoming, LinkCodec, Side, TxFrame};
use crate::control::{HeliLimits, HeliSetpoint};
use crate::platform::heli::hold::{BoardHold, BOARD_HOLD_S};
use crate::platform::heli::{HeliSim, HeliTelemetry};
use crate::platform::protocol::{LineStats, Message};
use crate::platform::xbee::{ApiMode, DecoderStats};
use serde::Serialize;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Settings of the helicopter side (`heli-sim`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoardConfig {
    /// The radio's AP mode.
    pub mode: ApiMode,
    /// The request type the console uses (decides the receive frame type sent back).
    pub frame: TxFrame,
    /// No valid setpoint for this long → safe hold, seconds.
    pub hold_after_s: f64,
    /// Telemetry rate, Hz.
    pub telemetry_hz: f64,
    /// Board-side clamps (the board does not trust the radio either).
    pub limits: HeliLimits,
}

impl Default for BoardConfig {
    fn default() -> Self {
        BoardConfig {
            mode: ApiMode::Transparent,
            frame: TxFrame::Transmit,
            hold_after_s: BOARD_HOLD_S,
            telemetry_hz: 20.0,
            limits: HeliLimits::default(),
        }
    }
}

/// What the helicopter side did, for its report line.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct BoardStats {
    /// Setpoints accepted.
    pub setpoints: u64,
    /// Telemetry messages sent.
    pub telemetry: u64,
    /// Times the safe hold was entered.
    pub holds: u64,
    /// Frame decoder counts.
    pub frames: DecoderStats,
    /// Line decoder counts.
    pub lines: LineStats,
    /// In safe hold now.
    pub in_hold: bool,
    /// Latest telemetry.
    pub last: HeliTelemetry,
}

/// Serve the helicopter's side of the link on `port` in real time until `stop`: the simulated
/// rig flies the setpoints it receives (clamped), answers with telemetry, and enters its safe
/// hold (travel held where it is, safe elevation, level pitch) when setpoints stop arriving.
/// `report` is called with the stats about once a second. Returns on stop or a port error.
pub fn serve_helicopter(
    port: &mut dyn serialport::SerialPort,
    config: BoardConfig,
    mut sim: HeliSim,
    stop: &AtomicBool,
    mut report: impl FnMut(&BoardStats),
) -> std::io::Result<BoardStats> {
    let mut codec = LinkCodec::new(Side::Helicopter, config.mode, config.frame, 0);
    let mut stats = BoardStats::default();
    let started = Instant::now();
    let mut setpoint = HeliSetpoint::default().safe(&config.limits);
    // The board powers up in its hold.
    let mut hold = BoardHold::holding(config.hold_after_s, setpoint);
    let mut next_tm = 0.0;
    let mut next_report = 1.0;
    let mut buf = [0u8; 512];
    let _ = port.set_timeout(Duration::from_millis(2));
    stats.in_hold = true;
    while !stop.load(Ordering::Relaxed) {
        match port.read(&mut buf) {
            Ok(n) => {
                for i in codec.feed(&buf[..n]) {
                    if let Incoming::Message(Message::Setpoint { setpoint: sp, .. }) = i {
                        setpoint = sp.clamped(&config.limits);
                        stats.setpoints += 1;
                        hold.received(started.elapsed().as_secs_f64());
                        stats.in_hold = false;
                    }
                }
            }
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::TimedOut | std::io::ErrorKind::Interrupted
                ) => {}
            Err(e) => return Err(e),
        }
        let now = started.elapsed().as_secs_f64();
        if !hold.is_fresh(now) {
            if hold.held().is_none() {
                stats.holds += 1;
            }
            stats.in_hold = true;
            setpoint = hold.hold(|| sim.hold_travel_deg(), &config.limits);
        }
        let dt = now - sim.time_s();
        if dt >= 1e-3 {
            sim.advance(&setpoint, dt);
        }
        let replies = codec.take_replies();
        if !replies.is_empty() {
            port.write_all(&replies)?;
        }
        if now >= next_tm {
            let t = sim.telemetry(stats.in_hold);
            stats.last = t;
            port.write_all(&codec.telemetry(&t))?;
            stats.telemetry += 1;
            next_tm += 1.0 / config.telemetry_hz.clamp(1.0, 200.0);
        }
        (stats.frames, stats.lines) = codec.stats();
        if now >= next_report {
            report(&stats);
            next_report += 1.0;
        }
    }
    Ok(stats)
}
