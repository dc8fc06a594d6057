//! BVH motion capture: a parser ([`Bvh`]) and the mapping of its skeleton onto the arm segments
//! ([`BvhMapping`], [`Bvh::to_human`]).
//!
//! The parser accepts any joint order, per-joint Euler orders (read from each `CHANNELS` line),
//! position channels on any joint, and any frame time. Rotation channels compose in the order
//! they are listed (`CHANNELS 3 Zrotation Xrotation Yrotation` → `R = Rz · Rx · Ry`, degrees).
//! Position channels give the joint's translation in its parent (replacing the `OFFSET`
//! component they name: [`PositionMode::Replace`], Blender's reading; [`PositionMode::Add`]
//! adds them instead). Malformed text is an error naming the file and line.

use std::path::Path;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use super::segments::{ArmSample, arm_frames};
use super::{
    ArmPose, HandPose, HumanFrame, HumanMotion, Skeleton, SkeletonArm, rotation_from_axes,
    shortest_arc,
};
use crate::error::MotionError;
use hexo_core::Time;
use hexo_robot::Side;

/// One channel of a joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    /// `Xposition`.
    XPosition,
    /// `Yposition`.
    YPosition,
    /// `Zposition`.
    ZPosition,
    /// `Xrotation` (degrees).
    XRotation,
    /// `Yrotation` (degrees).
    YRotation,
    /// `Zrotation` (degrees).
    ZRotation,
}

impl Channel {
    fn parse(s: &str) -> Option<Self> {
        Some(match s.to_ascii_lowercase().as_str() {
            "xposition" => Self::XPosition,
            "yposition" => Self::YPosition,
            "zposition" => Self::ZPosition,
            "xrotation" => Self::XRotation,
            "yrotation" => Self::YRotation,
            "zrotation" => Self::ZRotation,
            _ => return None,
        })
    }
}

/// One joint of the hierarchy.
#[derive(Clone, Debug, PartialEq)]
pub struct BvhJoint {
    /// Name as written.
    pub name: String,
    /// Parent joint index (`None` for a root).
    pub parent: Option<usize>,
    /// `OFFSET` in the parent, file units.
    pub offset: Vector3<f64>,
    /// Channels in file order.
    pub channels: Vec<Channel>,
    /// Index of its first channel in a frame's values.
    pub first_channel: usize,
    /// `End Site` offset, if the joint has one.
    pub end_site: Option<Vector3<f64>>,
    /// Line of its `ROOT` / `JOINT` keyword.
    pub line: usize,
}

/// How position channels combine with the `OFFSET`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PositionMode {
    /// The channel value is the translation component (Blender's reading).
    #[default]
    Replace,
    /// The channel value is added to the `OFFSET` component.
    Add,
}

/// A parsed BVH file.
#[derive(Clone, Debug, PartialEq)]
pub struct Bvh {
    /// File name (or `"<string>"`), for messages.
    pub origin: String,
    /// Joints in file order (parents before children).
    pub joints: Vec<BvhJoint>,
    /// Seconds per frame.
    pub frame_time: f64,
    /// Channels per frame.
    pub num_channels: usize,
    /// Values, frame-major; shape (n_frames × num_channels).
    pub values: Vec<f64>,
}

struct Tokens<'a> {
    toks: Vec<(&'a str, usize)>,
    pos: usize,
    origin: &'a str,
    last_line: usize,
}

impl<'a> Tokens<'a> {
    fn new(text: &'a str, origin: &'a str) -> Self {
        let mut toks = Vec::new();
        let mut last_line = 1;
        for (i, line) in text.lines().enumerate() {
            last_line = i + 1;
            for t in line.split_whitespace() {
                toks.push((t, i + 1));
            }
        }
        Self {
            toks,
            pos: 0,
            origin,
            last_line,
        }
    }

    fn err(&self, line: usize, what: impl Into<String>) -> MotionError {
        MotionError::Bvh {
            origin: self.origin.to_string(),
            line,
            what: what.into(),
        }
    }

    fn line(&self) -> usize {
        self.toks.get(self.pos).map_or(self.last_line, |t| t.1)
    }

    fn next(&mut self, expecting: &str) -> Result<(&'a str, usize), MotionError> {
        let t = self.toks.get(self.pos).copied().ok_or_else(|| {
            self.err(
                self.last_line,
                format!("file ends where {expecting} was expected"),
            )
        })?;
        self.pos += 1;
        Ok(t)
    }

    fn expect(&mut self, word: &str) -> Result<usize, MotionError> {
        let (t, line) = self.next(&format!("'{word}'"))?;
        if t.eq_ignore_ascii_case(word) {
            Ok(line)
        } else {
            Err(self.err(line, format!("expected '{word}', found '{t}'")))
        }
    }

