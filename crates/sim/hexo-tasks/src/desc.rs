//! Task, scene and object descriptions, read from TOML (`assets/{scenes,objects,tasks}/*.toml`,
//! embedded at build time; [`Library::load_dir`] reads another folder).
//!
//! A new object, room or task is a new file: nothing in Rust names them.

use std::collections::BTreeMap;
use std::path::Path;

use crate::TaskError;

mod builtin {
    include!(concat!(env!("OUT_DIR"), "/builtin.rs"));
}

/// A range `[lo, hi]` drawn uniformly.
pub type Range = [f64; 2];

/// Where the operator or robot stands at the table.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StandDesc {
    /// Nominal pelvis position (x, y), m.
    pub xy: [f64; 2],
    /// Heading (yaw of the pelvis' +x), degrees.
    pub heading_deg: f64,
    /// The robot stands this much farther back from the table than the operator, m (the G1's
    /// arms are shorter than a person's; default 0).
    #[serde(default)]
    pub robot_back: f64,
}

/// The table.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableDesc {
    /// Centre (x, y), m.
    pub center: [f64; 2],
    /// Depth (x) and width (y), m.
    pub size: [f64; 2],
    /// Height of the top surface, m.
    pub height: f64,
    /// Thickness of the top, m.
    pub top_thickness: f64,
    /// Leg radius, m.
    pub leg_radius: f64,
    /// Leg inset from the top's corners, m.
    pub leg_inset: f64,
    /// Colour.
    pub rgba: [f64; 4],
    /// MuJoCo friction (sliding, torsional, rolling).
    pub friction: [f64; 3],
    /// LiDAR reflectivity of the top (0–255).
    pub reflectivity: f32,
    /// LiDAR reflectivity of the legs.
    pub leg_reflectivity: f32,
}

/// The tray: a floor plate and four walls standing on the table.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrayDesc {
    /// Centre (x, y), m.
    pub center: [f64; 2],
    /// Outer half extents (x, y), m.
    pub half: [f64; 2],
    /// Wall height above the table, m.
    pub rim: f64,
    /// Wall half thickness, m.
    pub wall: f64,
    /// Floor plate thickness, m.
    pub floor: f64,
    /// Colour.
    pub rgba: [f64; 4],
    /// Friction.
    pub friction: [f64; 3],
    /// LiDAR reflectivity.
    pub reflectivity: f32,
}

impl TrayDesc {
    /// Inner half extents (inside the walls), m.
    #[must_use]
    pub fn inner_half(&self) -> [f64; 2] {
        [
            self.half[0] - 2.0 * self.wall,
            self.half[1] - 2.0 * self.wall,
        ]
    }
}

/// A room: a built-in furnished room of `hexo-sensors`, a table and a tray.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneDesc {
    /// Name (the file's stem).
    pub name: String,
    /// One line for people.
    pub description: String,
    /// Built-in room of `hexo_sensors::scene::Scene::named` (`room`, `corridor`, `lab`).
    pub room: String,
    /// Room primitives taken out, by name.
    #[serde(default)]
    pub remove: Vec<String>,
    /// Where the operator stands.
    pub stand: StandDesc,
    /// The table.
    pub table: TableDesc,
    /// The tray.
    pub tray: TrayDesc,
}

impl SceneDesc {
    /// x of the table's front edge (the side the operator stands at), m.
    #[must_use]
    pub fn front_edge(&self) -> f64 {
        self.table.center[0] - 0.5 * self.table.size[0]
    }
}

/// Geometric primitive types of object geoms.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GeomType {
    /// `size` = half extents (3).
    Box,
    /// `size` = radius, half height.
    Cylinder,
    /// `size` = radius, half length of the cylinder part.
    Capsule,
    /// `size` = radius.
    Sphere,
    /// `size` = three semi-axes.
    Ellipsoid,
    /// A mesh file (`mesh`, relative to the objects folder), `size` unused.
    Mesh,
}

/// One geom of an object, in the object's frame.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeomDesc {
    /// MJCF geom name (unique in the scene).
    pub name: String,
    /// Type.
    #[serde(rename = "type")]
    pub kind: GeomType,
    /// Size parameters as MuJoCo reads them for the type.
    #[serde(default)]
    pub size: Vec<f64>,
    /// Position in the object frame, m.
    #[serde(default)]
    pub pos: [f64; 3],
    /// Mesh file (type `mesh`), relative to the assets' `objects/` folder.
    #[serde(default)]
    pub mesh: Option<String>,
    /// Colour.
    pub rgba: [f64; 4],
}

