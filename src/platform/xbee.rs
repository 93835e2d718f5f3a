//! XBee API frames (pure encode/decode; no I/O): the frame envelope of API mode 1 and escaped
//! mode 2, the transmit requests 0x10 (Transmit Request) and 0x00 (legacy 802.15.4 TX64), and
//! the status / receive frames 0x8B, 0x89, 0x90, 0x80 that come back. Transparent mode (AP = 0,
//! the module's factory setting) has no framing at all: bytes go straight through.
//!
//! Envelope: `7E | len (u16 BE) | frame data | checksum`, len = frame data bytes, checksum
//! = 0xFF − (Σ frame data mod 256). In mode 2 every byte after the delimiter that is 0x7E, 0x7D,
//! 0x11 or 0x13 is sent as `7D, b ^ 0x20` (checksum computed before escaping). Checked byte for
//! byte against Digi's `digi-xbee` (tests/fixtures/xbee.json, tools/gen_xbee_fixtures.py).

use serde::{Deserialize, Serialize};

/// Start delimiter.
pub const START: u8 = 0x7E;
const ESCAPE: u8 = 0x7D;
/// Largest frame data length accepted, bytes (XBee payloads are ≤ 256; anything longer is
/// noise, and the decoder resynchronises).
pub const MAX_FRAME_DATA: usize = 300;
/// The 64-bit broadcast address.
pub const BROADCAST64: u64 = 0xFFFF;

/// The module's AP setting. On the command line (`--api`) it is the AP number; `api1` and
/// `api2` are the hidden old spellings of `link frame --mode`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum ApiMode {
    /// AP = 0: transparent, no framing (factory setting).
    #[default]
    #[value(name = "0", help = "AP=0, transparent")]
    Transparent,
    /// AP = 1: API frames, no escaping.
    #[value(name = "1", alias = "api1", help = "AP=1, API frames")]
    Api,
    /// AP = 2: API frames with escaping.
    #[value(name = "2", alias = "api2", help = "AP=2, escaped API frames")]
    Escaped,
}

impl ApiMode {
    /// From the AP number 0, 1 or 2.
    pub fn from_ap(ap: u8) -> Option<ApiMode> {
        match ap {
            0 => Some(ApiMode::Transparent),
            1 => Some(ApiMode::Api),
            2 => Some(ApiMode::Escaped),
            _ => None,
        }
    }
}

/// A decoded API frame (frame data, without envelope).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub enum ApiFrame {
    /// 0x10 Transmit Request.
    TransmitRequest {
        /// Frame id (0: no status frame wanted).
        frame_id: u8,
        /// Destination 64-bit address.
        dest64: u64,
        /// Destination 16-bit address (0xFFFE: unknown).
        dest16: u16,
        /// Broadcast radius (0: maximum hops).
        radius: u8,
        /// Transmit options.
        options: u8,
        /// RF payload.
        data: Vec<u8>,
    },
    /// 0x00 TX Request, 64-bit address (legacy 802.15.4 modules).
    Tx64Request {
        /// Frame id.
        frame_id: u8,
        /// Destination 64-bit address.
        dest64: u64,
        /// Options.
        options: u8,
        /// RF payload.
        data: Vec<u8>,
    },
    /// 0x8B Transmit Status.
    TransmitStatus {
        /// Frame id of the request.
        frame_id: u8,
        /// 16-bit address it went to.
        dest16: u16,
        /// Retries needed.
        retries: u8,
        /// Delivery status (0 = success).
        delivery: u8,
        /// Discovery status.
        discovery: u8,
    },
    /// 0x89 TX Status (legacy).
    TxStatus {
        /// Frame id of the request.
        frame_id: u8,
        /// Status (0 = success, 1 = no ACK, 2 = CCA failure, 3 = purged).
        status: u8,
    },
    /// 0x90 Receive Packet.
    Receive {
        /// Sender's 64-bit address.
        src64: u64,
        /// Sender's 16-bit address.
        src16: u16,
        /// Receive options.
        options: u8,
        /// RF payload.
        data: Vec<u8>,
    },
    /// 0x80 RX Packet, 64-bit address (legacy).
    Rx64 {
        /// Sender's 64-bit address.
        src64: u64,
        /// Received signal strength, −dBm.
        rssi: u8,
        /// Options.
        options: u8,
        /// RF payload.
        data: Vec<u8>,
    },
    /// Any other frame type, kept raw.
    Other {
        /// The frame type byte.
        frame_type: u8,
        /// The rest of the frame data.
        body: Vec<u8>,
    },
}

