//! The downloaded G1 model, fitted with hands and sensors, and the generated scene.
//! Needs the assets (`scripts/setup.sh`); skips with a message when they are absent unless
//! `HEXO_REQUIRE_ASSETS=1` (set by `scripts/test.sh`).

use hexo_robot::description::JointKind;
use hexo_robot::{
    BODY_JOINTS, HAND_JOINTS, MIMIC_JOINTS, RobotDescription, SceneConfig, default_assets_dir,
};

fn load() -> Option<RobotDescription> {
    let dir = default_assets_dir();
    match RobotDescription::load(&dir) {
        Ok(d) => Some(d),
        Err(e) if std::env::var_os("HEXO_REQUIRE_ASSETS").is_none() => {
            eprintln!("SKIP: robot assets not installed ({e})");
            None
        }
        Err(e) => panic!("{e}"),
    }
}

#[test]
fn tree_has_every_table_joint_in_mujoco_order() {
    let Some(desc) = load() else { return };
    let tree = desc.kinematic_tree().unwrap();
    // Free base + 29 body hinges + 24 hand hinges.
    assert_eq!(tree.nq(), 7 + 29 + 24);
    assert_eq!(tree.nv(), 6 + 29 + 24);
    let joints: Vec<_> = tree.joints().collect();
    assert_eq!(joints[0].kind, JointKind::Free);
    for j in &BODY_JOINTS {
        let t = joints.iter().find(|t| t.name == j.name).expect(j.name);
        let (lo, hi) = t.range.unwrap();
        assert!(
            (lo - j.lower).abs() < 1e-4 && (hi - j.upper).abs() < 1e-4,
            "{}",
            j.name
        );
    }
    for h in &HAND_JOINTS {
        assert!(joints.iter().any(|t| t.name == h.name), "{}", h.name);
    }
    for m in &MIMIC_JOINTS {
        assert!(joints.iter().any(|t| t.name == m.name), "{}", m.name);
    }
    for site in [
        "imu_in_pelvis",
        "imu_in_torso",
        "mid360",
        "left_palm",
        "right_palm",
        "L_index_tip",
        "R_thumb_tip",
    ] {
        assert!(
            tree.bodies
                .iter()
                .any(|b| b.sites.iter().any(|(n, _)| n == site)),
            "site {site}"
        );
    }
    // Parents precede children.
    for (i, b) in tree.bodies.iter().enumerate().skip(1) {
        assert!(b.parent < i);
    }
}

#[test]
fn scene_has_41_actuators_cameras_and_a_standing_key() {
    let Some(desc) = load() else { return };
    let scene = hexo_robot::scene::generate(&desc, &SceneConfig::default()).unwrap();
    assert_eq!(scene.actuators.len(), 41);
    assert_eq!(scene.actuators[0], "left_hip_pitch_joint");
    assert_eq!(scene.actuators[29], "L_pinky_proximal_joint");
    for cam in hexo_robot::CAMERAS {
        assert!(
            scene
                .xml
                .contains(&format!("<camera name=\"{}\"", cam.name)),
            "{}",
            cam.name
        );
    }
    assert!(!scene.xml.contains("rubber_hand"));
    assert!(scene.xml.contains("<key name=\"stand\""));
}

#[test]
fn a_wrong_range_in_the_model_is_reported() {
    let Some(desc) = load() else { return };
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(&desc.source).unwrap();
    let bad = text.replace("range=\"-0.087267 2.8798\"", "range=\"-0.1 2.0\"");
    std::fs::create_dir_all(dir.path().join("unitree_g1")).unwrap();
    std::fs::write(dir.path().join("unitree_g1/g1.xml"), bad).unwrap();
    let err = RobotDescription::load(dir.path()).unwrap_err().to_string();
    assert!(
        err.contains("left_knee_joint") && err.contains("range"),
        "{err}"
    );
    let missing = RobotDescription::load(&dir.path().join("nowhere"))
        .unwrap_err()
        .to_string();
    assert!(missing.contains("scripts/setup.sh"), "{missing}");
}

#[test]
fn leg_torque_scene_has_motors_on_the_legs_and_policy_gain_servos_elsewhere() {
    let Some(desc) = load() else { return };
    let cfg = SceneConfig {
        actuation: hexo_robot::BodyActuation::LegTorque,
        render_meshes: hexo_robot::RenderMeshes::None,
        ..SceneConfig::default()
    };
    let xml = hexo_robot::scene::generate(&desc, &cfg).unwrap().xml;
    let body = xml.split_once("-->").map_or(xml.as_str(), |(_, b)| b);
    let doc = hexo_robot::xml::Element::parse(body).unwrap();
    let act = doc.find_child("actuator").unwrap();
    for j in &BODY_JOINTS {
        let e = act
            .children
            .iter()
            .find(|e| e.get("joint") == Some(j.name))
            .unwrap();
        let num = |k: &str| hexo_robot::xml::parse_vec(e.get(k).unwrap()).unwrap();
        let leg = j.group == hexo_robot::joints::JointGroup::Leg;
        assert_eq!(hexo_robot::BodyActuation::LegTorque.is_torque(j), leg);
        if leg {
            assert_eq!(e.name, "motor", "{}", j.name);
            assert_eq!(num("ctrlrange"), vec![-j.effort, j.effort]);
        } else {
            assert_eq!(e.name, "position", "{}", j.name);
            assert_eq!(
                (num("kp"), num("kv")),
                (vec![j.kp], vec![j.kd]),
                "{}",
                j.name
            );
        }
    }
}

#[test]
fn grasping_contact_model_and_extra_bodies_reach_the_scene() {
    let Some(desc) = load() else { return };
    let plain = hexo_robot::scene::generate(&desc, &SceneConfig::default())
        .unwrap()
        .xml;
    let cfg = SceneConfig {
        render_meshes: hexo_robot::RenderMeshes::None,
        contact: hexo_robot::ContactModel::grasping(),
        extra_worldbody: vec![hexo_robot::xml::Element::parse(
            r#"<body name="box" pos="1 0 0.5"><freejoint/><geom type="box" size="0.02 0.02 0.02"/></body>"#,
        )
        .unwrap()],
        extra_key_qpos: vec![1.0, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0],
        ..SceneConfig::default()
    };
    let xml = hexo_robot::scene::generate(&desc, &cfg).unwrap().xml;
    let doc = |x: &str| hexo_robot::xml::Element::parse(x.split_once("-->").unwrap().1).unwrap();
    let (plain, doc) = (doc(&plain), doc(&xml));
    let opt = |d: &hexo_robot::xml::Element| {
        let o = d.find_child("option").unwrap();
        (
            o.get("cone").unwrap().to_owned(),
            o.get("impratio").unwrap().to_owned(),
        )
    };
    assert_eq!(opt(&plain), ("pyramidal".into(), "1".into()));
    assert_eq!(opt(&doc), ("elliptic".into(), "30".into()));
    let mut friction = Vec::new();
    doc.visit(&mut |e| {
        if e.name == "default" && e.get("class") == Some("inspire_collision") {
            friction.push(
                e.find_child("geom")
                    .unwrap()
                    .get("friction")
                    .unwrap()
                    .to_owned(),
            );
        }
    });
    assert_eq!(friction, vec!["1.5 0.05 0.002".to_owned()]);
    let key = doc.find_named("key", "stand").unwrap();
    let q = hexo_robot::xml::parse_vec(key.get("qpos").unwrap()).unwrap();
    assert_eq!(q.len(), 7 + 7 + 29 + 24, "the box's free joint comes first");
    assert_eq!(&q[..3], &[1.0, 0.0, 0.5]);
}