impl GeomDesc {
    /// Volume, m³ (meshes: their bounding size is not known here; 1 so masses split evenly).
    #[must_use]
    pub fn volume(&self) -> f64 {
        use std::f64::consts::PI;
        let s = |i: usize| self.size.get(i).copied().unwrap_or(0.0);
        match self.kind {
            GeomType::Box => 8.0 * s(0) * s(1) * s(2),
            GeomType::Cylinder => PI * s(0) * s(0) * 2.0 * s(1),
            GeomType::Capsule => PI * s(0) * s(0) * (2.0 * s(1) + 4.0 / 3.0 * s(0)),
            GeomType::Sphere => 4.0 / 3.0 * PI * s(0).powi(3),
            GeomType::Ellipsoid => 4.0 / 3.0 * PI * s(0) * s(1) * s(2),
            GeomType::Mesh => 1.0,
        }
    }

    fn size_count(&self) -> usize {
        match self.kind {
            GeomType::Box | GeomType::Ellipsoid => 3,
            GeomType::Cylinder | GeomType::Capsule => 2,
            GeomType::Sphere => 1,
            GeomType::Mesh => 0,
        }
    }
}

/// A graspable object.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectDesc {
    /// Name (the file's stem; also the MJCF body name).
    pub name: String,
    /// One line for people.
    pub description: String,
    /// Mass, kg.
    pub mass: f64,
    /// Friction of its geoms.
    pub friction: [f64; 3],
    /// Height of its centre above the surface it rests on, m.
    pub half_height: f64,
    /// LiDAR reflectivity.
    pub reflectivity: f32,
    /// Hand yaw may be chosen modulo this, degrees (0 = any yaw: rotationally symmetric).
    pub grasp_symmetry_deg: f64,
    /// Geoms.
    pub geoms: Vec<GeomDesc>,
}

/// Object sets of a task.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSets {
    /// The objects the demonstrations use.
    pub train: Vec<String>,
    /// Objects never in any demonstration (evaluation only).
    #[serde(default)]
    pub unseen: Vec<String>,
}

/// Where the toy and the operator are put.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpawnDesc {
    /// Toy distance behind the table's front edge, m.
    pub depth: Range,
    /// Toy lateral distance from the stand line, m (the side is drawn).
    pub lateral: Range,
    /// Toy yaw, degrees.
    pub yaw_deg: Range,
    /// Stand-spot offset along x and y, ± m.
    pub stand_offset: f64,
    /// Heading at the table, ± degrees.
    pub stand_yaw_deg: f64,
}

/// Operator tempo.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TempoDesc {
    /// Speed factor range (phases last nominal / speed).
    pub speed: Range,
}

/// The walk of Walk & PlaceToy.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WalkDesc {
    /// Distance from the start to the stand spot, m.
    pub distance: Range,
    /// Walking speed, m/s.
    pub speed: Range,
    /// Lateral offset of the start, ± m.
    pub lateral: f64,
}

/// Success thresholds.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuccessDesc {
    /// The toy counts as at rest below this speed, m/s.
    pub max_speed: f64,
    /// ... for this long, s.
    pub hold_s: f64,
    /// Highest centre above the tray floor that counts as in the tray, m.
    pub max_height: f64,
}

/// A task.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskDesc {
    /// Name (the file's stem).
    pub name: String,
    /// The language instruction (the dataset's task text).
    pub instruction: String,
    /// The scene (a `scenes/` name).
    pub scene: String,
    /// Time limit of a robot trial, s.
    pub time_limit_s: f64,
    /// Object sets.
    pub objects: ObjectSets,
    /// Spawn regions.
    pub spawn: SpawnDesc,
    /// Tempo.
    pub tempo: TempoDesc,
    /// The walk, for walking tasks.
    #[serde(default)]
    pub walk: Option<WalkDesc>,
    /// Success thresholds.
    pub success: SuccessDesc,
}

/// Which object set a trial draws from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectSet {
    /// The demonstrations' objects.
    Train,
    /// Held-out objects.
    Unseen,
}

impl ObjectSet {
    /// Parses `train` / `unseen`.
    ///
    /// # Errors
    /// [`TaskError::UnknownName`] listing the valid names.
    pub fn parse(s: &str) -> Result<Self, TaskError> {
        match s {
            "train" => Ok(Self::Train),
            "unseen" => Ok(Self::Unseen),
            _ => Err(TaskError::UnknownName {
                kind: "object set",
                name: s.to_owned(),
                valid: vec!["train".into(), "unseen".into()],
            }),
        }
    }
}

