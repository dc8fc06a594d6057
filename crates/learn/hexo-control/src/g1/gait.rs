//! The per-foot gait clock (observation and contact-schedule rewards).
//!
//! The left foot's phase `φ ∈ [0, 1)` advances at `1 / period_s` while a motion is commanded;
//! the right foot runs `offset` behind. A foot is scheduled for stance while its phase is below
//! `stance_ratio`. While the robot is commanded to stand or squat the clock is held: both feet
//! read mid-stance and the phase restarts at 0 when walking resumes, so the policy sees one
//! unambiguous "stand" signal.

use std::f64::consts::TAU;

use super::command::Command;
use crate::config::GaitConfig;

/// One env's clock.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GaitClock {
    /// Left-foot phase, [0, 1).
    pub phase: f64,
}

impl GaitClock {
    /// Per-foot phases (left, right) in [0, 1), or `None` while held.
    #[must_use]
    pub fn phases(&self, cfg: &GaitConfig, cmd: &Command) -> Option<[f64; 2]> {
        (!cmd.is_still()).then(|| [self.phase, (self.phase + cfg.offset).rem_euclid(1.0)])
    }

    /// Advances by `dt` seconds under `cmd` (held, and reset to 0, while standing).
    pub fn advance(&mut self, cfg: &GaitConfig, cmd: &Command, dt: f64) {
        if cmd.is_still() {
            self.phase = 0.0;
        } else {
            self.phase = (self.phase + dt / cfg.period_s.max(1e-3)).rem_euclid(1.0);
        }
    }

    /// `[sin 2πφ_l, cos 2πφ_l, sin 2πφ_r, cos 2πφ_r]`; mid-stance for both feet while held.
    #[must_use]
    pub fn observation(&self, cfg: &GaitConfig, cmd: &Command) -> [f64; 4] {
        let [l, r] = self.phases(cfg, cmd).unwrap_or([0.5 * cfg.stance_ratio; 2]);
        [
            (TAU * l).sin(),
            (TAU * l).cos(),
            (TAU * r).sin(),
            (TAU * r).cos(),
        ]
    }

    /// Feet scheduled for stance (both while held).
    #[must_use]
    pub fn stance(&self, cfg: &GaitConfig, cmd: &Command) -> [bool; 2] {
        self.phases(cfg, cmd)
            .map_or([true; 2], |p| p.map(|x| x < cfg.stance_ratio))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::g1::Role;

    #[test]
    fn clock_runs_while_walking_and_holds_while_standing() {
        let cfg = GaitConfig::default();
        let walk = Command {
            vx: 0.5,
            role: Role::Walk,
            ..Command::stand(0.78)
        };
        let stand = Command::stand(0.78);
        let mut c = GaitClock::default();
        // Half a period: the feet have swapped roles.
        for _ in 0..20 {
            c.advance(&cfg, &walk, 0.02);
        }
        assert!((c.phase - 0.5).abs() < 1e-9);
        // Both feet in stance (double support: the stance is 55 % of the period).
        assert_eq!(c.stance(&cfg, &walk), [true, true]);
        let o = c.observation(&cfg, &walk);
        assert!(
            (o[0] - 0.0).abs() < 1e-9 && (o[1] + 1.0).abs() < 1e-9,
            "{o:?}"
        );
        // The right foot is half a period behind: its clock reads the left's a half period ago.
        assert!(
            (o[2] - 0.0).abs() < 1e-9 && (o[3] - 1.0).abs() < 1e-9,
            "{o:?}"
        );
        // A quarter period later the left foot swings while the right stands.
        let mut q = c;
        for _ in 0..10 {
            q.advance(&cfg, &walk, 0.02);
        }
        assert_eq!(q.stance(&cfg, &walk), [false, true]);
        c.advance(&cfg, &stand, 0.02);
        assert_eq!(c.phase, 0.0);
        assert_eq!(c.stance(&cfg, &stand), [true, true]);
        let held = c.observation(&cfg, &stand);
        assert_eq!(held[0..2], held[2..4]);
    }
}
