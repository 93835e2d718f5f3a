//! The runtime room: what runs between the armband and the machine, below the console and
//! free of any terminal.
//!
//! - [`pipeline`]: a loaded profile on a stream of frames (Featurizer → Q-network →
//!   Recognizer, one window at a time), the same code offline training and `eval` use.
//! - [`source`]: where frames come from, behind one [`source::Source`] trait: a replayed
//!   session ([`source::Player`]), the practice armband ([`source::SyntheticArmband`]) and the
//!   live Myo armband.
//! - [`flight`]: the flight loop, source → pipeline → recognizer → Commander → platform →
//!   recorder ([`crate::session::Recorder`]), one tick in and a report out. It alone owns the arm state, the setpoints and the
//!   model in use; the console, `myopilot script` and the tests drive it with requests it may
//!   refuse or answer by disarming.

pub mod flight;
pub mod pipeline;
pub mod source;

pub use flight::{ArmState, Change, EventReport, FlightLoop, Sight, TickReport, WindowReport};
pub use pipeline::{softmax_confidence, FrameOutput, LivePipeline, WindowOutput, RECENT_WINDOWS};
