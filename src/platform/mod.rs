//! What the gestures drive: the helicopter (simulated, or real over an XBee radio) and the
//! simulated UR5 (the `platform` room of the design).

pub mod heli;
pub mod link;
pub mod protocol;
pub mod ur5;
pub mod xbee;
