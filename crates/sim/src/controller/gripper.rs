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
        self.target_at(self.current)
    }

    /// Finger target (m) for command `c`.
    pub fn target_at(&self, c: f32) -> f32 {
        let t = 0.5 * (c.clamp(-1.0, 1.0) + 1.0);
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

    #[test]
    fn panda_targets_equal_robosuite_actuator_commands() {
        // robosuite's PandaGripper: `current += [-1, +1] * 0.01 * sign(a)` per substep, clipped
        // to [-1, 1], then each actuator gets `bias + weight * current` of its ctrlrange
        // ([0, 0.04] for finger 1, [-0.04, 0] for finger 2). Finger 1's robosuite command is
        // the negated internal one, finger 2's is the same as finger 2's target here (mimic -1).
        let mut g = GripperController::new(0.04, 0.0, -1.0);
        let mut rs = [1.0f32, -1.0]; // robosuite's current_action after a full open
        let ctrl = |c: [f32; 2]| [0.02 + 0.02 * c[0], -0.02 + 0.02 * c[1]];
        for (k, a) in [0.7f32, 1.0, -0.2, 0.0, 1.0]
            .iter()
            .cycle()
            .take(500)
            .enumerate()
        {
            let t = g.substep(*a);
            let d = 0.01 * a.signum() * if *a == 0.0 { 0.0 } else { 1.0 };
            rs = [(rs[0] - d).clamp(-1.0, 1.0), (rs[1] + d).clamp(-1.0, 1.0)];
            let [f1, f2] = ctrl(rs);
            assert!(
                (t - f1).abs() < 1e-5 && (-t - f2).abs() < 1e-5,
                "substep {k}: {t} vs {f1} {f2}"
            );
        }
    }
}
