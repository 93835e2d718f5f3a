//! The helicopter board's own hold, written once: the real board's firmware model
//! ([`crate::platform::link::serve_helicopter`]) and the console's simulated board (heli-sim)
//! both use it, each with the limits it clamps to (the console: the profile's).

use crate::control::{HeliLimits, HeliSetpoint};

/// No setpoint for this long → the board's safe hold, seconds (as heli-sim and the real board
/// do).
pub const BOARD_HOLD_S: f64 = 0.5;

/// The board's dead-man hold: while setpoints keep arriving (each within
/// [`BoardHold::after_s`] of the last) it flies them; once they stop it holds the safe form of
/// where its travel comes to rest, made once per silence so the held travel does not drift.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoardHold {
    /// Seconds without a setpoint before the hold.
    pub after_s: f64,
    last_rx_s: Option<f64>,
    hold: Option<HeliSetpoint>,
}

impl BoardHold {
    /// A board that has received nothing yet; its first look makes the hold.
    pub fn new(after_s: f64) -> BoardHold {
        BoardHold {
            after_s,
            last_rx_s: None,
            hold: None,
        }
    }

    /// A board that starts holding `setpoint` (the real board powers up in its hold).
    pub fn holding(after_s: f64, setpoint: HeliSetpoint) -> BoardHold {
        BoardHold {
            hold: Some(setpoint),
            ..BoardHold::new(after_s)
        }
    }

    /// A setpoint arrived at `at_s` (seconds, the board's clock): the hold ends.
    pub fn received(&mut self, at_s: f64) {
        self.last_rx_s = Some(at_s);
        self.hold = None;
    }

    /// Whether the last setpoint is still in force at `now_s` (received at most
    /// [`BoardHold::after_s`] before; NaN times are never fresh).
    pub fn is_fresh(&self, now_s: f64) -> bool {
        self.last_rx_s.is_some_and(|t| now_s - t <= self.after_s)
    }

    /// The hold setpoint: made on the first call of a silence (travel where the body comes to
    /// rest, `rest_travel_deg`, its safe form within `limits`), the same one after that.
    pub fn hold(
        &mut self,
        rest_travel_deg: impl FnOnce() -> f64,
        limits: &HeliLimits,
    ) -> HeliSetpoint {
        *self.hold.get_or_insert_with(|| {
            HeliSetpoint {
                travel_deg: rest_travel_deg(),
                ..HeliSetpoint::default()
            }
            .safe(limits)
        })
    }

    /// The hold in force, if the board is holding.
    pub fn held(&self) -> Option<HeliSetpoint> {
        self.hold
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holds_after_silence_once_per_silence_with_the_given_limits() {
        let limits = HeliLimits {
            safe_elevation_deg: -7.0,
            ..HeliLimits::default()
        };
        let mut b = BoardHold::new(BOARD_HOLD_S);
        assert!(!b.is_fresh(0.0), "nothing received yet");
        b.received(1.0);
        assert!(b.is_fresh(1.5) && !b.is_fresh(1.51));
        assert_eq!(b.held(), None);
        let h = b.hold(|| 12.0, &limits);
        assert_eq!(
            (h.travel_deg, h.elevation_deg, h.pitch_deg),
            (12.0, -7.0, 0.0)
        );
        // Made once: a later look keeps the first rest travel.
        assert_eq!(b.hold(|| 40.0, &limits), h);
        b.received(2.0);
        assert_eq!(b.held(), None, "a setpoint ends the hold");
        assert!(!b.is_fresh(f64::NAN));
    }
}
