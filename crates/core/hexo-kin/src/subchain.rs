//! Fixed-size kinematic sub-chains: N hinge/slide joints between a root body and a tip frame,
//! everything else frozen, evaluated and solved on the stack.

use nalgebra::{
    Cholesky, Isometry3, Quaternion, SMatrix, SVector, Translation3, UnitQuaternion, Vector3,
};

use crate::KinError;
use crate::data::{KinData, check_data};
use crate::ik::{
    Goal, IkOptions, IkStatus, REGULARISED_PHASE_RTOL, damping_after_accept, goal_residual,
};
use crate::model::{BodyId, FrameRef, JointId, JointKind, KinModel};
use crate::so3::left_jacobian_inverse;

/// N consecutive-in-tree hinge or slide joints from a root body to a tip body or frame, with
/// every other joint frozen at the configuration it was extracted from.
///
/// ```text
///  world_from_tip(q) = world_from_root · C₀ · M₀(q₀) · C₁ · M₁(q₁) ⋯ M_{N−1}(q_{N−1}) · C_tip
/// ```
///
/// `Cᵢ` are constant isometries (body offsets, frozen joints, anchors moved to the origin) and
/// `Mᵢ` is a rotation about (hinge) or a translation along (slide) the joint's unit axis by
/// `qᵢ − refᵢ`. The root is the parent of the first joint's body; its world pose can be
/// replaced each control tick ([`set_world_from_root`](Self::set_world_from_root)) without
/// re-extracting. Equal to the full-model FK to rounding (≈1e-15).
///
/// `Copy`, stack-only: [`fk`](Self::fk), [`jacobian`](Self::jacobian) and
/// [`solve`](Self::solve) never allocate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SubChain<const N: usize> {
    joints: [JointId; N],
    root: BodyId,
    world_from_root: Isometry3<f64>,
    root_from_first: Isometry3<f64>,
    /// `world_from_root · root_from_first`, cached.
    world_from_first: Isometry3<f64>,
    /// `between[i]`: frame of joint `i−1` (after its motion) → frame of joint `i`; `between[0]`
    /// unused (it is `root_from_first`).
    between: [Isometry3<f64>; N],
    last_from_tip: Isometry3<f64>,
    axis: [Vector3<f64>; N],
    slide: [bool; N],
    reference: [f64; N],
    lower: [f64; N],
    upper: [f64; N],
}

/// Outcome of [`SubChain::solve`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SubChainReport<const N: usize> {
    /// Whether the goal is within tolerance.
    pub converged: bool,
    /// Why the solve stopped.
    pub status: IkStatus,
    /// Iterations run.
    pub iterations: usize,
    /// Position error, m (0 if the goal has no position weight).
    pub position_error: f64,
    /// Orientation error, rad (0 if the goal has no orientation weight).
    pub orientation_error: f64,
    /// Which joints end at a limit.
    pub at_limit: [bool; N],
}

/// Applies a joint's motion to the frame `x` in place (cheaper than composing an isometry).
#[inline(always)]
fn apply_motion(x: &mut Isometry3<f64>, slide: bool, axis: &Vector3<f64>, amount: f64) {
    if slide {
        x.translation.vector += x.rotation * (axis * amount);
    } else {
        let (s, c) = (0.5 * amount).sin_cos();
        let r = Quaternion::from_parts(c, axis * s);
        x.rotation = UnitQuaternion::new_unchecked(x.rotation.into_inner() * r);
    }
}

fn joint_motion(slide: bool, axis: &Vector3<f64>, angle: f64) -> Isometry3<f64> {
    if slide {
        Isometry3::from_parts(Translation3::from(axis * angle), UnitQuaternion::identity())
    } else {
        let (s, c) = (0.5 * angle).sin_cos();
        Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::new_unchecked(Quaternion::from_parts(c, axis * s)),
        )
    }
}

