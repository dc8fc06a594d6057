//! A scene description as geometry: `hexo-sensors` primitives (for LiDAR reflectivities) and
//! MJCF text, shared by the wearer's world (objects as mocap bodies, nothing collides) and the
//! robot's (objects as free bodies with mass and friction, the table and tray collide).

use std::fmt::Write as _;

use hexo_sensors::scene::{Primitive, Scene, Shape};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::desc::{GeomType, ObjectDesc, SceneDesc};

fn prim(name: &str, pos: [f64; 3], shape: Shape, refl: f32) -> Primitive {
    Primitive {
        name: name.to_owned(),
        pose: Isometry3::from_parts(
            Translation3::new(pos[0], pos[1], pos[2]),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.0),
        ),
        shape,
        reflectivity: refl,
    }
}

/// Names of the tray's geoms (floor, then the four walls).
pub const TRAY_GEOMS: [&str; 5] = [
    "tray_bottom",
    "tray_rim_front",
    "tray_rim_back",
    "tray_rim_left",
    "tray_rim_right",
];

/// The static scene: the room without the removed pieces, the table (`task_table_top`,
/// `task_table_leg0..3`) and the tray ([`TRAY_GEOMS`]).
#[must_use]
pub fn static_primitives(desc: &SceneDesc) -> Scene {
    let mut scene = Scene::named(&desc.room).unwrap_or_else(Scene::room);
    scene.name = desc.name.clone();
    scene.primitives.retain(|p| !desc.remove.contains(&p.name));
    let tb = &desc.table;
    let [cx, cy] = tb.center;
    let [dx, dy] = tb.size;
    let h = tb.height;
    let th = tb.top_thickness / 2.0;
    let p = &mut scene.primitives;
    p.push(prim(
        "task_table_top",
        [cx, cy, h - th],
        Shape::Box {
            half: [dx / 2.0, dy / 2.0, th],
        },
        tb.reflectivity,
    ));
    for (k, (sx, sy)) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)]
        .into_iter()
        .enumerate()
    {
        let leg_h = (h - 2.0 * th) / 2.0;
        p.push(prim(
            &format!("task_table_leg{k}"),
            [
                cx + sx * (dx / 2.0 - tb.leg_inset),
                cy + sy * (dy / 2.0 - tb.leg_inset),
                leg_h,
            ],
            Shape::Cylinder {
                radius: tb.leg_radius,
                half_height: leg_h,
            },
            tb.leg_reflectivity,
        ));
    }
    let tr = &desc.tray;
    let [tx, ty] = tr.center;
    let [hx, hy] = tr.half;
    let (r, w) = (tr.rim, tr.wall);
    p.push(prim(
        TRAY_GEOMS[0],
        [tx, ty, h + tr.floor / 2.0],
        Shape::Box {
            half: [hx, hy, tr.floor / 2.0],
        },
        tr.reflectivity,
    ));
    for (name, pos, half) in [
        (
            TRAY_GEOMS[1],
            [tx - hx + w, ty, h + r / 2.0],
            [w, hy, r / 2.0],
        ),
        (
            TRAY_GEOMS[2],
            [tx + hx - w, ty, h + r / 2.0],
            [w, hy, r / 2.0],
        ),
        (
            TRAY_GEOMS[3],
            [tx, ty + hy - w, h + r / 2.0],
            [hx, w, r / 2.0],
        ),
        (
            TRAY_GEOMS[4],
            [tx, ty - hy + w, h + r / 2.0],
            [hx, w, r / 2.0],
        ),
    ] {
        p.push(prim(name, pos, Shape::Box { half }, tr.reflectivity));
    }
    scene
}

fn fmt4(c: [f64; 4]) -> String {
    format!("{} {} {} {}", c[0], c[1], c[2], c[3])
}

/// The colour of a scene primitive: the table's and tray's from the description, the room's
/// by kind of furniture.
#[must_use]
pub fn rgba_for(desc: &SceneDesc, name: &str, refl: f32) -> String {
    let pick = |c: [f32; 3]| format!("{} {} {} 1", c[0], c[1], c[2]);
    if name.starts_with("task_table") {
        return fmt4(desc.table.rgba);
    }
    if name.starts_with("tray") {
        return fmt4(desc.tray.rgba);
    }
    let c = if name.starts_with("wall") {
        [0.82, 0.8, 0.74]
    } else if name == "ceiling" {
        [0.92, 0.92, 0.92]
    } else if name.starts_with("sofa") {
        [0.45, 0.25, 0.22]
    } else if name.starts_with("book") || name.starts_with("shelf") {
        [0.55, 0.4, 0.25]
    } else if name.starts_with("plant") {
        [0.2, 0.45, 0.2]
    } else if name.starts_with("tv") {
        [0.08, 0.08, 0.1]
    } else {
        let g = (refl / 255.0).clamp(0.15, 0.9);
        [g, g * 0.95, g * 0.9]
    };
    pick(c)
}

/// Which static geoms collide (the robot's scene) or none (the wearer's).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Collide {
    /// Nothing collides (kinematic worlds: rendering and ray casting only).
    Nothing,
    /// The floor, table and tray collide (`contype 1 conaffinity 1`), the rest of the room not.
    TaskSurfaces,
}

