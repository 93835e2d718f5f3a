//! The Myo's Bluetooth LE protocol as pure functions: its UUIDs, the commands written to the
//! command characteristic (`command.rs`, re-exported here), and decoders for every
//! notification and readable characteristic.
//!
//! Layouts follow Thalmic's `myohw.h`; multi-byte fields are **little-endian** (the header says
//! big-endian, but every implementation and every real capture decode little-endian; see
//! `../shared/docs/myo-ble-and-xbee.md` §1.4). No decoder panics: a wrong length or an unknown
//! code is a [`DecodeError`] naming the characteristic and what was wrong.

mod command;

pub use command::{Command, EmgMode, ImuMode, SleepMode, UnlockKind, Vibration, VibrationStep};

use serde::Serialize;
use uuid::Uuid;

/// A Myo UUID from its 16-bit short id: `d506XXXX-a904-deb9-4748-2c7f4a124842`.
pub const fn myo_uuid(short: u16) -> Uuid {
    Uuid::from_u128(0xd506_0000_a904_deb9_4748_2c7f_4a12_4842 | ((short as u128) << 96))
}

/// A Bluetooth SIG UUID from its 16-bit id: `0000XXXX-0000-1000-8000-00805f9b34fb`.
pub const fn sig_uuid(short: u16) -> Uuid {
    Uuid::from_u128(0x0000_0000_0000_1000_8000_0080_5f9b_34fb | ((short as u128) << 96))
}

/// The control service: the one UUID the armband advertises, used to recognise it in a scan.
pub const CONTROL_SERVICE: Uuid = myo_uuid(0x0001);
/// Firmware info (serial number = MAC, SKU, …), read, 20 bytes.
pub const INFO_CHAR: Uuid = myo_uuid(0x0101);
/// Firmware version, read, 8 bytes.
pub const FIRMWARE_CHAR: Uuid = myo_uuid(0x0201);
/// The command characteristic (write with response).
pub const COMMAND_CHAR: Uuid = myo_uuid(0x0401);
/// IMU data, notify, 20 bytes at 50 Hz.
pub const IMU_CHAR: Uuid = myo_uuid(0x0402);
/// Motion events (taps), indicate.
pub const MOTION_CHAR: Uuid = myo_uuid(0x0502);
/// Classifier events (poses, sync), indicate.
pub const CLASSIFIER_CHAR: Uuid = myo_uuid(0x0103);
/// The four raw EMG characteristics, notify, 16 bytes each (two frames). All four are needed
/// for 200 Hz: each carries a quarter of the notifications.
pub const EMG_CHARS: [Uuid; 4] = [
    myo_uuid(0x0105),
    myo_uuid(0x0205),
    myo_uuid(0x0305),
    myo_uuid(0x0405),
];
/// SIG battery level, read + notify, 1 byte percent.
pub const BATTERY_CHAR: Uuid = sig_uuid(0x2a19);

/// Spacing of the two EMG frames of one notification, seconds (200 Hz).
pub const EMG_FRAME_SPACING_S: f64 = 0.005;
/// Quaternion scale of the IMU packet (raw / 16384 = unit quaternion component).
pub const ORIENTATION_SCALE: f64 = 16384.0;
/// Accelerometer scale (raw / 2048 = g).
pub const ACCELEROMETER_SCALE: f64 = 2048.0;
/// Gyroscope scale (raw / 16 = degrees per second).
pub const GYROSCOPE_SCALE: f64 = 16.0;

/// What a characteristic carries, for routing a notification to its decoder.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CharKind {
    /// One of the four EMG characteristics (index 0..4).
    Emg(u8),
    /// IMU data.
    Imu,
    /// Battery level.
    Battery,
    /// Firmware version.
    Firmware,
    /// Firmware info.
    Info,
    /// Classifier event.
    Classifier,
    /// Motion event.
    Motion,
}

/// `myo decode --kind NAME`. By hand, not derived: `Emg` carries its characteristic's index,
/// and the command line names one of each kind ([`CharKind::EACH`]) by [`CharKind::name`].
impl clap::ValueEnum for CharKind {
    fn value_variants<'a>() -> &'a [Self] {
        &CharKind::EACH
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(clap::builder::PossibleValue::new(self.name()))
    }
}

