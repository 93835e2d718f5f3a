//! The line protocol inside XBee frames (or raw, in transparent mode) as a pure codec for
//! either end of the link: bytes in, messages out, and back. Re-exported from [`super`].

use crate::control::HeliSetpoint;
use crate::platform::heli::HeliTelemetry;
use crate::platform::protocol::{LineDecoder, LineStats, Message};
use crate::platform::xbee::{envelope, ApiFrame, ApiMode, DecoderStats, FrameDecoder};
use serde::{Deserialize, Serialize};

/// Which transmit request the console's radio takes (on the command line `tx` or `tx64`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum TxFrame {
    /// 0x10 Transmit Request (Zigbee / DigiMesh / 802.15.4 in 0x10-capable firmware).
    #[default]
    #[value(name = "tx", help = "0x10 Transmit Request")]
    Transmit,
    /// 0x00 TX Request 64-bit (legacy 802.15.4 modules).
    #[value(help = "0x00 TX64 (legacy 802.15.4)")]
    Tx64,
}

/// Which end of the link a codec is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The console: sends transmit requests, reads receive and status frames.
    Console,
    /// The helicopter side as `heli-sim` plays it (its radio and board together): reads the
    /// console's transmit requests, answers with status frames and sends telemetry as the
    /// receive frames the console's radio would deliver.
    Helicopter,
}

/// Something that arrived.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Incoming {
    /// A protocol message.
    Message(Message),
    /// A radio's delivery report for one of our frames.
    Delivery {
        /// The frame id reported.
        frame_id: u8,
        /// Delivered (status 0).
        ok: bool,
    },
}

/// Protocol lines in and out of XBee frames, for one end of the link. Pure: bytes in, bytes out.
#[derive(Debug, Clone)]
pub struct LinkCodec {
    side: Side,
    mode: ApiMode,
    frame: TxFrame,
    dest64: u64,
    frame_id: u8,
    seq: u32,
    frames: FrameDecoder,
    lines: LineDecoder,
    replies: Vec<u8>,
}

impl LinkCodec {
    /// A codec for `side` in `mode`, sending `frame` requests to `dest64` (the other radio's
    /// 64-bit address; 0 is the coordinator, 0xFFFF broadcast).
    pub fn new(side: Side, mode: ApiMode, frame: TxFrame, dest64: u64) -> LinkCodec {
        LinkCodec {
            side,
            mode,
            frame,
            dest64,
            frame_id: 0,
            seq: 0,
            frames: FrameDecoder::new(mode),
            lines: LineDecoder::new(),
            replies: Vec::new(),
        }
    }

    /// Decoder counts: frames, then lines.
    pub fn stats(&self) -> (DecoderStats, LineStats) {
        (self.frames.stats, self.lines.stats)
    }

    fn next_frame_id(&mut self) -> u8 {
        self.frame_id = if self.frame_id == 255 {
            1
        } else {
            self.frame_id + 1
        };
        self.frame_id
    }

    /// The bytes that carry `payload` to the other end.
    pub fn wrap(&mut self, payload: &[u8]) -> Vec<u8> {
        if self.mode == ApiMode::Transparent {
            return payload.to_vec();
        }
        let data = payload.to_vec();
        let frame = match (self.side, self.frame) {
            (Side::Console, TxFrame::Transmit) => ApiFrame::TransmitRequest {
                frame_id: self.next_frame_id(),
                dest64: self.dest64,
                dest16: 0xFFFE,
                radius: 0,
                options: 0,
                data,
            },
            (Side::Console, TxFrame::Tx64) => ApiFrame::Tx64Request {
                frame_id: self.next_frame_id(),
                dest64: self.dest64,
                options: 0,
                data,
            },
            (Side::Helicopter, TxFrame::Transmit) => ApiFrame::Receive {
                src64: self.dest64,
                src16: 0xFFFE,
                options: 0x01,
                data,
            },
            (Side::Helicopter, TxFrame::Tx64) => ApiFrame::Rx64 {
                src64: self.dest64,
                rssi: 40,
                options: 0,
                data,
            },
        };
        envelope(&frame.to_frame_data(), self.mode)
    }