/// Frame data that is too short for its type.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("XBee frame type 0x{frame_type:02X}: {len} bytes of frame data, needs at least {min}")]
pub struct FrameTooShort {
    /// The frame type.
    pub frame_type: u8,
    /// Bytes there were.
    pub len: usize,
    /// Bytes it needs.
    pub min: usize,
}

fn be64(b: &[u8]) -> u64 {
    b.iter().fold(0u64, |a, &x| (a << 8) | x as u64)
}

impl ApiFrame {
    /// The frame data (type byte first).
    pub fn to_frame_data(&self) -> Vec<u8> {
        let mut out = Vec::new();
        match self {
            ApiFrame::TransmitRequest {
                frame_id,
                dest64,
                dest16,
                radius,
                options,
                data,
            } => {
                out.extend([0x10, *frame_id]);
                out.extend(dest64.to_be_bytes());
                out.extend(dest16.to_be_bytes());
                out.extend([*radius, *options]);
                out.extend(data);
            }
            ApiFrame::Tx64Request {
                frame_id,
                dest64,
                options,
                data,
            } => {
                out.extend([0x00, *frame_id]);
                out.extend(dest64.to_be_bytes());
                out.push(*options);
                out.extend(data);
            }
            ApiFrame::TransmitStatus {
                frame_id,
                dest16,
                retries,
                delivery,
                discovery,
            } => {
                out.extend([0x8B, *frame_id]);
                out.extend(dest16.to_be_bytes());
                out.extend([*retries, *delivery, *discovery]);
            }
            ApiFrame::TxStatus { frame_id, status } => out.extend([0x89, *frame_id, *status]),
            ApiFrame::Receive {
                src64,
                src16,
                options,
                data,
            } => {
                out.push(0x90);
                out.extend(src64.to_be_bytes());
                out.extend(src16.to_be_bytes());
                out.push(*options);
                out.extend(data);
            }
            ApiFrame::Rx64 {
                src64,
                rssi,
                options,
                data,
            } => {
                out.push(0x80);
                out.extend(src64.to_be_bytes());
                out.extend([*rssi, *options]);
                out.extend(data);
            }
            ApiFrame::Other { frame_type, body } => {
                out.push(*frame_type);
                out.extend(body);
            }
        }
        out
    }

    /// Parse frame data (type byte first; not empty).
    pub fn parse(fd: &[u8]) -> Result<ApiFrame, FrameTooShort> {
        let Some(&frame_type) = fd.first() else {
            return Err(FrameTooShort {
                frame_type: 0,
                len: 0,
                min: 1,
            });
        };
        let need = |min: usize| {
            if fd.len() < min {
                Err(FrameTooShort {
                    frame_type,
                    len: fd.len(),
                    min,
                })
            } else {
                Ok(())
            }
        };
        Ok(match frame_type {
            0x10 => {
                need(14)?;
                ApiFrame::TransmitRequest {
                    frame_id: fd[1],
                    dest64: be64(&fd[2..10]),
                    dest16: u16::from_be_bytes([fd[10], fd[11]]),
                    radius: fd[12],
                    options: fd[13],
                    data: fd[14..].to_vec(),
                }
            }
            0x00 => {
                need(11)?;
                ApiFrame::Tx64Request {
                    frame_id: fd[1],
                    dest64: be64(&fd[2..10]),
                    options: fd[10],
                    data: fd[11..].to_vec(),
                }
            }
            0x8B => {
                need(7)?;
                ApiFrame::TransmitStatus {
                    frame_id: fd[1],
                    dest16: u16::from_be_bytes([fd[2], fd[3]]),
                    retries: fd[4],
                    delivery: fd[5],
                    discovery: fd[6],
                }
            }
            0x89 => {
                need(3)?;
                ApiFrame::TxStatus {
                    frame_id: fd[1],
                    status: fd[2],
                }
            }
            0x90 => {
                need(12)?;
                ApiFrame::Receive {
                    src64: be64(&fd[1..9]),
                    src16: u16::from_be_bytes([fd[9], fd[10]]),
                    options: fd[11],
                    data: fd[12..].to_vec(),
                }
            }
            0x80 => {
                need(11)?;
                ApiFrame::Rx64 {
                    src64: be64(&fd[1..9]),
                    rssi: fd[9],
                    options: fd[10],
                    data: fd[11..].to_vec(),
                }
            }
            _ => ApiFrame::Other {
                frame_type,
                body: fd[1..].to_vec(),
            },
        })
    }

