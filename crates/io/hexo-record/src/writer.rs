//! [`RecordingWriter`]: records → MCAP, chunked and compressed, with the chunk closed and the file
//! flushed at least every [`WriterOptions::flush_interval`] of recording time, so a crash or power
//! loss costs at most that much data.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

use hexo_core::{Duration, Time};

use crate::codec;
use crate::error::RecordError;
use crate::msg::{Calibration, Record, RecordingInfo};

/// Chunk compression.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Compression {
    /// Zstandard (better ratio on joint and point data).
    #[default]
    Zstd,
    /// LZ4 (fastest).
    Lz4,
    /// No compression.
    None,
}

/// Writer settings.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WriterOptions {
    /// Target uncompressed chunk size, bytes (default: 4 MiB).
    pub chunk_size: u64,
    /// Chunk compression (default: `zstd`).
    pub compression: Compression,
    /// Longest span of recording time kept in an open chunk before it is closed and the file
    /// flushed, s (default: 1.0). Bounds what a crash can lose.
    pub flush_interval_s: f64,
}

impl Default for WriterOptions {
    fn default() -> Self {
        Self {
            chunk_size: 4 << 20,
            compression: Compression::Zstd,
            flush_interval_s: 1.0,
        }
    }
}

/// What was written.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct RecordingStats {
    /// Messages per topic.
    pub messages: BTreeMap<String, u64>,
    /// First and last message time.
    pub span: Option<(Time, Time)>,
    /// Bytes in the file.
    pub bytes: u64,
}

/// Writes a hexo recording to one MCAP file.
pub struct RecordingWriter<W: Write + Seek = BufWriter<File>> {
    mcap: mcap::Writer<W>,
    path: PathBuf,
    channels: HashMap<&'static str, u16>,
    sequence: u32,
    buf: Vec<u8>,
    flush_interval: Duration,
    last_flush: Option<Time>,
    stats: RecordingStats,
}

impl RecordingWriter<BufWriter<File>> {
    /// Creates `path` (overwriting it) and writes the header, the `hexo.recording` metadata and,
    /// if given, the calibration attachment.
    ///
    /// # Errors
    /// [`RecordError::Io`] / [`RecordError::Mcap`].
    pub fn create(
        path: &Path,
        info: &RecordingInfo,
        calibration: Option<&Calibration>,
        options: &WriterOptions,
    ) -> Result<Self, RecordError> {
        let file = File::create(path).map_err(|source| RecordError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::new(
            BufWriter::with_capacity(1 << 20, file),
            path,
            info,
            calibration,
            options,
        )
    }
}

impl<W: Write + Seek> RecordingWriter<W> {
    /// Writes into any seekable writer; `path` only names it in errors.
    ///
    /// # Errors
    /// [`RecordError::Mcap`].
    pub fn new(
        w: W,
        path: &Path,
        info: &RecordingInfo,
        calibration: Option<&Calibration>,
        options: &WriterOptions,
    ) -> Result<Self, RecordError> {
        let mcap_err = |source| RecordError::Mcap {
            path: path.to_owned(),
            source,
        };
        let compression = match options.compression {
            Compression::Zstd => Some(mcap::Compression::Zstd),
            Compression::Lz4 => Some(mcap::Compression::Lz4),
            Compression::None => None,
        };
        let mut mcap = mcap::WriteOptions::new()
            .profile("")
            .library(concat!("hexo-record ", env!("CARGO_PKG_VERSION")))
            .compression(compression)
            .chunk_size(Some(options.chunk_size))
            .create(w)
            .map_err(mcap_err)?;
        let info_json = serde_json::to_value(info).map_err(|e| RecordError::Json {
            path: path.to_owned(),
            source: e,
        })?;
        let mut meta = BTreeMap::new();
        if let serde_json::Value::Object(map) = info_json {
            for (k, v) in map {
                let v = match v {
                    serde_json::Value::String(s) => s,
                    other => other.to_string(),
                };
                meta.insert(k, v);
            }
        }
        meta.insert(
            "format_version".to_owned(),
            crate::FORMAT_VERSION.to_string(),
        );
        mcap.write_metadata(&mcap::records::Metadata {
            name: RecordingInfo::METADATA_NAME.to_owned(),
            metadata: meta,
        })
        .map_err(mcap_err)?;
        let mut this = Self {
            mcap,
            path: path.to_owned(),
            channels: HashMap::new(),
            sequence: 0,
            buf: Vec::with_capacity(1 << 16),
            flush_interval: Duration::from_secs_f64(options.flush_interval_s),
            last_flush: None,
            stats: RecordingStats::default(),
        };
        if let Some(cal) = calibration {
            this.write_calibration(cal, Time::ZERO)?;
        }
        this.mcap.flush().map_err(mcap_err)?;
        Ok(this)
    }

