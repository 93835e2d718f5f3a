//! The Myo armband over Bluetooth LE: the protocol as pure functions ([`protocol`]), host-side
//! time and rate monitoring ([`timing`]), the transport trait ([`transport`]) with its btleplug
//! implementation ([`ble`]) and an in-memory fake ([`fake`]), the driver ([`driver`]) that keeps
//! an armband streaming, a survey of the armbands in range ([`survey`]) and headless recording
//! ([`record`]).
//!
//! Facts (UUIDs, layouts, quirks, what users of other Myo libraries run into) are in
//! `../shared/docs/myo-ble-and-xbee.md`; how this module answers each is in
//! `docs/ARCHITECTURE.md`.

pub mod ble;
pub mod driver;
pub mod fake;
pub mod live;
pub mod protocol;
pub mod record;
pub mod timing;
pub mod transport;

pub use driver::{ArmbandEvent, DeviceSummary, DriverCommand, DriverConfig, LinkState};
pub use live::LiveArmband;
pub use transport::{Advert, Transport, TransportError};

use protocol::{FirmwareVersion, BATTERY_CHAR, FIRMWARE_CHAR};
use std::time::Duration;

/// One armband found by [`survey`].
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceReport {
    /// What it advertised.
    pub advert: Advert,
    /// Battery percent, when it could be read.
    pub battery: Option<u8>,
    /// Firmware version, when it could be read.
    pub firmware: Option<FirmwareVersion>,
    /// Why the details are missing, when they are.
    pub note: Option<String>,
}

impl DeviceReport {
    /// Signal strength for a table, "-60 dBm" or "?".
    pub fn rssi_text(&self) -> String {
        self.advert
            .rssi
            .map(|r| format!("{r} dBm"))
            .unwrap_or_else(|| "?".into())
    }

    /// Battery for a table, "87 %" or "?".
    pub fn battery_text(&self) -> String {
        self.battery
            .map(|b| format!("{b} %"))
            .unwrap_or_else(|| "?".into())
    }

    /// Firmware for a table, "1.5.1970 REV-D" or "?".
    pub fn firmware_text(&self) -> String {
        self.firmware
            .map(|f| f.to_string())
            .unwrap_or_else(|| "?".into())
    }
}

/// The Myo armbands in range: scan for `window`, keep only devices that advertise the control
/// service, and connect to each briefly (limit `op` per call) to read its battery and firmware.
pub async fn survey<T: Transport>(
    transport: &T,
    window: Duration,
    op: Duration,
) -> Result<Vec<DeviceReport>, TransportError> {
    let adverts = transport.scan(window).await?;
    let mut out = Vec::new();
    for advert in adverts.into_iter().filter(Advert::is_myo) {
        let id = advert.id.as_str();
        let details = async {
            tokio::time::timeout(op, transport.connect(id))
                .await
                .map_err(|_| "connect timed out".to_string())?
                .map_err(|e| e.to_string())?;
            let read = |c| async move {
                tokio::time::timeout(op, transport.read(id, c))
                    .await
                    .ok()
                    .and_then(Result::ok)
            };
            let chars = tokio::time::timeout(op, transport.discover(id))
                .await
                .map_err(|_| "discover timed out".to_string())?
                .map_err(|e| e.to_string())?;
            let battery = match chars.contains(&BATTERY_CHAR) {
                true => read(BATTERY_CHAR)
                    .await
                    .and_then(|b| protocol::decode_battery(&b).ok()),
                false => None,
            };
            let firmware = read(FIRMWARE_CHAR)
                .await
                .and_then(|b| protocol::decode_firmware(&b).ok());
            Ok::<_, String>((battery, firmware))
        }
        .await;
        let _ = tokio::time::timeout(op, transport.disconnect(&advert.id)).await;
        out.push(match details {
            Ok((battery, firmware)) => DeviceReport {
                advert,
                battery,
                firmware,
                note: None,
            },
            Err(note) => DeviceReport {
                advert,
                battery: None,
                firmware: None,
                note: Some(note),
            },
        });
    }
    Ok(out)
}