    /// The RF payload of a receive or transmit frame.
    pub fn payload(&self) -> Option<&[u8]> {
        match self {
            ApiFrame::TransmitRequest { data, .. }
            | ApiFrame::Tx64Request { data, .. }
            | ApiFrame::Receive { data, .. }
            | ApiFrame::Rx64 { data, .. } => Some(data),
            _ => None,
        }
    }
}

/// The checksum of frame data.
pub fn checksum(frame_data: &[u8]) -> u8 {
    0xFF - frame_data.iter().fold(0u8, |a, &b| a.wrapping_add(b))
}

fn needs_escape(b: u8) -> bool {
    matches!(b, 0x7E | 0x7D | 0x11 | 0x13)
}

/// The full frame on the wire for `frame_data` in API mode 1 or 2 (transparent mode has no
/// frames: the payload itself is sent). Frame data longer than 65,535 bytes is cut (never
/// happens with payloads the link builds).
pub fn envelope(frame_data: &[u8], mode: ApiMode) -> Vec<u8> {
    let fd = &frame_data[..frame_data.len().min(u16::MAX as usize)];
    let mut body = Vec::with_capacity(fd.len() + 3);
    body.extend((fd.len() as u16).to_be_bytes());
    body.extend(fd);
    body.push(checksum(fd));
    let mut out = Vec::with_capacity(body.len() + 4);
    out.push(START);
    for b in body {
        if mode == ApiMode::Escaped && needs_escape(b) {
            out.extend([ESCAPE, b ^ 0x20]);
        } else {
            out.push(b);
        }
    }
    out
}

/// Counts of what the decoder threw away.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct DecoderStats {
    /// Frames decoded.
    pub frames: u64,
    /// Frames with a wrong checksum.
    pub bad_checksum: u64,
    /// Length fields of 0 or over [`MAX_FRAME_DATA`].
    pub bad_length: u64,
    /// Frames cut short by a new delimiter (mode 2).
    pub truncated: u64,
    /// Bytes outside any frame.
    pub stray_bytes: u64,
    /// Frames whose data was too short for their type.
    pub malformed: u64,
}

/// A streaming decoder of API frames from serial bytes: any bytes in, whole checked frames out,
/// resynchronising on the next delimiter after noise. Never panics; what it discards is counted.
#[derive(Debug, Clone)]
pub struct FrameDecoder {
    mode: ApiMode,
    buf: Vec<u8>,
    escape_next: bool,
    /// What was decoded and discarded so far.
    pub stats: DecoderStats,
}

impl FrameDecoder {
    /// A decoder for API mode 1 or 2 (in transparent mode it finds nothing).
    pub fn new(mode: ApiMode) -> FrameDecoder {
        FrameDecoder {
            mode,
            buf: Vec::new(),
            escape_next: false,
            stats: DecoderStats::default(),
        }
    }

