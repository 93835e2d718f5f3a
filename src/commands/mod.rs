//! Subcommands of the `myopilot` binary, one module per area (parsing lives beside each).

pub mod adapt;
pub mod console;
pub mod myo;
pub mod platform;
