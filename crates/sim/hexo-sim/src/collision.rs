//! Kinematic replay of whole-robot joint configurations in the robot scene and its
//! self-collisions: what `hexo dataset check` reports for a dataset's targets.
//!
//! Per configuration: the 29 body joints (clamped to their limits) and the 12 active Inspire
//! joints (the mimic joints follow with their ratios, as the equality constraints would make
//! them) are written into `qpos` with the pelvis at the standing keyframe, `mj_forward` runs
//! collision detection, and every contact between two robot bodies deeper than
//! [`SelfCollision::depth`] counts (the floor and the world are not the robot). Body pairs that
//! already touch in the standing pose are the model's own overlaps, not collisions, and are
//! ignored. The hand geoms collide with the robot's body but not with each other
//! (`hexo_robot::inspire`).

use std::collections::BTreeSet;

use hexo_robot::joints::MIMIC_JOINTS;
use hexo_robot::{BODY_JOINTS, HAND_JOINTS, NUM_ACTIVE_JOINTS, NUM_BODY_JOINTS};
use mujoco_rs::prelude::MjtObjBase;

use crate::{SimData, SimError, SimModel};

/// A body pair in contact, `(a, b)` with `a < b`, by body id.
pub type BodyPair = (usize, usize);

/// Self-collision checker over a robot scene.
pub struct SelfCollision<'m> {
    data: SimData<'m>,
    mimic: Vec<(usize, usize, f64)>,
    ignored: BTreeSet<BodyPair>,
    /// Penetration depth that counts as a collision, m (default: 0.002).
    pub depth: f64,
}

impl<'m> SelfCollision<'m> {
    /// A checker on a scene generated from the robot description.
    ///
    /// # Errors
    /// [`SimError::NotARobotScene`], [`SimError::UnknownName`] for a missing mimic joint.
    pub fn new(model: &'m SimModel) -> Result<Self, SimError> {
        model.robot_indices()?;
        let qadr = model.mj.jnt_qposadr();
        let mut mimic = Vec::new();
        for m in MIMIC_JOINTS.iter() {
            let j = model.id(MjtObjBase::mjOBJ_JOINT, m.name)?;
            let f = model.id(MjtObjBase::mjOBJ_JOINT, m.follows)?;
            mimic.push((
                usize::try_from(qadr[j]).unwrap_or(0),
                usize::try_from(qadr[f]).unwrap_or(0),
                m.ratio,
            ));
        }
        let mut this = Self {
            data: SimData::new(model),
            mimic,
            ignored: BTreeSet::new(),
            depth: 0.002,
        };
        let mut stand = [0.0; NUM_ACTIVE_JOINTS];
        stand[..NUM_BODY_JOINTS].copy_from_slice(&hexo_robot::joints::default_pose());
        for (i, h) in HAND_JOINTS.iter().enumerate() {
            stand[NUM_BODY_JOINTS + i] = h.lower.max(0.0_f64.min(h.upper));
        }
        this.ignored = this.pairs(&stand)?.into_iter().collect();
        Ok(this)
    }

    /// Body pairs ignored because they touch in the standing pose.
    #[must_use]
    pub fn ignored(&self) -> &BTreeSet<BodyPair> {
        &self.ignored
    }

    /// Name of a body (for reports).
    #[must_use]
    pub fn body_name(&self, body: usize) -> String {
        self.data
            .model()
            .name(MjtObjBase::mjOBJ_BODY, body)
            .unwrap_or_else(|| body.to_string())
    }

    fn pairs(&mut self, q: &[f64; NUM_ACTIVE_JOINTS]) -> Result<Vec<BodyPair>, SimError> {
        let mut body = [0.0; NUM_BODY_JOINTS];
        body.copy_from_slice(&q[..NUM_BODY_JOINTS]);
        for (i, v) in body.iter().enumerate() {
            if !v.is_finite() {
                return Err(SimError::NonFiniteControl { index: i });
            }
        }
        self.data.set_body_q(&body)?;
        let idx = self.data.model().robot_indices()?.clone();
        let hands = idx.hands.as_ref().ok_or(SimError::NoHands)?;
        {
            let qpos = self.data.mj.qpos_mut();
            for (i, h) in HAND_JOINTS.iter().enumerate() {
                let v = q[NUM_BODY_JOINTS + i];
                if !v.is_finite() {
                    return Err(SimError::NonFiniteControl {
                        index: NUM_BODY_JOINTS + i,
                    });
                }
                qpos[hands.qpos[i]] = v.clamp(h.lower, h.upper);
            }
            for &(j, f, ratio) in &self.mimic {
                qpos[j] = ratio * qpos[f];
            }
        }
        self.data.forward();
        let m = &self.data.model().mj;
        let body_of = m.geom_bodyid();
        let root_of = m.body_rootid();
        let robot_root = idx.pelvis;
        let mut out = BTreeSet::new();
        for c in self.data.mj.contact() {
            if c.dist > -self.depth {
                continue;
            }
            let (g1, g2) = (c.geom[0], c.geom[1]);
            let (Ok(g1), Ok(g2)) = (usize::try_from(g1), usize::try_from(g2)) else {
                continue;
            };
            let b1 = usize::try_from(body_of[g1]).unwrap_or(0);
            let b2 = usize::try_from(body_of[g2]).unwrap_or(0);
            let r1 = usize::try_from(root_of[b1]).unwrap_or(0);
            let r2 = usize::try_from(root_of[b2]).unwrap_or(0);
            if r1 != robot_root || r2 != robot_root || b1 == b2 {
                continue;
            }
            out.insert((b1.min(b2), b1.max(b2)));
        }
        Ok(out.into_iter().collect())
    }

    /// Body pairs of the robot in collision at `q` (41 values: body joints in SDK order, then
    /// the Inspire joints, rad), excluding the standing pose's own contacts.
    ///
    /// # Errors
    /// [`SimError::NonFiniteControl`] for a NaN joint.
    pub fn collisions(&mut self, q: &[f64; NUM_ACTIVE_JOINTS]) -> Result<Vec<BodyPair>, SimError> {
        let mut v = self.pairs(q)?;
        v.retain(|p| !self.ignored.contains(p));
        Ok(v)
    }

    /// Joint names in the order [`SelfCollision::collisions`] reads them.
    #[must_use]
    pub fn joint_names() -> Vec<&'static str> {
        BODY_JOINTS
            .iter()
            .map(|j| j.name)
            .chain(HAND_JOINTS.iter().map(|j| j.name))
            .collect()
    }
}