    /// Feed bytes; returns the frames completed by them.
    pub fn push(&mut self, bytes: &[u8]) -> Vec<ApiFrame> {
        let mut out = Vec::new();
        match self.mode {
            ApiMode::Transparent => {}
            ApiMode::Api => {
                self.buf.extend_from_slice(bytes);
                self.drain(&mut out);
            }
            ApiMode::Escaped => {
                for &b in bytes {
                    if b == START {
                        if self.buf.len() > 1 {
                            self.stats.truncated += 1;
                        }
                        self.buf.clear();
                        self.buf.push(START);
                        self.escape_next = false;
                        continue;
                    }
                    if self.buf.is_empty() {
                        self.stats.stray_bytes += 1;
                        continue;
                    }
                    if b == ESCAPE {
                        self.escape_next = true;
                        continue;
                    }
                    let v = if std::mem::take(&mut self.escape_next) {
                        b ^ 0x20
                    } else {
                        b
                    };
                    self.buf.push(v);
                    self.drain_escaped(&mut out);
                }
            }
        }
        out
    }

    fn finish(&mut self, fd: &[u8], out: &mut Vec<ApiFrame>) {
        match ApiFrame::parse(fd) {
            Ok(f) => {
                self.stats.frames += 1;
                out.push(f);
            }
            Err(_) => self.stats.malformed += 1,
        }
    }

    /// Mode 2: the buffer always starts at a delimiter; check it once it is complete.
    fn drain_escaped(&mut self, out: &mut Vec<ApiFrame>) {
        if self.buf.len() < 3 {
            return;
        }
        let len = u16::from_be_bytes([self.buf[1], self.buf[2]]) as usize;
        if len == 0 || len > MAX_FRAME_DATA {
            self.stats.bad_length += 1;
            self.buf.clear();
            return;
        }
        if self.buf.len() < 4 + len {
            return;
        }
        let frame = std::mem::take(&mut self.buf);
        let fd = &frame[3..3 + len];
        if checksum(fd) == frame[3 + len] {
            self.finish(fd, out);
        } else {
            self.stats.bad_checksum += 1;
        }
    }

    /// Mode 1: search for a delimiter, check, and on failure resume one byte after it.
    fn drain(&mut self, out: &mut Vec<ApiFrame>) {
        let mut start = 0;
        loop {
            match self.buf[start..].iter().position(|&b| b == START) {
                None => {
                    self.stats.stray_bytes += (self.buf.len() - start) as u64;
                    start = self.buf.len();
                    break;
                }
                Some(skip) => {
                    self.stats.stray_bytes += skip as u64;
                    start += skip;
                }
            }
            let rest = &self.buf[start..];
            if rest.len() < 3 {
                break;
            }
            let len = u16::from_be_bytes([rest[1], rest[2]]) as usize;
            if len == 0 || len > MAX_FRAME_DATA {
                self.stats.bad_length += 1;
                start += 1;
                continue;
            }
            if rest.len() < 4 + len {
                // Incomplete: but a false delimiter in noise can claim up to 300 bytes and stall
                // good frames behind it. If a complete frame with a valid checksum already sits
                // after it in the buffer, the claim was noise: skip to that frame.
                match (1..rest.len()).find(|&j| rest[j] == START && complete_frame_at(&rest[j..])) {
                    Some(j) => {
                        self.stats.stray_bytes += j as u64;
                        start += j;
                        continue;
                    }
                    None => break,
                }
            }
            let fd = rest[3..3 + len].to_vec();
            if checksum(&fd) == rest[3 + len] {
                start += 4 + len;
                self.finish(&fd, out);
            } else {
                self.stats.bad_checksum += 1;
                start += 1;
            }
        }
        self.buf.drain(..start);
    }
}

