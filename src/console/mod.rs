//! The operator console (ratatui + crossterm + tokio): screens, actions, keymaps, the script
//! runner, and the terminal loop. `App` holds the shared state and routes actions; the
//! components (`replay`, `pickers`, `help`) hold their own state, answer an action with
//! [`effect::Effect`]s the App applies, and draw themselves purely; `draw::draw` renders the
//! whole console as a pure function.

pub mod action;
pub mod adapt;
pub mod app;
pub mod bundled;
pub mod calibrate;
pub mod draw;
pub mod effect;
pub mod files;
pub mod help;
pub mod job_result;
pub mod keymap;
pub mod operate;
pub mod pickers;
pub mod recalibrate;
pub mod replay;
pub mod script;
pub mod setup;
pub mod terminal;
mod theme;

pub use action::Action;
pub use app::{interlock, jobs};
pub use app::{App, ConsoleConfig, Screen};
pub use keymap::{Key, Keymap, KeymapError, Scope};
