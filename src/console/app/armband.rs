//! The live armband from the console: scanning for one, connecting and letting it go, each on
//! a worker; the source change disarms first.

use super::*;

impl App {
    /// Use the live armband from now on (replay and synthetic sources rest).
    pub fn use_live(&mut self, live: crate::myo::LiveArmband) {
        self.interlock(Change::Source);
        self.flight.use_live(live);
        self.say("armband: starting Bluetooth");
    }

    /// Start a background scan for armbands (a job); the picker opens when it reports.
    pub(super) fn scan_armbands(&mut self) {
        use jobs::{JobKind, JobResult, Running};
        if self.config.deterministic {
            self.say("armband: not available in scripted runs");
            return;
        }
        if self.jobs.get(JobKind::ArmbandScan).is_some() {
            self.say("still scanning for armbands");
            return;
        }
        let job = Running::new(
            JobKind::ArmbandScan,
            "scanning for Myo armbands (about 3 s)",
            "",
            self.clock_s,
        );
        self.start_job(job, || {
            JobResult::ArmbandScan(
                tokio::runtime::Builder::new_current_thread()
                    .enable_all()
                    .build()
                    .map_err(|e| crate::myo::TransportError::Other(e.to_string()))
                    .and_then(|rt| {
                        rt.block_on(async {
                            let t = crate::myo::ble::BleTransport::new().await?;
                            crate::myo::survey(
                                &t,
                                std::time::Duration::from_secs(3),
                                std::time::Duration::from_secs(3),
                            )
                            .await
                        })
                    }),
            )
        });
    }

    /// A finished armband scan: the picker, or why not.
    pub(crate) fn armband_scan_done(&mut self, result: jobs::ScanReport) {
        match result {
            Ok(found) if found.is_empty() => {
                self.say("no Myo armband in range (charged? awake? tap it)")
            }
            Ok(found) => {
                self.help.close();
                self.picker = Some(crate::console::pickers::armbands(found));
            }
            Err(e) => self.say(e.to_string()),
        }
    }

    /// The armband key: release the live armband (its driver stops on a worker; the interlock
    /// now), or start the live armband.
    pub(super) fn toggle_armband(&mut self) {
        use jobs::{JobKind, Running};
        if self.jobs.get(JobKind::ArmbandStop).is_some() {
            self.say("still releasing the armband …");
        } else if self.flight.live().is_some() {
            self.interlock(Change::Source);
            let Some(live) = self.flight.take_live() else {
                return;
            };
            let need_fallback = self.flight.player().is_none() && self.flight.synthetic().is_none();
            let job = Running::new(
                JobKind::ArmbandStop,
                "releasing the armband",
                "",
                self.clock_s,
            );
            self.start_job(job, move || jobs::stop_armband_job(live, need_fallback));
        } else if self.config.deterministic {
            // Scripts and tests never touch the machine's Bluetooth.
            self.say("armband: not available in scripted runs");
        } else {
            let config = crate::myo::DriverConfig {
                device: self.config.device.clone(),
                ..Default::default()
            };
            self.use_live(crate::myo::LiveArmband::start_ble(config));
        }
    }
}
