//! One episode's randomisation, drawn from a seed, shared by the wearer and the robot.
//!
//! Episode `index` of a batch with seed `seed` is drawn from its own stream
//! ([`episode_seed`]), so an episode does not depend on which others run or in which order.
//! The draw order is fixed (side, object, tempo, object depth, lateral, yaw, stand x, y, heading,
//! then the walk's distance, speed and lateral offset); whoever needs more randomness (the
//! wearer's exoskeleton and sensor seeds, the expert's pauses) continues from the returned
//! generator.

use hexo_robot::Side;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::desc::{ObjectDesc, Range, SceneDesc, TaskDesc};

/// SplitMix64 of the batch seed and the episode index: episode seeds that do not overlap.
#[must_use]
pub fn episode_seed(seed: u64, index: u32) -> u64 {
    let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15_u64.wrapping_mul(u64::from(index) + 1));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Uniform in `[lo, hi)` (`lo` for an empty range).
pub fn uniform(rng: &mut ChaCha8Rng, [lo, hi]: Range) -> f64 {
    if hi > lo {
        rng.random_range(lo..hi)
    } else {
        lo
    }
}

/// The walk of a walking task.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WalkSample {
    /// Start (x, y) of the pelvis, m.
    pub start: [f64; 2],
    /// Distance walked, m.
    pub distance: f64,
    /// Walking speed, m/s.
    pub speed: f64,
}

/// One episode's draw.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TaskSample {
    /// Task name.
    pub task: String,
    /// Episode number in the batch.
    pub index: u32,
    /// The episode's seed (batch seed mixed with the index).
    pub seed: u64,
    /// Side of the object (and the hand that takes it).
    pub side: Side,
    /// Index of the object in the drawn-from set.
    pub object_index: usize,
    /// The object's name.
    pub object: String,
    /// Object position on the table (x, y), m.
    pub object_xy: [f64; 2],
    /// Object yaw, rad.
    pub object_yaw: f64,
    /// Tempo (phases last nominal / speed).
    pub speed: f64,
    /// Pelvis (x, y) at the table, m.
    pub stand: [f64; 2],
    /// Heading at the table, rad.
    pub stand_yaw: f64,
    /// The walk, for walking tasks.
    pub walk: Option<WalkSample>,
}

impl TaskSample {
    /// Draws episode `index` of a batch with seed `seed` from `objects` (a set of the task);
    /// returns the generator for the caller's further draws.
    #[must_use]
    pub fn draw(
        task: &TaskDesc,
        scene: &SceneDesc,
        objects: &[&ObjectDesc],
        seed: u64,
        index: u32,
    ) -> (Self, ChaCha8Rng) {
        let s = episode_seed(seed, index);
        let mut rng = ChaCha8Rng::seed_from_u64(s);
        let sp = &task.spawn;
        let side = if rng.random::<bool>() {
            Side::Left
        } else {
            Side::Right
        };
        let object_index = rng.random_range(0..objects.len().max(1));
        let speed = uniform(&mut rng, task.tempo.speed);
        let depth = uniform(&mut rng, sp.depth);
        let lateral = uniform(&mut rng, sp.lateral);
        let object_yaw = uniform(&mut rng, sp.yaw_deg).to_radians();
        let sg = if side == Side::Left { 1.0 } else { -1.0 };
        let off = sp.stand_offset;
        let nominal = scene.stand.xy;
        let stand = [
            nominal[0] + uniform(&mut rng, [-off, off]),
            nominal[1] + uniform(&mut rng, [-off, off]),
        ];
        let heading = scene.stand.heading_deg.to_radians();
        let mut stand_yaw =
            heading + uniform(&mut rng, [-sp.stand_yaw_deg, sp.stand_yaw_deg]).to_radians();
        let object_xy = [scene.front_edge() + depth, nominal[1] + sg * lateral];
        let walk = task.walk.as_ref().map(|w| {
            let distance = uniform(&mut rng, w.distance);
            let wspeed = uniform(&mut rng, w.speed);
            let lat = uniform(&mut rng, [-w.lateral, w.lateral]);
            let dx = (distance * distance - lat * lat).max(0.25).sqrt();
            let (c, s_) = (heading.cos(), heading.sin());
            let start = [stand[0] - dx * c - lat * s_, stand[1] - dx * s_ + lat * c];
            stand_yaw = (stand[1] - start[1]).atan2(stand[0] - start[0]);
            WalkSample {
                start,
                distance: (dx * dx + lat * lat).sqrt(),
                speed: wspeed,
            }
        });
        (
            Self {
                task: task.name.clone(),
                index,
                seed: s,
                side,
                object_index,
                object: objects
                    .get(object_index)
                    .map(|o| o.name.clone())
                    .unwrap_or_default(),
                object_xy,
                object_yaw,
                speed,
                stand,
                stand_yaw,
                walk,
            },
            rng,
        )
    }
}