impl CharKind {
    /// The kind of a characteristic UUID, None for one this program does not use.
    pub fn of(uuid: Uuid) -> Option<CharKind> {
        if let Some(i) = EMG_CHARS.iter().position(|&u| u == uuid) {
            return Some(CharKind::Emg(i as u8));
        }
        Some(match uuid {
            IMU_CHAR => CharKind::Imu,
            BATTERY_CHAR => CharKind::Battery,
            FIRMWARE_CHAR => CharKind::Firmware,
            INFO_CHAR => CharKind::Info,
            CLASSIFIER_CHAR => CharKind::Classifier,
            MOTION_CHAR => CharKind::Motion,
            _ => return None,
        })
    }

    /// One of each kind (EMG as its first characteristic), in the order `myo decode` lists them.
    pub const EACH: [CharKind; 7] = [
        CharKind::Emg(0),
        CharKind::Imu,
        CharKind::Battery,
        CharKind::Firmware,
        CharKind::Info,
        CharKind::Classifier,
        CharKind::Motion,
    ];

    /// The name used in messages and on the command line (`myo decode --kind NAME`).
    pub fn name(self) -> &'static str {
        match self {
            CharKind::Emg(_) => "emg",
            CharKind::Imu => "imu",
            CharKind::Battery => "battery",
            CharKind::Firmware => "firmware",
            CharKind::Info => "info",
            CharKind::Classifier => "classifier",
            CharKind::Motion => "motion",
        }
    }
}

/// A notification or read value that could not be decoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// The value has the wrong number of bytes.
    #[error("{kind}: {got} bytes, expected {expected}")]
    Length {
        /// Characteristic name.
        kind: &'static str,
        /// Bytes received.
        got: usize,
        /// What the layout needs, in words (e.g. "16", "at least 3").
        expected: &'static str,
    },
    /// A field holds a code the protocol does not define.
    #[error("{kind}: {field} = {value} is not a known code")]
    Code {
        /// Characteristic name.
        kind: &'static str,
        /// Field name.
        field: &'static str,
        /// The value found.
        value: u16,
    },
}

fn exact(
    kind: &'static str,
    bytes: &[u8],
    n: usize,
    expected: &'static str,
) -> Result<(), DecodeError> {
    if bytes.len() == n {
        Ok(())
    } else {
        Err(DecodeError::Length {
            kind,
            got: bytes.len(),
            expected,
        })
    }
}

fn le_i16(b: &[u8], at: usize) -> i16 {
    i16::from_le_bytes([b[at], b[at + 1]])
}

fn le_u16(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([b[at], b[at + 1]])
}

/// One EMG notification: two consecutive frames of the eight pods' raw readings (−128..127),
/// the first 5 ms before the second.
pub type EmgPair = [[i8; 8]; 2];

/// Decode an EMG notification (16 bytes: `int8 sample1[8]`, `int8 sample2[8]`).
pub fn decode_emg(bytes: &[u8]) -> Result<EmgPair, DecodeError> {
    exact("emg", bytes, 16, "16")?;
    let frame = |k: usize| std::array::from_fn(|c| bytes[8 * k + c] as i8);
    Ok([frame(0), frame(1)])
}

/// One IMU packet in physical units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ImuData {
    /// Orientation quaternion (w, x, y, z), raw / 16384.
    pub quat: [f64; 4],
    /// Accelerometer, g (raw / 2048, range ±16 g).
    pub accel_g: [f64; 3],
    /// Gyroscope, degrees per second (raw / 16, range ±2000).
    pub gyro_dps: [f64; 3],
}

/// Decode an IMU notification (20 bytes: 4 × i16 quaternion, 3 × i16 accelerometer, 3 × i16
/// gyroscope).
pub fn decode_imu(bytes: &[u8]) -> Result<ImuData, DecodeError> {
    exact("imu", bytes, 20, "20")?;
    let v = |i: usize| f64::from(le_i16(bytes, 2 * i));
    Ok(ImuData {
        quat: std::array::from_fn(|i| v(i) / ORIENTATION_SCALE),
        accel_g: std::array::from_fn(|i| v(4 + i) / ACCELEROMETER_SCALE),
        gyro_dps: std::array::from_fn(|i| v(7 + i) / GYROSCOPE_SCALE),
    })
}

impl From<ImuData> for crate::signal::ImuSample {
    fn from(d: ImuData) -> Self {
        crate::signal::ImuSample {
            quat: d.quat,
            accel_g: d.accel_g,
            gyro_dps: d.gyro_dps,
        }
    }
}

/// Decode the battery level (1 byte, percent 0..=100).
pub fn decode_battery(bytes: &[u8]) -> Result<u8, DecodeError> {
    exact("battery", bytes, 1, "1")?;
    if bytes[0] > 100 {
        return Err(DecodeError::Code {
            kind: "battery",
            field: "percent",
            value: u16::from(bytes[0]),
        });
    }
    Ok(bytes[0])
}

