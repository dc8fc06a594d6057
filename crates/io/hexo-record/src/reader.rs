//! [`RecordingReader`]: a streaming reader (one chunk in memory at a time, whatever the file's
//! length) that survives damage. Chunks are CRC-checked before any of their messages is yielded,
//! so a file cut by a crash yields every message of every complete chunk, then one
//! [`RecordError::Damaged`] naming the file, the byte offset where the good data ends, the last
//! channel and the last time read, and then nothing.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

use hexo_core::Time;
use mcap::records::Record as McapRecord;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::codec;
use crate::error::{Damage, RecordError};
use crate::msg::{Calibration, DataSource, Record, RecordingInfo};

/// One message read back.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// MCAP log time (= the record's stamp for hexo-written files).
    pub log_time: Time,
    /// The decoded record.
    pub record: Record,
}

struct ChannelInfo {
    topic: String,
    /// hexo knows the topic and the reader was not told to skip it.
    decode: bool,
}

/// Reads a hexo MCAP recording front to back.
pub struct RecordingReader {
    path: PathBuf,
    file: BufReader<File>,
    reader: LinearReader,
    /// Bytes handed to the MCAP state machine so far.
    delivered: u64,
    /// Offset just past the last record fully processed (the end of the good data).
    good_offset: u64,
    channels: HashMap<u16, ChannelInfo>,
    info: Option<RecordingInfo>,
    calibration: Option<Calibration>,
    /// Channel id and log time of the last message decoded.
    last: Option<(u16, Time)>,
    pending: Option<Result<Entry, RecordError>>,
    done: bool,
    counts: BTreeMap<String, u64>,
    skipped: BTreeMap<String, u64>,
    skip: Vec<String>,
    file_len: u64,
}

impl RecordingReader {
    /// Opens `path` and reads up to the first message (so [`Self::info`] and
    /// [`Self::calibration`], written before any message, are available).
    ///
    /// # Errors
    /// [`RecordError::Io`] if the file cannot be opened; [`RecordError::Damaged`] if even the
    /// header is unreadable.
    pub fn open(path: &Path) -> Result<Self, RecordError> {
        let file = File::open(path).map_err(|source| RecordError::Io {
            path: path.to_owned(),
            source,
        })?;
        let file_len = file.metadata().map(|m| m.len()).unwrap_or(0);
        let options = LinearReaderOptions::default()
            .with_validate_chunk_crcs(true)
            .with_prevalidate_chunk_crcs(true)
            .with_record_length_limit(1 << 31);
        let mut this = Self {
            path: path.to_owned(),
            file: BufReader::with_capacity(1 << 20, file),
            reader: LinearReader::new_with_options(options),
            delivered: 0,
            good_offset: 0,
            channels: HashMap::new(),
            info: None,
            calibration: None,
            last: None,
            pending: None,
            done: false,
            counts: BTreeMap::new(),
            skipped: BTreeMap::new(),
            skip: Vec::new(),
            file_len,
        };
        match this.advance() {
            // Not even the header and the recording metadata are readable: not a recording.
            Some(Err(e)) if this.info.is_none() => return Err(e),
            Some(first) => this.pending = Some(first),
            None => {}
        }
        Ok(this)
    }

    /// The file.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// File size, bytes.
    #[must_use]
    pub fn file_len(&self) -> u64 {
        self.file_len
    }

    /// Bytes read so far (for progress bars).
    #[must_use]
    pub fn position(&self) -> u64 {
        self.delivered
    }

    /// The `hexo.recording` metadata, if the file has it.
    #[must_use]
    pub fn info(&self) -> Option<&RecordingInfo> {
        self.info.as_ref()
    }

    /// The calibration attachment, if the file has one (and it was read already).
    #[must_use]
    pub fn calibration(&self) -> Option<&Calibration> {
        self.calibration.as_ref()
    }

    /// Messages read so far per topic.
    #[must_use]
    pub fn counts(&self) -> &BTreeMap<String, u64> {
        &self.counts
    }

