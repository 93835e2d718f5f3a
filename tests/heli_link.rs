//! The console's helicopter link against the helicopter side (`heli-sim`'s code) over a real
//! pseudo-terminal pair, in every radio mode: setpoints arrive, telemetry returns, and a cut link
//! puts the helicopter side into its safe hold. A frozen console (its loop stops handing
//! setpoints to the link) makes the radio go quiet, so the board holds on its own. A serial
//! device unplugged and plugged back: the link reports it down and reconnects. Also: a missing
//! port is a status, not a panic.

use myopilot::console::setup::{build, ConsoleOptions, PlatformSpec, SourceSpec};
use myopilot::console::Action;
use myopilot::control::{HeliLimits, HeliMode, HeliSetpoint};
use myopilot::platform::heli::station::HELI_XBEE;
use myopilot::platform::heli::{ControllerConfig, HeliParams, HeliSim};
use myopilot::platform::link::{
    serve_helicopter, BoardConfig, HeliLink, Incoming, LinkCodec, LinkConfig, LinkState, Quiet,
    Side, StampedSetpoint, TxFrame,
};
use myopilot::platform::protocol::Message;
use myopilot::platform::xbee::ApiMode;
use serialport::{SerialPort, TTYPort};
use std::io::{Read, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

fn wait_for(limit_s: f64, mut f: impl FnMut() -> bool) -> bool {
    let end = Instant::now() + Duration::from_secs_f64(limit_s);
    while Instant::now() < end {
        if f() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    false
}

/// A setpoint away from the safe one (elevation 5°, where the safe elevation is 0°).
const FLYING: HeliSetpoint = HeliSetpoint {
    mode: HeliMode::Gesture,
    travel_deg: 30.0,
    elevation_deg: 5.0,
    pitch_deg: 0.0,
};

fn fly(mode: ApiMode, frame: TxFrame) {
    let (mut master, slave) = TTYPort::pair().expect("a pseudo-terminal pair");
    let path = slave.name().expect("slave path");
    let stop = Arc::new(AtomicBool::new(false));
    let board_stop = stop.clone();
    let board = std::thread::spawn(move || {
        let sim = HeliSim::new(HeliParams::default(), ControllerConfig::default());
        let config = BoardConfig {
            mode,
            frame,
            ..BoardConfig::default()
        };
        serve_helicopter(&mut master, config, sim, &board_stop, |_| {})
    });
    let mut config = LinkConfig::new(&path);
    config.mode = mode;
    config.frame = frame;
    config.dest64 = 0x0013_A200_4000_0001;
    let link = HeliLink::start(config, None);
    let moving = wait_for(5.0, || {
        // The console's loop: the setpoint handed over again, freshly stamped, every tick.
        link.send(Some(StampedSetpoint::now(FLYING, HeliLimits::default())));
        let s = link.status();
        s.state == LinkState::Connected
            && s.telemetry
                .is_some_and(|t| t.angles.travel_deg > 0.5 && !t.safe_hold)
    });
    let status = link.status();
    assert!(moving, "{mode:?} {frame:?}: {status:?}");
    assert!(status.sent > 0 && status.received > 0);
    if mode != ApiMode::Transparent {
        assert!(
            status.delivered.0 > 0,
            "status frames come back: {status:?}"
        );
    }
    assert_eq!(status.frames.bad_checksum + status.lines.checksum, 0);
    // Cut the link: the helicopter side must enter its safe hold.
    drop(link);
    std::thread::sleep(Duration::from_millis(900));
    stop.store(true, Ordering::Relaxed);
    let stats = board.join().expect("board thread").expect("board ran");
    assert!(stats.setpoints > 0);
    assert!(stats.in_hold && stats.holds >= 1, "{stats:?}");
    assert!(stats.last.safe_hold);
    drop(slave);
}

#[test]
fn transparent_mode() {
    fly(ApiMode::Transparent, TxFrame::Transmit);
}

#[test]
fn api_mode_1_transmit_request() {
    fly(ApiMode::Api, TxFrame::Transmit);
}

#[test]
fn api_mode_2_escaped_transmit_request() {
    fly(ApiMode::Escaped, TxFrame::Transmit);
}

#[test]
fn api_mode_2_legacy_tx64() {
    fly(ApiMode::Escaped, TxFrame::Tx64);
}

#[test]
fn a_missing_port_is_a_status_not_a_panic() {
    let link = HeliLink::start(
        LinkConfig::new("/dev/myopilot-no-such-port"),
        Some(StampedSetpoint::now(
            HeliSetpoint::default(),
            HeliLimits::default(),
        )),
    );
    assert!(wait_for(2.0, || link.status().state == LinkState::Down));
    let s = link.status();
    assert!(s.error.unwrap().contains("/dev/myopilot-no-such-port"));
}

/// What crossed the board's port, with the time: each setpoint the board read, and each
/// telemetry message it wrote (whether it reported its safe hold).
#[derive(Default)]
struct Log {
    setpoints: Vec<(Instant, HeliSetpoint)>,
    telemetry: Vec<(Instant, bool)>,
}

/// The board's end of the pty pair with a tap on both directions (decoded by codecs of its
/// own, so the board's code runs unchanged).
struct Tap {
    port: TTYPort,
    inbound: LinkCodec,
    outbound: LinkCodec,
    log: Arc<Mutex<Log>>,
}

impl Tap {
    fn new(port: TTYPort, mode: ApiMode, frame: TxFrame, log: Arc<Mutex<Log>>) -> Tap {
        Tap {
            port,
            inbound: LinkCodec::new(Side::Helicopter, mode, frame, 0),
            outbound: LinkCodec::new(Side::Console, mode, frame, 0),
            log,
        }
    }
}

impl Read for Tap {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.port.read(buf)?;
        let at = Instant::now();
        let got = self.inbound.feed(&buf[..n]);
        let _ = self.inbound.take_replies();
        let mut log = self.log.lock().expect("log");
        for i in got {
            if let Incoming::Message(Message::Setpoint { setpoint, .. }) = i {
                log.setpoints.push((at, setpoint));
            }
        }
        Ok(n)
    }
}

impl Write for Tap {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.port.write(buf)?;
        let at = Instant::now();
        let got = self.outbound.feed(&buf[..n]);
        let mut log = self.log.lock().expect("log");
        for i in got {
            if let Incoming::Message(Message::Telemetry { telemetry, .. }) = i {
                log.telemetry.push((at, telemetry.safe_hold));
            }
        }
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.port.flush()
    }
}