impl<const N: usize> SubChain<N> {
    /// Extracts the chain of `joints` (hinge or slide, listed root to tip, each moving `tip`)
    /// with all other joints frozen at `data`'s configuration (run
    /// [`forward_kinematics`](crate::forward_kinematics) for the configuration you want first).
    ///
    /// # Errors
    /// [`KinError::InvalidId`], [`KinError::UnsupportedJoint`] (ball/free chain joint, or a free
    /// joint between root and tip), [`KinError::NotOnChain`] (a joint that does not move `tip`
    /// or joints out of root-to-tip order), [`KinError::DuplicateJoint`],
    /// [`KinError::SizeMismatch`] for `N == 0` or data from another model.
    pub fn extract(
        model: &KinModel,
        data: &KinData,
        joints: [JointId; N],
        tip: impl Into<FrameRef>,
    ) -> Result<Self, KinError> {
        check_data(model, data)?;
        if N == 0 {
            return Err(KinError::SizeMismatch {
                what: "sub-chain joints",
                expected: 1,
                got: 0,
            });
        }
        let tip = tip.into();
        let (tip_body, body_from_tip) = model.resolve(tip)?;
        for (i, &j) in joints.iter().enumerate() {
            let jt = model.joint(j)?;
            if !matches!(jt.kind, JointKind::Hinge | JointKind::Slide) {
                return Err(KinError::UnsupportedJoint {
                    joint: jt.name.clone(),
                    kind: jt.kind,
                    reason: "sub-chains take hinge and slide joints only",
                });
            }
            if joints[..i].contains(&j) {
                return Err(KinError::DuplicateJoint {
                    joint: jt.name.clone(),
                });
            }
            if !model.joint_moves(j, tip_body) || (i > 0 && j.0 < joints[i - 1].0) {
                return Err(KinError::NotOnChain {
                    joint: jt.name.clone(),
                    link: model.link_name(tip).to_owned(),
                });
            }
        }
        let mj = model.joints();
        let bodies = model.bodies();
        let first_body = mj[joints[0].0].body;
        let root = bodies[first_body.0].parent.unwrap_or(BodyId::WORLD);

        // Bodies from the first joint's body down to the tip body.
        let mut path = Vec::with_capacity(bodies[tip_body.0].depth);
        let mut b = tip_body.0;
        while b != root.0 {
            path.push(b);
            b = bodies[b].parent.map_or(0, |p| p.0);
        }
        path.reverse();

        let q = data.q();
        let qpos0 = model.qpos0();
        let mut chain = Self {
            joints,
            root,
            world_from_root: data.world_from_body[root.0],
            root_from_first: Isometry3::identity(),
            world_from_first: Isometry3::identity(),
            between: [Isometry3::identity(); N],
            last_from_tip: Isometry3::identity(),
            axis: [Vector3::z(); N],
            slide: [false; N],
            reference: [0.0; N],
            lower: [f64::NEG_INFINITY; N],
            upper: [f64::INFINITY; N],
        };
        let mut acc = Isometry3::identity();
        let mut next = 0;
        for &b in &path {
            let body = &bodies[b];
            if body.joints.clone().any(|j| mj[j].kind == JointKind::Free) {
                let j = body.joints.start;
                return Err(KinError::UnsupportedJoint {
                    joint: mj[j].name.clone(),
                    kind: JointKind::Free,
                    reason: "a free joint between the sub-chain root and tip cuts the chain",
                });
            }
            acc *= body.parent_from_body;
            for j in body.joints.clone() {
                let jt = &mj[j];
                let a = jt.qpos_adr;
                let anchor = Translation3::from(jt.pos);
                if next < N && joints[next].0 == j {
                    let slide = jt.kind == JointKind::Slide;
                    let to_joint = if slide { acc } else { acc * anchor };
                    if next == 0 {
                        chain.root_from_first = to_joint;
                    } else {
                        chain.between[next] = to_joint;
                    }
                    chain.axis[next] = jt.axis;
                    chain.slide[next] = slide;
                    chain.reference[next] = qpos0[a];
                    if let Some((lo, hi)) = jt.range {
                        chain.lower[next] = lo;
                        chain.upper[next] = hi;
                    }
                    acc = if slide {
                        Isometry3::identity()
                    } else {
                        Isometry3::from(anchor.inverse())
                    };
                    next += 1;
                    continue;
                }
                let frozen = match jt.kind {
                    JointKind::Slide => joint_motion(true, &jt.axis, q[a] - qpos0[a]),
                    JointKind::Hinge => {
                        Isometry3::from(anchor)
                            * joint_motion(false, &jt.axis, q[a] - qpos0[a])
                            * anchor.inverse()
                    }
                    JointKind::Ball => {
                        let r = UnitQuaternion::new_normalize(Quaternion::new(
                            q[a],
                            q[a + 1],
                            q[a + 2],
                            q[a + 3],
                        ));
                        Isometry3::from(anchor)
                            * Isometry3::from_parts(Translation3::identity(), r)
                            * anchor.inverse()
                    }
                    JointKind::Free => Isometry3::identity(),
                };
                acc *= frozen;
            }
        }
        chain.last_from_tip = acc * body_from_tip;
        chain.world_from_first = chain.world_from_root * chain.root_from_first;
        Ok(chain)
    }