/// Texture and material of the room's floor (`w_floor`), for the `<asset>` section.
pub const FLOOR_ASSETS: &str = r#"<texture name="w_floor" type="2d" builtin="checker" rgb1="0.56 0.5 0.44" rgb2="0.46 0.41 0.36" width="256" height="256"/>
<material name="w_floor" texture="w_floor" texrepeat="10 10" reflectance="0"/>
"#;

/// One static primitive as an MJCF `<geom>` line.
#[must_use]
pub fn geom_xml(desc: &SceneDesc, p: &Primitive, collide: Collide) -> String {
    let t = p.pose.translation.vector;
    let q = p.pose.rotation;
    let (ty, size) = match p.shape {
        Shape::Box { half } => ("box", format!("{} {} {}", half[0], half[1], half[2])),
        Shape::Cylinder {
            radius,
            half_height,
        } => ("cylinder", format!("{radius} {half_height}")),
        Shape::Plane => ("plane", "0 0 1".to_owned()),
    };
    let look = if ty == "plane" {
        r#"material="w_floor""#.to_owned()
    } else {
        format!(r#"rgba="{}""#, rgba_for(desc, &p.name, p.reflectivity))
    };
    let contact = match collide {
        Collide::Nothing => String::new(),
        Collide::TaskSurfaces => {
            let friction = if p.name.starts_with("task_table") {
                Some(desc.table.friction)
            } else if p.name.starts_with("tray") {
                Some(desc.tray.friction)
            } else if p.name == "floor" {
                Some([0.8, 0.02, 0.001])
            } else {
                None
            };
            match friction {
                Some(f) => format!(
                    r#" contype="1" conaffinity="1" condim="3" friction="{} {} {}""#,
                    f[0], f[1], f[2]
                ),
                None => r#" contype="0" conaffinity="0""#.to_owned(),
            }
        }
    };
    format!(
        r#"  <geom name="{}" type="{ty}" size="{size}" pos="{} {} {}" quat="{} {} {} {}" {look}{contact}/>"#,
        p.name, t.x, t.y, t.z, q.w, q.i, q.j, q.k
    )
}

/// How an object enters the model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ObjectMode {
    /// A mocap body, posed by the caller, colliding with nothing.
    Mocap,
    /// A free body with the description's mass and friction (`condim` 4: torsional friction,
    /// so a pinch resists twisting), starting at `pos`.
    Free {
        /// Initial position, m.
        pos: [f64; 3],
        /// Initial yaw, rad.
        yaw: f64,
    },
}

fn geom_type(k: GeomType) -> &'static str {
    match k {
        GeomType::Box => "box",
        GeomType::Cylinder => "cylinder",
        GeomType::Capsule => "capsule",
        GeomType::Sphere => "sphere",
        GeomType::Ellipsoid => "ellipsoid",
        GeomType::Mesh => "mesh",
    }
}

/// An object's `<body>` (name = the object's name; geoms as described; free bodies get a
/// `<freejoint name="NAME_free">`). The mass is split over the geoms by volume.
#[must_use]
pub fn object_body_xml(obj: &ObjectDesc, mode: ObjectMode) -> String {
    let mut s = String::new();
    match mode {
        ObjectMode::Mocap => {
            let _ = writeln!(
                s,
                r#"  <body name="{}" mocap="true" pos="0 0 -5">"#,
                obj.name
            );
        }
        ObjectMode::Free { pos, yaw } => {
            let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
            let _ = writeln!(
                s,
                r#"  <body name="{}" pos="{} {} {}" quat="{} {} {} {}">
    <freejoint name="{}_free"/>"#,
                obj.name, pos[0], pos[1], pos[2], q.w, q.i, q.j, q.k, obj.name
            );
        }
    }
    let total: f64 = obj.geoms.iter().map(super::desc::GeomDesc::volume).sum();
    for g in &obj.geoms {
        let size = g
            .size
            .iter()
            .map(|v| format!("{v}"))
            .collect::<Vec<_>>()
            .join(" ");
        let pos = if g.pos == [0.0; 3] {
            String::new()
        } else {
            format!(r#" pos="{} {} {}""#, g.pos[0], g.pos[1], g.pos[2])
        };
        let shape = match (&g.mesh, g.kind) {
            (Some(m), GeomType::Mesh) => format!(r#"type="mesh" mesh="{m}""#),
            _ => format!(r#"type="{}" size="{size}""#, geom_type(g.kind)),
        };
        let rgba = format!("{} {} {} {}", g.rgba[0], g.rgba[1], g.rgba[2], g.rgba[3]);
        let physics = match mode {
            ObjectMode::Mocap => String::new(),
            ObjectMode::Free { .. } => {
                let f = obj.friction;
                format!(
                    r#" mass="{}" friction="{} {} {}" condim="4" contype="1" conaffinity="1""#,
                    obj.mass * g.volume() / total.max(1e-12),
                    f[0],
                    f[1],
                    f[2]
                )
            }
        };
        let _ = writeln!(
            s,
            r#"    <geom name="{}" {shape}{pos} rgba="{rgba}"{physics}/>"#,
            g.name
        );
    }
    s.push_str("  </body>\n");
    s
}
