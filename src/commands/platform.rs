//! `sim heli`, `heli-sim`, `link frame`, `link monitor`: the platform side of the command line.

use crate::cli::{
    FkArgs, FrameArgs, FramingArgs, HeliSimArgs, MonitorArgs, RadioArgs, SimHeliArgs, SimUr5Args,
};
use anyhow::{bail, Context, Result};
use myopilot::control::script::ControlScript;
use myopilot::control::{HeliLimits, HeliMapping, WatchdogConfig};
use myopilot::platform::heli::params::RigFile;
use myopilot::platform::heli::run::{run_script, HeliRun};
use myopilot::platform::heli::HeliSim;
use myopilot::platform::link::{serve_helicopter, BoardConfig, LinkConfig, TxFrame};
use myopilot::platform::protocol::LineDecoder;
use myopilot::platform::xbee::{envelope, ApiFrame, ApiMode, FrameDecoder};
use myopilot::plot::{panels_svg, Panel, Series};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// `sim ur5`.
pub fn sim_ur5(out: &mut impl Write, args: &SimUr5Args) -> Result<()> {
    use myopilot::platform::ur5::sim::{run_square, square_script};
    use myopilot::platform::ur5::Ur5Gains;
    if args.task != "square" {
        bail!("--task {}: the task is `square`", args.task);
    }
    let script = match &args.script {
        Some(p) => ControlScript::load(p)?,
        None => square_script(),
    };
    let r = run_square(&script, Ur5Gains::default());
    if let Some(path) = &args.plot {
        let pts = |f: &dyn Fn(&myopilot::platform::ur5::sim::Ur5Sample) -> f64| {
            r.samples.iter().map(|s| (s.t_s, f(s))).collect::<Vec<_>>()
        };
        let errors = [
            Panel {
                y_desc: "position error ‖e_p‖ [mm]".into(),
                series: vec![Series {
                    label: "‖e_p‖".into(),
                    rgb: (31, 119, 180),
                    points: pts(&|s| s.e_p_m * 1000.0),
                }],
            },
            Panel {
                y_desc: "orientation error [deg]".into(),
                series: vec![Series {
                    label: "angle to the preset".into(),
                    rgb: (214, 39, 40),
                    points: pts(&|s| s.angle_deg),
                }],
            },
        ];
        panels_svg(
            path,
            "simulated UR5 — square task: errors",
            "time [s]",
            &errors,
            false,
        )?;
        let path_yz = path.with_extension("yz.svg");
        let reference: Vec<(f64, f64)> = r
            .samples
            .iter()
            .filter(|s| s.gun_on)
            .map(|s| (s.p_ref[1], s.p_ref[2]))
            .collect();
        let painted: Vec<(f64, f64)> = r.painted_yz.iter().map(|p| (p[0], p[1])).collect();
        let plane = [Panel {
            y_desc: "z [m]".into(),
            series: vec![
                Series {
                    label: "reference (gun on)".into(),
                    rgb: (120, 120, 120),
                    points: reference,
                },
                Series {
                    label: "paint on the wall".into(),
                    rgb: (31, 119, 180),
                    points: painted,
                },
            ],
        }];
        panels_svg(
            &path_yz,
            "simulated UR5 — painted path in the Y–Z plane",
            "y [m]",
            &plane,
            true,
        )?;
    }
    if args.json {
        let v = serde_json::json!({
            "position_mse_m2": r.position_mse_m2,
            "position_max_m": r.position_max_m,
            "orientation_step_deg": r.orientation_step_deg,
            "orientation_settling_s": r.orientation_settling_s,
            "orientation_overshoot_pct": r.orientation_overshoot_pct,
            "paint_points": r.painted_yz.len(),
            "stopped_by": r.stopped_by,
        });
        writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
        return Ok(());
    }
    writeln!(
        out,
        "square task on the simulated UR5 ({:.0} s simulated)",
        script.duration_s
    )?;
    writeln!(
        out,
        "orientation: {:.1}° preset change, settled (2 %) in {} s, overshoot {:.2} %",
        r.orientation_step_deg,
        r.orientation_settling_s
            .map(|v| format!("{v:.2}"))
            .unwrap_or_else(|| "—".into()),
        r.orientation_overshoot_pct
    )?;
    writeln!(
        out,
        "position while painting: MSE {:.3e} m², largest error {:.2} mm; {} paint points on the wall",
        r.position_mse_m2,
        r.position_max_m * 1000.0,
        r.painted_yz.len()
    )?;
    if let Some(s) = r.stopped_by {
        writeln!(out, "the arm STOPPED: a link touched the {s}")?;
    }
    if let Some(p) = &args.plot {
        writeln!(
            out,
            "figures: {} and {}",
            p.display(),
            p.with_extension("yz.svg").display()
        )?;
    }
    Ok(())
}

