//! The operator console (ratatui + crossterm + tokio): screens, actions, keymaps, the script
//! runner, and the terminal loop. `App` holds the state; `draw::draw` renders it as a pure
//! function; events become actions, actions update the state.

pub mod action;
pub mod adapt;
pub mod annotate;
pub mod app;
pub mod calibrate;
pub mod draw;
pub mod keymap;
pub mod operate;
pub mod script;
pub mod setup;
pub mod source;
pub mod terminal;

pub use action::Action;
pub use app::{interlock, jobs};
pub use app::{App, ConsoleConfig, Screen};
pub use keymap::{Key, Keymap, KeymapError, Scope};