    /// The bytes of one setpoint message (next sequence number).
    pub fn setpoint(&mut self, setpoint: &HeliSetpoint) -> Vec<u8> {
        self.seq = self.seq.wrapping_add(1);
        let line = Message::Setpoint {
            seq: self.seq,
            setpoint: *setpoint,
        }
        .encode();
        self.wrap(&line)
    }

    /// The bytes of one telemetry message (next sequence number).
    pub fn telemetry(&mut self, telemetry: &HeliTelemetry) -> Vec<u8> {
        self.seq = self.seq.wrapping_add(1);
        let line = Message::Telemetry {
            seq: self.seq,
            telemetry: *telemetry,
        }
        .encode();
        self.wrap(&line)
    }

    /// Feed received bytes; returns what they completed. On the helicopter side, transmit
    /// requests with a frame id queue a status frame ([`LinkCodec::take_replies`]).
    pub fn feed(&mut self, bytes: &[u8]) -> Vec<Incoming> {
        if self.mode == ApiMode::Transparent {
            return self
                .lines
                .push(bytes)
                .into_iter()
                .map(Incoming::Message)
                .collect();
        }
        let mut out = Vec::new();
        for frame in self.frames.push(bytes) {
            match &frame {
                ApiFrame::TransmitStatus {
                    frame_id, delivery, ..
                } => out.push(Incoming::Delivery {
                    frame_id: *frame_id,
                    ok: *delivery == 0,
                }),
                ApiFrame::TxStatus { frame_id, status } => out.push(Incoming::Delivery {
                    frame_id: *frame_id,
                    ok: *status == 0,
                }),
                _ => {}
            }
            if self.side == Side::Helicopter {
                let reply = match frame {
                    ApiFrame::TransmitRequest { frame_id, .. } if frame_id != 0 => {
                        Some(ApiFrame::TransmitStatus {
                            frame_id,
                            dest16: 0,
                            retries: 0,
                            delivery: 0,
                            discovery: 0,
                        })
                    }
                    ApiFrame::Tx64Request { frame_id, .. } if frame_id != 0 => {
                        Some(ApiFrame::TxStatus {
                            frame_id,
                            status: 0,
                        })
                    }
                    _ => None,
                };
                if let Some(r) = reply {
                    let bytes = envelope(&r.to_frame_data(), self.mode);
                    self.replies.extend(bytes);
                }
            }
            if let Some(p) = frame.payload() {
                out.extend(self.lines.push(p).into_iter().map(Incoming::Message));
            }
        }
        out
    }

    /// Status frames waiting to go back (helicopter side).
    pub fn take_replies(&mut self) -> Vec<u8> {
        std::mem::take(&mut self.replies)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::HeliMode;
    use crate::platform::heli::Angles;

    #[test]
    fn console_and_helicopter_codecs_talk_in_every_mode() {
        for mode in [ApiMode::Transparent, ApiMode::Api, ApiMode::Escaped] {
            for frame in [TxFrame::Transmit, TxFrame::Tx64] {
                let mut console = LinkCodec::new(Side::Console, mode, frame, 0x0013_A200_4000_0001);
                let mut heli = LinkCodec::new(Side::Helicopter, mode, frame, 0);
                let sp = HeliSetpoint {
                    mode: HeliMode::Imu,
                    travel_deg: 17.0,
                    elevation_deg: -3.5,
                    pitch_deg: 4.25,
                };
                let got = heli.feed(&console.setpoint(&sp));
                assert_eq!(got.len(), 1, "{mode:?} {frame:?}");
                assert!(
                    matches!(got[0], Incoming::Message(Message::Setpoint { setpoint, .. }) if setpoint == sp)
                );
                let t = HeliTelemetry {
                    t_s: 2.5,
                    angles: Angles {
                        travel_deg: 1.0,
                        elevation_deg: 2.0,
                        pitch_deg: 3.0,
                    },
                    front_n: 0.9,
                    back_n: 0.8,
                    safe_hold: false,
                };
                let mut back = heli.take_replies();
                back.extend(heli.telemetry(&t));
                let got = console.feed(&back);
                let want_delivery = usize::from(mode != ApiMode::Transparent);
                assert_eq!(got.len(), 1 + want_delivery, "{mode:?} {frame:?}");
                assert!(got.iter().any(|i| matches!(i, Incoming::Message(Message::Telemetry { telemetry, .. }) if *telemetry == t)));
            }
        }
    }
}