    fn number(&mut self, what: &str) -> Result<f64, MotionError> {
        let (t, line) = self.next(what)?;
        match t.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(self.err(line, format!("expected a number for {what}, found '{t}'"))),
        }
    }

    /// The rest of the current token's line (a joint name may contain spaces).
    fn name(&mut self, keyword_line: usize) -> Result<String, MotionError> {
        let mut parts = Vec::new();
        while let Some(&(t, line)) = self.toks.get(self.pos) {
            if line != keyword_line || t == "{" {
                break;
            }
            parts.push(t);
            self.pos += 1;
        }
        if parts.is_empty() {
            return Err(self.err(keyword_line, "joint without a name"));
        }
        Ok(parts.join(" "))
    }
}

const MAX_DEPTH: usize = 256;

impl Bvh {
    /// Reads a file.
    ///
    /// # Errors
    /// [`MotionError::Io`], [`MotionError::Bvh`].
    pub fn load(path: &Path) -> Result<Self, MotionError> {
        let text = std::fs::read_to_string(path).map_err(|source| MotionError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses BVH text; `origin` names it in errors.
    ///
    /// # Errors
    /// [`MotionError::Bvh`] with the line of the problem.
    pub fn parse(text: &str, origin: &str) -> Result<Self, MotionError> {
        let mut tk = Tokens::new(text, origin);
        tk.expect("HIERARCHY")?;
        let mut joints: Vec<BvhJoint> = Vec::new();
        let mut num_channels = 0;
        loop {
            let (t, line) = tk.next("'ROOT' or 'MOTION'")?;
            if t.eq_ignore_ascii_case("ROOT") {
                parse_joint(&mut tk, None, line, &mut joints, &mut num_channels, 0)?;
            } else if t.eq_ignore_ascii_case("MOTION") {
                break;
            } else {
                return Err(tk.err(line, format!("expected 'ROOT' or 'MOTION', found '{t}'")));
            }
        }
        if joints.is_empty() {
            return Err(tk.err(tk.line(), "no ROOT joint before MOTION"));
        }
        // "Frames: N" (also "Frames : N").
        let (t, line) = tk.next("'Frames:'")?;
        if !t.eq_ignore_ascii_case("Frames:") {
            if !t.eq_ignore_ascii_case("Frames") {
                return Err(tk.err(line, format!("expected 'Frames:', found '{t}'")));
            }
            tk.expect(":")?;
        }
        let (t, line) = tk.next("the frame count")?;
        let frames: usize = t
            .parse()
            .map_err(|_| tk.err(line, format!("expected the frame count, found '{t}'")))?;
        let l = tk.expect("Frame")?;
        let (t, line) = tk.next("'Time:'")?;
        if !t.eq_ignore_ascii_case("Time:") {
            if !t.eq_ignore_ascii_case("Time") {
                return Err(tk.err(line, format!("expected 'Frame Time:', found 'Frame {t}'")));
            }
            tk.expect(":")?;
        }
        let frame_time = tk.number("the frame time")?;
        if frame_time <= 0.0 {
            return Err(tk.err(l, format!("frame time {frame_time} must be positive")));
        }
        let needed = frames
            .checked_mul(num_channels)
            .ok_or_else(|| tk.err(line, "frame count too large"))?;
        let available = tk.toks.len() - tk.pos;
        if available < needed {
            let complete = available.checked_div(num_channels).unwrap_or(0);
            return Err(tk.err(
                tk.last_line,
                format!(
                    "file ends inside frame {} of {frames}: expected {needed} motion values ({num_channels} per frame), found {available}",
                    complete + 1
                ),
            ));
        }
        let mut values = Vec::with_capacity(needed);
        for k in 0..needed {
            let (t, line) = tk.toks[tk.pos];
            tk.pos += 1;
            match t.parse::<f64>() {
                Ok(v) if v.is_finite() => values.push(v),
                _ => {
                    let (frame, ch) = (k / num_channels.max(1), k % num_channels.max(1));
                    return Err(tk.err(
                        line,
                        format!(
                            "frame {frame}, channel {ch}: expected a finite number, found '{t}'"
                        ),
                    ));
                }
            }
        }
        if let Some(&(t, line)) = tk.toks.get(tk.pos) {
            return Err(tk.err(
                line,
                format!("unexpected '{t}' after the last of {frames} frames"),
            ));
        }
        Ok(Self {
            origin: origin.to_string(),
            joints,
            frame_time,
            num_channels,
            values,
        })
    }

    /// Number of frames.
    #[must_use]
    pub fn frames(&self) -> usize {
        self.values
            .len()
            .checked_div(self.num_channels)
            .unwrap_or(0)
    }

    /// Frames per second.
    #[must_use]
    pub fn rate_hz(&self) -> f64 {
        1.0 / self.frame_time
    }

    /// One frame's channel values; shape (num_channels).
    #[must_use]
    pub fn frame(&self, i: usize) -> &[f64] {
        &self.values[i * self.num_channels..(i + 1) * self.num_channels]
    }

    /// A joint by exact name.
    #[must_use]
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Children of joint `j`, in file order.
    pub fn children(&self, j: usize) -> impl Iterator<Item = usize> + '_ {
        self.joints
            .iter()
            .enumerate()
            .filter(move |(_, c)| c.parent == Some(j))
            .map(|(i, _)| i)
    }

    /// Joint `j`'s transform in its parent for channel values `values` (`None` = rest pose).
    #[must_use]
    pub fn local(&self, j: usize, values: Option<&[f64]>, mode: PositionMode) -> Isometry3<f64> {
        let joint = &self.joints[j];
        let mut t = joint.offset;
        let mut r = UnitQuaternion::identity();
        if let Some(values) = values {
            let mut replaced = [false; 3];
            for (k, c) in joint.channels.iter().enumerate() {
                let v = values[joint.first_channel + k];
                let axis = match c {
                    Channel::XPosition | Channel::XRotation => 0,
                    Channel::YPosition | Channel::YRotation => 1,
                    Channel::ZPosition | Channel::ZRotation => 2,
                };
                match c {
                    Channel::XPosition | Channel::YPosition | Channel::ZPosition => {
                        if mode == PositionMode::Replace && !replaced[axis] {
                            t[axis] = 0.0;
                            replaced[axis] = true;
                        }
                        t[axis] += v;
                    }
                    _ => {
                        let unit = [Vector3::x_axis(), Vector3::y_axis(), Vector3::z_axis()][axis];
                        r *= UnitQuaternion::from_axis_angle(&unit, v.to_radians());
                    }
                }
            }
        }
        Isometry3::from_parts(Translation3::from(t), r)
    }

    /// Global transforms (file units and axes) of every joint in frame `frame` (`None` = rest
    /// pose); `out` is resized to the joint count.
    pub fn global_pose(
        &self,
        frame: Option<usize>,
        mode: PositionMode,
        out: &mut Vec<Isometry3<f64>>,
    ) {
        out.resize(self.joints.len(), Isometry3::identity());
        let values = frame.map(|f| self.frame(f));
        for (j, joint) in self.joints.iter().enumerate() {
            let local = self.local(j, values, mode);
            out[j] = match joint.parent {
                Some(p) => out[p] * local,
                None => local,
            };
        }
    }
}

fn parse_joint(
    tk: &mut Tokens<'_>,
    parent: Option<usize>,
    keyword_line: usize,
    joints: &mut Vec<BvhJoint>,
    num_channels: &mut usize,
    depth: usize,
) -> Result<usize, MotionError> {
    if depth > MAX_DEPTH {
        return Err(tk.err(
            keyword_line,
            format!("hierarchy deeper than {MAX_DEPTH} joints"),
        ));
    }
    let name = tk.name(keyword_line)?;
    tk.expect("{")?;
    let index = joints.len();
    joints.push(BvhJoint {
        name: name.clone(),
        parent,
        offset: Vector3::zeros(),
        channels: Vec::new(),
        first_channel: *num_channels,
        end_site: None,
        line: keyword_line,
    });
    let mut has_offset = false;
    let mut has_channels = false;
    loop {
        let (t, line) = tk.next(&format!("'}}' closing joint '{name}'"))?;
        if t.eq_ignore_ascii_case("OFFSET") {
            if has_offset {
                return Err(tk.err(line, format!("joint '{name}' has two OFFSETs")));
            }
            let v = Vector3::new(
                tk.number("OFFSET x")?,
                tk.number("OFFSET y")?,
                tk.number("OFFSET z")?,
            );
            joints[index].offset = v;
            has_offset = true;
        } else if t.eq_ignore_ascii_case("CHANNELS") {
            if has_channels {
                return Err(tk.err(line, format!("joint '{name}' has two CHANNELS lines")));
            }
            let (n, nl) = tk.next("the channel count")?;
            let n: usize = n
                .parse()
                .map_err(|_| tk.err(nl, format!("expected a channel count, found '{n}'")))?;
            if n > 6 {
                return Err(tk.err(nl, format!("joint '{name}': {n} channels (at most 6)")));
            }
            let mut channels: Vec<Channel> = Vec::with_capacity(n);
            for _ in 0..n {
                let (c, cl) = tk.next("a channel name")?;
                let ch = Channel::parse(c)
                    .ok_or_else(|| tk.err(cl, format!("unknown channel '{c}'")))?;
                if channels.contains(&ch) {
                    return Err(tk.err(cl, format!("joint '{name}': channel '{c}' listed twice")));
                }
                channels.push(ch);
            }
            if index != joints.len() - 1 {
                // Children were parsed already: channel indices would not be in file order.
                return Err(tk.err(
                    line,
                    format!("joint '{name}': CHANNELS must come before its child joints"),
                ));
            }
            joints[index].first_channel = *num_channels;
            *num_channels += n;
            joints[index].channels = channels;
            has_channels = true;
        } else if t.eq_ignore_ascii_case("JOINT") {
            if !has_offset {
                return Err(tk.err(
                    line,
                    format!("joint '{name}' has no OFFSET before its children"),
                ));
            }
            parse_joint(tk, Some(index), line, joints, num_channels, depth + 1)?;
        } else if t.eq_ignore_ascii_case("End") {
            tk.expect("Site")?;
            tk.expect("{")?;
            tk.expect("OFFSET")?;
            let v = Vector3::new(
                tk.number("OFFSET x")?,
                tk.number("OFFSET y")?,
                tk.number("OFFSET z")?,
            );
            tk.expect("}")?;
            joints[index].end_site = Some(v);
        } else if t == "}" {
            if !has_offset {
                return Err(tk.err(line, format!("joint '{name}' has no OFFSET")));
            }
            return Ok(index);
        } else {
            return Err(tk.err(line, format!("unexpected '{t}' in joint '{name}'")));
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Mapping a skeleton onto the arm segments.
// ---------------------------------------------------------------------------------------------

/// A signed coordinate axis of the file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum UpAxis {
    /// +x.
    #[serde(rename = "+x")]
    PosX,
    /// −x.
    #[serde(rename = "-x")]
    NegX,
    /// +y (BVH's usual up).
    #[default]
    #[serde(rename = "+y")]
    PosY,
    /// −y.
    #[serde(rename = "-y")]
    NegY,
    /// +z.
    #[serde(rename = "+z")]
    PosZ,
    /// −z.
    #[serde(rename = "-z")]
    NegZ,
}

impl UpAxis {
    /// As a unit vector in file coordinates.
    #[must_use]
    pub fn vector(self) -> Vector3<f64> {
        match self {
            Self::PosX => Vector3::x(),
            Self::NegX => -Vector3::x(),
            Self::PosY => Vector3::y(),
            Self::NegY => -Vector3::y(),
            Self::PosZ => Vector3::z(),
            Self::NegZ => -Vector3::z(),
        }
    }
}

/// Name patterns (case-insensitive globs, `*` = any text; the first pattern that matches a
/// joint wins) locating one arm in a skeleton.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmNames {
    /// The wrist joint (rotates the hand); elbow and shoulder are its nearest ancestors with a
    /// bone of non-zero length unless named below (required, see [`BvhMapping::default`]).
    pub wrist: Vec<String>,
    /// The elbow joint (default: derived from the wrist).
    #[serde(default)]
    pub elbow: Vec<String>,
    /// The glenohumeral (upper-arm) joint (default: derived from the elbow).
    #[serde(default)]
    pub shoulder: Vec<String>,
    /// Thumb joints below the wrist (default: `["*thumb*"]`); other joints below the hand are
    /// read as the fingers.
    #[serde(default = "default_thumb")]
    pub thumb: Vec<String>,
}

fn default_thumb() -> Vec<String> {
    vec!["*thumb*".into()]
}

/// How a BVH skeleton maps onto the torso and arm segments.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BvhMapping {
    /// Length of one file unit, m (default: detected from the rest height along the torso's up:
    /// ≈1–2.5 units → m,
    /// 80–250 → cm, 800–2500 → mm, 15–40 → the CMU / cgspeed unit (1/0.45)·2.54 cm).
    #[serde(default)]
    pub unit_m: Option<f64>,
    /// The file's world up axis: the world's z (default: `"+y"`). The torso's own axes come
    /// from the skeleton (right → left shoulder = left, root → shoulder midpoint = up), so the
    /// rest pose need not be upright.
    #[serde(default)]
    pub up: UpAxis,
    /// Position channel semantics (default: `"replace"`).
    #[serde(default)]
    pub positions: PositionMode,
    /// The torso joint (default: none: the nearest common ancestor of the two shoulders).
    #[serde(default)]
    pub torso: Vec<String>,
    /// The left arm (default: CMU, LAFAN, Mixamo and SMPL-style names).
    #[serde(default = "default_left")]
    pub left: ArmNames,
    /// The right arm (default: likewise).
    #[serde(default = "default_right")]
    pub right: ArmNames,
}

fn default_left() -> ArmNames {
    ArmNames {
        wrist: [
            "LeftWrist",
            "*LeftHand",
            "LHand",
            "l_wrist",
            "left_wrist",
            "*L_Wrist",
            "lhand",
        ]
        .map(String::from)
        .to_vec(),
        elbow: Vec::new(),
        shoulder: Vec::new(),
        thumb: default_thumb(),
    }
}

fn default_right() -> ArmNames {
    ArmNames {
        wrist: [
            "RightWrist",
            "*RightHand",
            "RHand",
            "r_wrist",
            "right_wrist",
            "*R_Wrist",
            "rhand",
        ]
        .map(String::from)
        .to_vec(),
        elbow: Vec::new(),
        shoulder: Vec::new(),
        thumb: default_thumb(),
    }
}

impl Default for BvhMapping {
    fn default() -> Self {
        Self {
            unit_m: None,
            up: UpAxis::PosY,
            positions: PositionMode::Replace,
            torso: Vec::new(),
            left: default_left(),
            right: default_right(),
        }
    }
}

/// The CMU database / cgspeed BVH length unit, m: (1 / 0.45) · 2.54 cm (CMU mocap FAQ).
pub const CMU_UNIT_M: f64 = 0.0254 / 0.45;

/// Case-insensitive glob match with `*` wildcards.
#[must_use]
pub fn glob_match(pattern: &str, name: &str) -> bool {
    let p: Vec<char> = pattern.to_lowercase().chars().collect();
    let n: Vec<char> = name.to_lowercase().chars().collect();
    // Classic two-pointer wildcard match with backtracking to the last '*'.
    let (mut i, mut j, mut star, mut mark) = (0, 0, None, 0);
    while j < n.len() {
        if i < p.len() && p[i] != '*' && p[i] == n[j] {
            i += 1;
            j += 1;
        } else if i < p.len() && p[i] == '*' {
            star = Some(i);
            mark = j;
            i += 1;
        } else if let Some(s) = star {
            i = s + 1;
            mark += 1;
            j = mark;
        } else {
            return false;
        }
    }
    while i < p.len() && p[i] == '*' {
        i += 1;
    }
    i == p.len()
}

/// Resolved joints of one arm.
#[derive(Clone, Debug)]
struct ArmJoints {
    shoulder: usize,
    /// The joint whose rotation carries the elbow (the elbow's nearest ancestor not at the
    /// elbow: the shoulder, or a twist joint at the shoulder).
    upper_bone: usize,
    elbow: usize,
    wrist: usize,
    /// Joint whose rotation is the hand's.
    hand: usize,
    /// Hand bone end at rest (a finger joint position or end site), if any.
    hand_end: Option<BoneEnd>,
    /// The finger bone (start joint, end), if any.
    finger: Option<(usize, BoneEnd)>,
    /// The thumb bone, if any.
    thumb: Option<(usize, BoneEnd)>,
}

/// Where a bone ends: a child joint or a joint's end site.
#[derive(Clone, Copy, Debug)]
enum BoneEnd {
    Joint(usize),
    Site(usize),
}

impl Bvh {
    fn find(&self, patterns: &[String]) -> Option<usize> {
        patterns
            .iter()
            .find_map(|p| self.joints.iter().position(|j| glob_match(p, &j.name)))
    }