    /// Messages skipped per topic (topics hexo does not know, e.g. added by other tools, and
    /// those passed to [`Self::skip_topic`]).
    #[must_use]
    pub fn skipped(&self) -> &BTreeMap<String, u64> {
        &self.skipped
    }

    /// Stops decoding messages on `topic` (they are counted in [`Self::skipped`]): a reader
    /// that needs no LiDAR scans saves decoding ~20 k points per scan. Chunks are still read
    /// and CRC-checked, so damage is found and reported as before.
    pub fn skip_topic(&mut self, topic: &str) {
        if !self.skip.iter().any(|t| t == topic) {
            self.skip.push(topic.to_owned());
        }
        for ch in self.channels.values_mut() {
            if ch.topic == topic {
                ch.decode = false;
            }
        }
        if matches!(&self.pending, Some(Ok(e)) if e.record.topic() == topic) {
            self.pending = None;
            *self.skipped.entry(topic.to_owned()).or_default() += 1;
        }
    }

    fn damage(&mut self, reason: String) -> RecordError {
        self.done = true;
        let (channel, time) = match &self.last {
            Some((id, t)) => (
                Some(
                    self.channels
                        .get(id)
                        .map_or_else(|| format!("<channel {id}>"), |c| c.topic.clone()),
                ),
                Some(*t),
            ),
            None => (None, None),
        };
        RecordError::Damaged(Damage {
            path: self.path.clone(),
            offset: self.good_offset,
            channel,
            time,
            reason,
        })
    }

    fn handle(&mut self, record: McapRecord<'_>) -> Result<Option<Entry>, RecordError> {
        match record {
            McapRecord::Channel(c) => {
                let decode = codec::schema_for_topic(&c.topic).is_some()
                    && c.message_encoding == "protobuf"
                    && !self.skip.iter().any(|t| *t == c.topic);
                self.channels.insert(
                    c.id,
                    ChannelInfo {
                        topic: c.topic,
                        decode,
                    },
                );
            }
            McapRecord::Metadata(m) if m.name == RecordingInfo::METADATA_NAME => {
                self.info =
                    Some(
                        parse_info(&m.metadata).map_err(|reason| RecordError::BadMetadata {
                            path: self.path.clone(),
                            reason,
                        })?,
                    );
            }
            McapRecord::Attachment { header, data, .. }
                if header.name == Calibration::ATTACHMENT_NAME =>
            {
                self.calibration =
                    Some(
                        serde_json::from_slice(&data).map_err(|source| RecordError::Json {
                            path: self.path.clone(),
                            source,
                        })?,
                    );
            }
            McapRecord::Message { header, data } => {
                let log_time = Time(i64::try_from(header.log_time).unwrap_or(i64::MAX));
                let Some(ch) = self.channels.get(&header.channel_id) else {
                    return Err(RecordError::Decode {
                        path: self.path.clone(),
                        topic: format!("<channel {}>", header.channel_id),
                        time: log_time,
                        offset: self.good_offset,
                        reason: "message on a channel never declared".to_owned(),
                    });
                };
                if !ch.decode {
                    bump(&mut self.skipped, &ch.topic);
                    return Ok(None);
                }
                let record =
                    codec::decode(&ch.topic, &data, log_time).map_err(|e| RecordError::Decode {
                        path: self.path.clone(),
                        topic: ch.topic.clone(),
                        time: log_time,
                        offset: self.good_offset,
                        reason: e.to_string(),
                    })?;
                bump(&mut self.counts, &ch.topic);
                self.last = Some((header.channel_id, log_time));
                return Ok(Some(Entry { log_time, record }));
            }
            _ => {}
        }
        Ok(None)
    }