/// The armband's firmware version.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct FirmwareVersion {
    /// Major version (0 is the old firmware that needs another start sequence; 1.x is current).
    pub major: u16,
    /// Minor version.
    pub minor: u16,
    /// Patch (build) number.
    pub patch: u16,
    /// Hardware revision: 0 unknown, 1 REV-C, 2 REV-D, 3 REV-S.
    pub hardware_rev: u16,
}

impl std::fmt::Display for FirmwareVersion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let rev = match self.hardware_rev {
            1 => "REV-C",
            2 => "REV-D",
            3 => "REV-S",
            _ => "rev ?",
        };
        write!(f, "{}.{}.{} {rev}", self.major, self.minor, self.patch)
    }
}

/// Decode the firmware version (8 bytes: major, minor, patch, hardware revision, u16 each).
pub fn decode_firmware(bytes: &[u8]) -> Result<FirmwareVersion, DecodeError> {
    exact("firmware", bytes, 8, "8")?;
    Ok(FirmwareVersion {
        major: le_u16(bytes, 0),
        minor: le_u16(bytes, 2),
        patch: le_u16(bytes, 4),
        hardware_rev: le_u16(bytes, 6),
    })
}

/// The firmware info characteristic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct FirmwareInfo {
    /// Serial number; reversed it is the Bluetooth address.
    pub serial_number: [u8; 6],
    /// Pose that unlocks the armband (classifier pose code).
    pub unlock_pose: u16,
    /// Active classifier: 0 built-in, 1 custom.
    pub active_classifier_type: u8,
    /// Index of the active classifier.
    pub active_classifier_index: u8,
    /// Whether a custom classifier is stored.
    pub has_custom_classifier: bool,
    /// Whether the armband streams with indications instead of notifications.
    pub stream_indicating: bool,
    /// Colour: 0 unknown, 1 black, 2 white.
    pub sku: u8,
}

impl FirmwareInfo {
    /// The Bluetooth address (the serial number reversed), `AA:BB:CC:DD:EE:FF`.
    pub fn mac(&self) -> String {
        let s = self.serial_number;
        format!(
            "{:02X}:{:02X}:{:02X}:{:02X}:{:02X}:{:02X}",
            s[5], s[4], s[3], s[2], s[1], s[0]
        )
    }
}

/// Decode firmware info (20 bytes; the 7 reserved bytes at the end may be missing).
pub fn decode_info(bytes: &[u8]) -> Result<FirmwareInfo, DecodeError> {
    if !(13..=20).contains(&bytes.len()) {
        return Err(DecodeError::Length {
            kind: "info",
            got: bytes.len(),
            expected: "13 to 20",
        });
    }
    Ok(FirmwareInfo {
        serial_number: std::array::from_fn(|i| bytes[i]),
        unlock_pose: le_u16(bytes, 6),
        active_classifier_type: bytes[8],
        active_classifier_index: bytes[9],
        has_custom_classifier: bytes[10] != 0,
        stream_indicating: bytes[11] != 0,
        sku: bytes[12],
    })
}

/// The arm the armband is synced to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Arm {
    /// Right arm (1).
    Right,
    /// Left arm (2).
    Left,
    /// Unknown (0xff or any other code).
    Unknown,
}

/// Which way the armband's +x axis points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum XDirection {
    /// Toward the wrist (1).
    TowardWrist,
    /// Toward the elbow (2).
    TowardElbow,
    /// Unknown.
    Unknown,
}

/// The armband's own classifier poses (not used for control: this program recognises gestures
/// itself, with the classifier off).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Pose {
    /// 0.
    Rest,
    /// 1.
    Fist,
    /// 2.
    WaveIn,
    /// 3.
    WaveOut,
    /// 4.
    FingersSpread,
    /// 5.
    DoubleTap,
    /// 0xffff.
    Unknown,
}

/// A classifier event (indicate).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ClassifierEvent {
    /// The sync gesture was performed.
    ArmSynced {
        /// Which arm.
        arm: Arm,
        /// Orientation on the arm.
        x_direction: XDirection,
    },
    /// The armband was taken off.
    ArmUnsynced,
    /// A pose.
    Pose {
        /// The pose.
        pose: Pose,
    },
    /// Unlocked.
    Unlocked,
    /// Locked.
    Locked,
    /// The sync gesture failed (1: too hard).
    SyncFailed {
        /// Reason code.
        reason: u8,
    },
}

