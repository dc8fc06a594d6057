//! LeRobot v3.0 and v2.1 metadata, regenerated from the journal after every commit.
//!
//! v3.0 keeps LeRobot's file layout with one episode per data file and per video file
//! (`file_index` = episode mod 1000, `chunk_index` = episode / 1000, `from_timestamp` 0): this is
//! what makes each episode an atomic commit (a Parquet file or an mp4 cannot be appended to
//! atomically). LeRobot's reader addresses files through the episode table, so this is a valid
//! v3.0 dataset; `lerobot`'s own tools merge files if fewer, larger ones are wanted.

use std::path::PathBuf;
use std::sync::Arc;

use arrow::array::{
    ArrayRef, Float64Array, Float64Builder, Int64Array, ListBuilder, RecordBatch, StringArray,
    StringBuilder,
};
use arrow::datatypes::{DataType, Field, Schema};
use serde_json::{Value, json};

use crate::error::DatasetError;
use crate::journal::{EpisodeRecord, Format, Journal, write_file_derived};
use crate::layout::{ACTION_DIM, Layout, STATE_DIM, action_names, state_names};
use crate::parquet_io::{FLAGS_KEY, write_small_batch};
use crate::stats::{FeatureStats, QUANTILE_KEYS, StatShape};
use crate::video::VideoOptions;

/// Episodes per chunk (LeRobot's `DEFAULT_CHUNK_SIZE`).
pub const CHUNK_SIZE: usize = 1000;

/// `data_path` template of `info.json`.
#[must_use]
pub fn data_template(format: Format) -> &'static str {
    match format {
        Format::LeRobotV21 => "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet",
        _ => "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
    }
}

/// `video_path` template of `info.json`.
#[must_use]
pub fn video_template(format: Format) -> &'static str {
    match format {
        Format::LeRobotV21 => {
            "videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4"
        }
        _ => "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4",
    }
}

/// Relative path of an episode's data file.
#[must_use]
pub fn data_path(format: Format, episode: usize) -> String {
    let (c, f) = (episode / CHUNK_SIZE, episode % CHUNK_SIZE);
    match format {
        Format::LeRobotV21 => format!("data/chunk-{c:03}/episode_{episode:06}.parquet"),
        _ => format!("data/chunk-{c:03}/file-{f:03}.parquet"),
    }
}

/// Relative path of an episode's video of `key`.
#[must_use]
pub fn video_path(format: Format, key: &str, episode: usize) -> String {
    let (c, f) = (episode / CHUNK_SIZE, episode % CHUNK_SIZE);
    match format {
        Format::LeRobotV21 => format!("videos/chunk-{c:03}/{key}/episode_{episode:06}.mp4"),
        _ => format!("videos/{key}/chunk-{c:03}/file-{f:03}.mp4"),
    }
}

/// The `features` object of `info.json`.
#[must_use]
pub fn features_json(layout: &Layout, video: &VideoOptions) -> Value {
    let mut f = serde_json::Map::new();
    f.insert(
        "observation.state".into(),
        json!({"dtype": "float32", "shape": [STATE_DIM], "names": state_names()}),
    );
    f.insert(
        "action".into(),
        json!({"dtype": "float32", "shape": [ACTION_DIM], "names": action_names()}),
    );
    for cam in &layout.cameras {
        f.insert(
            cam.key(),
            json!({
                "dtype": "video",
                "shape": [cam.height, cam.width, 3],
                "names": ["height", "width", "channels"],
                "info": {
                    "video.height": cam.height,
                    "video.width": cam.width,
                    "video.codec": video.codec.info_name(),
                    "video.pix_fmt": "yuv420p",
                    "video.is_depth_map": false,
                    "video.fps": layout.fps,
                    "video.channels": 3,
                    "has_audio": false
                }
            }),
        );
    }
    f.insert(
        FLAGS_KEY.into(),
        json!({"dtype": "int64", "shape": [1], "names": null}),
    );
    f.insert(
        "timestamp".into(),
        json!({"dtype": "float32", "shape": [1], "names": null}),
    );
    for k in ["frame_index", "episode_index", "index", "task_index"] {
        f.insert(
            k.into(),
            json!({"dtype": "int64", "shape": [1], "names": null}),
        );
    }
    Value::Object(f)
}

