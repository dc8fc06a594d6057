//! [`ReadAhead`]: a [`RecordingReader`] on a thread of its own, so reading, decompressing and
//! decoding the next records overlaps with whatever the consumer does with the last ones
//! (conversion retargets while the next chunk is decoded: on two cores that is most of the
//! reader's time saved).
//!
//! Records cross the thread in batches (a channel message per record would cost more than
//! decoding a small one), and at most [`QUEUED_BATCHES`] batches wait, each of bounded weight,
//! so memory stays bounded whatever the file's length.

use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

use crate::error::RecordError;
use crate::msg::Record;
use crate::reader::{Entry, RecordingReader};

/// Batches waiting in the channel at most.
pub const QUEUED_BATCHES: usize = 4;

/// Weight of a batch at which it is sent: 256 small records, or two LiDAR scans, or 16 images.
pub const BATCH_WEIGHT: usize = 256;

/// The weight at which the `n`-th batch (from 0) of a stream is sent: 16, 32, 64, … up to
/// [`BATCH_WEIGHT`]. The small first batches let the consumer start at once instead of after a
/// whole batch has been read (conversion's front stages waited ~1 ms for the first one of a 12 s
/// exoskeleton recording, whose records stream through in ~7 ms); later ones are big, so the
/// hand-offs stay few.
#[must_use]
pub fn batch_weight_limit(n: usize) -> usize {
    (16usize << n.min(16)).min(BATCH_WEIGHT)
}

/// A record's weight for batching across threads: 1 for small records, more for scans and
/// images, so a batch of [`BATCH_WEIGHT`] stays small in memory.
#[must_use]
pub fn record_weight(record: &Record) -> usize {
    match record {
        Record::Lidar(_) => 128,
        Record::Image(_) => 16,
        _ => 1,
    }
}

struct Batch {
    entries: Vec<Result<Entry, RecordError>>,
    /// The reader's file position after the batch's last entry.
    position: u64,
}

/// The entries of a [`RecordingReader`], read on a thread of their own, in the same order and
/// with the same errors (the last item, after which nothing follows).
pub struct ReadAhead {
    rx: Option<Receiver<Batch>>,
    current: std::vec::IntoIter<Result<Entry, RecordError>>,
    position: u64,
    thread: Option<JoinHandle<()>>,
}

impl ReadAhead {
    /// Starts reading `reader` (as it stands: its skipped topics stay skipped) on a new thread.
    ///
    /// # Errors
    /// [`RecordError::Io`] when the thread cannot be started.
    pub fn new(reader: RecordingReader) -> Result<Self, RecordError> {
        let (tx, rx) = sync_channel(QUEUED_BATCHES);
        let position = reader.position();
        let path = reader.path().to_owned();
        let thread = std::thread::Builder::new()
            .name("hexo-read-ahead".to_owned())
            .spawn(move || produce(reader, &tx))
            .map_err(|source| RecordError::Io { path, source })?;
        Ok(Self {
            rx: Some(rx),
            current: Vec::new().into_iter(),
            position,
            thread: Some(thread),
        })
    }

    /// File offset read up to by the entries handed out so far (for progress bars).
    #[must_use]
    pub fn position(&self) -> u64 {
        self.position
    }
}

fn produce(mut reader: RecordingReader, tx: &SyncSender<Batch>) {
    let mut entries = Vec::new();
    let mut w = 0;
    let mut sent = 0;
    while let Some(e) = reader.next() {
        w += e
            .as_ref()
            .map_or(BATCH_WEIGHT, |e| record_weight(&e.record));
        entries.push(e);
        if w >= batch_weight_limit(sent) {
            let batch = Batch {
                entries: std::mem::take(&mut entries),
                position: reader.position(),
            };
            if tx.send(batch).is_err() {
                return; // the consumer stopped
            }
            w = 0;
            sent += 1;
        }
    }
    let _ = tx.send(Batch {
        entries,
        position: reader.position(),
    });
}

impl Iterator for ReadAhead {
    type Item = Result<Entry, RecordError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(e) = self.current.next() {
                return Some(e);
            }
            let batch = self.rx.as_ref()?.recv().ok()?;
            self.position = batch.position;
            self.current = batch.entries.into_iter();
        }
    }
}

impl Drop for ReadAhead {
    fn drop(&mut self) {
        // Closing the channel ends the thread at its next send.
        self.rx = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
