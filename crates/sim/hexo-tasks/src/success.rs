//! Honest success detection for placing an object in the tray, on plain state (so it is tested
//! on constructed states, and the same code scores robot trials and wearer episodes).
//!
//! The object counts as **placed** at an instant when its centre is inside the tray's inner box
//! (inside the walls, above the floor, at most `max_height` above it), it moves slower than
//! `max_speed`, and it touches no hand. The trial **succeeds** once it has been placed without
//! interruption for `hold_s` and the robot has not fallen; a fall at any time fails the trial.

use nalgebra::{Point3, Vector3};

use crate::desc::{SceneDesc, SuccessDesc};

/// What the detector needs to know at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaceObservation {
    /// Time, s.
    pub t: f64,
    /// Object centre (world), m.
    pub object: Point3<f64>,
    /// Object linear velocity (world), m/s.
    pub velocity: Vector3<f64>,
    /// Whether any hand geom touches the object.
    pub touching_hand: bool,
    /// Whether the robot has fallen (see [`fallen`]).
    pub fallen: bool,
}

/// The tray's inside as an axis-aligned box (world frame).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct TrayBox {
    /// Centre of the inside (x, y), m.
    pub center: [f64; 2],
    /// Inner half extents (x, y), m.
    pub half: [f64; 2],
    /// Height of the tray floor's top surface, m.
    pub floor_z: f64,
    /// Highest centre height that counts, m.
    pub top_z: f64,
}

impl TrayBox {
    /// The inside of a scene's tray.
    #[must_use]
    pub fn of(scene: &SceneDesc, success: &SuccessDesc) -> Self {
        let floor_z = scene.table.height + scene.tray.floor;
        Self {
            center: scene.tray.center,
            half: scene.tray.inner_half(),
            floor_z,
            top_z: floor_z + success.max_height,
        }
    }

    /// Whether a point is inside.
    #[must_use]
    pub fn contains(&self, p: &Point3<f64>) -> bool {
        (p.x - self.center[0]).abs() <= self.half[0]
            && (p.y - self.center[1]).abs() <= self.half[1]
            && p.z > self.floor_z
            && p.z <= self.top_z
    }
}

/// Whether the robot has fallen: pelvis below `min_height` or the torso tilted more than
/// `max_tilt` (rad) from upright.
#[must_use]
pub fn fallen(pelvis_z: f64, torso_up: &Vector3<f64>, min_height: f64, max_tilt: f64) -> bool {
    pelvis_z < min_height || torso_up.z < max_tilt.cos()
}

/// The verdict so far.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Not (yet) successful.
    Pending,
    /// Placed and held still for the hold time.
    Success,
    /// The robot fell.
    Fallen,
}

/// The success state machine of one trial.
#[derive(Clone, Debug, PartialEq)]
pub struct PlaceDetector {
    tray: TrayBox,
    max_speed: f64,
    hold_s: f64,
    placed_since: Option<f64>,
    verdict: Verdict,
    /// Time of the verdict (success or fall), s.
    pub decided_at: Option<f64>,
    /// Whether the object was ever placed (inside, slow, free) at some instant.
    pub ever_placed: bool,
}

impl PlaceDetector {
    /// A detector for a tray and thresholds.
    #[must_use]
    pub fn new(tray: TrayBox, success: &SuccessDesc) -> Self {
        Self {
            tray,
            max_speed: success.max_speed,
            hold_s: success.hold_s,
            placed_since: None,
            verdict: Verdict::Pending,
            decided_at: None,
            ever_placed: false,
        }
    }

    /// The tray box.
    #[must_use]
    pub fn tray(&self) -> &TrayBox {
        &self.tray
    }

    /// Whether the object is placed at this instant (inside, slow, touching no hand).
    #[must_use]
    pub fn placed_now(&self, o: &PlaceObservation) -> bool {
        self.tray.contains(&o.object) && o.velocity.norm() < self.max_speed && !o.touching_hand
    }

    /// Feeds one observation; returns the verdict so far (final once not pending).
    pub fn update(&mut self, o: &PlaceObservation) -> Verdict {
        if self.verdict != Verdict::Pending {
            return self.verdict;
        }
        if o.fallen {
            self.verdict = Verdict::Fallen;
            self.decided_at = Some(o.t);
            return self.verdict;
        }
        if self.placed_now(o) {
            self.ever_placed = true;
            let since = *self.placed_since.get_or_insert(o.t);
            if o.t - since >= self.hold_s - 1e-9 {
                self.verdict = Verdict::Success;
                self.decided_at = Some(o.t);
            }
        } else {
            self.placed_since = None;
        }
        self.verdict
    }

