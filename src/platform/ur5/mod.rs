//! The simulated UR5 painting arm: kinematics, the minimum-norm controller.

pub mod controller;
pub mod kinematics;
pub mod scene;
pub mod sim;
pub mod station;

pub use controller::{orientation_error, Ur5Controller, Ur5Gains};
pub use kinematics::{forward, jacobian, Joints, JOINTS};