    fn ancestors(&self, j: usize) -> Vec<usize> {
        let mut v = vec![j];
        let mut k = j;
        while let Some(p) = self.joints[k].parent {
            v.push(p);
            k = p;
        }
        v
    }

    /// Nearest ancestor of `j` at a non-zero rest distance from it.
    fn proper_parent(&self, j: usize, rest: &[Isometry3<f64>]) -> Option<usize> {
        let mut k = self.joints[j].parent?;
        loop {
            if (rest[k].translation.vector - rest[j].translation.vector).norm() > 1e-9 {
                return Some(k);
            }
            k = self.joints[k].parent?;
        }
    }

    fn end_point(&self, end: BoneEnd, pose: &[Isometry3<f64>]) -> Vector3<f64> {
        match end {
            BoneEnd::Joint(c) => pose[c].translation.vector,
            BoneEnd::Site(j) => {
                (pose[j] * Point3::from(self.joints[j].end_site.unwrap_or_else(Vector3::zeros)))
                    .coords
            }
        }
    }

    /// The first bone of non-zero length starting at `j` (a child with an offset, or the end
    /// site), skipping children that match `skip`.
    fn first_bone(&self, j: usize, skip: &[String]) -> Option<BoneEnd> {
        for c in self.children(j) {
            if skip.iter().any(|p| glob_match(p, &self.joints[c].name)) {
                continue;
            }
            if self.joints[c].offset.norm() > 1e-9 {
                return Some(BoneEnd::Joint(c));
            }
        }
        self.joints[j]
            .end_site
            .filter(|s| s.norm() > 1e-9)
            .map(|_| BoneEnd::Site(j))
    }