impl FramingArgs {
    /// The AP mode (default transparent, the factory setting).
    pub fn mode(&self) -> ApiMode {
        self.api.unwrap_or_default()
    }

    /// The transmit request type: `--tx64`, else the old `--frame`/`--type`, else 0x10.
    pub fn frame(&self) -> TxFrame {
        if self.tx64 {
            TxFrame::Tx64
        } else {
            self.frame.unwrap_or_default()
        }
    }

    /// The destination's 64-bit address (default 0, the coordinator).
    pub fn dest64(&self) -> Result<u64> {
        self.dest.as_deref().map_or(Ok(0), parse_hex64)
    }

    /// The names of the options given, in the order the help lists them.
    fn given(&self) -> Vec<&'static str> {
        [
            ("api", self.api.is_some()),
            ("tx64", self.tx64 || self.frame.is_some()),
            ("dest", self.dest.is_some()),
        ]
        .into_iter()
        .filter_map(|(name, given)| given.then_some(name))
        .collect()
    }
}

impl RadioArgs {
    /// The names of the radio options given, in the order the help lists them (for refusing
    /// them where no radio is opened).
    pub fn given(&self) -> Vec<&'static str> {
        let serial = [("port", self.port.is_some()), ("baud", self.baud.is_some())];
        let serial = serial.into_iter().filter_map(|(n, g)| g.then_some(n));
        serial.chain(self.framing.given()).collect()
    }

    /// The port, which `what` (the command, for the message) needs.
    fn port(&self, what: &str) -> Result<&str> {
        match &self.port {
            Some(p) => Ok(p),
            None => bail!("{what} needs --port PATH (the XBee radio's serial port)"),
        }
    }

    /// The baud rate (default: [`LinkConfig::new`]'s, the XBee factory 9600).
    fn baud(&self) -> u32 {
        self.baud.unwrap_or(LinkConfig::new("").baud)
    }

    /// The console's link to the helicopter radio these options describe; `what` names the
    /// option that needs the radio, for the messages.
    pub fn link_config(&self, what: &str) -> Result<LinkConfig> {
        let mut l = LinkConfig::new(self.port(what)?);
        l.baud = self.baud();
        l.mode = self.framing.mode();
        l.frame = self.framing.frame();
        l.dest64 = self.framing.dest64()?;
        Ok(l)
    }
}

