//! Gripper command -> finger position targets, rate-limited like robosuite's
//! `grip_action`: every physics substep the internal command moves by at most 0.01 towards
//! `sign(action)` (so a full open-to-close swing takes 200 substeps = 8 control steps);
//! -1 opens, +1 closes.

/// Rate-limited gripper command.
#[derive(Debug, Clone)]
pub struct GripperController {
    current: f32,
    /// Finger opening (m) at command -1.
    open: f32,
    /// Finger opening (m) at command +1.
    closed: f32,
}

impl GripperController {
    /// A controller mapping commands to finger positions in `[closed, open]` metres.
    pub fn new(open: f32, closed: f32, initial: f32) -> Self {
        Self {
            current: initial.clamp(-1.0, 1.0),
            open,
            closed,
        }
    }

    /// Advances one substep towards the sign of `action` and returns the finger target (m).
    pub fn substep(&mut self, action: f32) -> f32 {
        let dir = if action > 0.0 {
            1.0
        } else if action < 0.0 {
            -1.0
        } else {
            0.0
        };
        self.current = (self.current + 0.01 * dir).clamp(-1.0, 1.0);
        self.target()
    }

    /// Current internal command in [-1, 1].
    pub fn command(&self) -> f32 {
        self.current
    }

    /// Finger target (m) for the current command.
    pub fn target(&self) -> f32 {
        let t = 0.5 * (self.current + 1.0);
        self.open + (self.closed - self.open) * t
    }

    /// Sets the command so that its finger target is `opening` (m, clamped to the travel):
    /// used when a fixed initial state sets the fingers.
    pub fn set_from_opening(&mut self, opening: f32) {
        let span = self.closed - self.open;
        if span.abs() > f32::EPSILON {
            let t = ((opening - self.open) / span).clamp(0.0, 1.0);
            self.current = 2.0 * t - 1.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_swing_takes_two_hundred_substeps() {
        let mut g = GripperController::new(0.035, 0.0, -1.0);
        assert_eq!(g.target(), 0.035);
        for _ in 0..199 {
            g.substep(0.3);
        }
        assert!(g.command() < 1.0 && g.target() > 0.0);
        g.substep(0.3);
        assert!((g.command() - 1.0).abs() < 1e-5, "{}", g.command());
        assert!(g.target().abs() < 1e-6);
        // Zero holds, negative opens at the same rate.
        g.substep(0.0);
        assert!((g.command() - 1.0).abs() < 1e-5);
        g.substep(-1.0);
        assert!((g.command() - 0.99).abs() < 1e-5);
    }
}