    fn arm_joints(
        &self,
        names: &ArmNames,
        rest: &[Isometry3<f64>],
        side: Side,
    ) -> Result<ArmJoints, MotionError> {
        let missing = |what: &str, patterns: &[String]| MotionError::Skeleton {
            origin: self.origin.clone(),
            what: format!(
                "no {} {what} joint: none of {patterns:?} matches a joint name (set the mapping's patterns)",
                side.name()
            ),
        };
        let wrist = self
            .find(&names.wrist)
            .ok_or_else(|| missing("wrist", &names.wrist))?;
        let elbow = if names.elbow.is_empty() {
            self.proper_parent(wrist, rest)
                .ok_or_else(|| missing("elbow (parent of the wrist)", &names.wrist))?
        } else {
            self.find(&names.elbow)
                .ok_or_else(|| missing("elbow", &names.elbow))?
        };
        let shoulder = if names.shoulder.is_empty() {
            self.proper_parent(elbow, rest)
                .ok_or_else(|| missing("shoulder (parent of the elbow)", &names.wrist))?
        } else {
            self.find(&names.shoulder)
                .ok_or_else(|| missing("shoulder", &names.shoulder))?
        };
        // The hand's rotation: descend through zero-length, non-thumb children of the wrist.
        let mut hand = wrist;
        'descend: loop {
            for c in self.children(hand) {
                let thumb = names
                    .thumb
                    .iter()
                    .any(|p| glob_match(p, &self.joints[c].name));
                if !thumb && self.joints[c].offset.norm() <= 1e-9 {
                    hand = c;
                    continue 'descend;
                }
            }
            break;
        }
        let hand_end = self.first_bone(hand, &names.thumb);
        let finger = match hand_end {
            Some(BoneEnd::Joint(f)) => self.first_bone(f, &names.thumb).map(|e| (f, e)),
            _ => None,
        };
        let thumb = self
            .ancestors_below(wrist)
            .into_iter()
            .find(|&c| {
                names
                    .thumb
                    .iter()
                    .any(|p| glob_match(p, &self.joints[c].name))
            })
            .and_then(|t| self.first_bone(t, &[]).map(|e| (t, e)));
        let upper_bone = self.proper_parent(elbow, rest).unwrap_or(shoulder);
        Ok(ArmJoints {
            shoulder,
            upper_bone,
            elbow,
            wrist,
            hand,
            hand_end,
            finger,
            thumb,
        })
    }

