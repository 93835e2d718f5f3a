//! The small surface of Bluetooth LE the driver needs, as a trait: scan, connect, discover,
//! subscribe, read, write, a stream of notifications and link events, disconnect.
//!
//! Two implementations: [`super::ble::BleTransport`] (btleplug, the real radio) and
//! [`super::fake::FakeArmband`] (in memory, simulated time, injectable faults), so the driver's
//! logic is tested without a radio and the btleplug code stays thin.

use std::future::Future;
use std::time::Duration;
use tokio::sync::mpsc::UnboundedReceiver;
use tokio::time::Instant;
use uuid::Uuid;

/// A device seen in a scan.
#[derive(Debug, Clone, PartialEq)]
pub struct Advert {
    /// The transport's identifier for connecting (the address on Linux and Windows, a system
    /// UUID on macOS).
    pub id: String,
    /// Bluetooth address, `AA:BB:CC:DD:EE:FF`, when the platform shows it.
    pub mac: Option<String>,
    /// Advertised or GAP name.
    pub name: Option<String>,
    /// Signal strength, dBm.
    pub rssi: Option<i16>,
    /// Advertised service UUIDs.
    pub services: Vec<Uuid>,
}

impl Advert {
    /// True when the device advertises the Myo control service. Scan filters are not to be
    /// trusted (BlueZ merges every client's filters), so the driver checks each device itself.
    pub fn is_myo(&self) -> bool {
        self.services.contains(&super::protocol::CONTROL_SERVICE)
    }

    /// True when `wanted` (a MAC, any case, or a name) names this device.
    pub fn matches(&self, wanted: &str) -> bool {
        let w = wanted.trim();
        self.id.eq_ignore_ascii_case(w)
            || self
                .mac
                .as_deref()
                .is_some_and(|m| m.eq_ignore_ascii_case(w))
            || self.name.as_deref() == Some(w)
    }

    /// How the device is shown to the operator: name and address.
    pub fn label(&self) -> String {
        let name = self.name.as_deref().unwrap_or("Myo");
        format!("{name} {}", self.mac.as_deref().unwrap_or(&self.id))
    }
}

/// What the link delivers after a connection, in arrival order.
#[derive(Debug, Clone, PartialEq)]
pub enum LinkEvent {
    /// A notification (or indication) of a subscribed characteristic.
    Notification {
        /// The characteristic.
        uuid: Uuid,
        /// Its value.
        value: Vec<u8>,
        /// Host arrival time (stamped where the transport first sees it).
        at: Instant,
    },
    /// The link dropped.
    Disconnected {
        /// When the transport noticed.
        at: Instant,
    },
}

/// Why a Bluetooth operation failed. Each message says what is missing and how to fix it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TransportError {
    /// No Bluetooth adapter.
    #[error("Bluetooth: no adapter found — plug in a Bluetooth 4.0+ (LE) adapter or enable the built-in one; replay still works (`--source replay FILE`)")]
    NoAdapter,
    /// The adapter is powered off.
    #[error(
        "Bluetooth is off — turn it on (`bluetoothctl power on`, or the system's Bluetooth switch)"
    )]
    PoweredOff,
    /// The system Bluetooth service is not reachable.
    #[error("Bluetooth unreachable ({0}): on Linux start BlueZ 5 and the system D-Bus (`systemctl start bluetooth`)")]
    ServiceUnavailable(String),
    /// The operating system refused access.
    #[error("Bluetooth: permission denied — on Linux join the `bluetooth` group (or allow BlueZ in its D-Bus policy); on macOS allow Bluetooth for the terminal (Settings > Privacy)")]
    PermissionDenied,
    /// No such device (not in range, or not scanned yet).
    #[error(
        "Bluetooth: device {0} not found (out of range, asleep, or connected to another host)"
    )]
    NotFound(String),
    /// An operation needed a connection that is not there.
    #[error("Bluetooth: {0} is not connected")]
    NotConnected(String),
    /// An operation took too long.
    #[error("Bluetooth: {what} timed out after {seconds:.1} s")]
    Timeout {
        /// The operation.
        what: String,
        /// The limit, seconds.
        seconds: f64,
    },
    /// The device lacks a characteristic the driver needs: not a Myo, or old firmware.
    #[error("Bluetooth: {device} has no characteristic {uuid} — not a Myo armband, or firmware older than 1.0")]
    MissingCharacteristic {
        /// The device.
        device: String,
        /// The missing characteristic.
        uuid: Uuid,
    },
    /// Anything else the Bluetooth stack reported.
    #[error("Bluetooth: {0}")]
    Other(String),
}

