//! myopilot: fly a robot with your forearm.
//!
//! A Myo armband's EMG and IMU (live over Bluetooth LE, or replayed from a session file) go
//! through the paper's signal pipeline ([`signal`]) into a user-specific Deep Q-Network that
//! recognises six gestures; a console turns them into platform setpoints. See
//! `docs/ARCHITECTURE.md` for how the modules fit together.

#![warn(missing_docs)]

pub mod alloc;
pub mod atomic;
pub mod console;
pub mod control;
pub mod dirs;
pub mod gesture;
pub mod hgr;
pub mod myo;
pub mod platform;
pub mod plot;
pub mod profile;
pub mod rng;
pub mod runtime;
pub mod session;
pub mod signal;
pub mod study;
pub mod synth;
