//! [`Transport`] over btleplug: the real radio. Kept thin on purpose (the driver's logic is
//! tested against the fake); what it adds is what btleplug leaves to its users:
//! - notifications are drained in their own task into an unbounded queue, stamped on arrival
//!   (btleplug's per-peripheral channel holds 16 and drops silently when a consumer lags);
//! - disconnects come from the adapter's event stream, filtered to this device;
//! - btleplug's errors become [`TransportError`]s that say how to fix them.

use super::protocol::CONTROL_SERVICE;
use super::transport::{Advert, LinkEvent, Transport, TransportError};
use btleplug::api::{
    Central, CentralEvent, CentralState, Characteristic, Manager as _, Peripheral as _, ScanFilter,
    WriteType,
};
use btleplug::platform::{Adapter, Manager, Peripheral};
use futures::StreamExt;
use std::collections::HashMap;
use std::sync::Mutex;
use std::time::Duration;
use tokio::sync::mpsc::{unbounded_channel, UnboundedReceiver};
use tokio::time::Instant;
use uuid::Uuid;

/// The first Bluetooth adapter of this machine, through btleplug.
pub struct BleTransport {
    adapter: Adapter,
    peripherals: Mutex<HashMap<String, Peripheral>>,
}

/// btleplug's error in this program's words.
pub fn map_error(e: btleplug::Error) -> TransportError {
    match e {
        btleplug::Error::PermissionDenied => TransportError::PermissionDenied,
        btleplug::Error::NoAdapterAvailable => TransportError::NoAdapter,
        btleplug::Error::DeviceNotFound => TransportError::NotFound("the armband".into()),
        btleplug::Error::NotConnected => TransportError::NotConnected("the armband".into()),
        btleplug::Error::TimedOut(d) => TransportError::Timeout {
            what: "Bluetooth".into(),
            seconds: d.as_secs_f64(),
        },
        other => {
            let text = other.to_string();
            let lower = text.to_lowercase();
            if lower.contains("d-bus")
                || lower.contains("dbus")
                || lower.contains("org.freedesktop")
                || lower.contains("no such file")
                || lower.contains("bluez")
            {
                TransportError::ServiceUnavailable(text)
            } else if lower.contains("not ready") || lower.contains("powered") {
                TransportError::PoweredOff
            } else if lower.contains("permission") || lower.contains("not authorized") {
                TransportError::PermissionDenied
            } else {
                TransportError::Other(text)
            }
        }
    }
}

impl BleTransport {
    /// Opens the first adapter. Fails with a fixable message when there is no Bluetooth stack,
    /// no adapter, no permission, or the adapter is off.
    pub async fn new() -> Result<BleTransport, TransportError> {
        let manager = Manager::new().await.map_err(map_error)?;
        let adapter = manager
            .adapters()
            .await
            .map_err(map_error)?
            .into_iter()
            .next()
            .ok_or(TransportError::NoAdapter)?;
        if let Ok(CentralState::PoweredOff) = adapter.adapter_state().await {
            return Err(TransportError::PoweredOff);
        }
        Ok(BleTransport {
            adapter,
            peripherals: Mutex::new(HashMap::new()),
        })
    }

    fn peripheral(&self, id: &str) -> Result<Peripheral, TransportError> {
        let map = self.peripherals.lock().unwrap_or_else(|p| p.into_inner());
        map.get(id)
            .cloned()
            .ok_or_else(|| TransportError::NotFound(id.to_string()))
    }

    fn characteristic(p: &Peripheral, uuid: Uuid) -> Result<Characteristic, TransportError> {
        p.characteristics()
            .into_iter()
            .find(|c| c.uuid == uuid)
            .ok_or_else(|| TransportError::MissingCharacteristic {
                device: p.address().to_string(),
                uuid,
            })
    }
}

impl Transport for BleTransport {
    async fn scan(&self, window: Duration) -> Result<Vec<Advert>, TransportError> {
        self.adapter
            .start_scan(ScanFilter {
                services: vec![CONTROL_SERVICE],
            })
            .await
            .map_err(map_error)?;
        tokio::time::sleep(window).await;
        let found = self.adapter.peripherals().await.map_err(map_error);
        let _ = self.adapter.stop_scan().await;
        let mut out = Vec::new();
        for p in found? {
            let Ok(Some(props)) = p.properties().await else {
                continue;
            };
            let id = p.id().to_string();
            // macOS hides addresses (all zeros): the system id stands in.
            let mac = (props.address.into_inner() != [0; 6]).then(|| props.address.to_string());
            out.push(Advert {
                id: id.clone(),
                mac,
                name: props.local_name.or(props.advertisement_name),
                rssi: props.rssi,
                services: props.services,
            });
            self.peripherals
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .insert(id, p);
        }
        Ok(out)
    }

    async fn connect(&self, id: &str) -> Result<(), TransportError> {
        let p = self.peripheral(id)?;
        if !p.is_connected().await.unwrap_or(false) {
            p.connect().await.map_err(map_error)?;
        }
        Ok(())
    }

    async fn discover(&self, id: &str) -> Result<Vec<Uuid>, TransportError> {
        let p = self.peripheral(id)?;
        p.discover_services().await.map_err(map_error)?;
        Ok(p.characteristics().into_iter().map(|c| c.uuid).collect())
    }

    async fn subscribe(&self, id: &str, uuid: Uuid) -> Result<(), TransportError> {
        let p = self.peripheral(id)?;
        let c = Self::characteristic(&p, uuid)?;
        p.subscribe(&c).await.map_err(map_error)
    }

    async fn read(&self, id: &str, uuid: Uuid) -> Result<Vec<u8>, TransportError> {
        let p = self.peripheral(id)?;
        let c = Self::characteristic(&p, uuid)?;
        p.read(&c).await.map_err(map_error)
    }

    async fn write(&self, id: &str, uuid: Uuid, bytes: &[u8]) -> Result<(), TransportError> {
        let p = self.peripheral(id)?;
        let c = Self::characteristic(&p, uuid)?;
        p.write(&c, bytes, WriteType::WithResponse)
            .await
            .map_err(map_error)
    }

    async fn events(&self, id: &str) -> Result<UnboundedReceiver<LinkEvent>, TransportError> {
        let p = self.peripheral(id)?;
        let (tx, rx) = unbounded_channel();
        let mut notifications = p.notifications().await.map_err(map_error)?;
        let mut central = self.adapter.events().await.map_err(map_error)?;
        let this = p.id();
        let ntx = tx.clone();
        // The drain: nothing slow in here, so btleplug's 16-slot buffer never fills.
        tokio::spawn(async move {
            while let Some(n) = notifications.next().await {
                let event = LinkEvent::Notification {
                    uuid: n.uuid,
                    value: n.value,
                    at: Instant::now(),
                };
                if ntx.send(event).is_err() {
                    break;
                }
            }
        });
        tokio::spawn(async move {
            while let Some(ev) = central.next().await {
                if let CentralEvent::DeviceDisconnected(gone) = ev {
                    if gone == this {
                        let _ = tx.send(LinkEvent::Disconnected { at: Instant::now() });
                        break;
                    }
                }
                if tx.is_closed() {
                    break;
                }
            }
        });
        Ok(rx)
    }

    async fn disconnect(&self, id: &str) -> Result<(), TransportError> {
        let p = self.peripheral(id)?;
        p.disconnect().await.map_err(map_error)
    }
}