impl SerialPort for Tap {
    fn name(&self) -> Option<String> {
        self.port.name()
    }
    fn baud_rate(&self) -> serialport::Result<u32> {
        self.port.baud_rate()
    }
    fn data_bits(&self) -> serialport::Result<serialport::DataBits> {
        self.port.data_bits()
    }
    fn flow_control(&self) -> serialport::Result<serialport::FlowControl> {
        self.port.flow_control()
    }
    fn parity(&self) -> serialport::Result<serialport::Parity> {
        self.port.parity()
    }
    fn stop_bits(&self) -> serialport::Result<serialport::StopBits> {
        self.port.stop_bits()
    }
    fn timeout(&self) -> Duration {
        self.port.timeout()
    }
    fn set_baud_rate(&mut self, baud_rate: u32) -> serialport::Result<()> {
        self.port.set_baud_rate(baud_rate)
    }
    fn set_data_bits(&mut self, data_bits: serialport::DataBits) -> serialport::Result<()> {
        self.port.set_data_bits(data_bits)
    }
    fn set_flow_control(&mut self, flow: serialport::FlowControl) -> serialport::Result<()> {
        self.port.set_flow_control(flow)
    }
    fn set_parity(&mut self, parity: serialport::Parity) -> serialport::Result<()> {
        self.port.set_parity(parity)
    }
    fn set_stop_bits(&mut self, stop_bits: serialport::StopBits) -> serialport::Result<()> {
        self.port.set_stop_bits(stop_bits)
    }
    fn set_timeout(&mut self, timeout: Duration) -> serialport::Result<()> {
        self.port.set_timeout(timeout)
    }
    fn write_request_to_send(&mut self, level: bool) -> serialport::Result<()> {
        self.port.write_request_to_send(level)
    }
    fn write_data_terminal_ready(&mut self, level: bool) -> serialport::Result<()> {
        self.port.write_data_terminal_ready(level)
    }
    fn read_clear_to_send(&mut self) -> serialport::Result<bool> {
        self.port.read_clear_to_send()
    }
    fn read_data_set_ready(&mut self) -> serialport::Result<bool> {
        self.port.read_data_set_ready()
    }
    fn read_ring_indicator(&mut self) -> serialport::Result<bool> {
        self.port.read_ring_indicator()
    }
    fn read_carrier_detect(&mut self) -> serialport::Result<bool> {
        self.port.read_carrier_detect()
    }
    fn bytes_to_read(&self) -> serialport::Result<u32> {
        self.port.bytes_to_read()
    }
    fn bytes_to_write(&self) -> serialport::Result<u32> {
        self.port.bytes_to_write()
    }
    fn clear(&self, buffer_to_clear: serialport::ClearBuffer) -> serialport::Result<()> {
        self.port.clear(buffer_to_clear)
    }
    fn try_clone(&self) -> serialport::Result<Box<dyn SerialPort>> {
        self.port.try_clone()
    }
    fn set_break(&self) -> serialport::Result<()> {
        self.port.set_break()
    }
    fn clear_break(&self) -> serialport::Result<()> {
        self.port.clear_break()
    }
}

