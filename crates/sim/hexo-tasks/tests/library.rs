//! The descriptions: they load, cross-check, name bad input, and draw episodes reproducibly.

use hexo_tasks::desc::ObjectSet;
use hexo_tasks::robot::LowerBodyKind;
use hexo_tasks::{Library, TaskError, TaskSample};

#[test]
fn builtin_descriptions_are_the_files_on_disk_and_cross_check() {
    let lib = Library::builtin().expect("builtin");
    let disk = Library::load_dir(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets"))
        .expect("assets folder");
    assert_eq!(
        lib, &disk,
        "embedded assets differ from the folder: rebuild"
    );
    for name in ["place_toy", "walk_place_toy"] {
        let t = lib.task(name).expect("task");
        assert!(!t.instruction.is_empty());
        let s = lib.scene(&t.scene).expect("scene");
        // The toys spawn on the table and beside the tray, never inside it.
        let [dlo, dhi] = t.spawn.depth;
        assert!(s.front_edge() + dlo > s.table.center[0] - s.table.size[0] / 2.0);
        assert!(dhi < s.table.size[0]);
        assert!(
            t.spawn.lateral[0] > s.tray.half[1] + 0.03,
            "toys must start clear of the tray"
        );
        assert_eq!(lib.object_set(t, ObjectSet::Train).expect("train").len(), 3);
    }
    assert!(lib.task("walk_place_toy").expect("task").walk.is_some());
    assert!(lib.task("place_toy").expect("task").walk.is_none());
}

#[test]
fn bad_names_list_the_valid_ones() {
    let lib = Library::builtin().expect("builtin");
    let msg = lib.task("place_toys").expect_err("unknown").to_string();
    assert!(
        msg.contains("place_toys") && msg.contains("place_toy, walk_place_toy"),
        "{msg}"
    );
    let msg = lib.object("toy_cat").expect_err("unknown").to_string();
    assert!(
        msg.contains("toy_cube") && msg.contains("toy_duck"),
        "{msg}"
    );
    let msg = lib.scene("kitchen").expect_err("unknown").to_string();
    assert!(msg.contains("living_room"), "{msg}");
    let msg = ObjectSet::parse("test").expect_err("unknown").to_string();
    assert!(msg.contains("train, unseen"), "{msg}");
    let msg = LowerBodyKind::parse("legs")
        .expect_err("unknown")
        .to_string();
    assert!(msg.contains("kinematic, controller"), "{msg}");
    let task = lib.task("place_toy").expect("task");
    assert!(matches!(
        lib.object_set(task, ObjectSet::Unseen),
        Err(TaskError::EmptySet { .. })
    ));
}

#[test]
fn malformed_descriptions_name_the_file() {
    let good = Library::builtin().expect("builtin");
    let task = toml::to_string(good.task("place_toy").expect("task")).expect("toml");
    let files = |extra: (&str, String)| {
        let mut v: Vec<(String, String)> = good
            .objects
            .values()
            .map(|o| {
                (
                    format!("objects/{}.toml", o.name),
                    toml::to_string(o).expect("toml"),
                )
            })
            .collect();
        v.extend(good.scenes.values().map(|s| {
            (
                format!("scenes/{}.toml", s.name),
                toml::to_string(s).expect("toml"),
            )
        }));
        v.push((extra.0.to_owned(), extra.1));
        v.into_iter()
    };
    // Round trip through TOML gives the same library.
    let again =
        Library::from_texts(files(("tasks/place_toy.toml", task.clone()))).expect("round trip");
    assert_eq!(
        again.task("place_toy").expect("task"),
        good.task("place_toy").expect("task")
    );
    // A typo'd field.
    let bad = task.replace("time_limit_s", "time_limit");
    let msg = Library::from_texts(files(("tasks/place_toy.toml", bad)))
        .expect_err("bad")
        .to_string();
    assert!(msg.contains("tasks/place_toy.toml"), "{msg}");
    // An unknown object.
    let bad = task.replace("\"toy_duck\"", "\"toy_cat\"");
    let msg = Library::from_texts(files(("tasks/place_toy.toml", bad)))
        .expect_err("bad")
        .to_string();
    assert!(
        msg.contains("toy_cat") && msg.contains("tasks/place_toy.toml"),
        "{msg}"
    );
    // A name that is not the file's.
    let msg = Library::from_texts(files(("tasks/other.toml", task)))
        .expect_err("bad")
        .to_string();
    assert!(msg.contains("stem"), "{msg}");
}

#[test]
fn episodes_are_drawn_from_their_own_seed() {
    let lib = Library::builtin().expect("builtin");
    let task = lib.task("walk_place_toy").expect("task");
    let scene = lib.scene(&task.scene).expect("scene");
    let objs = lib.object_set(task, ObjectSet::Train).expect("train");
    let a: Vec<TaskSample> = (0..50)
        .map(|k| TaskSample::draw(task, scene, &objs, 9, k).0)
        .collect();
    let b: Vec<TaskSample> = (0..50)
        .rev()
        .map(|k| TaskSample::draw(task, scene, &objs, 9, k).0)
        .collect();
    assert!(a.iter().eq(b.iter().rev()), "order does not matter");
    assert_ne!(a[0], a[1]);
    assert_ne!(a[0], TaskSample::draw(task, scene, &objs, 10, 0).0);
    let mut seen = [0; 3];
    for s in &a {
        seen[s.object_index] += 1;
        let [lo, hi] = task.spawn.lateral;
        let lat = (s.object_xy[1] - scene.stand.xy[1]).abs();
        assert!(lat >= lo && lat <= hi);
        let w = s.walk.expect("walk");
        let d = (w.start[0] - s.stand[0]).hypot(w.start[1] - s.stand[1]);
        assert!((d - w.distance).abs() < 1e-9);
        // The heading at the table points from the start to the stand spot.
        let heading = (s.stand[1] - w.start[1]).atan2(s.stand[0] - w.start[0]);
        assert!((heading - s.stand_yaw).abs() < 1e-12);
    }
    assert!(seen.iter().all(|&n| n > 5), "every toy drawn: {seen:?}");
}