    /// Every joint below `j` (depth-first, file order).
    fn ancestors_below(&self, j: usize) -> Vec<usize> {
        (0..self.joints.len())
            .filter(|&k| k != j && self.ancestors(k).contains(&j))
            .collect()
    }

    /// Maps the skeleton onto the torso and arm segments, frame by frame (see [`super`] for the
    /// frames and the rest-pose convention).
    ///
    /// # Errors
    /// [`MotionError::Skeleton`] when a segment is not found or the unit cannot be detected;
    /// [`MotionError::Frame`] from validation.
    pub fn to_human(&self, mapping: &BvhMapping) -> Result<HumanMotion, MotionError> {
        let skel_err = |what: String| MotionError::Skeleton {
            origin: self.origin.clone(),
            what,
        };
        let mut rest = Vec::new();
        self.global_pose(None, mapping.positions, &mut rest);
        let arms = [
            self.arm_joints(&mapping.left, &rest, Side::Left)?,
            self.arm_joints(&mapping.right, &rest, Side::Right)?,
        ];
        let torso = if mapping.torso.is_empty() {
            let a = self.ancestors(arms[0].shoulder);
            let b = self.ancestors(arms[1].shoulder);
            a.into_iter()
                .find(|j| b.contains(j))
                .ok_or_else(|| skel_err("the two shoulders have no common ancestor".into()))?
        } else {
            self.find(&mapping.torso).ok_or_else(|| {
                skel_err(format!(
                    "no torso joint: none of {:?} matches",
                    mapping.torso
                ))
            })?
        };
        // The torso at rest, from the skeleton itself (so a rest pose that is not upright, as in
        // LAFAN1, works): left = right → left shoulder, up = root → shoulder midpoint
        // (orthogonalised), forward = left × up.
        let world_up = mapping.up.vector();
        let (pl, pr) = (
            rest[arms[0].shoulder].translation.vector,
            rest[arms[1].shoulder].translation.vector,
        );
        if (pl - pr).norm() < 1e-9 {
            return Err(skel_err(
                "the two shoulders coincide in the rest pose".into(),
            ));
        }
        let left = (pl - pr).normalize();
        let root = rest[self.ancestors(torso).last().copied().unwrap_or(torso)]
            .translation
            .vector;
        let spine = (pl + pr) * 0.5 - root;
        let spine = spine - left * spine.dot(&left);
        let up = if spine.norm() > 1e-9 {
            spine.normalize()
        } else {
            let u = world_up - left * world_up.dot(&left);
            if u.norm() < 1e-9 {
                return Err(skel_err(
                    "the shoulders lie along the up axis; check `up`".into(),
                ));
            }
            u.normalize()
        };
        let forward = left.cross(&up);
        let file_from_torso_rest = rotation_from_axes(&forward, &left, &up);
        // The world (Z-up): z = the file's up axis; y = the rest left direction made horizontal
        // (or the most horizontal file axis if the rest pose lies on its side); x = y × z.
        let mut y_w = left - world_up * left.dot(&world_up);
        if y_w.norm() < 0.5 {
            y_w = [Vector3::x(), Vector3::y(), Vector3::z()]
                .into_iter()
                .min_by(|a, b| a.dot(&world_up).abs().total_cmp(&b.dot(&world_up).abs()))
                .unwrap_or_else(Vector3::x);
            y_w -= world_up * y_w.dot(&world_up);
        }
        let y_w = y_w.normalize();
        let world_from_file = rotation_from_axes(&y_w.cross(&world_up), &y_w, &world_up).inverse();
        // Units from the standing height (the extent along the torso's up at rest).
        let heights: Vec<f64> = rest
            .iter()
            .enumerate()
            .flat_map(|(j, t)| {
                let end = self.joints[j]
                    .end_site
                    .map(|s| (t * Point3::from(s)).coords.dot(&up));
                std::iter::once(t.translation.vector.dot(&up)).chain(end)
            })
            .collect();
        let height = heights.iter().copied().fold(f64::MIN, f64::max)
            - heights.iter().copied().fold(f64::MAX, f64::min);
        let unit = match mapping.unit_m {
            Some(u) if u.is_finite() && u > 0.0 => u,
            Some(u) => return Err(skel_err(format!("unit_m {u} must be positive"))),
            None if (0.8..=2.5).contains(&height) => 1.0,
            None if (80.0..=250.0).contains(&height) => 0.01,
            None if (800.0..=2500.0).contains(&height) => 0.001,
            None if (15.0..=40.0).contains(&height) => CMU_UNIT_M,
            None => {
                return Err(skel_err(format!(
                    "cannot tell the length unit from a rest height of {height} units; set unit_m"
                )));
            }
        };
        let torso_from_file_rest = file_from_torso_rest.inverse();
        // Rest frames of the segments, in file coordinates: the shortest arc from the reference
        // direction (−z of the torso) onto the bone.
        let segment_rest = |from: Vector3<f64>, to: Vector3<f64>| {
            let bone = torso_from_file_rest * (to - from);
            file_from_torso_rest * shortest_arc(&-Vector3::z(), &bone.normalize())
        };
        let mut rest_frames = Vec::new();
        for a in &arms {
            let p = |j: usize| rest[j].translation.vector;
            let upper = segment_rest(p(a.upper_bone), p(a.elbow));
            // Without a hand bone the hand is taken as aligned with the forearm at rest.
            let hand = match a.hand_end {
                Some(e) => segment_rest(p(a.hand), self.end_point(e, &rest)),
                None => segment_rest(p(a.elbow), p(a.wrist)),
            };
            let rest_gh =
                (torso_from_file_rest * (p(a.shoulder) - rest[torso].translation.vector)) * unit;
            let finger_rest = a.finger.map(|(f, e)| bone_angle(self, &rest, a, f, e));
            let thumb_rest = a.thumb.map(|(t, e)| bone_angle(self, &rest, a, t, e));
            rest_frames.push((upper, hand, rest_gh, finger_rest, thumb_rest));
        }
        let has_fingers = arms.iter().all(|a| a.finger.is_some());
        // The pelvis: the root segment, its rest frame the torso's rest frame (so an upright
        // rest pose has the trunk at the identity). None when the torso is the root.
        let root_joint = self.ancestors(torso).last().copied().unwrap_or(torso);
        let pelvis = (root_joint != torso).then_some(root_joint);
        // Skeleton points: every joint, then every end site (`<joint>_end`).
        let sites: Vec<usize> = (0..self.joints.len())
            .filter(|&j| self.joints[j].end_site.is_some())
            .collect();
        let mut names: Vec<String> = self.joints.iter().map(|j| j.name.clone()).collect();
        let mut parents: Vec<Option<usize>> = self.joints.iter().map(|j| j.parent).collect();
        for &j in &sites {
            names.push(format!("{}_end", self.joints[j].name));
            parents.push(Some(j));
        }
        let mut positions = Vec::with_capacity(self.frames() * names.len());
        let mut pose = Vec::new();
        let mut frames = Vec::with_capacity(self.frames());
        let mut samples: [Vec<ArmSample>; 2] = Default::default();
        for f in 0..self.frames() {
            self.global_pose(Some(f), mapping.positions, &mut pose);
            let to_world = |p: Vector3<f64>| Point3::from(world_from_file * p * unit);
            positions.extend(pose.iter().map(|t| to_world(t.translation.vector)));
            positions.extend(
                sites
                    .iter()
                    .map(|&j| to_world(self.end_point(BoneEnd::Site(j), &pose))),
            );
            let file_from_torso = pose[torso].rotation * file_from_torso_rest;
            let torso_from_file = file_from_torso.inverse();
            let world_from_torso = Isometry3::from_parts(
                Translation3::from(world_from_file * pose[torso].translation.vector * unit),
                world_from_file * file_from_torso,
            );
            let pelvis_from_torso = pelvis
                .map(|p| (pose[p].rotation * file_from_torso_rest).inverse() * file_from_torso);
            let mut arm_pose = [ArmPose::hanging(0.0); 2];
            for (k, a) in arms.iter().enumerate() {
                let (upper_rest, hand_rest, rest_gh, finger_rest, thumb_rest) = &rest_frames[k];
                // The segment frames come from the joint positions (`segments`); the bones'
                // rotations give the hand and the upper arm's twist where the arm is straight.
                let at = |j: usize| {
                    Point3::from(
                        torso_from_file
                            * (pose[j].translation.vector - pose[torso].translation.vector),
                    )
                };
                samples[k].push(ArmSample {
                    shoulder: at(a.shoulder),
                    elbow: at(a.elbow),
                    wrist: at(a.wrist),
                    upper_arm_bone: torso_from_file * pose[a.upper_bone].rotation * upper_rest,
                    hand: Some(torso_from_file * pose[a.hand].rotation * hand_rest),
                });
                let gh = torso_from_file
                    * (pose[a.shoulder].translation.vector - pose[torso].translation.vector)
                    * unit;
                let mut hand = HandPose::default();
                if let (Some((fj, fe)), Some(r)) = (a.finger, finger_rest) {
                    let c = ((bone_angle(self, &pose, a, fj, fe) - r)
                        / std::f64::consts::FRAC_PI_2)
                        .clamp(0.0, 1.0);
                    hand.flexion[1..].fill(c);
                }
                if let (Some((tj, te)), Some(r)) = (a.thumb, thumb_rest) {
                    let c = ((bone_angle(self, &pose, a, tj, te) - r).abs()
                        / std::f64::consts::FRAC_PI_2)
                        .clamp(0.0, 1.0);
                    hand.flexion[0] = c;
                    hand.thumb_opposition = c;
                }
                arm_pose[k] = ArmPose {
                    gh_offset: gh - rest_gh,
                    hand,
                    ..ArmPose::hanging(0.0)
                };
            }
            #[allow(clippy::cast_precision_loss)]
            let stamp = Time::from_secs_f64(f as f64 * self.frame_time);
            frames.push(HumanFrame {
                stamp,
                world_from_torso,
                pelvis_from_torso,
                left: arm_pose[0],
                right: arm_pose[1],
            });
        }
        for (k, side) in Side::BOTH.into_iter().enumerate() {
            for (frame, s) in frames.iter_mut().zip(arm_frames(&samples[k])) {
                let arm = frame.arm_mut(side);
                arm.torso_from_upper_arm = s.torso_from_upper_arm;
                arm.elbow_flexion = s.elbow_flexion;
                arm.forearm_from_hand = s.forearm_from_hand;
            }
        }
        let skeleton = Skeleton {
            names,
            parents,
            positions,
            arms: arms.clone().map(|a| SkeletonArm {
                shoulder: a.shoulder,
                elbow: a.elbow,
                wrist: a.wrist,
            }),
        };
        HumanMotion::new(self.origin.clone(), frames, true, has_fingers)?.with_skeleton(skeleton)
    }
}

/// Angle between the hand bone and a finger (or thumb) bone, rad.
fn bone_angle(b: &Bvh, pose: &[Isometry3<f64>], a: &ArmJoints, start: usize, end: BoneEnd) -> f64 {
    let hand_dir = match a.hand_end {
        Some(e) => b.end_point(e, pose) - pose[a.hand].translation.vector,
        None => pose[a.wrist].translation.vector - pose[a.elbow].translation.vector,
    };
    let finger_dir = b.end_point(end, pose) - pose[start].translation.vector;
    hand_dir.angle(&finger_dir)
}

#[cfg(test)]
mod tests;