/// A board serving a fresh pty pair through a [`Tap`] that logs what crosses it.
struct TappedBoard {
    board: std::thread::JoinHandle<std::io::Result<myopilot::platform::link::BoardStats>>,
    stop: Arc<AtomicBool>,
    log: Arc<Mutex<Log>>,
    /// The console's end (the slave's path).
    path: String,
    /// The pair's slave, kept open while the board runs.
    slave: TTYPort,
}

fn spawn_tapped_board(mode: ApiMode, frame: TxFrame) -> TappedBoard {
    let (master, slave) = TTYPort::pair().expect("a pseudo-terminal pair");
    let path = slave.name().expect("slave path");
    let log = Arc::new(Mutex::new(Log::default()));
    let stop = Arc::new(AtomicBool::new(false));
    let (board_stop, board_log) = (stop.clone(), log.clone());
    let board = std::thread::spawn(move || {
        let sim = HeliSim::new(HeliParams::default(), ControllerConfig::default());
        let config = BoardConfig {
            mode,
            frame,
            ..BoardConfig::default()
        };
        let mut port = Tap::new(master, mode, frame, board_log);
        serve_helicopter(&mut port, config, sim, &board_stop, |_| {})
    });
    TappedBoard {
        board,
        stop,
        log,
        path,
        slave,
    }
}

/// A scripted console on heli-xbee over `path` replaying the bundled demo session at 4× (its
/// wave out, then its open: elevation +5°), to fly a board for real.
fn demo_console_on(path: &str, mode: ApiMode, frame: TxFrame) -> myopilot::console::App {
    let mut link = LinkConfig::new(path);
    link.mode = mode;
    link.frame = frame;
    let options = ConsoleOptions {
        platform: PlatformSpec::over(&HELI_XBEE, link),
        source: SourceSpec::Replay {
            path: std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("sessions/demo-12345.jsonl"),
            speed: 4.0,
        },
        ..ConsoleOptions::demo().scripted()
    };
    build(&options).expect("console")
}

