//! The real terminal: raw mode and the alternate screen (restored on quit, Ctrl-C, SIGTERM,
//! SIGHUP and panic), a tokio loop with the data tick (100 Hz) apart from the redraw (30 Hz),
//! keys from crossterm on their own thread, resizes redrawn at once. Every iteration's work
//! (one `select!` branch: an advance, a redraw, a key) is timed; the longest is logged on exit
//! ([`LoopStats`], printed too with `MYOPILOT_LOOP_STATS=1`). Nothing slow runs here: loads and
//! the armband's release are jobs (`console::jobs`).

use super::app::App;
use super::draw::draw;
use crossterm::event::{Event, KeyEventKind};
use crossterm::execute;
use crossterm::terminal::{
    disable_raw_mode, enable_raw_mode, EnterAlternateScreen, LeaveAlternateScreen,
};
use ratatui::backend::CrosstermBackend;
use ratatui::Terminal;
use std::io::{self, Stdout};
use std::time::{Duration, Instant};

/// Data tick, seconds of console time per step.
pub const TICK: Duration = Duration::from_millis(10);
/// Redraw interval (30 frames/s).
pub const FRAME: Duration = Duration::from_millis(33);

/// The longest one loop iteration's work should take: at 100 Hz data and 30 Hz redraws,
/// longer is a visibly stuck screen and a late watchdog.
pub const LOOP_BUDGET: Duration = Duration::from_millis(20);

/// How long the console loop's iterations took (wall clock): each iteration runs one
/// `select!` branch (an advance, a redraw, a key or a resize), timed from its start to its end.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LoopStats {
    /// Iterations timed.
    pub iterations: u64,
    /// The longest iteration's work.
    pub longest: Duration,
    /// The branch that took it ("advance", "live", "draw", "key", "resize"); empty before the
    /// first.
    pub longest_branch: &'static str,
    /// Iterations whose work took longer than [`LOOP_BUDGET`].
    pub over_budget: u64,
}

impl LoopStats {
    /// Counts one iteration of `branch` that took `took`.
    pub fn record(&mut self, branch: &'static str, took: Duration) {
        self.iterations += 1;
        if took > LOOP_BUDGET {
            self.over_budget += 1;
        }
        if took > self.longest {
            self.longest = took;
            self.longest_branch = branch;
            if took > LOOP_BUDGET {
                tracing::warn!(
                    "console loop: {branch} took {:.1} ms (budget {} ms)",
                    took.as_secs_f64() * 1e3,
                    LOOP_BUDGET.as_millis()
                );
            }
        }
    }

    /// One line: the longest iteration, its branch, and how many went over the budget.
    pub fn summary(&self) -> String {
        format!(
            "console loop: longest iteration {:.2} ms ({}), {} of {} over {} ms",
            self.longest.as_secs_f64() * 1e3,
            if self.longest_branch.is_empty() {
                "none"
            } else {
                self.longest_branch
            },
            self.over_budget,
            self.iterations,
            LOOP_BUDGET.as_millis()
        )
    }
}

fn restore() {
    let _ = disable_raw_mode();
    let _ = execute!(io::stdout(), LeaveAlternateScreen, crossterm::cursor::Show);
}

struct Guard;

impl Drop for Guard {
    fn drop(&mut self) {
        restore();
    }
}

/// Run the console in this terminal until the operator quits or a signal arrives. The loop's
/// timing ([`LoopStats::summary`]) goes to the log on exit, and to stderr when the environment
/// has `MYOPILOT_LOOP_STATS` set (non-empty).
pub fn run(app: App) -> io::Result<()> {
    let stats = run_timed(app)?;
    tracing::info!("{}", stats.summary());
    if std::env::var_os("MYOPILOT_LOOP_STATS").is_some_and(|v| !v.is_empty()) {
        eprintln!("{}", stats.summary());
    }
    Ok(())
}

