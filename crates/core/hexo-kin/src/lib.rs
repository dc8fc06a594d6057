//! # hexo-kin
//!
//! Kinematics of tree-structured robots (the G1, the exoskeleton, a human skeleton), split into
//! an immutable [`KinModel`] and a mutable [`KinData`], evaluated by free functions:
//!
//! * [`forward_kinematics`] — world poses of bodies and frames, reproducing MuJoCo's
//!   `mj_kinematics` step for step (same joint semantics, same quaternion normalisation), so a
//!   model built from an MJCF gives MuJoCo's `xpos`/`xquat`/`site_xpos` to rounding;
//! * [`point_jacobian`], [`frame_jacobian`], [`frame_jacobian_subset`] — 6×nv geometric
//!   Jacobians with MuJoCo's column (dof) semantics, comparable to `mj_jac`;
//! * [`solve_ik`] — Levenberg–Marquardt inverse kinematics on any subset of joints for any
//!   number of position / orientation / pose targets, with limits, warm start and optional
//!   regularisation toward a rest configuration;
//! * [`SubChain`] — a chain of `N` hinge/slide joints extracted once, with stack-only
//!   [`fk`](SubChain::fk), [`jacobian`](SubChain::jacobian) and [`solve`](SubChain::solve) for
//!   the small per-frame sub-problems of retargeting (shoulder: upper-arm orientation →
//!   pitch/roll/yaw; wrist: hand quaternion → roll/pitch/yaw), a few µs per solve;
//! * [`integrate`] / [`difference`] — `mj_integratePos` / `mj_differentiatePos`.
//!
//! **Does not**: parse MJCF or URDF (build the model with [`KinModelBuilder`] from whatever you
//! parsed), compute dynamics, masses, contacts or collisions, or know anything about the G1
//! (that lives in `hexo-robot`).
//!
//! ## Concepts
//!
//! ```text
//!  world (body 0, fixed)
//!   └─ pelvis        parent_from_body, joints: [free]
//!       ├─ hip_pitch  parent_from_body, joints: [hinge]
//!       │   └─ …
//!       └─ torso      parent_from_body, joints: [hinge]   frames: [imu]  (body_from_frame)
//! ```
//!
//! * **Body**: a rigid frame with a parent, a constant `parent_from_body` (MJCF body `pos` +
//!   `quat`) and zero or more joints applied in order. Bodies are indexed by [`BodyId`] in
//!   insertion order (parents first).
//! * **Joint** ([`JointKind`]): free (qpos 7 = position + quaternion wxyz, qvel 6 = world
//!   linear then body-local angular velocity), ball (qpos 4 quaternion wxyz, qvel 3 local
//!   angular), hinge and slide (1 and 1), each with an anchor `pos` and an `axis` in the body
//!   frame, an optional range and a reference (`ref`). Joints are numbered in body order
//!   ([`JointId`]); joint `j` owns `qpos[joint.qpos_range()]` and `qvel[joint.dof_range()]`,
//!   exactly MuJoCo's layout.
//! * **Frame**: a named pose fixed on a body (a MuJoCo site), [`FrameId`]. A [`FrameRef`] is a
//!   body or a frame, wherever a pose is referred to.
//!
//! ## Conventions and shapes
//!
//! * Poses are `Isometry3<f64>` named `a_from_b` (`world_from_body * p_body = p_world`);
//!   rotations `UnitQuaternion<f64>`; `q` slices in MuJoCo's `[w, x, y, z]` order.
//! * `q`: `nq` numbers, `qvel` and Jacobian columns: `nv`. Jacobians are
//!   [`nalgebra::Matrix6xX`]: rows 0..3 linear velocity of the point in world, rows 3..6 angular
//!   velocity in world; the caller allocates them once (`Matrix6xX::zeros(model.nv())`).
//! * Functions taking `q` check its length and finiteness first and return [`KinError`]
//!   instead of panicking (unreachable IK targets are not errors: the report says
//!   `converged: false`).
//! * FK, Jacobians and everything on [`SubChain`] never allocate; [`solve_ik`] keeps its
//!   buffers in [`KinData`] (allocated on the first solve of a given size) and allocates only
//!   the report's `at_limit` list when some joint ends at a limit.
//!
//! ## IK in short
//!
//! Residual per target `[w_p·(p − p*); w_o·log(R·R*ᵀ)]` (world frame); Levenberg–Marquardt
//! with Nielsen's damping update, exact log-map derivative, step length capped at
//! `max_step`, hinge/slide limits by projection plus an active set, ball limits by clamping
//! the rotation angle. Optional rest regularisation runs as a first phase, then the task alone
//! polishes, so converged results meet the tolerances exactly. [`SubChain::solve`] is the same
//! algorithm on stack matrices and agrees with [`solve_ik`] (tested to 1e-7 in the joints).
//!
//! ## Example
//!
//! ```
//! use hexo_kin::*;
//! use nalgebra::{Isometry3, Vector3, Matrix6xX};
//!
//! let mut b = KinModelBuilder::new();
//! let upper = b.add_body("upper", BodyId::WORLD, Isometry3::translation(0.0, 0.0, 1.0));
//! let shoulder = b.add_joint(upper, JointSpec::hinge("shoulder", Vector3::y()).with_range(-2.0, 2.0));
//! let lower = b.add_body("lower", upper, Isometry3::translation(0.3, 0.0, 0.0));
//! let elbow = b.add_joint(lower, JointSpec::hinge("elbow", Vector3::y()).with_range(0.0, 2.5));
//! let hand = b.add_frame("hand", lower, Isometry3::translation(0.25, 0.0, 0.0));
//! let model = b.build()?;
//! let mut data = KinData::new(&model);
//!
//! forward_kinematics(&model, &mut data, &[0.3, 0.8])?;
//! let target = data.world_from_frame(hand).translation.vector;
//!
//! let mut jac = Matrix6xX::zeros(model.nv());
//! frame_jacobian(&model, &data, hand, &mut jac)?;
//!
//! let mut q = vec![0.0, 0.2];
//! let report = solve_ik(&model, &mut data, &mut q, &[shoulder, elbow],
//!     &[IkTarget::new(hand, Goal::position(target))], &IkOptions::default())?;
//! assert!(report.converged);
//!
//! let chain = SubChain::<2>::extract(&model, &data, [shoulder, elbow], hand)?;
//! let (q2, rep) = chain.solve(&Goal::position(target), [0.0, 0.2], &IkOptions::default())?;
//! assert!(rep.converged && (q2[1] - 0.8).abs() < 1e-5);
//! # Ok::<(), KinError>(())
//! ```

mod data;
mod error;
mod ik;
mod jacobian;
mod linalg;
mod model;
pub mod so3;
mod subchain;

pub use data::{KinData, difference, forward_kinematics, integrate, normalize_quaternions};
pub use error::KinError;
pub use ik::{Goal, IkOptions, IkReport, IkStatus, IkTarget, solve_ik, solve_ik_with_rest};
pub use jacobian::{frame_jacobian, frame_jacobian_subset, point_jacobian, subset_nv};
pub use model::{
    Body, BodyId, Frame, FrameId, FrameRef, Joint, JointId, JointKind, JointSpec, KinModel,
    KinModelBuilder,
};
pub use subchain::{OrientationSolutions, SubChain, SubChainReport};