/// `info.json`.
#[must_use]
pub fn info_json(
    format: Format,
    journal: &Journal,
    layout: &Layout,
    video: &VideoOptions,
) -> Value {
    let eps = journal.episodes();
    let n = eps.len();
    let frames: usize = eps.iter().map(|e| e.length).sum();
    let tasks = journal.tasks().len();
    let has_video = !layout.cameras.is_empty();
    match format {
        Format::LeRobotV21 => json!({
            "codebase_version": "v2.1",
            "robot_type": layout.robot_type,
            "total_episodes": n,
            "total_frames": frames,
            "total_tasks": tasks,
            "total_videos": n * layout.cameras.len(),
            "total_chunks": n.div_ceil(CHUNK_SIZE).max(1),
            "chunks_size": CHUNK_SIZE,
            "fps": layout.fps,
            "splits": {"train": format!("0:{n}")},
            "data_path": data_template(format),
            "video_path": if has_video { Value::from(video_template(format)) } else { Value::Null },
            "features": features_json(layout, video),
        }),
        _ => json!({
            "codebase_version": "v3.0",
            "robot_type": layout.robot_type,
            "total_episodes": n,
            "total_frames": frames,
            "total_tasks": tasks,
            "chunks_size": CHUNK_SIZE,
            "data_files_size_in_mb": 100,
            "video_files_size_in_mb": 200,
            "fps": layout.fps,
            "splits": {"train": format!("0:{n}")},
            "data_path": data_template(format),
            "video_path": if has_video { Value::from(video_template(format)) } else { Value::Null },
            "features": features_json(layout, video),
        }),
    }
}

/// Global statistics (`meta/stats.json`), aggregated over the episodes.
#[must_use]
pub fn global_stats(episodes: &[EpisodeRecord], with_quantiles: bool) -> Value {
    let mut out = serde_json::Map::new();
    let Some(first) = episodes.first() else {
        return Value::Object(out);
    };
    for key in first.stats.keys() {
        let all: Vec<&FeatureStats> = episodes.iter().filter_map(|e| e.stats.get(key)).collect();
        if let Some(agg) = FeatureStats::aggregate(&all) {
            out.insert(key.clone(), agg.to_json(with_quantiles));
        }
    }
    Value::Object(out)
}

fn json_bytes(path: &std::path::Path, v: &Value, pretty: bool) -> Result<Vec<u8>, DatasetError> {
    let r = if pretty {
        serde_json::to_vec_pretty(v)
    } else {
        serde_json::to_vec(v)
    };
    r.map_err(|source| DatasetError::Json {
        path: path.to_owned(),
        source,
    })
}

/// Writes every metadata file of the format (derived from the journal, not synced: see
/// [`write_file_derived`]) and returns their paths.
///
/// # Errors
/// I/O, JSON or Parquet errors.
pub fn write_meta(
    format: Format,
    journal: &Journal,
    layout: &Layout,
    video: &VideoOptions,
) -> Result<Vec<PathBuf>, DatasetError> {
    let root = journal.root();
    let eps = journal.episodes();
    let info_path = root.join("meta/info.json");
    let mut written = vec![write_file_derived(
        &info_path,
        &json_bytes(&info_path, &info_json(format, journal, layout, video), true)?,
    )?];
    match format {
        Format::LeRobotV21 => {
            let mut episodes = String::new();
            let mut ep_stats = String::new();
            for e in eps {
                episodes.push_str(
                    &serde_json::to_string(&json!({
                        "episode_index": e.index, "tasks": [e.task], "length": e.length,
                        "source": e.source.name(), "success": e.success,
                    }))
                    .unwrap_or_default(),
                );
                episodes.push('\n');
                let stats: serde_json::Map<String, Value> = e
                    .stats
                    .iter()
                    .map(|(k, s)| (k.clone(), s.to_json(false)))
                    .collect();
                ep_stats.push_str(
                    &serde_json::to_string(&json!({"episode_index": e.index, "stats": stats}))
                        .unwrap_or_default(),
                );
                ep_stats.push('\n');
            }
            let mut tasks = String::new();
            for (i, t) in journal.tasks().iter().enumerate() {
                tasks.push_str(
                    &serde_json::to_string(&json!({"task_index": i, "task": t}))
                        .unwrap_or_default(),
                );
                tasks.push('\n');
            }
            let sp = root.join("meta/stats.json");
            written.extend([
                write_file_derived(&root.join("meta/episodes.jsonl"), episodes.as_bytes())?,
                write_file_derived(&root.join("meta/episodes_stats.jsonl"), ep_stats.as_bytes())?,
                write_file_derived(&root.join("meta/tasks.jsonl"), tasks.as_bytes())?,
                write_file_derived(&sp, &json_bytes(&sp, &global_stats(eps, false), true)?)?,
            ]);
        }
        _ => {
            let sp = root.join("meta/stats.json");
            written.extend([
                write_file_derived(&sp, &json_bytes(&sp, &global_stats(eps, true), true)?)?,
                write_tasks_parquet(journal)?,
                write_episodes_parquet(journal, layout)?,
            ]);
        }
    }
    Ok(written)
}

