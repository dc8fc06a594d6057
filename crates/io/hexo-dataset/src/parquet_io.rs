//! Arrow/Parquet helpers: the per-frame data table of both LeRobot versions, and small tables.

use std::fs::File;
use std::path::Path;
use std::sync::Arc;

use arrow::array::{ArrayRef, FixedSizeListArray, Float32Array, Int64Array, RecordBatch};
use arrow::datatypes::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::basic::Compression;
use parquet::file::properties::{EnabledStatistics, WriterProperties};

use crate::error::DatasetError;
use crate::layout::{ACTION_DIM, STATE_DIM};

fn pq_err(path: &Path) -> impl Fn(String) -> DatasetError + '_ {
    move |reason| DatasetError::Parquet {
        path: path.to_owned(),
        reason,
    }
}

/// Key of the per-frame quality flags column.
pub const FLAGS_KEY: &str = "quality.flags";

/// Arrow schema of the data table (LeRobot feature order: user features, then the defaults).
#[must_use]
pub fn data_schema() -> Arc<Schema> {
    let list = |n: usize| {
        DataType::FixedSizeList(
            Arc::new(Field::new("item", DataType::Float32, true)),
            i32::try_from(n).unwrap_or(0),
        )
    };
    Arc::new(Schema::new(vec![
        Field::new("observation.state", list(STATE_DIM), true),
        Field::new("action", list(ACTION_DIM), true),
        Field::new(FLAGS_KEY, DataType::Int64, true),
        Field::new("timestamp", DataType::Float32, true),
        Field::new("frame_index", DataType::Int64, true),
        Field::new("episode_index", DataType::Int64, true),
        Field::new("index", DataType::Int64, true),
        Field::new("task_index", DataType::Int64, true),
    ]))
}

/// One episode's rows.
pub struct EpisodeTable<'a> {
    /// Shape (n, 41).
    pub states: &'a [f32],
    /// Shape (n, 33).
    pub actions: &'a [f32],
    /// Shape (n).
    pub flags: &'a [i64],
    /// Dataset episode index.
    pub episode_index: usize,
    /// Global index of the first row.
    pub from_index: usize,
    /// Task index.
    pub task_index: usize,
    /// Frames per second.
    pub fps: u32,
}

fn i64_of(v: usize) -> i64 {
    i64::try_from(v).unwrap_or(i64::MAX)
}

/// Writes one episode as a Parquet file (snappy, like pyarrow's default).
///
/// # Errors
/// [`DatasetError::Parquet`] / [`DatasetError::Io`].
pub fn write_episode_table(path: &Path, t: &EpisodeTable<'_>) -> Result<(), DatasetError> {
    let err = pq_err(path);
    let n = t.flags.len();
    if t.states.len() != n * STATE_DIM || t.actions.len() != n * ACTION_DIM {
        return Err(DatasetError::SizeMismatch {
            what: "episode table",
            expected: n * STATE_DIM,
            got: t.states.len(),
        });
    }
    let schema = data_schema();
    let list = |values: &[f32], dim: usize| -> Result<ArrayRef, DatasetError> {
        let field = Arc::new(Field::new("item", DataType::Float32, true));
        let a = FixedSizeListArray::try_new(
            field,
            i32::try_from(dim).unwrap_or(0),
            Arc::new(Float32Array::from(values.to_vec())),
            None,
        )
        .map_err(|e| err(e.to_string()))?;
        Ok(Arc::new(a))
    };
    #[allow(clippy::cast_precision_loss)]
    let ts: Vec<f32> = (0..n)
        .map(|k| (k as f64 / f64::from(t.fps)) as f32)
        .collect();
    let columns: Vec<ArrayRef> = vec![
        list(t.states, STATE_DIM)?,
        list(t.actions, ACTION_DIM)?,
        Arc::new(Int64Array::from(t.flags.to_vec())),
        Arc::new(Float32Array::from(ts)),
        Arc::new(Int64Array::from((0..n).map(i64_of).collect::<Vec<_>>())),
        Arc::new(Int64Array::from(vec![i64_of(t.episode_index); n])),
        Arc::new(Int64Array::from(
            (t.from_index..t.from_index + n)
                .map(i64_of)
                .collect::<Vec<_>>(),
        )),
        Arc::new(Int64Array::from(vec![i64_of(t.task_index); n])),
    ];
    let batch = RecordBatch::try_new(schema.clone(), columns).map_err(|e| err(e.to_string()))?;
    write_batch(path, &batch)
}

/// Writes one record batch to a Parquet file (snappy, no dictionary: the columns are continuous
/// floats, which dictionary encoding only hashes to fall back to plain pages; constant integer
/// columns compress to almost nothing with snappy alone).
///
/// # Errors
/// [`DatasetError::Parquet`] / [`DatasetError::Io`].
pub fn write_batch(path: &Path, batch: &RecordBatch) -> Result<(), DatasetError> {
    let props = WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .set_dictionary_enabled(false)
        .build();
    write_with(path, batch, props)
}

/// Writes a small metadata table (a few rows, many columns: the episodes and tasks tables)
/// without compression or column statistics, which cost more than they save there.
///
/// # Errors
/// [`DatasetError::Parquet`] / [`DatasetError::Io`].
pub fn write_small_batch(path: &Path, batch: &RecordBatch) -> Result<(), DatasetError> {
    let props = WriterProperties::builder()
        .set_compression(Compression::UNCOMPRESSED)
        .set_dictionary_enabled(false)
        .set_statistics_enabled(EnabledStatistics::None)
        .build();
    write_with(path, batch, props)
}

fn write_with(
    path: &Path,
    batch: &RecordBatch,
    props: WriterProperties,
) -> Result<(), DatasetError> {
    let err = pq_err(path);
    let file = File::create(path).map_err(crate::error::io(path))?;
    let mut w =
        ArrowWriter::try_new(file, batch.schema(), Some(props)).map_err(|e| err(e.to_string()))?;
    w.write(batch).map_err(|e| err(e.to_string()))?;
    w.close().map_err(|e| err(e.to_string()))?;
    Ok(())
}

/// Reads every row of a Parquet file into record batches.
///
/// # Errors
/// [`DatasetError::Parquet`] / [`DatasetError::Io`].
pub fn read_batches(path: &Path) -> Result<Vec<RecordBatch>, DatasetError> {
    let err = pq_err(path);
    let file = File::open(path).map_err(crate::error::io(path))?;
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)
        .map_err(|e| err(e.to_string()))?
        .build()
        .map_err(|e| err(e.to_string()))?;
    reader.map(|b| b.map_err(|e| err(e.to_string()))).collect()
}