/// `ur5 fk`.
pub fn ur5_fk(out: &mut impl Write, args: &FkArgs) -> Result<()> {
    use myopilot::platform::ur5::kinematics::{forward, jacobian, manipulability, JOINT_LIMIT_RAD};
    let q: Vec<f64> = args
        .q
        .split(',')
        .map(|v| v.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--q {}: six numbers in radians, comma-separated", args.q))?;
    let Ok(q) = <[f64; 6]>::try_from(q.clone()) else {
        bail!("--q {}: {} values; the UR5 has 6 joints", args.q, q.len());
    };
    if let Some((i, v)) = q
        .iter()
        .enumerate()
        .find(|(_, v)| !(v.is_finite() && v.abs() <= JOINT_LIMIT_RAD))
    {
        bail!("--q: joint {} = {v} is outside ±2π rad", i + 1);
    }
    let t = forward(&q);
    let j = jacobian(&q);
    let rows = |m: &dyn Fn(usize, usize) -> f64, n: usize, k: usize| -> Vec<Vec<f64>> {
        (0..n).map(|r| (0..k).map(|c| m(r, c)).collect()).collect()
    };
    if args.json {
        let v = serde_json::json!({
            "q": q,
            "T": rows(&|r, c| t[(r, c)], 4, 4),
            "J": rows(&|r, c| j[(r, c)], 6, 6),
            "manipulability": manipulability(&j),
        });
        writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
        return Ok(());
    }
    writeln!(
        out,
        "flange position [m]: x {:+.6}  y {:+.6}  z {:+.6}",
        t[(0, 3)],
        t[(1, 3)],
        t[(2, 3)]
    )?;
    writeln!(out, "pose T_0^6:")?;
    for r in 0..4 {
        writeln!(
            out,
            "  {:+.6} {:+.6} {:+.6} {:+.6}",
            t[(r, 0)],
            t[(r, 1)],
            t[(r, 2)],
            t[(r, 3)]
        )?;
    }
    writeln!(out, "geometric Jacobian (rows vx vy vz wx wy wz):")?;
    for r in 0..6 {
        let cells: Vec<String> = (0..6).map(|c| format!("{:+.6}", j[(r, c)])).collect();
        writeln!(out, "  {}", cells.join(" "))?;
    }
    writeln!(out, "manipulability {:.6}", manipulability(&j))?;
    Ok(())
}

fn rig(path: &Option<PathBuf>) -> Result<RigFile> {
    Ok(match path {
        Some(p) => RigFile::load(p)?,
        None => RigFile::default(),
    })
}

/// `sim heli`.
pub fn sim_heli(out: &mut impl Write, args: &SimHeliArgs) -> Result<()> {
    let script = ControlScript::load(&args.script)?;
    let mut rig = rig(&args.rig)?;
    rig.controller.plain_pid = args.plain_pid;
    let run = run_script(
        &script,
        rig.model,
        rig.controller,
        HeliMapping::default(),
        HeliLimits::default(),
        WatchdogConfig::default(),
    );
    if let Some(path) = &args.plot {
        heli_plot(path, &run, &args.script)?;
    }
    if args.json {
        let v = serde_json::json!({
            "script": args.script.display().to_string(),
            "plain_pid": args.plain_pid,
            "duration_s": script.duration_s,
            "mse_deg2": run.mse_deg2,
            "watchdog_trips": run.watchdog_trips,
            "steps": run.steps,
        });
        writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
        return Ok(());
    }
    writeln!(
        out,
        "{}: {:.1} s simulated, controller {}",
        args.script.display(),
        script.duration_s,
        if args.plain_pid {
            "plain PID"
        } else {
            "PD-PID (integral band 3°..20°)"
        }
    )?;
    writeln!(
        out,
        "{:>8}  {:<9} {:>8} {:>8} {:>11} {:>10}",
        "t [s]", "axis", "from", "to", "settle [s]", "overshoot"
    )?;
    for s in &run.steps {
        let settle = s
            .metrics
            .settling_s
            .map(|v| format!("{v:.2}"))
            .unwrap_or_else(|| "—".into());
        writeln!(
            out,
            "{:>8.2}  {:<9} {:>7.1}° {:>7.1}° {:>11} {:>9.1}%",
            s.t_s, s.axis, s.from_deg, s.to_deg, settle, s.metrics.overshoot_pct
        )?;
    }
    writeln!(
        out,
        "MSE of the error norm (eq. 17): {:.4} deg² ({:.6} rad²); watchdog trips: {}",
        run.mse_deg2,
        run.mse_deg2 * (std::f64::consts::PI / 180.0).powi(2),
        run.watchdog_trips
    )?;
    if let Some(p) = &args.plot {
        writeln!(out, "figure: {}", p.display())?;
    }
    Ok(())
}

fn heli_plot(path: &Path, run: &HeliRun, script: &Path) -> Result<()> {
    let pts = |f: &dyn Fn(&myopilot::platform::heli::run::HeliSample) -> f64| {
        run.samples
            .iter()
            .map(|s| (s.t_s, f(s)))
            .collect::<Vec<_>>()
    };
    let line = |label: &str, rgb, points| Series {
        label: label.to_string(),
        rgb,
        points,
    };
    let (blue, grey, red) = ((31, 119, 180), (120, 120, 120), (214, 39, 40));
    let panels = [
        Panel {
            y_desc: "travel [deg]".into(),
            series: vec![
                line("setpoint", grey, pts(&|s| s.setpoint.travel_deg)),
                line("travel", blue, pts(&|s| s.angles.travel_deg)),
            ],
        },
        Panel {
            y_desc: "elevation [deg]".into(),
            series: vec![
                line("setpoint", grey, pts(&|s| s.setpoint.elevation_deg)),
                line("elevation", blue, pts(&|s| s.angles.elevation_deg)),
            ],
        },
        Panel {
            y_desc: "pitch [deg]".into(),
            series: vec![
                line("reference", grey, pts(&|s| s.pitch_ref_deg)),
                line("pitch", blue, pts(&|s| s.angles.pitch_deg)),
            ],
        },
        Panel {
            y_desc: "error norm [deg]".into(),
            series: vec![line("‖e‖", red, pts(&|s| s.error_norm_deg))],
        },
    ];
    let title = format!("simulated helicopter — {}", script.display());
    panels_svg(path, &title, "time [s]", &panels, false)?;
    Ok(())
}

fn stop_flag() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    // Ctrl-C ends the loop cleanly (the port is closed, the last line printed).
    let _ = ctrlc_like(move || s.store(true, Ordering::Relaxed));
    stop
}