/// Writes a Parquet file through a temporary name and a rename (not synced, like
/// [`write_file_derived`]); returns `path`.
fn write_staged_then_rename(
    path: &std::path::Path,
    batch: &RecordBatch,
) -> Result<PathBuf, DatasetError> {
    let tmp = crate::journal::temporary_path(path)?;
    write_small_batch(&tmp, batch)?;
    std::fs::rename(&tmp, path).map_err(crate::error::io(path))?;
    Ok(path.to_owned())
}

/// pandas metadata that makes `pd.read_parquet` restore the (unnamed) task index, as pyarrow
/// writes it for `pd.DataFrame({"task_index": …}, index=tasks).to_parquet(…)`.
fn pandas_tasks_metadata() -> String {
    json!({
        "index_columns": ["__index_level_0__"],
        "column_indexes": [{"name": null, "field_name": null, "pandas_type": "unicode", "numpy_type": "object",
                            "metadata": {"encoding": "UTF-8"}}],
        "columns": [
            {"name": "task_index", "field_name": "task_index", "pandas_type": "int64", "numpy_type": "int64", "metadata": null},
            {"name": null, "field_name": "__index_level_0__", "pandas_type": "unicode", "numpy_type": "object", "metadata": null}
        ],
        "creator": {"library": "pyarrow", "version": "21.0.0"},
        "pandas_version": "2.2.3"
    })
    .to_string()
}

fn write_tasks_parquet(journal: &Journal) -> Result<PathBuf, DatasetError> {
    let path = journal.root().join("meta/tasks.parquet");
    let tasks = journal.tasks();
    let mut meta = std::collections::HashMap::new();
    meta.insert("pandas".to_owned(), pandas_tasks_metadata());
    let schema = Arc::new(
        Schema::new(vec![
            Field::new("task_index", DataType::Int64, true),
            Field::new("__index_level_0__", DataType::Utf8, true),
        ])
        .with_metadata(meta),
    );
    let idx: Vec<i64> = (0..tasks.len())
        .map(|i| i64::try_from(i).unwrap_or(0))
        .collect();
    let batch = RecordBatch::try_new(
        schema,
        vec![
            Arc::new(Int64Array::from(idx)),
            Arc::new(StringArray::from(tasks)),
        ],
    )
    .map_err(|e| DatasetError::Parquet {
        path: path.clone(),
        reason: e.to_string(),
    })?;
    write_staged_then_rename(&path, &batch)
}

fn i64v(v: usize) -> i64 {
    i64::try_from(v).unwrap_or(i64::MAX)
}

/// The schema of `meta/episodes/chunk-000/file-000.parquet`.
#[must_use]
pub fn episodes_schema(layout: &Layout, stat_keys: &[(String, StatShape)]) -> Schema {
    let mut fields = vec![
        Field::new("episode_index", DataType::Int64, true),
        Field::new(
            "tasks",
            DataType::List(Arc::new(Field::new("item", DataType::Utf8, true))),
            true,
        ),
        Field::new("length", DataType::Int64, true),
        Field::new("data/chunk_index", DataType::Int64, true),
        Field::new("data/file_index", DataType::Int64, true),
        Field::new("dataset_from_index", DataType::Int64, true),
        Field::new("dataset_to_index", DataType::Int64, true),
    ];
    for cam in &layout.cameras {
        let k = cam.key();
        fields.push(Field::new(
            format!("videos/{k}/chunk_index"),
            DataType::Int64,
            true,
        ));
        fields.push(Field::new(
            format!("videos/{k}/file_index"),
            DataType::Int64,
            true,
        ));
        fields.push(Field::new(
            format!("videos/{k}/from_timestamp"),
            DataType::Float64,
            true,
        ));
        fields.push(Field::new(
            format!("videos/{k}/to_timestamp"),
            DataType::Float64,
            true,
        ));
    }
    fields.push(Field::new(
        "meta/episodes/chunk_index",
        DataType::Int64,
        true,
    ));
    fields.push(Field::new(
        "meta/episodes/file_index",
        DataType::Int64,
        true,
    ));
    for (key, shape) in stat_keys {
        for stat in ["min", "max", "mean", "std"]
            .iter()
            .chain(QUANTILE_KEYS.iter())
        {
            fields.push(Field::new(
                format!("stats/{key}/{stat}"),
                stat_type(*shape),
                true,
            ));
        }
        fields.push(Field::new(
            format!("stats/{key}/count"),
            DataType::List(Arc::new(Field::new("item", DataType::Int64, true))),
            true,
        ));
    }
    fields.push(Field::new("source", DataType::Utf8, true));
    fields.push(Field::new("success", DataType::Boolean, true));
    Schema::new(fields)
}

fn f64_list() -> DataType {
    DataType::List(Arc::new(Field::new("item", DataType::Float64, true)))
}