/// Decode a classifier event: 3 bytes per `myohw.h`, 6 on the wire; parsed by type, anything
/// from 3 bytes up accepted (bytes past the union are padding).
pub fn decode_classifier(bytes: &[u8]) -> Result<ClassifierEvent, DecodeError> {
    if bytes.len() < 3 {
        return Err(DecodeError::Length {
            kind: "classifier",
            got: bytes.len(),
            expected: "at least 3",
        });
    }
    Ok(match bytes[0] {
        1 => ClassifierEvent::ArmSynced {
            arm: match bytes[1] {
                1 => Arm::Right,
                2 => Arm::Left,
                _ => Arm::Unknown,
            },
            x_direction: match bytes[2] {
                1 => XDirection::TowardWrist,
                2 => XDirection::TowardElbow,
                _ => XDirection::Unknown,
            },
        },
        2 => ClassifierEvent::ArmUnsynced,
        3 => {
            let code = le_u16(bytes, 1);
            let pose = match code {
                0 => Pose::Rest,
                1 => Pose::Fist,
                2 => Pose::WaveIn,
                3 => Pose::WaveOut,
                4 => Pose::FingersSpread,
                5 => Pose::DoubleTap,
                0xffff => Pose::Unknown,
                other => {
                    return Err(DecodeError::Code {
                        kind: "classifier",
                        field: "pose",
                        value: other,
                    })
                }
            };
            ClassifierEvent::Pose { pose }
        }
        4 => ClassifierEvent::Unlocked,
        5 => ClassifierEvent::Locked,
        6 => ClassifierEvent::SyncFailed { reason: bytes[1] },
        other => {
            return Err(DecodeError::Code {
                kind: "classifier",
                field: "type",
                value: u16::from(other),
            })
        }
    })
}

/// A motion event (indicate): a tap.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct MotionEvent {
    /// Event type (0: tap).
    pub kind: u8,
    /// Tap direction code.
    pub tap_direction: u8,
    /// Number of taps.
    pub tap_count: u8,
}

/// Decode a motion event (3 bytes, more accepted as padding).
pub fn decode_motion(bytes: &[u8]) -> Result<MotionEvent, DecodeError> {
    if bytes.len() < 3 {
        return Err(DecodeError::Length {
            kind: "motion",
            got: bytes.len(),
            expected: "at least 3",
        });
    }
    Ok(MotionEvent {
        kind: bytes[0],
        tap_direction: bytes[1],
        tap_count: bytes[2],
    })
}

/// Any decoded value, for tools that decode by kind (`myopilot myo decode`).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Decoded {
    /// Two EMG frames.
    Emg(EmgPair),
    /// An IMU packet.
    Imu(ImuData),
    /// Battery percent.
    Battery(u8),
    /// Firmware version.
    Firmware(FirmwareVersion),
    /// Firmware info.
    Info(FirmwareInfo),
    /// Classifier event.
    Classifier(ClassifierEvent),
    /// Motion event.
    Motion(MotionEvent),
}

/// Decode `bytes` as characteristic `kind`.
pub fn decode(kind: CharKind, bytes: &[u8]) -> Result<Decoded, DecodeError> {
    Ok(match kind {
        CharKind::Emg(_) => Decoded::Emg(decode_emg(bytes)?),
        CharKind::Imu => Decoded::Imu(decode_imu(bytes)?),
        CharKind::Battery => Decoded::Battery(decode_battery(bytes)?),
        CharKind::Firmware => Decoded::Firmware(decode_firmware(bytes)?),
        CharKind::Info => Decoded::Info(decode_info(bytes)?),
        CharKind::Classifier => Decoded::Classifier(decode_classifier(bytes)?),
        CharKind::Motion => Decoded::Motion(decode_motion(bytes)?),
    })
}