    /// The chain's joints, root to tip (the order of `q`).
    #[must_use]
    pub fn joints(&self) -> &[JointId; N] {
        &self.joints
    }

    /// The root body (parent of the first joint's body).
    #[must_use]
    pub fn root(&self) -> BodyId {
        self.root
    }

    /// Current world pose of the root body.
    #[must_use]
    pub fn world_from_root(&self) -> &Isometry3<f64> {
        &self.world_from_root
    }

    /// Moves the chain's root (e.g. the torso pose of this control tick). Everything between
    /// root and tip stays as extracted.
    pub fn set_world_from_root(&mut self, world_from_root: Isometry3<f64>) {
        self.world_from_root = world_from_root;
        self.world_from_first = world_from_root * self.root_from_first;
    }

    /// Joint limits `(lower, upper)`, ±∞ where unlimited.
    #[must_use]
    pub fn limits(&self) -> (&[f64; N], &[f64; N]) {
        (&self.lower, &self.upper)
    }

    /// Clamps `q` into the limits.
    #[must_use]
    pub fn clamp(&self, mut q: [f64; N]) -> [f64; N] {
        for ((v, lo), hi) in q.iter_mut().zip(&self.lower).zip(&self.upper) {
            *v = v.clamp(*lo, *hi);
        }
        q
    }

    /// World pose of the tip.
    #[inline]
    #[must_use]
    pub fn fk(&self, q: &[f64; N]) -> Isometry3<f64> {
        let mut x = self.world_from_first;
        for (i, qi) in q.iter().enumerate() {
            if i > 0 {
                x *= self.between[i];
            }
            apply_motion(&mut x, self.slide[i], &self.axis[i], qi - self.reference[i]);
        }
        x * self.last_from_tip
    }

    /// World pose of the tip and the 6×N geometric Jacobian at the tip origin (rows: world
    /// linear velocity, world angular velocity; column `i` per unit `q[i]` velocity).
    #[inline]
    #[must_use]
    pub fn jacobian(&self, q: &[f64; N]) -> (Isometry3<f64>, SMatrix<f64, 6, N>) {
        let mut origin = [Vector3::zeros(); N];
        let mut axis_w = [Vector3::zeros(); N];
        let mut x = self.world_from_first;
        for (i, qi) in q.iter().enumerate() {
            if i > 0 {
                x *= self.between[i];
            }
            origin[i] = x.translation.vector;
            axis_w[i] = x.rotation * self.axis[i];
            apply_motion(&mut x, self.slide[i], &self.axis[i], qi - self.reference[i]);
        }
        let x = x * self.last_from_tip;
        let p = x.translation.vector;
        let mut jac = SMatrix::<f64, 6, N>::zeros();
        for i in 0..N {
            let (lin, ang) = if self.slide[i] {
                (axis_w[i], Vector3::zeros())
            } else {
                (axis_w[i].cross(&(p - origin[i])), axis_w[i])
            };
            jac.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
            jac.fixed_view_mut::<3, 1>(3, i).copy_from(&ang);
        }
        (x, jac)
    }

    /// Levenberg–Marquardt from `q0` toward `goal`, regularised toward `q0` with
    /// `opts.rest_weight`; same algorithm, options and stopping rules as
    /// [`solve_ik`](crate::solve_ik) (so the two agree), on stack matrices.
    ///
    /// # Errors
    /// [`KinError::NonFinite`] for a non-finite `q0` or goal, [`KinError::InvalidOption`].
    pub fn solve(
        &self,
        goal: &Goal,
        q0: [f64; N],
        opts: &IkOptions,
    ) -> Result<([f64; N], SubChainReport<N>), KinError> {
        self.solve_with_rest(goal, q0, &q0, opts)
    }