/// All descriptions, cross-checked.
#[derive(Clone, Debug, PartialEq)]
pub struct Library {
    /// Scenes by name.
    pub scenes: BTreeMap<String, SceneDesc>,
    /// Objects by name.
    pub objects: BTreeMap<String, ObjectDesc>,
    /// Tasks by name.
    pub tasks: BTreeMap<String, TaskDesc>,
}

fn parse<T: serde::de::DeserializeOwned>(origin: &str, text: &str) -> Result<T, TaskError> {
    toml::from_str(text).map_err(|e| TaskError::Toml {
        origin: origin.to_owned(),
        source: Box::new(e),
    })
}

impl Library {
    /// The built-in descriptions (this crate's `assets/`, embedded).
    ///
    /// # Errors
    /// A malformed or inconsistent asset (a bug caught by the tests).
    pub fn builtin() -> Result<&'static Library, TaskError> {
        static LIB: std::sync::OnceLock<Result<Library, String>> = std::sync::OnceLock::new();
        LIB.get_or_init(|| {
            Self::from_texts(
                builtin::BUILTIN
                    .iter()
                    .map(|(p, t)| ((*p).to_owned(), (*t).to_owned())),
            )
            .map_err(|e| e.to_string())
        })
        .as_ref()
        .map_err(|e| TaskError::Invalid(e.clone()))
    }

    /// Reads `DIR/{scenes,objects,tasks}/*.toml`.
    ///
    /// # Errors
    /// [`TaskError::Io`], [`TaskError::Toml`] naming the file, [`TaskError::Invalid`].
    pub fn load_dir(dir: &Path) -> Result<Library, TaskError> {
        let mut texts = Vec::new();
        for kind in ["scenes", "objects", "tasks"] {
            let d = dir.join(kind);
            let rd = std::fs::read_dir(&d).map_err(|e| TaskError::Io {
                path: d.clone(),
                source: e,
            })?;
            let mut files: Vec<_> = rd
                .flatten()
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "toml"))
                .collect();
            files.sort();
            for p in files {
                let text = std::fs::read_to_string(&p).map_err(|e| TaskError::Io {
                    path: p.clone(),
                    source: e,
                })?;
                let name = p
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                texts.push((format!("{kind}/{name}"), text));
            }
        }
        Self::from_texts(texts.into_iter())
    }

    /// From `(path under the assets folder, text)` pairs.
    ///
    /// # Errors
    /// [`TaskError::Toml`], [`TaskError::Invalid`].
    pub fn from_texts(files: impl Iterator<Item = (String, String)>) -> Result<Library, TaskError> {
        let mut lib = Library {
            scenes: BTreeMap::new(),
            objects: BTreeMap::new(),
            tasks: BTreeMap::new(),
        };
        for (path, text) in files {
            let stem = Path::new(&path)
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            let named = |name: &str| -> Result<(), TaskError> {
                if name == stem {
                    Ok(())
                } else {
                    Err(TaskError::Invalid(format!(
                        "{path}: name '{name}' must be the file's stem '{stem}'"
                    )))
                }
            };
            if path.starts_with("scenes/") {
                let s: SceneDesc = parse(&path, &text)?;
                named(&s.name)?;
                lib.scenes.insert(s.name.clone(), s);
            } else if path.starts_with("objects/") {
                let o: ObjectDesc = parse(&path, &text)?;
                named(&o.name)?;
                lib.objects.insert(o.name.clone(), o);
            } else if path.starts_with("tasks/") {
                let t: TaskDesc = parse(&path, &text)?;
                named(&t.name)?;
                lib.tasks.insert(t.name.clone(), t);
            }
        }
        lib.validate()?;
        Ok(lib)
    }

    fn validate(&self) -> Result<(), TaskError> {
        let bad = |m: String| Err(TaskError::Invalid(m));
        for o in self.objects.values() {
            let positive = |v: f64| v.is_finite() && v > 0.0;
            if !positive(o.mass) || !positive(o.half_height) {
                return bad(format!(
                    "objects/{}.toml: mass and half_height must be > 0",
                    o.name
                ));
            }
            if o.geoms.is_empty() {
                return bad(format!("objects/{}.toml: no geoms", o.name));
            }
            for g in &o.geoms {
                if g.size.len() != g.size_count() || !g.size.iter().all(|s| positive(*s)) {
                    return bad(format!(
                        "objects/{}.toml: geom {} of type {:?} needs {} positive sizes, has {:?}",
                        o.name,
                        g.name,
                        g.kind,
                        g.size_count(),
                        g.size
                    ));
                }
                if g.kind == GeomType::Mesh && g.mesh.is_none() {
                    return bad(format!(
                        "objects/{}.toml: mesh geom {} has no mesh file",
                        o.name, g.name
                    ));
                }
            }
        }
        for s in self.scenes.values() {
            if !hexo_sensors::scene::Scene::NAMES.contains(&s.room.as_str()) {
                return bad(format!(
                    "scenes/{}.toml: unknown room '{}' (known: {})",
                    s.name,
                    s.room,
                    hexo_sensors::scene::Scene::NAMES.join(", ")
                ));
            }
            let t = &s.tray;
            if t.inner_half().iter().any(|h| *h <= 0.0) || t.rim <= t.floor {
                return bad(format!(
                    "scenes/{}.toml: tray walls leave no inside",
                    s.name
                ));
            }
        }
        for t in self.tasks.values() {
            if !self.scenes.contains_key(&t.scene) {
                return bad(format!(
                    "tasks/{}.toml: unknown scene '{}' (known: {})",
                    t.name,
                    t.scene,
                    self.scenes.keys().cloned().collect::<Vec<_>>().join(", ")
                ));
            }
            if t.objects.train.is_empty() {
                return bad(format!("tasks/{}.toml: objects.train is empty", t.name));
            }
            for o in t.objects.train.iter().chain(&t.objects.unseen) {
                if !self.objects.contains_key(o) {
                    return bad(format!(
                        "tasks/{}.toml: unknown object '{o}' (known: {})",
                        t.name,
                        self.objects.keys().cloned().collect::<Vec<_>>().join(", ")
                    ));
                }
            }
            let ranges = [
                ("spawn.depth", t.spawn.depth),
                ("spawn.lateral", t.spawn.lateral),
                ("spawn.yaw_deg", t.spawn.yaw_deg),
                ("tempo.speed", t.tempo.speed),
            ];
            let walk = t
                .walk
                .iter()
                .flat_map(|w| [("walk.distance", w.distance), ("walk.speed", w.speed)]);
            for (what, [lo, hi]) in ranges.into_iter().chain(walk) {
                if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                    return bad(format!(
                        "tasks/{}.toml: {what} [{lo}, {hi}] must be a finite range",
                        t.name
                    ));
                }
            }
            if t.tempo.speed[0] <= 0.1 || t.walk.as_ref().is_some_and(|w| w.speed[0] <= 0.1) {
                return bad(format!("tasks/{}.toml: speeds must be above 0.1", t.name));
            }
            if t.walk.as_ref().is_some_and(|w| w.distance[0] < 0.5) {
                return bad(format!(
                    "tasks/{}.toml: walk.distance must be at least 0.5 m",
                    t.name
                ));
            }
        }
        Ok(())
    }

    /// A task by name.
    ///
    /// # Errors
    /// [`TaskError::UnknownName`] listing the valid names.
    pub fn task(&self, name: &str) -> Result<&TaskDesc, TaskError> {
        self.tasks.get(name).ok_or_else(|| TaskError::UnknownName {
            kind: "task",
            name: name.to_owned(),
            valid: self.tasks.keys().cloned().collect(),
        })
    }

    /// A scene by name.
    ///
    /// # Errors
    /// [`TaskError::UnknownName`] listing the valid names.
    pub fn scene(&self, name: &str) -> Result<&SceneDesc, TaskError> {
        self.scenes.get(name).ok_or_else(|| TaskError::UnknownName {
            kind: "scene",
            name: name.to_owned(),
            valid: self.scenes.keys().cloned().collect(),
        })
    }

    /// An object by name.
    ///
    /// # Errors
    /// [`TaskError::UnknownName`] listing the valid names.
    pub fn object(&self, name: &str) -> Result<&ObjectDesc, TaskError> {
        self.objects
            .get(name)
            .ok_or_else(|| TaskError::UnknownName {
                kind: "object",
                name: name.to_owned(),
                valid: self.objects.keys().cloned().collect(),
            })
    }

    /// The objects of a task's set, in the set's order.
    ///
    /// # Errors
    /// [`TaskError::EmptySet`] when the task has no objects in that set.
    pub fn object_set(
        &self,
        task: &TaskDesc,
        set: ObjectSet,
    ) -> Result<Vec<&ObjectDesc>, TaskError> {
        let names = match set {
            ObjectSet::Train => &task.objects.train,
            ObjectSet::Unseen => &task.objects.unseen,
        };
        if names.is_empty() {
            return Err(TaskError::EmptySet {
                task: task.name.clone(),
                set: format!("{set:?}").to_lowercase(),
            });
        }
        names.iter().map(|n| self.object(n)).collect()
    }
}
