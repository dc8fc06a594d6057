//! [`RecordingReader`]: a streaming reader (one chunk in memory at a time, whatever the file's
//! length) that survives damage. Chunks are CRC-checked before any of their messages is yielded,
//! so a file cut by a crash yields every message of every complete chunk, then one
//! [`RecordError::Damaged`] naming the file, the byte offset where the good data ends, the last
//! channel and the last time read, and then nothing.

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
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
    file: Ahead,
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
    /// File byte ranges passed over unread (whole chunks of skipped topics with their message
    /// indexes, found in the summary), sorted.
    skip_ranges: VecDeque<(u64, u64)>,
    /// Bytes of the file passed over so far.
    skipped_bytes: u64,
    file_len: u64,
    /// The file's summary section, once read (`Some(None)`: the file has none).
    summary: Option<Option<mcap::Summary>>,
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
            file: Ahead::new(file, 1 << 20),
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
            skip_ranges: VecDeque::new(),
            skipped_bytes: 0,
            file_len,
            summary: None,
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

    /// File offset read up to (for progress bars).
    #[must_use]
    pub fn position(&self) -> u64 {
        self.delivered + self.skipped_bytes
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

    /// Messages per topic in the whole file, from its summary's statistics: `None` for a file
    /// without a summary (one cut by a crash) or without statistics. Reads the summary the first
    /// time.
    pub fn summary_counts(&mut self) -> Option<BTreeMap<String, u64>> {
        let s = self.summary()?;
        let stats = s.stats.as_ref()?;
        let mut counts = BTreeMap::new();
        for (id, ch) in &s.channels {
            let n = stats.channel_message_counts.get(id).copied().unwrap_or(0);
            *counts.entry(ch.topic.clone()).or_default() += n;
        }
        Some(counts)
    }

    /// The summary section (read the first time it is asked for).
    fn summary(&mut self) -> Option<&mcap::Summary> {
        cached_summary(&mut self.summary, &self.path, self.file_len)
    }

    /// Stops decoding messages on `topic` (they are counted in [`Self::skipped`]): a reader
    /// that needs no LiDAR scans saves decoding ~20 k points per scan. When the file is complete
    /// (it has its summary), chunks that hold nothing but skipped topics are not even read (hexo
    /// writes each scan in a chunk of its own, so an exoskeleton recording's scans, ~95 % of its
    /// bytes, are passed over); their messages are not counted. Every chunk that is read is
    /// CRC-checked, so damage is found and reported as before.
    pub fn skip_topic(&mut self, topic: &str) {
        self.skip_topics(&[topic]);
    }

    /// [`Self::skip_topic`] for several topics at once (the summary is read once).
    pub fn skip_topics(&mut self, topics: &[&str]) {
        for &topic in topics {
            self.skip_one(topic);
        }
        self.plan_skips();
    }

    fn skip_one(&mut self, topic: &str) {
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

    /// Finds, in the summary, the chunks ahead that hold only skipped topics.
    fn plan_skips(&mut self) {
        if self.skip.is_empty() {
            return;
        }
        let (from, file_len) = (self.delivered + self.skipped_bytes, self.file_len);
        let Some(summary) = cached_summary(&mut self.summary, &self.path, file_len) else {
            return;
        };
        let skipped: Vec<u16> = summary
            .channels
            .iter()
            .filter(|(_, c)| self.skip.contains(&c.topic))
            .map(|(id, _)| *id)
            .collect();
        let mut ranges: Vec<(u64, u64)> = summary
            .chunk_indexes
            .iter()
            .filter(|ci| {
                ci.chunk_start_offset >= from
                    && !ci.message_index_offsets.is_empty()
                    && ci
                        .message_index_offsets
                        .keys()
                        .all(|id| skipped.contains(id))
            })
            .map(|ci| {
                let start = ci.chunk_start_offset;
                (start, start + ci.chunk_length + ci.message_index_length)
            })
            .filter(|&(_, end)| end <= file_len)
            .collect();
        ranges.sort_unstable();
        self.skip_ranges = ranges.into();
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

    /// Takes in a record that is not a message (channels, metadata, the calibration).
    fn handle(&mut self, record: McapRecord<'_>) -> Result<(), RecordError> {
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
            _ => {}
        }
        Ok(())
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
                    let at = self.delivered + self.skipped_bytes;
                    let reason = if at == self.good_offset {
                        "file ends without the MCAP footer (recording was not finished)".to_owned()
                    } else {
                        format!(
                            "file ends inside a record ({} bytes after the last complete one)",
                            at - self.good_offset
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
                    let got = match read_some(
                        &mut self.file,
                        &mut self.skip_ranges,
                        self.delivered + self.skipped_bytes,
                        &mut self.skipped_bytes,
                        buf,
                    ) {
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
                    // Messages (nearly every record) are decoded straight from the reader's
                    // buffer, without an owned copy; the other records go through `handle`.
                    if let Some((id, log_time, payload)) = message_parts(opcode, data) {
                        self.good_offset = self.delivered + self.skipped_bytes;
                        let Some(ch) = self.channels.get(&id) else {
                            self.done = true;
                            return Some(Err(RecordError::Decode {
                                path: self.path.clone(),
                                topic: format!("<channel {id}>"),
                                time: log_time,
                                offset: self.good_offset,
                                reason: "message on a channel never declared".to_owned(),
                            }));
                        };
                        if !ch.decode {
                            bump(&mut self.skipped, &ch.topic);
                            continue;
                        }
                        return Some(match codec::decode(&ch.topic, payload, log_time) {
                            Ok(record) => {
                                bump(&mut self.counts, &ch.topic);
                                self.last = Some((id, log_time));
                                Ok(Entry { log_time, record })
                            }
                            Err(e) => {
                                self.done = true;
                                Err(RecordError::Decode {
                                    path: self.path.clone(),
                                    topic: ch.topic.clone(),
                                    time: log_time,
                                    offset: self.good_offset,
                                    reason: e.to_string(),
                                })
                            }
                        });
                    }
                    // The reader asks for exactly what it needs, so everything delivered so far
                    // belongs to records it has accepted (whole chunks, CRC-checked).
                    let parsed = mcap::parse_record(opcode, data).map(McapRecord::into_owned);
                    self.good_offset = self.delivered + self.skipped_bytes;
                    let record = match parsed {
                        Ok(r) => r,
                        Err(e) => return Some(Err(self.damage(e.to_string()))),
                    };
                    if let Err(e) = self.handle(record) {
                        self.done = true;
                        return Some(Err(e));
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

/// Channel id, log time and payload of an MCAP message record, read in place (the record is
/// `channel_id u16, sequence u32, log_time u64, publish_time u64, data`, little-endian).
fn message_parts(opcode: u8, data: &[u8]) -> Option<(u16, Time, &[u8])> {
    if opcode != mcap::records::op::MESSAGE {
        return None;
    }
    let id = u16::from_le_bytes(data.get(0..2)?.try_into().ok()?);
    let raw = u64::from_le_bytes(data.get(6..14)?.try_into().ok()?);
    let payload = data.get(22..)?;
    Some((id, Time(i64::try_from(raw).unwrap_or(i64::MAX)), payload))
}

/// A read-ahead buffer over the file that never reads ahead into a range the reader is going
/// to pass over (a `BufReader` would fill its whole buffer, i.e. read the skipped scan chunks).
struct Ahead {
    file: File,
    buf: Vec<u8>,
    /// Unread bytes are `buf[at..len]`.
    at: usize,
    len: usize,
}

impl Ahead {
    fn new(file: File, capacity: usize) -> Self {
        Self {
            file,
            buf: vec![0; capacity],
            at: 0,
            len: 0,
        }
    }

    /// Reads up to `out.len()` bytes, reading ahead by at most `limit` bytes.
    fn read(&mut self, out: &mut [u8], limit: u64) -> std::io::Result<usize> {
        if self.at == self.len {
            let cap = usize::try_from(limit).map_or(self.buf.len(), |l| l.min(self.buf.len()));
            if out.len() >= cap {
                let n = cap.max(1).min(out.len());
                return self.file.read(&mut out[..n]);
            }
            self.len = self.file.read(&mut self.buf[..cap])?;
            self.at = 0;
        }
        let k = out.len().min(self.len - self.at);
        out[..k].copy_from_slice(&self.buf[self.at..self.at + k]);
        self.at += k;
        Ok(k)
    }

    /// Moves to file offset `to` (dropping what was read ahead).
    fn seek(&mut self, to: u64) -> std::io::Result<()> {
        self.at = 0;
        self.len = 0;
        self.file.seek(SeekFrom::Start(to)).map(|_| ())
    }
}

/// Fills `buf` from the file at offset `pos`, passing over the `skip` ranges (seeking past
/// each one it reaches and adding its length to `skipped`); fewer bytes only at the end of the
/// file.
fn read_some(
    file: &mut Ahead,
    skip: &mut VecDeque<(u64, u64)>,
    mut pos: u64,
    skipped: &mut u64,
    buf: &mut [u8],
) -> std::io::Result<usize> {
    let mut filled = 0;
    while filled < buf.len() {
        while let Some(&(start, end)) = skip.front() {
            if pos >= end {
                skip.pop_front();
            } else if pos >= start {
                file.seek(end)?;
                *skipped += end - pos;
                pos = end;
                skip.pop_front();
            } else {
                break;
            }
        }
        let limit = skip.front().map_or(u64::MAX, |&(start, _)| start - pos);
        match file.read(&mut buf[filled..], limit) {
            Ok(0) => break,
            Ok(k) => {
                filled += k;
                pos += k as u64;
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(filled)
}

/// `cache`, filled with [`read_summary`] the first time (a free function, so callers can
/// borrow the reader's other fields beside it).
fn cached_summary<'a>(
    cache: &'a mut Option<Option<mcap::Summary>>,
    path: &Path,
    file_len: u64,
) -> Option<&'a mcap::Summary> {
    cache
        .get_or_insert_with(|| read_summary(path, file_len))
        .as_ref()
}

/// The summary section of a complete MCAP file (`None` without one, e.g. a file cut by a crash).
fn read_summary(path: &Path, file_len: u64) -> Option<mcap::Summary> {
    use mcap::sans_io::summary_reader::{SummaryReadEvent, SummaryReader, SummaryReaderOptions};
    // Buffered: the summary reader asks for one record header or body at a time.
    let mut file = std::io::BufReader::with_capacity(1 << 16, File::open(path).ok()?);
    let mut reader =
        SummaryReader::new_with_options(SummaryReaderOptions::default().with_file_size(file_len));
    while let Some(event) = reader.next_event() {
        match event.ok()? {
            SummaryReadEvent::ReadRequest(n) => {
                let k = file.read(reader.insert(n)).ok()?;
                reader.notify_read(k);
            }
            SummaryReadEvent::SeekRequest(to) => {
                let at = file.seek(to).ok()?;
                reader.notify_seeked(at);
            }
        }
    }
    reader.finish()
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