/// [`run`], handing back the loop's timing (the terminal restored by then).
pub fn run_timed(mut app: App) -> io::Result<LoopStats> {
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        restore();
        default_hook(info);
    }));
    enable_raw_mode()?;
    let guard = Guard;
    execute!(io::stdout(), EnterAlternateScreen, crossterm::cursor::Hide)?;
    let mut terminal = Terminal::new(CrosstermBackend::new(io::stdout()))?;
    terminal.clear()?;
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let mut stats = LoopStats::default();
    let result = rt.block_on(event_loop(&mut app, &mut terminal, &mut stats));
    // An armband being released lets go before the process ends (its driver's own bound).
    app.jobs
        .wait_for(super::jobs::JobKind::ArmbandStop, Duration::from_secs(4));
    drop(app);
    drop(guard);
    result.map(|()| stats)
}

async fn event_loop(
    app: &mut App,
    terminal: &mut Terminal<CrosstermBackend<Stdout>>,
    stats: &mut LoopStats,
) -> io::Result<()> {
    let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel::<Event>();
    std::thread::Builder::new()
        .name("keys".into())
        .spawn(move || {
            while let Ok(ev) = crossterm::event::read() {
                if tx.send(ev).is_err() {
                    break;
                }
            }
        })?;
    #[cfg(unix)]
    let (mut term_sig, mut hup_sig, mut int_sig) = {
        use tokio::signal::unix::{signal, SignalKind};
        (
            signal(SignalKind::terminate())?,
            signal(SignalKind::hangup())?,
            signal(SignalKind::interrupt())?,
        )
    };
    let mut tick = tokio::time::interval(TICK);
    let mut frame = tokio::time::interval(FRAME);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    frame.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    // The size the keys are judged by (below the minimum only stop and quit act).
    if let Ok(s) = terminal.size() {
        app.resize(s.width, s.height);
    }
    let mut last = Instant::now();
    while !app.quit {
        #[cfg(unix)]
        let signal = async {
            tokio::select! {
                _ = term_sig.recv() => {},
                _ = hup_sig.recv() => {},
                _ = int_sig.recv() => {},
            }
        };
        #[cfg(not(unix))]
        let signal = async {
            let _ = tokio::signal::ctrl_c().await;
        };
        // The live armband wakes the loop as its data arrives, so a frame reaches the pipeline
        // within microseconds instead of waiting for the next tick.
        let live = async {
            match app.flight.live_mut() {
                Some(l) => l.ready().await,
                None => std::future::pending::<()>().await,
            }
        };
        tokio::select! {
            _ = tick.tick() => {
                let now = Instant::now();
                let dt = now.duration_since(last).as_secs_f64().min(0.1);
                last = now;
                app.advance(dt);
                stats.record("advance", now.elapsed());
            }
            _ = live => {
                let now = Instant::now();
                let dt = now.duration_since(last).as_secs_f64().clamp(1e-6, 0.1);
                last = now;
                app.advance(dt);
                stats.record("live", now.elapsed());
            }
            _ = frame.tick() => {
                let t0 = Instant::now();
                terminal.draw(|f| draw(app, f))?;
                stats.record("draw", t0.elapsed());
            }
            ev = rx.recv() => {
                let t0 = Instant::now();
                match ev {
                    Some(Event::Key(k)) if k.kind != KeyEventKind::Release => {
                        app.handle_key(k);
                        stats.record("key", t0.elapsed());
                    }
                    Some(Event::Resize(w, h)) => {
                        app.resize(w, h);
                        terminal.autoresize()?;
                        terminal.draw(|f| draw(app, f))?;
                        stats.record("resize", t0.elapsed());
                    }
                    Some(_) => {}
                    None => app.update(super::Action::Quit),
                }
            }
            _ = signal => {
                tracing::info!("signal: quitting");
                app.update(super::Action::Quit);
            }
        }
    }
    Ok(())
}