    fn mcap_err(&self, source: mcap::McapError) -> RecordError {
        RecordError::Mcap {
            path: self.path.clone(),
            source,
        }
    }

    /// Adds the calibration as the `calibration.json` attachment (JSON).
    ///
    /// # Errors
    /// [`RecordError::Mcap`].
    pub fn write_calibration(
        &mut self,
        calibration: &Calibration,
        at: Time,
    ) -> Result<(), RecordError> {
        let data = serde_json::to_vec_pretty(calibration).map_err(|e| RecordError::Json {
            path: self.path.clone(),
            source: e,
        })?;
        let t = u64::try_from(at.as_nanos()).unwrap_or(0);
        self.mcap
            .attach(&mcap::Attachment {
                log_time: t,
                create_time: t,
                name: Calibration::ATTACHMENT_NAME.to_owned(),
                media_type: "application/json".to_owned(),
                data: data.into(),
            })
            .map_err(|e| self.mcap_err(e))
    }

    fn channel(&mut self, topic: &'static str) -> Result<u16, RecordError> {
        if let Some(id) = self.channels.get(topic) {
            return Ok(*id);
        }
        let schema = codec::schema_for_topic(topic).ok_or(RecordError::UnknownTopic {
            topic: topic.to_owned(),
        })?;
        let sid = self
            .mcap
            .add_schema(&schema.name, schema.encoding, &schema.data)
            .map_err(|e| self.mcap_err(e))?;
        let mut meta = BTreeMap::new();
        if matches!(
            topic,
            crate::topics::ROBOT_STATE | crate::topics::JOINT_TARGETS
        ) {
            let names: Vec<&str> = hexo_robot::BODY_JOINTS
                .iter()
                .map(|j| j.name)
                .chain(hexo_robot::HAND_JOINTS.iter().map(|j| j.name))
                .collect();
            meta.insert("joint_names".to_owned(), names.join(","));
        }
        let id = self
            .mcap
            .add_channel(sid, topic, "protobuf", &meta)
            .map_err(|e| self.mcap_err(e))?;
        self.channels.insert(topic, id);
        Ok(id)
    }

    /// Appends one record. Records should come in time order per topic; the file's log time is
    /// the record's stamp.
    ///
    /// # Errors
    /// [`RecordError::NegativeTime`] for a stamp before the clock's zero (MCAP times are
    /// unsigned), [`RecordError::Mcap`] on I/O failure.
    pub fn write(&mut self, record: &Record) -> Result<(), RecordError> {
        let topic = record.topic();
        let stamp = record.stamp();
        let log_time = u64::try_from(stamp.as_nanos()).map_err(|_| RecordError::NegativeTime {
            topic: topic.to_owned(),
            stamp,
        })?;
        let channel_id = self.channel(topic)?;
        // Each LiDAR scan goes into a chunk of its own, so that a reader that needs no scans
        // (conversion with the online odometry's poses) passes over them unread.
        let own_chunk = matches!(record, Record::Lidar(_));
        if own_chunk {
            self.flush()?;
        }
        codec::encode(record, &mut self.buf);
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time,
            publish_time: log_time,
        };
        self.sequence = self.sequence.wrapping_add(1);
        if let Err(e) = self.mcap.write_to_known_channel(&header, &self.buf) {
            return Err(self.mcap_err(e));
        }
        if own_chunk {
            self.flush()?;
        }
        *self.stats.messages.entry(topic.to_owned()).or_default() += 1;
        self.stats.span = Some(match self.stats.span {
            None => (stamp, stamp),
            Some((a, b)) => (a.min(stamp), b.max(stamp)),
        });
        match self.last_flush {
            None => self.last_flush = Some(stamp),
            Some(t) if stamp - t >= self.flush_interval => {
                self.flush()?;
                self.last_flush = Some(stamp);
            }
            Some(_) => {}
        }
        Ok(())
    }

    /// Closes the open chunk and flushes the file: everything written so far survives a crash.
    ///
    /// # Errors
    /// [`RecordError::Mcap`].
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.mcap.flush().map_err(|e| self.mcap_err(e))
    }

    /// Writes the summary and footer and flushes.
    ///
    /// # Errors
    /// [`RecordError::Mcap`] / [`RecordError::Io`].
    pub fn finish(mut self) -> Result<RecordingStats, RecordError> {
        self.mcap.finish().map_err(|e| self.mcap_err(e))?;
        let mut inner = self.mcap.into_inner();
        inner.flush().map_err(|source| RecordError::Io {
            path: self.path.clone(),
            source,
        })?;
        self.stats.bytes = inner.stream_position().map_err(|source| RecordError::Io {
            path: self.path.clone(),
            source,
        })?;
        Ok(self.stats)
    }
}