    /// [`solve`](Self::solve) regularised toward `rest` instead of `q0`.
    ///
    /// # Errors
    /// As [`solve`](Self::solve).
    pub fn solve_with_rest(
        &self,
        goal: &Goal,
        q0: [f64; N],
        rest: &[f64; N],
        opts: &IkOptions,
    ) -> Result<([f64; N], SubChainReport<N>), KinError> {
        goal.check()?;
        opts.check()?;
        crate::model::check_finite_pub(&q0, || "q0".to_owned())?;
        crate::model::check_finite_pub(rest, || "rest".to_owned())?;
        let rest = SVector::<f64, N>::from_column_slice(rest);
        let mut st = LmState {
            x: SVector::from(self.clamp(q0)),
            lambda: opts.initial_damping,
            iterations: 0,
        };
        let w2 = opts.rest_weight * opts.rest_weight;
        // Same two phases as `solve_ik`: regularised, then the task alone.
        let (mut ev, mut status) = self.lm_phase(goal, &rest, w2, opts, &mut st);
        if w2 > 0.0 && !ev.converged && st.iterations < opts.max_iterations {
            (ev, status) = self.lm_phase(goal, &rest, 0.0, opts, &mut st);
        }
        let x = st.x;
        let mut at_limit = [false; N];
        for i in 0..N {
            at_limit[i] = x[i] <= self.lower[i] || x[i] >= self.upper[i];
        }
        let report = SubChainReport {
            converged: ev.converged,
            status,
            iterations: st.iterations,
            position_error: if goal.position_weight > 0.0 {
                ev.pos_err
            } else {
                0.0
            },
            orientation_error: if goal.orientation_weight > 0.0 {
                ev.ori_err
            } else {
                0.0
            },
            at_limit,
        };
        Ok((x.into(), report))
    }

    #[inline]
    fn evaluate(
        &self,
        goal: &Goal,
        x: &SVector<f64, N>,
        rest: &SVector<f64, N>,
        w2: f64,
        opts: &IkOptions,
    ) -> Eval<N> {
        let qa: [f64; N] = (*x).into();
        let (pose, jac) = self.jacobian(&qa);
        let mut r = [0.0; 6];
        let (pos_err, ori_err, eo) = goal_residual(goal, &pose, &mut r);
        let mut cost = 0.5 * r.iter().map(|v| v * v).sum::<f64>();
        if w2 > 0.0 {
            cost += 0.5 * w2 * (x - rest).norm_squared();
        }
        let mut converged = true;
        if goal.position_weight > 0.0 {
            converged &= pos_err <= opts.position_tolerance;
        }
        if goal.orientation_weight > 0.0 {
            converged &= ori_err <= opts.orientation_tolerance;
        }
        Eval {
            cost,
            pos_err,
            ori_err,
            converged,
            r: SVector::from(r),
            jac,
            eo,
        }
    }