/// Install a SIGINT/SIGTERM handler through tokio's signal support on a helper thread.
fn ctrlc_like(f: impl Fn() + Send + 'static) -> Result<()> {
    std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            let rt = match tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()
            {
                Ok(rt) => rt,
                Err(_) => return,
            };
            rt.block_on(async {
                #[cfg(unix)]
                {
                    use tokio::signal::unix::{signal, SignalKind};
                    if let (Ok(mut a), Ok(mut b)) = (
                        signal(SignalKind::interrupt()),
                        signal(SignalKind::terminate()),
                    ) {
                        tokio::select! { _ = a.recv() => {}, _ = b.recv() => {} }
                    }
                }
                #[cfg(not(unix))]
                {
                    let _ = tokio::signal::ctrl_c().await;
                }
            });
            f();
        })?;
    Ok(())
}

fn open_port(port: &str, baud: u32) -> Result<Box<dyn serialport::SerialPort>> {
    serialport::new(port, baud)
        .timeout(Duration::from_millis(10))
        .open()
        .with_context(|| {
            format!("{port}: cannot open the serial port (is it plugged in, and yours to open?)")
        })
}

/// `heli-sim`.
pub fn heli_sim(out: &mut impl Write, args: &HeliSimArgs) -> Result<()> {
    let rig = rig(&args.rig)?;
    if args.radio.framing.dest.is_some() {
        bail!("--dest: heli-sim answers whoever sends (it takes --port --baud --api --tx64)");
    }
    let (name, baud) = (args.radio.port("heli-sim")?, args.radio.baud());
    let mut port = open_port(name, baud)?;
    let stop = stop_flag();
    if let Some(s) = args.seconds {
        let st = stop.clone();
        std::thread::spawn(move || {
            std::thread::sleep(Duration::from_secs_f64(s.clamp(0.0, 1e7)));
            st.store(true, Ordering::Relaxed);
        });
    }
    let config = BoardConfig {
        mode: args.radio.framing.mode(),
        frame: args.radio.framing.frame(),
        ..BoardConfig::default()
    };
    writeln!(
        out,
        "heli-sim: serving {name} ({baud} baud, {:?}); Ctrl-C to stop",
        config.mode
    )?;
    out.flush()?;
    let sim = HeliSim::new(rig.model, rig.controller);
    let stats = serve_helicopter(port.as_mut(), config, sim, &stop, |s| {
        let a = s.last.angles;
        eprintln!(
            "t {:7.1} s  travel {:7.2}°  elevation {:6.2}°  pitch {:6.2}°  setpoints {}  {}  bad frames {} lines {}",
            s.last.t_s,
            a.travel_deg,
            a.elevation_deg,
            a.pitch_deg,
            s.setpoints,
            if s.in_hold { "SAFE HOLD" } else { "flying" },
            s.frames.bad_checksum + s.frames.bad_length + s.frames.malformed,
            s.lines.checksum + s.lines.field + s.lines.shape + s.lines.too_long + s.lines.version,
        );
    })
    .with_context(|| format!("{name}: serial port failed"))?;
    writeln!(
        out,
        "heli-sim: stopped; {} setpoints, {} telemetry, {} safe holds",
        stats.setpoints, stats.telemetry, stats.holds
    )?;
    Ok(())
}

