//! GR00T's `meta/modality.json` (Isaac-GR00T `LeRobot_compatible_data_schema.md`): named index
//! ranges into `observation.state` and `action`, camera keys, and the task annotation.
//! Key names follow GR00T's Unitree G1 full-body embodiment (`left_leg … right_hand`,
//! `navigate_command`, `base_height_command`, video `ego_view` for the head camera).

use serde_json::{Value, json};

use crate::error::DatasetError;
use crate::journal::write_file_derived;
use crate::layout::Layout;
use hexo_record::Camera;

/// The modality object.
#[must_use]
pub fn modality_json(layout: &Layout) -> Value {
    let r = |a: usize, b: usize| json!({"start": a, "end": b});
    let ra =
        |a: usize, b: usize, absolute: bool| json!({"start": a, "end": b, "absolute": absolute});
    let mut video = serde_json::Map::new();
    for cam in &layout.cameras {
        let name = match cam.camera {
            Camera::Head => "ego_view",
            Camera::LeftWrist => "left_wrist",
            Camera::RightWrist => "right_wrist",
        };
        video.insert(name.to_owned(), json!({"original_key": cam.key()}));
    }
    json!({
        "state": {
            "left_leg": r(0, 6), "right_leg": r(6, 12), "waist": r(12, 15),
            "left_arm": r(15, 22), "right_arm": r(22, 29),
            "left_hand": r(29, 35), "right_hand": r(35, 41)
        },
        "action": {
            "waist": ra(0, 3, true), "left_arm": ra(3, 10, true), "right_arm": ra(10, 17, true),
            "left_hand": ra(17, 23, true), "right_hand": ra(23, 29, true),
            "navigate_command": ra(29, 32, true), "base_height_command": ra(32, 33, true)
        },
        "video": video,
        "annotation": {"human.task_description": {"original_key": "task_index"}}
    })
}

/// Writes `meta/modality.json` (not synced: see [`write_file_derived`]); returns `path`.
///
/// # Errors
/// I/O or JSON errors.
pub fn write_modality(
    path: &std::path::Path,
    layout: &Layout,
) -> Result<std::path::PathBuf, DatasetError> {
    let bytes =
        serde_json::to_vec_pretty(&modality_json(layout)).map_err(|source| DatasetError::Json {
            path: path.to_owned(),
            source,
        })?;
    write_file_derived(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::{ACTION_DIM, STATE_DIM, action_joint_indices, action_names, state_names};

    #[test]
    fn ranges_tile_state_and_action_and_match_names() {
        let m = modality_json(&Layout {
            fps: 30,
            robot_type: "x".into(),
            cameras: vec![],
        });
        for (group, dim) in [("state", STATE_DIM), ("action", ACTION_DIM)] {
            let mut cover = vec![0; dim];
            for (_, v) in m[group].as_object().unwrap() {
                for i in v["start"].as_u64().unwrap()..v["end"].as_u64().unwrap() {
                    cover[i as usize] += 1;
                }
            }
            assert!(cover.iter().all(|&c| c == 1), "{group} ranges tile exactly");
        }
        let s = state_names();
        assert_eq!(&s[15], "kLeftShoulderPitch");
        assert_eq!(&s[29], "kLeftHandPinky");
        let a = action_names();
        assert_eq!(&a[0], "kWaistYaw");
        assert_eq!(&a[3], "kLeftShoulderPitch");
        assert_eq!(&a[17], "kLeftHandPinky");
        assert_eq!(&a[32], "base_height");
        // Action joint names are the state names at the action's indices.
        for (k, &i) in action_joint_indices().iter().enumerate() {
            assert_eq!(a[k], s[i]);
        }
    }
}
