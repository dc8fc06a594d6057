//! Fixed-size sub-chains: FK and Jacobian equal the full model's, solves equal the general
//! solver's, shoulder/wrist-style orientation problems, root updates and extraction errors.
#![allow(clippy::unwrap_used)]

mod common;

use common::*;
use hexo_kin::*;
use nalgebra::{Matrix6xX, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn ids<const N: usize>(model: &KinModel, names: [&str; N]) -> [JointId; N] {
    names.map(|n| model.joint_id(n).unwrap())
}

fn set<const N: usize>(model: &KinModel, q: &mut [f64], joints: &[JointId; N], v: &[f64; N]) {
    for (j, x) in joints.iter().zip(v) {
        q[model.joint(*j).unwrap().qpos_adr] = *x;
    }
}

fn random_chain_q<const N: usize>(chain: &SubChain<N>, rng: &mut ChaCha8Rng) -> [f64; N] {
    let (lo, hi) = chain.limits();
    std::array::from_fn(|i| rng.random_range(lo[i]..hi[i]))
}

#[test]
fn fk_and_jacobian_equal_the_full_model() {
    let model = test_tree();
    let mut data = KinData::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(41);
    let hand = model.frame_id("hand").unwrap();
    // j4 has a non-zero reference; mount (a fixed body) and j5/j7 are frozen inside the chain.
    let joints = ids(&model, ["j2", "j4", "j6"]);
    let mut full_jac = Matrix6xX::zeros(3);
    for _ in 0..50 {
        let q = random_q(&model, &mut rng);
        forward_kinematics(&model, &mut data, &q).unwrap();
        let chain = SubChain::<3>::extract(&model, &data, joints, hand).unwrap();
        for _ in 0..10 {
            let qc = random_chain_q(&chain, &mut rng);
            let mut qf = q.clone();
            set(&model, &mut qf, &joints, &qc);
            forward_kinematics(&model, &mut data, &qf).unwrap();
            let (dp, dr) = pose_diff(&chain.fk(&qc), data.world_from_frame(hand));
            assert!(dp < 1e-14 && dr < 1e-14, "{dp:e} {dr:e}");
            let (x, jac) = chain.jacobian(&qc);
            assert_eq!(x, chain.fk(&qc));
            frame_jacobian_subset(&model, &data, hand, &joints, &mut full_jac).unwrap();
            assert!((jac - &full_jac).amax() < 1e-14);
        }
    }
}

#[test]
fn slide_joints_and_body_frames_work_as_tips() {
    let model = test_tree();
    let mut data = KinData::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(43);
    let head = model.body_id("head").unwrap();
    let joints = ids(&model, ["lift", "tilt"]);
    for _ in 0..20 {
        let q = random_q(&model, &mut rng);
        forward_kinematics(&model, &mut data, &q).unwrap();
        let chain = SubChain::<2>::extract(&model, &data, joints, head).unwrap();
        let qc = [rng.random_range(-0.2..0.3), rng.random_range(-3.0..3.0)];
        let mut qf = q.clone();
        set(&model, &mut qf, &joints, &qc);
        forward_kinematics(&model, &mut data, &qf).unwrap();
        let (dp, dr) = pose_diff(&chain.fk(&qc), data.world_from_body(head));
        assert!(dp < 1e-14 && dr < 1e-14);
    }
}

#[test]
fn solves_equal_the_general_solver() {
    let model = test_tree();
    let mut data = KinData::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(47);
    let hand = model.frame_id("hand").unwrap();
    let joints = ids(&model, ["j5", "j6", "j7"]);
    let mut agree = 0;
    for trial in 0..60 {
        // Every other trial with the two-phase rest regularisation.
        let opts = IkOptions {
            rest_weight: if trial % 2 == 1 { 0.05 } else { 0.0 },
            ..IkOptions::default()
        };
        let q = random_q(&model, &mut rng);
        forward_kinematics(&model, &mut data, &q).unwrap();
        let chain = SubChain::<3>::extract(&model, &data, joints, hand).unwrap();
        let q_true = random_chain_q(&chain, &mut rng);
        let pose = chain.fk(&q_true);
        let goal = match trial % 3 {
            0 => Goal::orientation(pose.rotation),
            1 => Goal::pose(pose),
            _ => Goal::pose(pose).with_weights(1.0, 0.3),
        };
        let q0: [f64; 3] = std::array::from_fn(|i| q_true[i] + rng.random_range(-0.4..0.4));
        let (qs, rep) = chain.solve(&goal, q0, &opts).unwrap();

        let mut qf = q.clone();
        set(&model, &mut qf, &joints, &q0);
        let general = solve_ik(
            &model,
            &mut data,
            &mut qf,
            &joints,
            &[IkTarget::new(hand, goal)],
            &opts,
        )
        .unwrap();
        let qg: [f64; 3] = std::array::from_fn(|i| qf[model.joint(joints[i]).unwrap().qpos_adr]);
        assert_eq!(
            rep.converged, general.converged,
            "trial {trial}: {rep:?} vs {general:?}"
        );
        let diff = qs
            .iter()
            .zip(&qg)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(diff < 1e-7, "trial {trial}: {qs:?} vs {qg:?}");
        assert!(rep.iterations.abs_diff(general.iterations) <= 1);
        if rep.converged {
            agree += 1;
            let (dp, dr) = pose_diff(&chain.fk(&qs), &pose);
            if goal.position_weight > 0.0 {
                assert!(dp < 1e-6);
            }
            assert!(dr < 1e-6);
        }
    }
    assert!(agree >= 55, "{agree}/60 converged");
}

/// A shoulder: pitch (y), roll (x), yaw (z) with the G1-like geometry; the upper-arm
/// orientation is the target. Warm starts along a trajectory must converge every tick.
#[test]
fn shoulder_orientation_tracking_at_500_hz() {
    let model = humanoid_30();
    let data = KinData::new(&model);
    let joints = ids(
        &model,
        [
            "left_shoulder_pitch_joint",
            "left_shoulder_roll_joint",
            "left_shoulder_yaw_joint",
        ],
    );
    let upper_arm = model.body_id("left_shoulder_yaw_link").unwrap();
    let chain = SubChain::<3>::extract(&model, &data, joints, upper_arm).unwrap();
    let opts = IkOptions::default();
    let mut q = [0.0; 3];
    let mut max_iters = 0;
    for step in 0..2000 {
        let t = step as f64 * 0.002;
        let q_true = [
            -0.8 + 1.2 * (1.3 * t).sin(),
            0.6 + 0.5 * (0.9 * t).sin(),
            0.8 * (1.7 * t).cos(),
        ];
        let goal = Goal::orientation(chain.fk(&q_true).rotation);
        let (qs, rep) = chain.solve(&goal, q, &opts).unwrap();
        assert!(rep.converged, "step {step}: {rep:?}");
        for i in 0..3 {
            assert!(
                (qs[i] - q_true[i]).abs() < 1e-5,
                "step {step}: {qs:?} vs {q_true:?}"
            );
        }
        max_iters = max_iters.max(rep.iterations);
        q = qs;
    }
    assert!(
        max_iters <= 5,
        "warm-started ticks take {max_iters} iterations"
    );
}

/// A wrist: roll (x), pitch (y), yaw (z); random hand orientations within limits, cold start.
#[test]
fn wrist_orientation_from_cold_start() {
    let model = humanoid_30();
    let mut data = KinData::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(53);
    let joints = ids(
        &model,
        [
            "right_wrist_roll_joint",
            "right_wrist_pitch_joint",
            "right_wrist_yaw_joint",
        ],
    );
    let hand = model.frame_id("right_hand").unwrap();
    let opts = IkOptions::default();
    let mut ok = 0;
    for _ in 0..200 {
        let q = random_q(&model, &mut rng);
        forward_kinematics(&model, &mut data, &q).unwrap();
        let chain = SubChain::<3>::extract(&model, &data, joints, hand).unwrap();
        let q_true = random_chain_q(&chain, &mut rng);
        let goal = Goal::orientation(chain.fk(&q_true).rotation);
        let (qs, rep) = chain.solve(&goal, [0.0; 3], &opts).unwrap();
        let (lo, hi) = chain.limits();
        for i in 0..3 {
            assert!(qs[i] >= lo[i] && qs[i] <= hi[i]);
            assert_eq!(rep.at_limit[i], qs[i] == lo[i] || qs[i] == hi[i]);
        }
        if rep.converged {
            ok += 1;
        }
    }
    assert!(ok >= 190, "{ok}/200");
}

#[test]
fn moving_the_root_moves_the_tip_rigidly() {
    let model = test_tree();
    let data = KinData::new(&model);
    let hand = model.frame_id("hand").unwrap();
    let mut chain =
        SubChain::<3>::extract(&model, &data, ids(&model, ["j1", "j2", "j3"]), hand).unwrap();
    assert_eq!(chain.root(), model.body_id("base").unwrap());
    let q = [0.3, -0.4, 0.5];
    let before = chain.fk(&q);
    let old_root = *chain.world_from_root();
    let new_root = iso([1.0, 2.0, 0.5], [0.2, 1.0, 0.1], 1.3);
    chain.set_world_from_root(new_root);
    let (dp, dr) = pose_diff(&chain.fk(&q), &(new_root * old_root.inverse() * before));
    assert!(dp < 1e-14 && dr < 1e-14);
}

#[test]
fn unreachable_and_bad_inputs() {
    let model = test_tree();
    let data = KinData::new(&model);
    let hand = model.frame_id("hand").unwrap();
    let chain =
        SubChain::<3>::extract(&model, &data, ids(&model, ["j1", "j2", "j3"]), hand).unwrap();
    let (q, rep) = chain
        .solve(
            &Goal::position(Vector3::new(5.0, 5.0, 5.0)),
            [0.0; 3],
            &IkOptions::default(),
        )
        .unwrap();
    assert!(!rep.converged && rep.position_error > 4.0 && q.iter().all(|v| v.is_finite()));
    assert!(matches!(
        chain.solve(
            &Goal::position(Vector3::new(5.0, f64::NAN, 5.0)),
            [0.0; 3],
            &IkOptions::default()
        ),
        Err(KinError::NonFinite { .. })
    ));
    assert!(matches!(
        chain.solve(
            &Goal::position(Vector3::zeros()),
            [0.0, f64::INFINITY, 0.0],
            &IkOptions::default()
        ),
        Err(KinError::NonFinite { index: 1, .. })
    ));

    let err = SubChain::<2>::extract(&model, &data, ids(&model, ["j3", "j1"]), hand);
    assert!(matches!(err, Err(KinError::NotOnChain { .. })));
    let err = SubChain::<2>::extract(&model, &data, ids(&model, ["j1", "neck"]), hand);
    assert!(matches!(
        err,
        Err(KinError::UnsupportedJoint {
            kind: JointKind::Ball,
            ..
        })
    ));
    let err = SubChain::<2>::extract(&model, &data, ids(&model, ["j1", "tilt"]), hand);
    assert!(matches!(err, Err(KinError::NotOnChain { .. })));
    let err = SubChain::<2>::extract(&model, &data, ids(&model, ["j1", "j1"]), hand);
    assert!(matches!(err, Err(KinError::DuplicateJoint { .. })));
    let err = SubChain::<1>::extract(&model, &data, ids(&model, ["root"]), hand);
    assert!(matches!(
        err,
        Err(KinError::UnsupportedJoint {
            kind: JointKind::Free,
            ..
        })
    ));
}

#[test]
fn closed_form_orientation_solutions_reach_the_target_and_include_the_generating_pose() {
    let model = test_tree();
    let mut data = KinData::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(47);
    let hand = model.frame_id("hand").unwrap();
    // Three hinges with fixed rotations between them (and a non-zero reference on j4).
    let joints = ids(&model, ["j2", "j4", "j6"]);
    let mut found = 0;
    for _ in 0..20 {
        let q = random_q(&model, &mut rng);
        forward_kinematics(&model, &mut data, &q).unwrap();
        let chain = SubChain::<3>::extract(&model, &data, joints, hand).unwrap();
        for _ in 0..20 {
            let qc = random_chain_q(&chain, &mut rng);
            let target = chain.fk(&qc).rotation;
            let sols = chain.orientation_solutions(&target);
            for (s, &e) in sols.as_slice().iter().zip(sols.errors()) {
                let error = chain.fk(s).rotation.angle_to(&target);
                assert!(error < 1e-9 && (error - e).abs() < 1e-15);
            }
            // One of them is the pose that made the target (angles modulo 2π).
            let wrap = |a: f64| (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU);
            if sols
                .as_slice()
                .iter()
                .any(|s| (0..3).all(|i| (wrap(s[i]) - wrap(qc[i])).abs() < 1e-7))
            {
                found += 1;
            }
        }
    }
    // Only axes that happen to be degenerate for a pose may miss; nearly all must be found.
    assert!(found >= 390, "{found} of 400");
}