/// The board's safe hold after 0.5 s of silence, the link's 0.3 s setpoint age: a frozen
/// console is held within their sum plus one repeat period; the bound adds room for a loaded
/// test machine (a safety bound, not a performance figure).
const HOLD_BOUND_S: f64 = 1.2;
/// No setpoint that is not the safe one reaches the board later than the link's 0.3 s age
/// limit after the console's last hand-over, plus this much for scheduling and the pty.
const SCHEDULING_MARGIN_S: f64 = 0.15;

#[test]
fn a_frozen_console_goes_quiet_and_the_board_holds() {
    let (mode, frame) = (ApiMode::Escaped, TxFrame::Transmit);
    let TappedBoard {
        board,
        stop,
        log,
        path,
        slave,
    } = spawn_tapped_board(mode, frame);
    let mut app = demo_console_on(&path, mode, frame);
    // Armed once the link is up and the board's pose is known (arming never moves it: the
    // setpoint starts at the board's hold); then the practice wearer's gestures fly it.
    let mut up = false;
    for _ in 0..500 {
        app.advance(0.01);
        std::thread::sleep(Duration::from_millis(10));
        app.update(Action::ToggleArm);
        if app.armed() {
            up = true;
            break;
        }
    }
    assert!(up, "armed: {}", app.message.clone().unwrap_or_default().1);
    // The console's loop at its 100 Hz tick until the board's telemetry shows it flying.
    let mut last_tick = Instant::now();
    let end = last_tick + Duration::from_secs(30);
    let mut moving = false;
    while Instant::now() < end && !moving {
        app.advance(0.01);
        last_tick = Instant::now();
        moving = app
            .telemetry()
            .is_some_and(|t| t.angles.elevation_deg > 1.0 && !t.safe_hold);
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(
        moving,
        "flying before the freeze: {:?}",
        app.flight.platform().status().link
    );
    // Freeze: the loop stops (no more `advance`, so nothing more is handed to the link).
    let frozen_at = last_tick;
    let held = wait_for(3.0, || {
        let log = log.lock().expect("log");
        log.telemetry
            .iter()
            .any(|(t, hold)| *t > frozen_at && *hold)
    });
    let log_now = log.lock().expect("log");
    let first_hold = log_now
        .telemetry
        .iter()
        .find(|(t, hold)| *t > frozen_at && *hold)
        .map(|(t, _)| t.duration_since(frozen_at).as_secs_f64());
    let last_flying = log_now
        .setpoints
        .iter()
        .rev()
        .find(|(_, sp)| sp.elevation_deg != 0.0 || sp.pitch_deg != 0.0)
        .map(|(t, _)| t.saturating_duration_since(frozen_at).as_secs_f64());
    let after: Vec<_> = log_now
        .setpoints
        .iter()
        .filter(|(t, _)| *t > frozen_at)
        .map(|(t, sp)| (t.duration_since(frozen_at).as_secs_f64(), *sp))
        .collect();
    drop(log_now);
    eprintln!(
        "frozen console: last flying setpoint at the board {:.3} s after the last hand-over, \
         board hold reported {:.3} s after it; setpoints after the freeze: {}",
        last_flying.unwrap_or(f64::NAN),
        first_hold.unwrap_or(f64::NAN),
        after.len()
    );
    let status = app.flight.platform().link_now();
    eprintln!("link status after the freeze: {status:?}");
    // The safe form the link sends once brings the board out of its hold for the hold time:
    // stop the board only once its latest telemetry, after the last setpoint, says it holds
    // again (a loaded machine may take a while).
    wait_for(3.0, || {
        let log = log.lock().expect("log");
        let last_setpoint = log.setpoints.last().map(|(t, _)| *t);
        log.telemetry
            .last()
            .is_some_and(|(t, hold)| *hold && last_setpoint.is_none_or(|s| *t > s))
    });
    stop.store(true, Ordering::Relaxed);
    drop(app);
    let stats = board.join().expect("board thread").expect("board ran");
    drop(slave);
    let tail = &after[after.len().saturating_sub(3)..];
    assert!(
        held,
        "the board never held: {stats:?}; {} setpoints after the freeze, the last {tail:?}",
        after.len()
    );
    let hold_s = first_hold.unwrap_or(f64::INFINITY);
    assert!(
        hold_s <= HOLD_BOUND_S,
        "board hold {hold_s:.3} s after the freeze"
    );
    let last = last_flying.unwrap_or(0.0);
    assert!(
        last <= 0.3 + SCHEDULING_MARGIN_S,
        "a flying setpoint reached the board {last:.3} s after the freeze: {after:?}"
    );
    // After the flying ones: the safe form once (safe elevation, level), then silence.
    let safe: Vec<_> = after
        .iter()
        .filter(|(_, sp)| sp.elevation_deg == 0.0 && sp.pitch_deg == 0.0)
        .collect();
    assert_eq!(safe.len(), 1, "{after:?}");
    assert!(safe[0].0 >= last, "{after:?}");
    let status = status.expect("on heli-xbee");
    assert_eq!(status.quiet, Some(Quiet::Stale), "{status:?}");
    assert!(status.setpoint_age_s.is_some_and(|a| a > 0.3), "{status:?}");
    assert_eq!(status.stale_stops, 1, "{status:?}");
    // That the board held is asserted from its telemetry above (`held`); its `in_hold` at the
    // moment its thread is stopped races with the link's one safe form on a loaded machine.
    assert!(stats.holds >= 1, "{stats:?}");
}

/// A board on a fresh pty pair: its thread, its stop flag, the slave's path (and the pair's
/// slave, kept open while the board runs).
fn spawn_board() -> (
    std::thread::JoinHandle<std::io::Result<myopilot::platform::link::BoardStats>>,
    Arc<AtomicBool>,
    String,
    TTYPort,
) {
    let (mut master, slave) = TTYPort::pair().expect("a pseudo-terminal pair");
    let path = slave.name().expect("slave path");
    let stop = Arc::new(AtomicBool::new(false));
    let board_stop = stop.clone();
    let board = std::thread::spawn(move || {
        let sim = HeliSim::new(HeliParams::default(), ControllerConfig::default());
        serve_helicopter(
            &mut master,
            BoardConfig::default(),
            sim,
            &board_stop,
            |_| {},
        )
    });
    (board, stop, path, slave)
}

#[test]
fn a_serial_device_unplugged_and_plugged_back_reconnects() {
    // The port the console opens is a name that comes and goes (as /dev/ttyUSB0 does): a
    // symlink to the current pty.
    let dir = tempfile::Builder::new()
        .prefix("myopilot-replug-")
        .tempdir()
        .expect("temp dir");
    let name = dir.path().join("ttyXBEE");
    let (board, stop, path, slave) = spawn_board();
    std::os::unix::fs::symlink(&path, &name).expect("symlink");
    let link = HeliLink::start(LinkConfig::new(&name.to_string_lossy()), None);
    let alive =
        |link: &HeliLink| link.send(Some(StampedSetpoint::now(FLYING, HeliLimits::default())));
    // Up: telemetry arrives and setpoints have been going out for a while (a loaded test
    // machine may see telemetry before the first setpoint is read by the board).
    let up = wait_for(5.0, || {
        alive(&link);
        let s = link.status();
        s.state == LinkState::Connected && s.sent >= 5
    });
    assert!(up, "{:?}", link.status());
    for _ in 0..10 {
        alive(&link);
        std::thread::sleep(Duration::from_millis(10));
    }
    // Unplug: the device goes (the board's end closes, the name disappears).
    let unplugged = Instant::now();
    std::fs::remove_file(&name).expect("unlink");
    stop.store(true, Ordering::Relaxed);
    let first = board.join().expect("board thread").expect("board ran");
    assert!(first.setpoints > 0, "{first:?}");
    drop(slave);
    let down = wait_for(3.0, || {
        alive(&link);
        link.status().state == LinkState::Down
    });
    let status = link.status();
    assert!(down, "{status:?}");
    let to_down = unplugged.elapsed().as_secs_f64();
    assert!(status.error.is_some(), "{status:?}");
    // Out for a second, the console still running.
    wait_for(1.0, || {
        alive(&link);
        false
    });
    assert_eq!(link.status().state, LinkState::Down);
    // Plug back: a new device under the same name.
    let (board, stop, path, slave) = spawn_board();
    std::os::unix::fs::symlink(&path, &name).expect("symlink");
    let replugged = Instant::now();
    let back = wait_for(8.0, || {
        alive(&link);
        let s = link.status();
        s.state == LinkState::Connected && s.opens == 2
    });
    let reconnect_s = replugged.elapsed().as_secs_f64();
    let status = link.status();
    eprintln!(
        "serial device unplugged: link down after {to_down:.3} s; plugged back after 1 s \
         out: connected again {reconnect_s:.3} s after the device returned"
    );
    drop(link);
    stop.store(true, Ordering::Relaxed);
    let second = board.join().expect("board thread").expect("board ran");
    drop(slave);
    assert!(back, "{status:?}");
    // The backoff is capped at 4 s; a safety bound with room for a loaded machine.
    assert!(reconnect_s <= 6.0, "reconnected after {reconnect_s:.3} s");
    assert!(second.setpoints > 0, "setpoints flow again: {second:?}");
}

#[test]
fn a_link_that_closes_leaves_the_board_with_the_safe_command() {
    let (mode, frame) = (ApiMode::Transparent, TxFrame::Transmit);
    let TappedBoard {
        board,
        stop,
        log,
        path,
        slave,
    } = spawn_tapped_board(mode, frame);
    let link = HeliLink::start(LinkConfig::new(&path), None);
    let flying = wait_for(5.0, || {
        link.send(Some(StampedSetpoint::now(FLYING, HeliLimits::default())));
        log.lock().expect("log").setpoints.len() >= 3
    });
    assert!(flying, "{:?}", link.status());
    // The console switches platform (or quits) right after handing over a flying setpoint.
    link.send(Some(StampedSetpoint::now(FLYING, HeliLimits::default())));
    drop(link);
    std::thread::sleep(Duration::from_millis(200));
    stop.store(true, Ordering::Relaxed);
    let _ = board.join();
    drop(slave);
    let log = log.lock().expect("log");
    let last = log.setpoints.last().map(|s| s.1).expect("setpoints");
    assert_eq!(
        (last.elevation_deg, last.pitch_deg),
        (0.0, 0.0),
        "the last setpoint the board got was not the safe one: {last:?}"
    );
}

#[test]
fn a_radio_link_lost_while_armed_disarms_and_stays_disarmed_when_it_returns() {
    let dir = tempfile::Builder::new()
        .prefix("myopilot-radiolost-")
        .tempdir()
        .expect("temp dir");
    let name = dir.path().join("ttyXBEE");
    let (board, stop, path, slave) = spawn_board();
    std::os::unix::fs::symlink(&path, &name).expect("symlink");
    let options = ConsoleOptions {
        platform: PlatformSpec::over(&HELI_XBEE, LinkConfig::new(&name.to_string_lossy())),
        ..ConsoleOptions::demo().scripted()
    };
    let mut app = build(&options).expect("console");
    let link_is =
        |app: &myopilot::console::App, want: LinkState| app.radio_link_state() == Some(want);
    let tick = |app: &mut myopilot::console::App| {
        app.advance(0.01);
        std::thread::sleep(Duration::from_millis(10));
    };
    let up = (0..500).any(|_| {
        tick(&mut app);
        link_is(&app, LinkState::Connected)
    });
    assert!(up, "the link came up");
    // Arming waits for the board's first telemetry (its pose): refused until then.
    let armed = (0..500).any(|_| {
        app.update(Action::ToggleArm);
        if !app.armed() {
            tick(&mut app);
        }
        app.armed()
    });
    assert!(armed, "{:?}", app.message);
    // Unplugged while armed: disarmed, the safe command held.
    std::fs::remove_file(&name).expect("unlink");
    stop.store(true, Ordering::Relaxed);
    board.join().expect("board thread").expect("board ran");
    drop(slave);
    let down = (0..500).any(|_| {
        tick(&mut app);
        !app.armed()
    });
    assert!(down, "disarmed when the link went");
    let said = app
        .message
        .as_ref()
        .map(|m| m.1.clone())
        .unwrap_or_default();
    assert!(said.contains("radio link lost"), "{said}");
    // Plugged back: the link reconnects, and nothing is armed until the operator arms.
    let (board, stop, path, slave) = spawn_board();
    std::os::unix::fs::symlink(&path, &name).expect("symlink");
    let back = (0..800).any(|_| {
        tick(&mut app);
        link_is(&app, LinkState::Connected)
    });
    assert!(back, "the link came back");
    assert!(!app.armed(), "re-arming is the operator's act");
    // Disarmed, nothing is sent to the board that came back: it holds by itself, where it is
    // (a hold repeated while disarmed flew a fresh board to where the console last was).
    for _ in 0..100 {
        tick(&mut app);
    }
    drop(app);
    stop.store(true, Ordering::Relaxed);
    let stats = board.join().expect("board thread").expect("board ran");
    drop(slave);
    assert!(
        stats.setpoints <= 1,
        "setpoints reached the board while disarmed: {stats:?}"
    );
}

#[test]
fn the_stop_reaches_the_board_and_a_disarmed_platform_switch_sends_nothing() {
    // Second fresh-eye trial: the stop's safe command was handed to the link and cleared by
    // the next tick before the link's next send slot, so it never went out; `p` while disarmed
    // sent the old board a setpoint.
    let (mode, frame) = (ApiMode::Escaped, TxFrame::Transmit);
    let TappedBoard {
        board,
        stop,
        log,
        path,
        slave,
    } = spawn_tapped_board(mode, frame);
    let mut app = demo_console_on(&path, mode, frame);
    let tick = |app: &mut myopilot::console::App| {
        app.advance(0.01);
        std::thread::sleep(Duration::from_millis(10));
    };
    let armed = (0..500).any(|_| {
        tick(&mut app);
        app.update(Action::ToggleArm);
        app.armed()
    });
    assert!(armed, "armed: {:?}", app.message);
    // Flying: the demo's open lifts the elevation setpoint.
    let flying = (0..3000).any(|_| {
        tick(&mut app);
        app.telemetry()
            .is_some_and(|t| t.angles.elevation_deg > 1.0)
    });
    assert!(flying, "{:?}", app.flight.platform().status().link);
    let stopped_at = Instant::now();
    app.update(Action::Stop);
    for _ in 0..50 {
        tick(&mut app);
    }
    let safe_after_stop = {
        let log = log.lock().expect("log");
        log.setpoints
            .iter()
            .filter(|(t, _)| *t > stopped_at)
            .any(|(_, sp)| sp.elevation_deg == 0.0 && sp.pitch_deg == 0.0)
    };
    assert!(
        safe_after_stop,
        "the stop's safe command never reached the board"
    );
    // Disarmed: a platform switch sends the board nothing.
    for _ in 0..100 {
        tick(&mut app);
    }
    let switched_at = Instant::now();
    app.update(Action::NextPlatform);
    assert_eq!(app.platform_name(), "ur5-sim");
    drop(app);
    std::thread::sleep(Duration::from_millis(300));
    stop.store(true, Ordering::Relaxed);
    board.join().expect("board thread").expect("board ran");
    drop(slave);
    let log = log.lock().expect("log");
    let after: Vec<_> = log
        .setpoints
        .iter()
        .filter(|(t, _)| *t > switched_at)
        .collect();
    assert!(
        after.is_empty(),
        "setpoints after a disarmed switch: {after:?}"
    );
}