    /// The verdict so far.
    #[must_use]
    pub fn verdict(&self) -> Verdict {
        self.verdict
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Library;

    fn detector() -> PlaceDetector {
        let lib = Library::builtin().expect("library");
        let task = lib.task("place_toy").expect("task");
        let scene = lib.scene(&task.scene).expect("scene");
        PlaceDetector::new(TrayBox::of(scene, &task.success), &task.success)
    }

    fn obs(t: f64, p: [f64; 3], v: f64, touching: bool) -> PlaceObservation {
        PlaceObservation {
            t,
            object: Point3::new(p[0], p[1], p[2]),
            velocity: Vector3::new(v, 0.0, 0.0),
            touching_hand: touching,
            fallen: false,
        }
    }

    /// Runs a constant state at 100 Hz for `secs`.
    fn run(
        d: &mut PlaceDetector,
        t0: f64,
        secs: f64,
        f: impl Fn(f64) -> PlaceObservation,
    ) -> Verdict {
        let mut v = d.verdict();
        for k in 0..=(secs * 100.0).round() as i64 {
            v = d.update(&f(t0 + k as f64 * 0.01));
        }
        v
    }

    #[test]
    fn toy_resting_in_the_tray_succeeds_after_the_hold_time() {
        let mut d = detector();
        let tray = *d.tray();
        let z = tray.floor_z + 0.025;
        let c = tray.center;
        // 0.45 s is not enough…
        assert_eq!(
            run(&mut d, 0.0, 0.45, |t| obs(t, [c[0], c[1], z], 0.002, false)),
            Verdict::Pending
        );
        // …0.5 s is.
        assert_eq!(
            run(&mut d, 0.46, 0.1, |t| obs(t, [c[0], c[1], z], 0.002, false)),
            Verdict::Success
        );
        assert!((d.decided_at.unwrap() - 0.5).abs() < 0.011);
    }

    #[test]
    fn toy_on_the_rim_is_not_in_the_tray() {
        let mut d = detector();
        let tray = *d.tray();
        // Centre over the front wall (inner edge + 6 mm), at rim height + half the cube.
        let x = tray.center[0] - tray.half[0] - 0.006;
        let z = tray.floor_z + 0.035 + 0.025;
        assert!(!tray.contains(&Point3::new(x, tray.center[1], z)));
        assert_eq!(
            run(&mut d, 0.0, 2.0, |t| obs(
                t,
                [x, tray.center[1], z],
                0.0,
                false
            )),
            Verdict::Pending
        );
        assert!(!d.ever_placed);
    }

    #[test]
    fn toy_still_in_the_hand_over_the_tray_is_not_success() {
        let mut d = detector();
        let tray = *d.tray();
        let c = tray.center;
        // Held still inside the box (just above the floor) but the fingers touch it.
        let p = [c[0], c[1], tray.floor_z + 0.03];
        assert_eq!(
            run(&mut d, 0.0, 3.0, |t| obs(t, p, 0.0, true)),
            Verdict::Pending
        );
        // Held above the box: not inside either.
        let high = [c[0], c[1], tray.top_z + 0.05];
        assert_eq!(
            run(&mut d, 3.0, 3.0, |t| obs(t, high, 0.0, false)),
            Verdict::Pending
        );
        // Released: it rests, and then it counts.
        assert_eq!(
            run(&mut d, 6.0, 0.6, |t| obs(t, p, 0.0, false)),
            Verdict::Success
        );
    }

    #[test]
    fn toy_that_bounces_out_fails_and_interruptions_restart_the_hold() {
        let mut d = detector();
        let tray = *d.tray();
        let c = tray.center;
        let inside = [c[0], c[1], tray.floor_z + 0.025];
        // Still inside for 0.3 s, then it bounces (fast) and lands beside the tray.
        assert_eq!(
            run(&mut d, 0.0, 0.3, |t| obs(t, inside, 0.0, false)),
            Verdict::Pending
        );
        assert_eq!(
            run(&mut d, 0.31, 0.1, |t| obs(t, inside, 0.4, false)),
            Verdict::Pending
        );
        let outside = [
            c[0] - tray.half[0] - 0.06,
            c[1],
            tray.floor_z - 0.008 + 0.025,
        ];
        assert_eq!(
            run(&mut d, 0.42, 3.0, |t| obs(t, outside, 0.0, false)),
            Verdict::Pending
        );
        assert!(d.ever_placed, "it was inside and still for a moment");
    }

    #[test]
    fn a_fall_fails_the_trial_even_with_the_toy_in_the_tray() {
        let mut d = detector();
        let tray = *d.tray();
        let c = tray.center;
        let mut o = obs(0.0, [c[0], c[1], tray.floor_z + 0.025], 0.0, false);
        d.update(&o);
        o.t = 0.2;
        o.fallen = true;
        assert_eq!(d.update(&o), Verdict::Fallen);
        o.t = 1.0;
        o.fallen = false;
        assert_eq!(d.update(&o), Verdict::Fallen, "verdicts are final");
        assert!(fallen(0.3, &Vector3::z(), 0.45, 1.0));
        assert!(fallen(0.78, &Vector3::new(0.9, 0.0, 0.44), 0.45, 1.0));
        assert!(!fallen(0.78, &Vector3::new(0.1, 0.0, 0.99), 0.45, 1.0));
    }
}
