//! The helicopter link's line protocol (version MP1; docs/helicopter-protocol.md): ASCII lines,
//! one message each, XOR-checksummed like NMEA, carried as the payload of XBee frames or raw in
//! transparent mode.
//!
//! ```text
//! $MP1,S,<seq>,<G|I>,<travel_deg>,<elevation_deg>,<pitch_deg>*HH\n                     setpoint
//! $MP1,T,<seq>,<t_ms>,<travel>,<elevation>,<pitch>,<front_n>,<back_n>,<flags>*HH\n     telemetry
//! ```
//! HH = XOR of every byte between `$` and `*`, two upper-case hex digits. flags bit 0: the board
//! is in its safe hold. Lines longer than [`MAX_LINE`] bytes, bad checksums, other versions and
//! malformed fields are counted and skipped; numbers must be finite.

use crate::control::{HeliMode, HeliSetpoint};
use crate::platform::heli::{Angles, HeliTelemetry};
use serde::Serialize;

/// Protocol version tag.
pub const VERSION: &str = "MP1";
/// Longest line accepted, bytes (with `$` and checksum, without the newline).
pub const MAX_LINE: usize = 120;

/// One message of the link.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Message {
    /// Console → helicopter.
    Setpoint {
        /// Sequence number (wraps).
        seq: u32,
        /// The setpoint.
        setpoint: HeliSetpoint,
    },
    /// Helicopter → console.
    Telemetry {
        /// Sequence number (wraps).
        seq: u32,
        /// What the helicopter reports.
        telemetry: HeliTelemetry,
    },
}

fn xor(body: &[u8]) -> u8 {
    body.iter().fold(0, |a, b| a ^ b)
}

fn finish(body: String) -> Vec<u8> {
    let c = xor(body.as_bytes());
    format!("${body}*{c:02X}\n").into_bytes()
}

impl Message {
    /// The line on the wire, newline included.
    pub fn encode(&self) -> Vec<u8> {
        match self {
            Message::Setpoint { seq, setpoint: s } => finish(format!(
                "{VERSION},S,{seq},{},{:.2},{:.2},{:.2}",
                match s.mode {
                    HeliMode::Gesture => 'G',
                    HeliMode::Imu => 'I',
                },
                s.travel_deg,
                s.elevation_deg,
                s.pitch_deg
            )),
            Message::Telemetry { seq, telemetry: t } => finish(format!(
                "{VERSION},T,{seq},{},{:.2},{:.2},{:.2},{:.3},{:.3},{}",
                (t.t_s * 1000.0).round().clamp(0.0, u64::MAX as f64) as u64,
                t.angles.travel_deg,
                t.angles.elevation_deg,
                t.angles.pitch_deg,
                t.front_n,
                t.back_n,
                u8::from(t.safe_hold)
            )),
        }
    }
}

/// Why a line was skipped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineError {
    /// No `$…*HH` shape.
    Shape,
    /// Checksum mismatch.
    Checksum,
    /// Another protocol version.
    Version,
    /// Wrong field count, unknown type, or a value that is not a finite number.
    Field,
}

fn num(s: &str) -> Result<f64, LineError> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(LineError::Field),
    }
}

/// Parse one line (without the newline; a trailing `\r` is allowed).
pub fn parse_line(line: &[u8]) -> Result<Message, LineError> {
    let line = line.strip_suffix(b"\r").unwrap_or(line);
    let text = std::str::from_utf8(line).map_err(|_| LineError::Shape)?;
    let body = text.strip_prefix('$').ok_or(LineError::Shape)?;
    let (body, sum) = body.rsplit_once('*').ok_or(LineError::Shape)?;
    let sum = u8::from_str_radix(sum, 16).map_err(|_| LineError::Shape)?;
    if sum != xor(body.as_bytes()) {
        return Err(LineError::Checksum);
    }
    let f: Vec<&str> = body.split(',').collect();
    if f[0] != VERSION {
        return Err(LineError::Version);
    }
    let seq = |s: &str| s.parse::<u32>().map_err(|_| LineError::Field);
    match (f.get(1).copied(), f.len()) {
        (Some("S"), 7) => Ok(Message::Setpoint {
            seq: seq(f[2])?,
            setpoint: HeliSetpoint {
                mode: match f[3] {
                    "G" => HeliMode::Gesture,
                    "I" => HeliMode::Imu,
                    _ => return Err(LineError::Field),
                },
                travel_deg: num(f[4])?,
                elevation_deg: num(f[5])?,
                pitch_deg: num(f[6])?,
            },
        }),
        (Some("T"), 10) => Ok(Message::Telemetry {
            seq: seq(f[2])?,
            telemetry: HeliTelemetry {
                t_s: f[3].parse::<u64>().map_err(|_| LineError::Field)? as f64 / 1000.0,
                angles: Angles {
                    travel_deg: num(f[4])?,
                    elevation_deg: num(f[5])?,
                    pitch_deg: num(f[6])?,
                },
                front_n: num(f[7])?,
                back_n: num(f[8])?,
                safe_hold: match f[9] {
                    "0" => false,
                    "1" => true,
                    _ => return Err(LineError::Field),
                },
            },
        }),
        _ => Err(LineError::Field),
    }
}