    /// One Levenberg–Marquardt run, step for step the same as the general solver's.
    fn lm_phase(
        &self,
        goal: &Goal,
        rest: &SVector<f64, N>,
        w2: f64,
        opts: &IkOptions,
        st: &mut LmState<N>,
    ) -> (Eval<N>, IkStatus) {
        let mut x = st.x;
        let mut cur = self.evaluate(goal, &x, rest, w2, opts);
        let mut lambda = st.lambda;
        let mut nu = 2.0;
        let mut iterations = st.iterations;
        let mut status = IkStatus::MaxIterations;
        'outer: while iterations < opts.max_iterations {
            if cur.converged {
                status = IkStatus::Converged;
                break;
            }
            iterations += 1;
            let jl = left_jacobian_inverse(&cur.eo) * goal.orientation_weight;
            let mut jw = cur.jac;
            for i in 0..N {
                let lin = jw.fixed_view::<3, 1>(0, i) * goal.position_weight;
                let ang = jl * jw.fixed_view::<3, 1>(3, i);
                jw.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
                jw.fixed_view_mut::<3, 1>(3, i).copy_from(&ang);
            }
            let mut a: SMatrix<f64, N, N> = jw.transpose() * jw;
            let mut g: SVector<f64, N> = jw.transpose() * cur.r;
            if w2 > 0.0 {
                g += (x - rest) * w2;
                for i in 0..N {
                    a[(i, i)] += w2;
                }
            }
            for c in 0..N {
                if (x[c] <= self.lower[c] && g[c] > 0.0) || (x[c] >= self.upper[c] && g[c] < 0.0) {
                    a.row_mut(c).fill(0.0);
                    a.column_mut(c).fill(0.0);
                    a[(c, c)] = 1.0;
                    g[c] = 0.0;
                }
            }
            if g.iter().all(|&v| v == 0.0) {
                status = IkStatus::Stalled;
                break;
            }
            loop {
                let mut damped = a;
                for i in 0..N {
                    damped[(i, i)] += lambda;
                }
                let Some(chol) = Cholesky::new(damped) else {
                    lambda *= nu;
                    nu *= 2.0;
                    if lambda > opts.max_damping {
                        status = IkStatus::Stalled;
                        break 'outer;
                    }
                    continue;
                };
                let mut delta = chol.solve(&(-g));
                let step = delta.amax();
                if step > opts.max_step {
                    delta *= opts.max_step / step;
                }
                let pred = -(delta.dot(&g) + 0.5 * delta.dot(&(a * delta)));
                let mut xt = x + delta;
                for i in 0..N {
                    xt[i] = xt[i].clamp(self.lower[i], self.upper[i]);
                }
                let trial = self.evaluate(goal, &xt, rest, w2, opts);
                if trial.cost < cur.cost {
                    let decrease = cur.cost - trial.cost;
                    let rho = if pred > 0.0 { decrease / pred } else { 1.0 };
                    lambda = damping_after_accept(lambda, rho, opts);
                    nu = 2.0;
                    x = xt;
                    cur = trial;
                    if delta.amax() < opts.step_tolerance && !cur.converged {
                        status = IkStatus::Stalled;
                        break 'outer;
                    }
                    if w2 > 0.0 && decrease <= REGULARISED_PHASE_RTOL * (cur.cost + decrease) {
                        status = IkStatus::Stalled;
                        break 'outer;
                    }
                    break;
                }
                lambda *= nu;
                nu *= 2.0;
                if lambda > opts.max_damping {
                    status = IkStatus::Stalled;
                    break 'outer;
                }
            }
        }
        if cur.converged {
            status = IkStatus::Converged;
        }
        st.x = x;
        st.lambda = lambda;
        st.iterations = iterations;
        (cur, status)
    }
}

struct LmState<const N: usize> {
    x: SVector<f64, N>,
    lambda: f64,
    iterations: usize,
}

struct Eval<const N: usize> {
    cost: f64,
    pos_err: f64,
    ori_err: f64,
    converged: bool,
    r: SVector<f64, 6>,
    jac: SMatrix<f64, 6, N>,
    eo: Vector3<f64>,
}

