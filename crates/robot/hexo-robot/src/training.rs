//! The training model of the G1: the same robot, simplified where a locomotion policy does not
//! need the detail (issue 12's measurements, 2-core CPU):
//!
//! - **hands welded**: the Inspire finger hinges are removed, so every phalanx is a rigid child
//!   of its hand (masses and inertias kept); no hand actuators, no mimic equalities;
//! - **feet-only collisions**: each foot's seven sole capsules become one box of the same
//!   extent, the only robot geoms that collide by type/affinity (with the floor and with each
//!   other); every other robot geom collides through an explicit, frictionless (`condim 1`)
//!   pair only: foot–other shin, hand–thigh, and each falling-relevant body (pelvis, torso,
//!   head, thighs, shins, elbows, palms) against the floor, so a fall still registers as a body
//!   contact while a standing robot has the feet's contacts alone;
//! - **Newton solver at 10 iterations / 20 line-search steps**.
//!
//! The full model (fingers, all capsules) stays the model of evaluation, tasks and the demo.
//! Measured (hexo bench, 5 ms steps, standing): 123–148 constraint rows and 138–213 µs per
//! physics step for the full model against the feet's rows and ~70 µs here.

use crate::xml::Element;

/// Half extents and centre of the box that replaces a foot's capsules, `*_ankle_roll_link`
/// frame, m: the capsules span x ∈ [−0.054, 0.132], y ∈ [−0.026, 0.026] at z = −0.025 with a
/// 1 cm radius, so the box's sole is where the capsules' was (z = −0.035, the sole sites'
/// plane is 2 mm below).
pub const FOOT_BOX_CENTRE: [f64; 3] = [0.039, 0.0, -0.025];
/// See [`FOOT_BOX_CENTRE`].
pub const FOOT_BOX_HALF: [f64; 3] = [0.103, 0.036, 0.01];

/// Robot geoms that touch the floor in a fall (explicit `condim 1` pairs with the floor).
pub const FALL_GEOMS: &[&str] = &[
    "pelvis_collision",
    "torso_collision",
    "head_collision",
    "left_thigh_collision",
    "right_thigh_collision",
    "left_shin_collision",
    "right_shin_collision",
    "left_elbow_yaw_collision",
    "right_elbow_yaw_collision",
    "L_palm_collision",
    "R_palm_collision",
];

/// Self-collision pairs kept (`condim 1`): the feet against the other leg, the hands against
/// the thighs (the cases a walking or squatting robot with moving arms meets).
pub const SELF_PAIRS: &[(&str, &str)] = &[
    ("left_foot_box", "right_shin_collision"),
    ("right_foot_box", "left_shin_collision"),
    ("left_foot_box", "right_linkage_brace_collision"),
    ("right_foot_box", "left_linkage_brace_collision"),
    ("L_palm_collision", "left_thigh_collision"),
    ("R_palm_collision", "right_thigh_collision"),
];

fn is_hand_body(e: &Element) -> bool {
    e.name == "body"
        && e.get("name")
            .is_some_and(|n| n == "L_hand_base_link" || n == "R_hand_base_link")
}

fn weld_hand(body: &mut Element) {
    body.remove_where(&|c| c.name == "joint");
}

fn is_foot_capsule(e: &Element) -> bool {
    e.name == "geom"
        && e.get("name").is_some_and(|n| {
            (n.starts_with("left_foot") || n.starts_with("right_foot")) && n.ends_with("_collision")
        })
}

/// Applies the training simplifications to the robot's `<body name="pelvis">` tree in place.
pub fn simplify_body_tree(root: &mut Element) {
    fn walk(e: &mut Element) {
        if is_hand_body(e) {
            weld_hand(e);
        }
        if e.name == "body" {
            let side = match e.get("name") {
                Some("left_ankle_roll_link") => Some("left"),
                Some("right_ankle_roll_link") => Some("right"),
                _ => None,
            };
            if let Some(side) = side {
                e.children.retain(|c| !is_foot_capsule(c));
                let [cx, cy, cz] = FOOT_BOX_CENTRE;
                let [hx, hy, hz] = FOOT_BOX_HALF;
                e.children.push(
                    Element::new("geom")
                        .attr("name", format!("{side}_foot_box"))
                        .attr("type", "box")
                        .attr("pos", format!("{cx} {cy} {cz}"))
                        .attr("size", format!("{hx} {hy} {hz}"))
                        .attr("contype", "1")
                        .attr("conaffinity", "1")
                        .attr("group", "3")
                        .attr("rgba", ".2 .6 .2 .3"),
                );
            }
        }
        if e.name == "geom" && !e.get("name").is_some_and(|n| n.ends_with("_foot_box")) {
            // Every other robot geom: no type/affinity collisions (visual geoms already have none).
            e.set("contype", "0");
            e.set("conaffinity", "0");
        }
        for c in &mut e.children {
            walk(c);
        }
    }
    walk(root);
}

/// The explicit `<pair>` elements of the training model (`floor` is the floor geom's name).
#[must_use]
pub fn contact_pairs(floor: &str) -> Vec<Element> {
    let pair = |a: &str, b: &str| {
        Element::new("pair")
            .attr("geom1", a)
            .attr("geom2", b)
            .attr("condim", "1")
    };
    FALL_GEOMS
        .iter()
        .map(|g| pair(floor, g))
        .chain(SELF_PAIRS.iter().map(|(a, b)| pair(a, b)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hands_lose_their_joints_and_feet_get_one_box() {
        let mut root = Element::new("body").attr("name", "pelvis").child(
            Element::new("body")
                .attr("name", "left_ankle_roll_link")
                .child(
                    Element::new("geom")
                        .attr("name", "left_foot1_collision")
                        .attr("class", "foot_capsule"),
                )
                .child(Element::new("geom").attr("name", "left_foot7_collision"))
                .child(
                    Element::new("body").attr("name", "L_hand_base_link").child(
                        Element::new("body")
                            .attr("name", "L_thumb")
                            .child(Element::new("joint").attr("name", "L_thumb_joint"))
                            .child(Element::new("geom").attr("name", "L_thumb_collision")),
                    ),
                ),
        );
        simplify_body_tree(&mut root);
        let mut joints = 0;
        let mut geoms = Vec::new();
        root.visit(&mut |e| {
            if e.name == "joint" {
                joints += 1;
            }
            if e.name == "geom" {
                geoms.push((
                    e.get("name").unwrap_or_default().to_owned(),
                    e.get("contype").unwrap_or_default().to_owned(),
                ));
            }
        });
        assert_eq!(joints, 0);
        assert!(
            geoms.contains(&("left_foot_box".into(), "1".into())),
            "{geoms:?}"
        );
        assert!(
            geoms.contains(&("L_thumb_collision".into(), "0".into())),
            "{geoms:?}"
        );
        assert!(!geoms.iter().any(|(n, _)| n.starts_with("left_foot1")));
        assert_eq!(
            contact_pairs("floor").len(),
            FALL_GEOMS.len() + SELF_PAIRS.len()
        );
    }
}
