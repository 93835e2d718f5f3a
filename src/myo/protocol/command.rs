//! The commands written to the Myo's command characteristic (`[id][payload size][payload]`)
//! and the modes they set; re-exported from [`super`].

/// EMG streaming mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EmgMode {
    /// No EMG (0x00).
    None = 0x00,
    /// Power-line filtered EMG, 200 Hz (0x02).
    Filtered = 0x02,
    /// Raw, unfiltered EMG, 200 Hz (0x03): what this program uses, as the paper's data do.
    Raw = 0x03,
}

/// IMU streaming mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImuMode {
    /// No IMU (0x00).
    None = 0x00,
    /// IMU data, 50 Hz (0x01).
    Data = 0x01,
    /// Motion events only (0x02).
    Events = 0x02,
    /// Data and events (0x03).
    All = 0x03,
    /// Raw IMU (0x04).
    Raw = 0x04,
}

/// Sleep behaviour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SleepMode {
    /// Sleeps when idle or unworn (0).
    Normal = 0,
    /// Never sleeps while connected (1); without it the armband drops the link within ~30 s.
    NeverSleep = 1,
}

/// Vibration lengths of the `vibrate` command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Vibration {
    /// None (0).
    None = 0,
    /// Short (1).
    Short = 1,
    /// Medium (2).
    Medium = 2,
    /// Long (3).
    Long = 3,
}

/// Unlock behaviour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UnlockKind {
    /// Lock now (0).
    Lock = 0,
    /// Unlock for a while (1).
    Timed = 1,
    /// Stay unlocked (2).
    Hold = 2,
}

/// One step of a `vibrate2` pattern.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct VibrationStep {
    /// Duration, milliseconds.
    pub duration_ms: u16,
    /// Strength, 0 (off) to 255.
    pub strength: u8,
}

/// A command for the command characteristic: `[id][payload size][payload]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    /// Start/stop streaming (id 0x01): EMG, IMU and classifier modes.
    SetMode {
        /// EMG mode.
        emg: EmgMode,
        /// IMU mode.
        imu: ImuMode,
        /// Classifier on.
        classifier: bool,
    },
    /// Vibrate (0x03).
    Vibrate(Vibration),
    /// Switch off until charged (0x04). The armband cannot be woken over BLE after this.
    DeepSleep,
    /// Custom vibration pattern of six steps (0x07).
    Vibrate2([VibrationStep; 6]),
    /// Sleep mode (0x09).
    SetSleepMode(SleepMode),
    /// Unlock (0x0a).
    Unlock(UnlockKind),
    /// Notify the user that an action was recognised (0x0b, single).
    UserAction,
}

impl Command {
    /// Raw EMG + IMU data, classifier off: what the driver streams with (`01 03 03 01 00`).
    pub const STREAM_RAW: Command = Command::SetMode {
        emg: EmgMode::Raw,
        imu: ImuMode::Data,
        classifier: false,
    };
    /// Everything off (`01 03 00 00 00`).
    pub const STREAM_OFF: Command = Command::SetMode {
        emg: EmgMode::None,
        imu: ImuMode::None,
        classifier: false,
    };

    /// The bytes written to the command characteristic.
    pub fn encode(&self) -> Vec<u8> {
        let (id, payload): (u8, Vec<u8>) = match *self {
            Command::SetMode {
                emg,
                imu,
                classifier,
            } => (0x01, vec![emg as u8, imu as u8, u8::from(classifier)]),
            Command::Vibrate(v) => (0x03, vec![v as u8]),
            Command::DeepSleep => (0x04, vec![]),
            Command::Vibrate2(steps) => (
                0x07,
                steps
                    .iter()
                    .flat_map(|s| {
                        let d = s.duration_ms.to_le_bytes();
                        [d[0], d[1], s.strength]
                    })
                    .collect(),
            ),
            Command::SetSleepMode(m) => (0x09, vec![m as u8]),
            Command::Unlock(u) => (0x0a, vec![u as u8]),
            Command::UserAction => (0x0b, vec![0]),
        };
        let mut out = Vec::with_capacity(2 + payload.len());
        out.push(id);
        out.push(payload.len() as u8);
        out.extend(payload);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::myo::protocol::parse_hex;

    fn hex(s: &str) -> Vec<u8> {
        parse_hex(s).unwrap()
    }

    #[test]
    fn commands_match_the_peers_byte_strings() {
        assert_eq!(Command::STREAM_RAW.encode(), hex("0103030100"));
        assert_eq!(Command::STREAM_OFF.encode(), hex("0103000000"));
        assert_eq!(
            Command::SetSleepMode(SleepMode::NeverSleep).encode(),
            hex("090101")
        );
        assert_eq!(
            Command::SetSleepMode(SleepMode::Normal).encode(),
            hex("090100")
        );
        assert_eq!(Command::Vibrate(Vibration::Short).encode(), hex("030101"));
        assert_eq!(Command::DeepSleep.encode(), hex("0400"));
        assert_eq!(Command::Unlock(UnlockKind::Hold).encode(), hex("0a0102"));
        assert_eq!(Command::UserAction.encode(), hex("0b0100"));
        let mut steps = [VibrationStep::default(); 6];
        steps[0] = VibrationStep {
            duration_ms: 0x0190,
            strength: 255,
        };
        let v2 = Command::Vibrate2(steps).encode();
        assert_eq!(v2.len(), 20);
        assert_eq!(&v2[..5], &[0x07, 18, 0x90, 0x01, 0xff]);
    }
}