impl SubChain<3> {
    /// The joint values that put the tip at world orientation `target`, in closed form: the
    /// generalised Euler decomposition of a rotation about three hinge axes (Paden–Kahan
    /// sub-problem 2 for the first two joints, sub-problem 1 for the third). Up to two
    /// solutions, each angle within (−π, π] of its joint's reference; joint limits are not
    /// applied (see [`Self::limits`]). Position is ignored.
    ///
    /// Returns no solution when a joint slides, when the middle axis is parallel to the first
    /// or the last (the decomposition is then not unique), or when `target` is out of reach of
    /// the axes. Each solution is checked by FK and kept only within 1e-9 rad of `target`.
    /// About half the time of a warm-started [`Self::solve`] on the same problem (0.5 µs
    /// against 1.1 µs on the shoulder of `cargo bench -p hexo-kin`'s G1-shaped test humanoid),
    /// and exact.
    #[must_use]
    pub fn orientation_solutions(&self, target: &UnitQuaternion<f64>) -> OrientationSolutions {
        let mut out = OrientationSolutions::default();
        if self.slide.iter().any(|&s| s) {
            return out;
        }
        // world_from_tip(q) = W · R(a0, θ0) · B1 · R(a1, θ1) · B2 · R(a2, θ2) · T, θi = qi − refi.
        // Moving B1 and B2 to the right: = W · R(a0, θ0) · R(u1, θ1) · R(u2, θ2) · B1B2 · T with
        // u1 = B1·a1 and u2 = B1B2·a2, so H = R(a0, θ0) R(u1, θ1) R(u2, θ2) is known.
        let b1 = self.between[1].rotation;
        let b12 = b1 * self.between[2].rotation;
        let (w0, w1, w2) = (self.axis[0], b1 * self.axis[1], b12 * self.axis[2]);
        let h = self.world_from_first.rotation.inverse()
            * target
            * (b12 * self.last_from_tip.rotation).inverse();
        // Sub-problem 2: R(w0, θ0) R(w1, θ1) p = q with p = w2 (fixed by R(w2, θ2)), q = H·w2.
        let (p, q) = (w2, h * w2);
        let c01 = w0.dot(&w1);
        let cross = w0.cross(&w1);
        let den = c01 * c01 - 1.0;
        let cross2 = cross.norm_squared();
        if den.abs() < 1e-9 || cross2 < 1e-9 || w1.cross(&w2).norm_squared() < 1e-9 {
            return out;
        }
        let alpha = (c01 * w1.dot(&p) - w0.dot(&q)) / den;
        let beta = (c01 * w0.dot(&q) - w1.dot(&p)) / den;
        let g2 =
            (p.norm_squared() - alpha * alpha - beta * beta - 2.0 * alpha * beta * c01) / cross2;
        if g2 < -1e-12 {
            return out;
        }
        let g = g2.max(0.0).sqrt();
        let gammas = [g, -g];
        for &gamma in &gammas[..if g > 0.0 { 2 } else { 1 }] {
            // The common point: c = R(w1, θ1)·p = R(w0, −θ0)·q.
            let c = w0 * alpha + w1 * beta + cross * gamma;
            let theta1 = sp1(&w1, &p, &c);
            let theta0 = sp1(&w0, &c, &q);
            let r01 = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_unchecked(w0), theta0)
                * UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_unchecked(w1), theta1);
            // Sub-problem 1 for the last joint: R(w2, θ2) = (R(w0, θ0) R(w1, θ1))⁻¹ H.
            let k = r01.inverse() * h;
            let v = any_perpendicular(&w2);
            let theta2 = sp1(&w2, &v, &(k * v));
            let sol = [
                theta0 + self.reference[0],
                theta1 + self.reference[1],
                theta2 + self.reference[2],
            ];
            if sol.iter().all(|x| x.is_finite()) {
                let error = self.fk(&sol).rotation.angle_to(target);
                if error < 1e-9 {
                    out.push(sol, error);
                }
            }
        }
        out
    }
}

/// Up to two 3-joint solutions ([`SubChain::orientation_solutions`]), on the stack.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OrientationSolutions {
    items: [[f64; 3]; 2],
    errors: [f64; 2],
    len: usize,
}

impl OrientationSolutions {
    fn push(&mut self, q: [f64; 3], error: f64) {
        if self.len < 2 {
            self.items[self.len] = q;
            self.errors[self.len] = error;
            self.len += 1;
        }
    }

    /// The solutions.
    #[must_use]
    pub fn as_slice(&self) -> &[[f64; 3]] {
        &self.items[..self.len]
    }

    /// Their remaining orientation errors (FK against the target, rad; below 1e-9), in the same
    /// order.
    #[must_use]
    pub fn errors(&self) -> &[f64] {
        &self.errors[..self.len]
    }
}

/// Paden–Kahan sub-problem 1: the angle about unit `axis` that turns `from` onto `to` (both
/// projected on the plane normal to `axis`).
fn sp1(axis: &Vector3<f64>, from: &Vector3<f64>, to: &Vector3<f64>) -> f64 {
    let a = from - axis * axis.dot(from);
    let b = to - axis * axis.dot(to);
    axis.dot(&a.cross(&b)).atan2(a.dot(&b))
}

/// A unit vector normal to unit `v`.
fn any_perpendicular(v: &Vector3<f64>) -> Vector3<f64> {
    let e = if v.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    v.cross(&e).normalize()
}