/// Counts of skipped lines by reason.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct LineStats {
    /// Messages decoded.
    pub messages: u64,
    /// Lines that were not `$…*HH`.
    pub shape: u64,
    /// Checksum mismatches.
    pub checksum: u64,
    /// Other protocol versions.
    pub version: u64,
    /// Bad fields.
    pub field: u64,
    /// Lines over [`MAX_LINE`] bytes.
    pub too_long: u64,
}

/// Bytes in, messages out: splits on newlines, whatever the chunking.
#[derive(Debug, Clone, Default)]
pub struct LineDecoder {
    buf: Vec<u8>,
    overflow: bool,
    /// What was decoded and skipped.
    pub stats: LineStats,
}

impl LineDecoder {
    /// An empty decoder.
    pub fn new() -> LineDecoder {
        LineDecoder::default()
    }

    /// Feed bytes; returns the messages completed by them.
    pub fn push(&mut self, bytes: &[u8]) -> Vec<Message> {
        let mut out = Vec::new();
        for &b in bytes {
            if b == b'\n' {
                if self.overflow {
                    self.stats.too_long += 1;
                } else if !self.buf.is_empty() {
                    match parse_line(&self.buf) {
                        Ok(m) => {
                            self.stats.messages += 1;
                            out.push(m);
                        }
                        Err(LineError::Shape) => self.stats.shape += 1,
                        Err(LineError::Checksum) => self.stats.checksum += 1,
                        Err(LineError::Version) => self.stats.version += 1,
                        Err(LineError::Field) => self.stats.field += 1,
                    }
                }
                self.buf.clear();
                self.overflow = false;
            } else if !self.overflow {
                if self.buf.len() >= MAX_LINE {
                    self.overflow = true;
                    self.buf.clear();
                } else {
                    self.buf.push(b);
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_checksum_by_hand() {
        let m = Message::Setpoint {
            seq: 1,
            setpoint: HeliSetpoint {
                mode: HeliMode::Gesture,
                travel_deg: 30.0,
                elevation_deg: 5.0,
                pitch_deg: 0.0,
            },
        };
        let line = m.encode();
        assert_eq!(
            std::str::from_utf8(&line).unwrap(),
            "$MP1,S,1,G,30.00,5.00,0.00*21\n"
        );
        let t = Message::Telemetry {
            seq: 9,
            telemetry: HeliTelemetry {
                t_s: 1.234,
                angles: Angles {
                    travel_deg: -12.5,
                    elevation_deg: 3.25,
                    pitch_deg: 7.0,
                },
                front_n: 1.0,
                back_n: 0.75,
                safe_hold: true,
            },
        };
        let mut d = LineDecoder::new();
        let mut bytes = line.clone();
        bytes.extend(t.encode());
        let got: Vec<Message> = bytes.iter().flat_map(|b| d.push(&[*b])).collect();
        assert_eq!(got, vec![m, t]);
    }

    #[test]
    fn bad_lines_are_counted_and_skipped() {
        let mut d = LineDecoder::new();
        let mut bytes = b"garbage\n$MP1,S,1,G,30.00,5.00,0.00*00\n$MP2,S*".to_vec();
        bytes.extend(format!("{:02X}\n", xor(b"MP2,S")).as_bytes());
        let nan = "MP1,S,1,G,NaN,0,0";
        bytes.extend(format!("${nan}*{:02X}\n", xor(nan.as_bytes())).as_bytes());
        bytes.extend(vec![b'x'; 500]);
        bytes.push(b'\n');
        assert!(d.push(&bytes).is_empty());
        let s = d.stats;
        assert_eq!(
            (s.shape, s.checksum, s.version, s.field, s.too_long),
            (1, 1, 1, 1, 1)
        );
    }
}