fn stat_type(shape: StatShape) -> DataType {
    match shape {
        StatShape::Vector => f64_list(),
        StatShape::Image => DataType::List(Arc::new(Field::new(
            "item",
            DataType::List(Arc::new(Field::new("item", f64_list(), true))),
            true,
        ))),
    }
}

fn stat_column(
    eps: &[EpisodeRecord],
    key: &str,
    shape: StatShape,
    pick: &dyn Fn(&FeatureStats) -> Vec<f64>,
) -> ArrayRef {
    match shape {
        StatShape::Vector => {
            let mut b = ListBuilder::new(Float64Builder::new());
            for e in eps {
                if let Some(s) = e.stats.get(key) {
                    b.values().append_slice(&pick(s));
                    b.append(true);
                } else {
                    b.append(false);
                }
            }
            Arc::new(b.finish())
        }
        StatShape::Image => {
            let mut b = ListBuilder::new(ListBuilder::new(ListBuilder::new(Float64Builder::new())));
            for e in eps {
                if let Some(s) = e.stats.get(key) {
                    for v in pick(s) {
                        b.values().values().values().append_value(v);
                        b.values().values().append(true);
                        b.values().append(true);
                    }
                    b.append(true);
                } else {
                    b.append(false);
                }
            }
            Arc::new(b.finish())
        }
    }
}

fn write_episodes_parquet(journal: &Journal, layout: &Layout) -> Result<PathBuf, DatasetError> {
    let path = journal
        .root()
        .join("meta/episodes/chunk-000/file-000.parquet");
    let eps = journal.episodes();
    let stat_keys: Vec<(String, StatShape)> = eps
        .first()
        .map(|e| e.stats.iter().map(|(k, s)| (k.clone(), s.shape)).collect())
        .unwrap_or_default();
    let schema = Arc::new(episodes_schema(layout, &stat_keys));
    let int = |f: &dyn Fn(&EpisodeRecord) -> usize| -> ArrayRef {
        Arc::new(Int64Array::from(
            eps.iter().map(|e| i64v(f(e))).collect::<Vec<_>>(),
        ))
    };
    let mut tasks = ListBuilder::new(StringBuilder::new());
    for e in eps {
        tasks.values().append_value(&e.task);
        tasks.append(true);
    }
    let mut cols: Vec<ArrayRef> = vec![
        int(&|e| e.index),
        Arc::new(tasks.finish()),
        int(&|e| e.length),
        int(&|e| e.index / CHUNK_SIZE),
        int(&|e| e.index % CHUNK_SIZE),
        int(&|e| e.from_index),
        int(&|e| e.from_index + e.length),
    ];
    let fps = f64::from(layout.fps);
    for _cam in &layout.cameras {
        cols.push(int(&|e| e.index / CHUNK_SIZE));
        cols.push(int(&|e| e.index % CHUNK_SIZE));
        cols.push(Arc::new(Float64Array::from(vec![0.0; eps.len()])));
        #[allow(clippy::cast_precision_loss)]
        cols.push(Arc::new(Float64Array::from(
            eps.iter()
                .map(|e| e.length as f64 / fps)
                .collect::<Vec<_>>(),
        )));
    }
    cols.push(int(&|_| 0));
    cols.push(int(&|_| 0));
    for (key, shape) in &stat_keys {
        cols.push(stat_column(eps, key, *shape, &|s| s.min.clone()));
        cols.push(stat_column(eps, key, *shape, &|s| s.max.clone()));
        cols.push(stat_column(eps, key, *shape, &|s| s.mean.clone()));
        cols.push(stat_column(eps, key, *shape, &|s| s.std.clone()));
        for k in 0..5 {
            cols.push(stat_column(eps, key, *shape, &|s| s.quantiles[k].clone()));
        }
        let mut b = ListBuilder::new(arrow::array::Int64Builder::new());
        for e in eps {
            b.values().append_value(
                e.stats
                    .get(key)
                    .map_or(0, |s| i64::try_from(s.count).unwrap_or(0)),
            );
            b.append(true);
        }
        cols.push(Arc::new(b.finish()));
    }
    cols.push(Arc::new(StringArray::from(
        eps.iter().map(|e| e.source.name()).collect::<Vec<_>>(),
    )));
    cols.push(Arc::new(arrow::array::BooleanArray::from(
        eps.iter().map(|e| e.success).collect::<Vec<_>>(),
    )));
    if eps.is_empty() {
        // LeRobot needs at least the file; an empty table with the schema.
        let batch = RecordBatch::new_empty(schema);
        return write_staged_then_rename(&path, &batch);
    }
    let batch = RecordBatch::try_new(schema, cols).map_err(|e| DatasetError::Parquet {
        path: path.clone(),
        reason: e.to_string(),
    })?;
    write_staged_then_rename(&path, &batch)
}
