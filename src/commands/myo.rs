//! `devices`, `record`, `myo decode`: the armband on the command line.

use crate::cli::{DecodeArgs, DevicesArgs, RecordArgs};
use anyhow::{Context, Result};
use myopilot::myo::ble::BleTransport;
use myopilot::myo::protocol;
use myopilot::myo::record::{record, Progress};
use myopilot::myo::{survey, DriverConfig};
use std::io::Write;
use std::time::Duration;

fn runtime() -> Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("cannot start the async runtime")
}

/// `myopilot devices`: the armbands in range with their battery and firmware.
pub fn devices(out: &mut impl Write, args: &DevicesArgs) -> Result<()> {
    let window = Duration::from_secs_f64(args.seconds.clamp(0.5, 60.0));
    let found = runtime()?.block_on(async {
        let t = BleTransport::new().await?;
        survey(&t, window, Duration::from_secs(5)).await
    })?;
    if found.is_empty() {
        writeln!(
            out,
            "no Myo armband in range after {:.1} s (charged? awake? tap it; connected to another host?)",
            window.as_secs_f64()
        )?;
        return Ok(());
    }
    writeln!(
        out,
        "{:<18} {:<12} {:>6} {:>8}  firmware",
        "MAC", "name", "RSSI", "battery"
    )?;
    for d in found {
        let a = &d.advert;
        writeln!(
            out,
            "{:<18} {:<12} {:>6} {:>8}  {}{}",
            a.mac.as_deref().unwrap_or(&a.id),
            a.name.as_deref().unwrap_or("?"),
            d.rssi_text(),
            d.battery_text(),
            d.firmware_text(),
            d.note
                .as_ref()
                .map(|n| format!("  ({n})"))
                .unwrap_or_default(),
        )?;
    }
    Ok(())
}

/// `myopilot record`: headless recording with a live rate line on stderr.
pub fn record_command(out: &mut impl Write, args: &RecordArgs) -> Result<()> {
    if let Some(s) = args.seconds {
        anyhow::ensure!(s.is_finite() && s > 0.0, "--seconds {s}: a positive number");
    }
    let config = DriverConfig {
        device: args.device.clone(),
        ..Default::default()
    };
    let printed = std::cell::Cell::new(false);
    let summary = runtime()?.block_on(async {
        let t = BleTransport::new().await?;
        let stop = async {
            let _ = tokio::signal::ctrl_c().await;
        };
        let line =
            |p: &Progress| {
                printed.set(true);
                eprint!(
                "\r{:7.1} s  {:<10} EMG {:6.1} Hz  IMU {:5.1} Hz  gaps {}  lost ~{}  battery {}   ",
                p.seconds,
                p.state.label(),
                p.rates.emg_hz,
                p.rates.imu_hz,
                p.rates.gaps,
                p.rates.lost_frames,
                p.battery.map(|b| format!("{b} %")).unwrap_or_else(|| "?".into())
            );
            };
        record(
            t,
            config,
            &args.out,
            args.user.clone(),
            args.seconds,
            stop,
            line,
        )
        .await
    });
    if printed.get() {
        eprintln!();
    }
    let s = summary?;
    writeln!(
        out,
        "recorded {:.1} s to {}: {} EMG frames, {} IMU samples; {} gaps, ~{} frames lost{}",
        s.seconds,
        s.path.display(),
        s.emg_frames,
        s.imu_samples,
        s.rates.gaps,
        s.rates.lost_frames,
        if s.refused > 0 {
            format!(", {} corrupted samples left out", s.refused)
        } else {
            String::new()
        }
    )?;
    Ok(())
}

/// `myopilot myo decode`.
pub fn decode(out: &mut impl Write, args: &DecodeArgs) -> Result<()> {
    let text = args.hex.join(" ");
    let bytes = protocol::parse_hex(&text).map_err(|e| anyhow::anyhow!("hex {text:?}: {e}"))?;
    let decoded = protocol::decode(args.kind, &bytes)?;
    let mut json = serde_json::to_value(&decoded)?;
    if let protocol::Decoded::Info(i) = &decoded {
        json["mac"] = serde_json::Value::String(i.mac());
    }
    if let protocol::Decoded::Firmware(f) = &decoded {
        json["text"] = serde_json::Value::String(f.to_string());
    }
    writeln!(out, "{}", serde_json::to_string(&json)?)?;
    Ok(())
}