fn parse_hex64(s: &str) -> Result<u64> {
    let t = s.trim().trim_start_matches("0x").trim_start_matches("0X");
    if t.is_empty() || t.len() > 16 {
        bail!("--dest {s}: a 64-bit address is 1 to 16 hex digits");
    }
    u64::from_str_radix(t, 16).with_context(|| format!("--dest {s}: not hexadecimal"))
}

/// `link frame`.
pub fn link_frame(out: &mut impl Write, args: &FrameArgs) -> Result<()> {
    let framing = &args.framing;
    // A frame exists only in an API mode: without --api, mode 1.
    let mode = match framing.api.unwrap_or(ApiMode::Api) {
        ApiMode::Transparent => bail!("--api 0: a frame is built in API mode 1 or 2 (--api 1|2)"),
        m => m,
    };
    let dest64 = framing.dest64()?;
    let data = args
        .payload
        .replace("\\n", "\n")
        .replace("\\r", "\r")
        .into_bytes();
    if data.len() > 256 {
        bail!(
            "--payload: {} bytes; one XBee frame carries at most 256",
            data.len()
        );
    }
    let frame = match framing.frame() {
        TxFrame::Transmit => ApiFrame::TransmitRequest {
            frame_id: args.frame_id,
            dest64,
            dest16: 0xFFFE,
            radius: 0,
            options: 0,
            data,
        },
        TxFrame::Tx64 => ApiFrame::Tx64Request {
            frame_id: args.frame_id,
            dest64,
            options: 0,
            data,
        },
    };
    let bytes = envelope(&frame.to_frame_data(), mode);
    let hex: Vec<String> = bytes.iter().map(|b| format!("{b:02X}")).collect();
    writeln!(out, "{}", hex.join(" "))?;
    Ok(())
}

/// `link monitor`.
pub fn link_monitor(out: &mut impl Write, args: &MonitorArgs) -> Result<()> {
    if let Some(name) = args.radio.framing.given().iter().find(|n| **n != "api") {
        bail!("--{name}: link monitor reads every frame type (it takes --port --baud --api)");
    }
    let (name, baud) = (args.radio.port("link monitor")?, args.radio.baud());
    let mut port = open_port(name, baud)?;
    let stop = stop_flag();
    let mode = args.radio.framing.mode();
    let mut frames = FrameDecoder::new(mode);
    let mut lines = LineDecoder::new();
    let started = Instant::now();
    let mut buf = [0u8; 512];
    writeln!(
        out,
        "monitoring {name} ({baud} baud, {mode:?}); Ctrl-C to stop"
    )?;
    while !stop.load(Ordering::Relaxed)
        && args
            .seconds
            .is_none_or(|s| started.elapsed().as_secs_f64() < s)
    {
        let n = match port.read(&mut buf) {
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => continue,
            Err(e) => return Err(e).with_context(|| format!("{name}: read failed")),
        };
        let t = started.elapsed().as_secs_f64();
        let payloads: Vec<Vec<u8>> = if mode == ApiMode::Transparent {
            vec![buf[..n].to_vec()]
        } else {
            frames
                .push(&buf[..n])
                .into_iter()
                .map(|f| {
                    let _ = writeln!(out, "{t:9.3}  frame {f:?}");
                    f.payload().map(|p| p.to_vec()).unwrap_or_default()
                })
                .collect()
        };
        for p in payloads {
            for m in lines.push(&p) {
                writeln!(out, "{t:9.3}  {m:?}")?;
            }
        }
        out.flush()?;
    }
    writeln!(out, "frames {:?}", frames.stats)?;
    writeln!(out, "lines  {:?}", lines.stats)?;
    Ok(())
}
