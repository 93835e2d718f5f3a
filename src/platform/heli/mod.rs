//! The 3-DOF tandem helicopter: rig parameters, the rigid-body model, the board's embedded
//! controller and the simulated helicopter that joins them.

pub mod controller;
pub mod hold;
pub mod model;
pub mod params;
pub mod run;
pub mod sim;
pub mod station;

pub use controller::{Angles, ControllerConfig, EmbeddedController};
pub use model::{HeliState, MotorForces};
pub use params::{HeliParams, ParamsError};
pub use sim::{step_metrics, HeliSim, HeliTelemetry, StepMetrics};