/// Parse a hex string (spaces, colons and a `0x` prefix allowed), for captured bytes on the
/// command line.
pub fn parse_hex(text: &str) -> Result<Vec<u8>, String> {
    let t = text.trim();
    let t = t
        .strip_prefix("0x")
        .or_else(|| t.strip_prefix("0X"))
        .unwrap_or(t);
    let digits: Vec<char> = t
        .chars()
        .filter(|c| !c.is_whitespace() && *c != ':' && *c != '-')
        .collect();
    if !digits.len().is_multiple_of(2) {
        return Err(format!(
            "{} hex digits: bytes need an even number",
            digits.len()
        ));
    }
    digits
        .chunks(2)
        .map(|p| {
            let s: String = p.iter().collect();
            u8::from_str_radix(&s, 16).map_err(|_| format!("{s:?} is not a hex byte"))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hex(s: &str) -> Vec<u8> {
        parse_hex(s).unwrap()
    }

    #[test]
    fn uuids_follow_the_myohw_base() {
        assert_eq!(
            CONTROL_SERVICE.to_string(),
            "d5060001-a904-deb9-4748-2c7f4a124842"
        );
        assert_eq!(
            EMG_CHARS[3].to_string(),
            "d5060405-a904-deb9-4748-2c7f4a124842"
        );
        assert_eq!(IMU_CHAR.to_string(), "d5060402-a904-deb9-4748-2c7f4a124842");
        assert_eq!(
            BATTERY_CHAR.to_string(),
            "00002a19-0000-1000-8000-00805f9b34fb"
        );
        // The header's byte array, reversed, is the UUID.
        let mut base = [
            0x42u8, 0x48, 0x12, 0x4a, 0x7f, 0x2c, 0x48, 0x47, 0xb9, 0xde, 0x04, 0xa9, 0x01, 0x00,
            0x06, 0xd5,
        ];
        base.reverse();
        assert_eq!(Uuid::from_bytes(base), CONTROL_SERVICE);
        assert_eq!(CharKind::of(EMG_CHARS[2]), Some(CharKind::Emg(2)));
        assert_eq!(CharKind::of(CONTROL_SERVICE), None);
    }

    #[test]
    fn emg_vector_from_dl_myo() {
        let pair = decode_emg(&hex("090d01fefefefa0206e9fcfdfcfe0502")).unwrap();
        assert_eq!(pair[0], [9, 13, 1, -2, -2, -2, -6, 2]);
        assert_eq!(pair[1], [6, -23, -4, -3, -4, -2, 5, 2]);
        assert!(matches!(
            decode_emg(&[0; 15]),
            Err(DecodeError::Length { got: 15, .. })
        ));
    }

    #[test]
    fn imu_vector_from_dl_myo() {
        let d = decode_imu(&hex("3e2eab2be5f824004e01bd0757000300f5fffcff")).unwrap();
        assert_eq!(
            d.quat,
            [
                0.7225341796875,
                0.68231201171875,
                -0.11102294921875,
                0.002197265625
            ]
        );
        assert_eq!(d.accel_g, [0.1630859375, 0.96728515625, 0.04248046875]);
        assert_eq!(d.gyro_dps, [0.1875, -0.6875, -0.25]);
    }

    #[test]
    fn firmware_and_info_vectors() {
        let v = decode_firmware(&hex("01000500b2070200")).unwrap();
        assert_eq!((v.major, v.minor, v.patch, v.hardware_rev), (1, 5, 1970, 2));
        assert_eq!(v.to_string(), "1.5.1970 REV-D");
        let info = decode_info(&hex("8e3294853bd2050000000100000000000000000000")[..20]).unwrap();
        assert_eq!(info.mac(), "D2:3B:85:94:32:8E");
        assert_eq!(info.unlock_pose, 5);
        assert!(info.has_custom_classifier);
        assert!(!info.stream_indicating);
        assert!(decode_info(&[0; 12]).is_err());
    }

    #[test]
    fn classifier_and_motion_vectors() {
        assert_eq!(
            decode_classifier(&hex("030100000000")).unwrap(),
            ClassifierEvent::Pose { pose: Pose::Fist }
        );
        assert_eq!(
            decode_classifier(&hex("01010202d708")).unwrap(),
            ClassifierEvent::ArmSynced {
                arm: Arm::Right,
                x_direction: XDirection::TowardElbow
            }
        );
        // The 3-byte form of the header is accepted too.
        assert_eq!(
            decode_classifier(&hex("030300")).unwrap(),
            ClassifierEvent::Pose {
                pose: Pose::WaveOut
            }
        );
        assert!(matches!(
            decode_classifier(&hex("090000")),
            Err(DecodeError::Code { field: "type", .. })
        ));
        let m = decode_motion(&hex("000201")).unwrap();
        assert_eq!((m.kind, m.tap_direction, m.tap_count), (0, 2, 1));
    }

    #[test]
    fn battery_is_a_percentage() {
        assert_eq!(decode_battery(&[87]), Ok(87));
        assert!(decode_battery(&[101]).is_err());
        assert!(decode_battery(&[]).is_err());
    }

    #[test]
    fn hex_parsing_names_the_problem() {
        assert_eq!(parse_hex("0x01 02:0a").unwrap(), vec![1, 2, 10]);
        assert!(parse_hex("123").unwrap_err().contains("even"));
        assert!(parse_hex("zz").unwrap_err().contains("zz"));
    }
}
