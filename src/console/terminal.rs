//! The real terminal: raw mode and the alternate screen (restored on quit, Ctrl-C, SIGTERM,
//! SIGHUP and panic), a tokio loop with the data tick (100 Hz) apart from the redraw (30 Hz),
//! keys from crossterm on their own thread, resizes redrawn at once.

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

/// Run the console in this terminal until the operator quits or a signal arrives.
pub fn run(mut app: App) -> io::Result<()> {
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        restore();
        default_hook(info);
    }));
    enable_raw_mode()?;
    let _guard = Guard;
    execute!(io::stdout(), EnterAlternateScreen, crossterm::cursor::Hide)?;
    let mut terminal = Terminal::new(CrosstermBackend::new(io::stdout()))?;
    terminal.clear()?;
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let result = rt.block_on(event_loop(&mut app, &mut terminal));
    drop(app);
    result
}

async fn event_loop(
    app: &mut App,
    terminal: &mut Terminal<CrosstermBackend<Stdout>>,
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
            match app.live.as_mut() {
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
            }
            _ = live => {
                let now = Instant::now();
                let dt = now.duration_since(last).as_secs_f64().clamp(1e-6, 0.1);
                last = now;
                app.advance(dt);
            }
            _ = frame.tick() => {
                terminal.draw(|f| draw(app, f))?;
            }
            ev = rx.recv() => match ev {
                Some(Event::Key(k)) if k.kind != KeyEventKind::Release => app.handle_key(k),
                Some(Event::Resize(_, _)) => {
                    terminal.autoresize()?;
                    terminal.draw(|f| draw(app, f))?;
                }
                Some(_) => {}
                None => app.update(super::Action::Quit),
            },
            _ = signal => {
                tracing::info!("signal: quitting");
                app.update(super::Action::Quit);
            }
        }
    }
    Ok(())
}