/// True when `b` starts with a whole unescaped frame whose checksum is right.
fn complete_frame_at(b: &[u8]) -> bool {
    if b.len() < 5 || b[0] != START {
        return false;
    }
    let len = u16::from_be_bytes([b[1], b[2]]) as usize;
    len > 0 && len <= MAX_FRAME_DATA && b.len() >= 4 + len && checksum(&b[3..3 + len]) == b[3 + len]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hex(s: &str) -> Vec<u8> {
        s.split_whitespace()
            .map(|h| u8::from_str_radix(h, 16).unwrap())
            .collect()
    }

    #[test]
    fn digi_classic_vector_and_its_escaping() {
        let fd = hex("10 01 00 13 A2 00 40 0A 01 27 FF FE 00 00 54 78 44 61 74 61 30 41");
        assert_eq!(checksum(&fd), 0x13);
        let api1 = envelope(&fd, ApiMode::Api);
        assert_eq!(
            api1,
            hex("7E 00 16 10 01 00 13 A2 00 40 0A 01 27 FF FE 00 00 54 78 44 61 74 61 30 41 13")
        );
        let api2 = envelope(&fd, ApiMode::Escaped);
        assert_eq!(
            api2,
            hex("7E 00 16 10 01 00 7D 33 A2 00 40 0A 01 27 FF FE 00 00 54 78 44 61 74 61 30 41 7D 33")
        );
        for (mode, bytes) in [(ApiMode::Api, api1), (ApiMode::Escaped, api2)] {
            let mut d = FrameDecoder::new(mode);
            let frames = d.push(&bytes);
            assert_eq!(
                frames,
                vec![ApiFrame::TransmitRequest {
                    frame_id: 1,
                    dest64: 0x0013_A200_400A_0127,
                    dest16: 0xFFFE,
                    radius: 0,
                    options: 0,
                    data: b"TxData0A".to_vec(),
                }]
            );
        }
    }

    #[test]
    fn resynchronises_after_noise_and_bad_checksums() {
        let good = envelope(
            &ApiFrame::TxStatus {
                frame_id: 7,
                status: 0,
            }
            .to_frame_data(),
            ApiMode::Api,
        );
        let mut bad = good.clone();
        *bad.last_mut().unwrap() ^= 0xFF;
        let mut stream = vec![0x00, 0x7E, 0xFF, 0xFF];
        stream.extend(&bad);
        stream.extend(&good);
        stream.extend([0x12, 0x34]);
        stream.extend(&good);
        let mut d = FrameDecoder::new(ApiMode::Api);
        // Byte at a time: the same result as all at once.
        let mut frames = Vec::new();
        for b in &stream {
            frames.extend(d.push(std::slice::from_ref(b)));
        }
        assert_eq!(frames.len(), 2);
        assert_eq!(d.stats.bad_checksum, 1);
        assert!(d.stats.bad_length >= 1);
    }

    #[test]
    fn a_false_long_length_in_noise_does_not_stall_good_frames() {
        let good = envelope(
            &ApiFrame::TxStatus {
                frame_id: 1,
                status: 0,
            }
            .to_frame_data(),
            ApiMode::Api,
        );
        let mut stream = vec![0x7E, 0x01, 0x00];
        stream.extend(&good);
        let mut d = FrameDecoder::new(ApiMode::Api);
        let frames: Vec<ApiFrame> = stream.iter().flat_map(|b| d.push(&[*b])).collect();
        assert_eq!(frames.len(), 1);
    }

    #[test]
    fn escaped_mode_cuts_a_frame_at_a_raw_delimiter() {
        let good = envelope(
            &ApiFrame::TxStatus {
                frame_id: 0x13,
                status: 0x7E,
            }
            .to_frame_data(),
            ApiMode::Escaped,
        );
        let mut stream = good[..4].to_vec();
        stream.extend(&good);
        let mut d = FrameDecoder::new(ApiMode::Escaped);
        let frames = d.push(&stream);
        assert_eq!(
            frames,
            vec![ApiFrame::TxStatus {
                frame_id: 0x13,
                status: 0x7E
            }]
        );
        assert_eq!(d.stats.truncated, 1);
    }

    #[test]
    fn short_frames_are_counted_not_parsed() {
        let mut d = FrameDecoder::new(ApiMode::Api);
        assert!(d.push(&envelope(&[0x90, 1, 2], ApiMode::Api)).is_empty());
        assert_eq!(d.stats.malformed, 1);
        assert!(ApiFrame::parse(&[]).is_err());
    }
}