impl TransportError {
    /// True for errors no retry can fix (no adapter, powered off, no service, no permission):
    /// the driver reports them and stops instead of looping.
    pub fn is_fatal(&self) -> bool {
        matches!(
            self,
            TransportError::NoAdapter
                | TransportError::PoweredOff
                | TransportError::ServiceUnavailable(_)
                | TransportError::PermissionDenied
        )
    }
}

/// Bluetooth LE as the driver uses it. Identifiers are [`Advert::id`]s.
pub trait Transport: Send + Sync + 'static {
    /// Devices seen during a scan of `window` (implementations filter on the Myo control
    /// service where they can; callers must not rely on it).
    fn scan(
        &self,
        window: Duration,
    ) -> impl Future<Output = Result<Vec<Advert>, TransportError>> + Send;
    /// Connect.
    fn connect(&self, id: &str) -> impl Future<Output = Result<(), TransportError>> + Send;
    /// Discover services; the characteristic UUIDs found.
    fn discover(&self, id: &str) -> impl Future<Output = Result<Vec<Uuid>, TransportError>> + Send;
    /// Enable notifications (or indications) of a characteristic.
    fn subscribe(
        &self,
        id: &str,
        characteristic: Uuid,
    ) -> impl Future<Output = Result<(), TransportError>> + Send;
    /// Read a characteristic.
    fn read(
        &self,
        id: &str,
        characteristic: Uuid,
    ) -> impl Future<Output = Result<Vec<u8>, TransportError>> + Send;
    /// Write a characteristic, with response.
    fn write(
        &self,
        id: &str,
        characteristic: Uuid,
        bytes: &[u8],
    ) -> impl Future<Output = Result<(), TransportError>> + Send;
    /// The device's notifications and link events from now on, drained by the transport in its
    /// own task into an unbounded queue, so a slow consumer never costs a sample.
    fn events(
        &self,
        id: &str,
    ) -> impl Future<Output = Result<UnboundedReceiver<LinkEvent>, TransportError>> + Send;
    /// Disconnect.
    fn disconnect(&self, id: &str) -> impl Future<Output = Result<(), TransportError>> + Send;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows `text` takes, word-wrapped at `width` columns (as the console's message line wraps).
    fn rows(text: &str, width: usize) -> usize {
        let (mut rows, mut used) = (1, 0);
        for word in text.split(' ') {
            let w = word.chars().count();
            if used > 0 && used + 1 + w > width {
                rows += 1;
                used = w;
            } else {
                used += w + usize::from(used > 0);
            }
        }
        rows
    }

    #[test]
    fn a_fatal_error_and_the_fall_back_fit_the_message_rows_at_80_columns() {
        // The console shows "{err} — replaying the bundled demo (O opens a session)" on up to
        // three rows: at 80×24 the D-Bus error cut off what happens next.
        for e in [
            TransportError::NoAdapter,
            TransportError::PoweredOff,
            TransportError::ServiceUnavailable(
                "Failed to connect to socket /run/dbus/system_bus_socket: No such file or directory"
                    .into(),
            ),
            TransportError::PermissionDenied,
        ] {
            assert!(e.is_fatal());
            let msg = format!("{e} — replaying the bundled demo (O opens a session)");
            assert!(rows(&msg, 80) <= 3, "{} rows: {msg}", rows(&msg, 80));
        }
    }
}