    fn advance(&mut self) -> Option<Result<Entry, RecordError>> {
        if let Some(e) = self.pending.take() {
            return Some(e);
        }
        if self.done {
            return None;
        }
        loop {
            let event = match self.reader.next_event() {
                None => {
                    self.done = true;
                    return None;
                }
                Some(Err(mcap::McapError::UnexpectedEof)) => {
                    let reason = if self.delivered == self.good_offset {
                        "file ends without the MCAP footer (recording was not finished)".to_owned()
                    } else {
                        format!(
                            "file ends inside a record ({} bytes after the last complete one)",
                            self.delivered - self.good_offset
                        )
                    };
                    return Some(Err(self.damage(reason)));
                }
                Some(Err(e)) => {
                    let reason = e.to_string();
                    return Some(Err(self.damage(reason)));
                }
                Some(Ok(ev)) => ev,
            };
            match event {
                LinearReadEvent::ReadRequest(n) => {
                    let buf = self.reader.insert(n);
                    let got = match read_some(&mut self.file, buf) {
                        Ok(k) => k,
                        Err(e) => {
                            self.done = true;
                            return Some(Err(RecordError::Io {
                                path: self.path.clone(),
                                source: e,
                            }));
                        }
                    };
                    self.reader.notify_read(got);
                    self.delivered += got as u64;
                }
                LinearReadEvent::Record { data, opcode } => {
                    if let Some(ch) = message_channel(opcode, data)
                        .and_then(|id| self.channels.get(&id))
                        .filter(|c| !c.decode)
                    {
                        bump(&mut self.skipped, &ch.topic);
                        self.good_offset = self.delivered;
                        continue;
                    }
                    // The reader asks for exactly what it needs, so everything delivered so far
                    // belongs to records it has accepted (whole chunks, CRC-checked).
                    let parsed = mcap::parse_record(opcode, data).map(McapRecord::into_owned);
                    self.good_offset = self.delivered;
                    let record = match parsed {
                        Ok(r) => r,
                        Err(e) => return Some(Err(self.damage(e.to_string()))),
                    };
                    match self.handle(record) {
                        Ok(Some(entry)) => return Some(Ok(entry)),
                        Ok(None) => {}
                        Err(e) => {
                            self.done = true;
                            return Some(Err(e));
                        }
                    }
                }
            }
        }
    }
}

/// Counts one message of `topic` (allocating the key only the first time).
fn bump(counts: &mut BTreeMap<String, u64>, topic: &str) {
    match counts.get_mut(topic) {
        Some(c) => *c += 1,
        None => {
            counts.insert(topic.to_owned(), 1);
        }
    }
}

/// The channel of an MCAP message record (its first two bytes, little-endian), read before
/// parsing, so a message on a skipped channel is counted without being copied.
fn message_channel(opcode: u8, data: &[u8]) -> Option<u16> {
    (opcode == mcap::records::op::MESSAGE && data.len() >= 2)
        .then(|| u16::from_le_bytes([data[0], data[1]]))
}

fn read_some(file: &mut BufReader<File>, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut filled = 0;
    while filled < buf.len() {
        match file.read(&mut buf[filled..]) {
            Ok(0) => break,
            Ok(k) => filled += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(filled)
}

fn parse_info(m: &BTreeMap<String, String>) -> Result<RecordingInfo, String> {
    let get = |k: &str| {
        m.get(k)
            .cloned()
            .ok_or_else(|| format!("metadata `{}` lacks `{k}`", RecordingInfo::METADATA_NAME))
    };
    let source = match get("source")?.as_str() {
        "exo" => DataSource::Exo,
        "teleop" => DataSource::Teleop,
        other => return Err(format!("unknown source `{other}` (expected exo or teleop)")),
    };
    Ok(RecordingInfo {
        source,
        simulated: get("simulated")? == "true",
        robot_type: get("robot_type")?,
        producer: get("producer")?,
        clock: get("clock")?,
        odometry: m.get("odometry").cloned(),
    })
}

impl Iterator for RecordingReader {
    type Item = Result<Entry, RecordError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.advance()
    }
}
