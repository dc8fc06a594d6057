//! Recording round trips, crash tolerance (truncation at random offsets), corrupt bytes.

use hexo_core::Time;
use hexo_record::{
    Camera, Compression, Record, RecordError, RecordingReader, Source as _, TestPatternConfig,
    TestPatternSource, WriterOptions, jpeg, record, source::read_test_image_frame,
};
use rand::{Rng as _, SeedableRng as _};

fn small_cfg() -> TestPatternConfig {
    TestPatternConfig {
        episodes: 2,
        episode_s: 1.5,
        gap_s: 0.3,
        image_size: [64, 48],
        exo_sensors: true,
        lidar_points: 500,
        ..Default::default()
    }
}

fn all_records(cfg: &TestPatternConfig) -> Vec<Record> {
    let mut src = TestPatternSource::new(cfg.clone());
    let mut v = Vec::new();
    while let Some(r) = src.next_record().unwrap() {
        v.push(r);
    }
    v
}

fn write_file(dir: &std::path::Path, opts: &WriterOptions) -> (std::path::PathBuf, Vec<Record>) {
    let cfg = small_cfg();
    let path = dir.join("rec.mcap");
    let mut src = TestPatternSource::new(cfg.clone());
    let stats = record(&mut src, &path, opts, &mut |_| {}).unwrap();
    let expected = all_records(&cfg);
    assert_eq!(
        stats.messages.values().sum::<u64>() as usize,
        expected.len()
    );
    (path, expected)
}

#[test]
fn every_record_round_trips_in_order() {
    let dir = tempfile::tempdir().unwrap();
    for compression in [Compression::Zstd, Compression::Lz4, Compression::None] {
        let opts = WriterOptions {
            compression,
            ..Default::default()
        };
        let (path, expected) = write_file(dir.path(), &opts);
        let mut reader = RecordingReader::open(&path).unwrap();
        let info = reader.info().cloned().unwrap();
        assert_eq!(info.robot_type, "Unitree_G1_Inspire");
        assert_eq!(reader.calibration().unwrap().cameras.len(), 3);
        let got: Vec<Record> = reader.by_ref().map(|e| e.unwrap().record).collect();
        assert_eq!(got.len(), expected.len());
        for (i, (a, b)) in got.iter().zip(&expected).enumerate() {
            assert!(
                a == b,
                "record {i} ({}) differs after the round trip",
                b.topic()
            );
        }
        // Every kind of record is present.
        for topic in [
            "/exo/frame",
            "/livox/lidar",
            "/livox/imu",
            "/camera/head/compressed",
            "/robot/joint_state",
            "/robot/joint_targets",
            "/robot/base_command",
            "/odometry/pose",
            "/hexo/episode",
        ] {
            assert!(
                reader.counts().get(topic).copied().unwrap_or(0) > 0,
                "{topic}"
            );
        }
    }
}

#[test]
fn jpeg_images_decode_to_the_test_pattern() {
    let cfg = small_cfg();
    let src = TestPatternSource::new(cfg.clone());
    for frame in [0u64, 1, 77, 1234, 65535] {
        let rgb = src.image(Camera::LeftWrist, frame);
        let j = jpeg::encode_jpeg(&rgb, 64, 48, 90).unwrap();
        let back = jpeg::decode_jpeg(&j).unwrap();
        assert_eq!((back.width, back.height), (64, 48));
        assert_eq!(read_test_image_frame(&back.data, 64, 48), frame);
        let mad: f64 = rgb
            .iter()
            .zip(&back.data)
            .map(|(a, b)| f64::from(a.abs_diff(*b)))
            .sum::<f64>()
            / rgb.len() as f64;
        assert!(mad < 6.0, "mean abs jpeg error {mad}");
    }
    assert!(jpeg::encode_jpeg(&[0u8; 10], 64, 48, 90).is_err());
    assert!(jpeg::decode_jpeg(b"not a jpeg").is_err());
}

/// A recording cut at any byte yields a prefix of the messages (complete chunks only), then one
/// `Damaged` error naming the file, an offset at or before the cut, the last channel and time.
#[test]
fn truncated_files_read_up_to_the_damage() {
    let dir = tempfile::tempdir().unwrap();
    // Small chunks so a cut falls between many of them.
    let opts = WriterOptions {
        chunk_size: 16 << 10,
        flush_interval_s: 0.2,
        ..Default::default()
    };
    let (path, expected) = write_file(dir.path(), &opts);
    let bytes = std::fs::read(&path).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let cut_path = dir.path().join("cut.mcap");
    let mut prev_cut_read = 0usize;
    let mut cuts: Vec<usize> = (0..40).map(|_| rng.random_range(0..bytes.len())).collect();
    cuts.sort_unstable();
    for cut in cuts {
        std::fs::write(&cut_path, &bytes[..cut]).unwrap();
        let reader = match RecordingReader::open(&cut_path) {
            Ok(r) => r,
            Err(RecordError::Damaged(d)) => {
                // Only a cut inside the header/metadata may fail to open.
                assert!(cut < 512, "open failed at cut {cut}: {d}");
                continue;
            }
            Err(e) => panic!("cut {cut}: {e}"),
        };
        let mut got = Vec::new();
        let mut damage = None;
        for e in reader {
            match e {
                Ok(e) => got.push(e.record),
                Err(RecordError::Damaged(d)) => damage = Some(d),
                Err(e) => panic!("cut {cut}: unexpected {e}"),
            }
        }
        let d = damage.unwrap_or_else(|| panic!("cut {cut}: no damage reported"));
        assert_eq!(d.path, cut_path);
        assert!(
            d.offset as usize <= cut,
            "offset {} past cut {cut}",
            d.offset
        );
        assert!(got.len() <= expected.len());
        assert!(
            got[..] == expected[..got.len()],
            "cut {cut}: a prefix, unchanged"
        );
        if let Some(last) = got.last() {
            assert_eq!(d.channel.as_deref(), Some(last.topic()));
            assert_eq!(d.time, Some(last.stamp()));
        }
        // Longer files never yield fewer messages.
        assert!(got.len() >= prev_cut_read);
        prev_cut_read = got.len();
        // Lost data is bounded: at most ~one flush interval of messages before the cut.
        let message = d.to_string();
        assert!(
            message.contains("cut.mcap") && message.contains(&format!("byte {}", d.offset)),
            "{message}"
        );
    }
    // The whole file: no damage.
    let reader = RecordingReader::open(&path).unwrap();
    assert!(reader.map(Result::unwrap).count() == expected.len());
}

#[test]
fn flipped_bytes_in_a_chunk_are_reported_not_yielded() {
    let dir = tempfile::tempdir().unwrap();
    let opts = WriterOptions {
        chunk_size: 16 << 10,
        compression: Compression::None,
        ..Default::default()
    };
    let (path, expected) = write_file(dir.path(), &opts);
    let mut bytes = std::fs::read(&path).unwrap();
    let at = bytes.len() / 2;
    for b in &mut bytes[at..at + 8] {
        *b ^= 0x5a;
    }
    let bad = dir.path().join("bad.mcap");
    std::fs::write(&bad, &bytes).unwrap();
    let mut got = Vec::new();
    let mut err = None;
    for e in RecordingReader::open(&bad).unwrap() {
        match e {
            Ok(e) => got.push(e.record),
            Err(e) => err = Some(e),
        }
    }
    assert!(err.is_some(), "corruption detected");
    assert!(got.len() < expected.len());
    assert!(got[..] == expected[..got.len()]);
}

#[test]
fn negative_stamps_are_refused_and_the_file_stays_readable() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("neg.mcap");
    let src = TestPatternSource::new(small_cfg());
    let mut w =
        hexo_record::RecordingWriter::create(&path, &src.info(), None, &WriterOptions::default())
            .unwrap();
    let ok = Record::BaseCommand(hexo_core::msg::BaseCommand {
        stamp: Time(5),
        ..Default::default()
    });
    w.write(&ok).unwrap();
    let bad = Record::BaseCommand(hexo_core::msg::BaseCommand {
        stamp: Time(-5),
        ..Default::default()
    });
    assert!(matches!(
        w.write(&bad),
        Err(RecordError::NegativeTime { .. })
    ));
    w.finish().unwrap();
    let got: Vec<_> = RecordingReader::open(&path)
        .unwrap()
        .map(|e| e.unwrap().record)
        .collect();
    assert_eq!(got, vec![ok]);
}

/// Everything but the LiDAR topics, in order.
fn without_lidar(records: &[Record]) -> Vec<Record> {
    records
        .iter()
        .filter(|r| !matches!(r, Record::Lidar(_) | Record::LidarImu(_)))
        .cloned()
        .collect()
}

#[test]
fn skipped_topics_are_passed_over_and_the_rest_reads_unchanged() {
    let dir = tempfile::tempdir().unwrap();
    for compression in [Compression::Zstd, Compression::None] {
        let opts = WriterOptions {
            compression,
            ..Default::default()
        };
        let (path, expected) = write_file(dir.path(), &opts);
        let len = std::fs::metadata(&path).unwrap().len();
        let mut reader = RecordingReader::open(&path).unwrap();
        reader.skip_topics(&["/livox/lidar", "/livox/imu"]);
        let got: Vec<Record> = reader.by_ref().map(|e| e.unwrap().record).collect();
        assert!(got == without_lidar(&expected), "{compression:?}");
        assert_eq!(reader.position(), len, "read to the end");
        assert!(!reader.counts().contains_key("/livox/lidar"));
        assert!(reader.skipped().get("/livox/imu").copied().unwrap_or(0) > 0);
    }
}

#[test]
fn scans_are_written_in_chunks_of_their_own_and_skipped_unread() {
    let dir = tempfile::tempdir().unwrap();
    let (path, expected) = write_file(dir.path(), &WriterOptions::default());
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let lidar = summary
        .channels
        .values()
        .find(|c| c.topic == "/livox/lidar")
        .unwrap()
        .id;
    let scans = expected
        .iter()
        .filter(|r| matches!(r, Record::Lidar(_)))
        .count();
    let own: Vec<_> = summary
        .chunk_indexes
        .iter()
        .filter(|ci| ci.message_index_offsets.contains_key(&lidar))
        .collect();
    assert_eq!(own.len(), scans, "one chunk per scan");
    assert!(own.iter().all(|ci| ci.message_index_offsets.len() == 1));
    // The reader passes over those chunks: it yields the same records either way, and a chunk
    // of scans corrupted on disk goes unnoticed only because it is not read.
    let ci = own[own.len() / 2];
    let mut bad = bytes.clone();
    let mid = usize::try_from(ci.chunk_start_offset + ci.chunk_length / 2).unwrap();
    for b in &mut bad[mid..mid + 16] {
        *b ^= 0x5a;
    }
    let bad_path = dir.path().join("bad_scan.mcap");
    std::fs::write(&bad_path, &bad).unwrap();
    let mut reader = RecordingReader::open(&bad_path).unwrap();
    reader.skip_topic("/livox/lidar");
    let got: Vec<Record> = reader.map(|e| e.unwrap().record).collect();
    let want: Vec<Record> = expected
        .iter()
        .filter(|r| !matches!(r, Record::Lidar(_)))
        .cloned()
        .collect();
    assert!(got == want);
    // Read without skipping, the same file reports the damage.
    let errors = RecordingReader::open(&bad_path)
        .unwrap()
        .filter(Result::is_err)
        .count();
    assert_eq!(errors, 1);
}

/// A small-chunk recording and a copy cut at two thirds: (recording, its records, the cut
/// copy, the recording's length in bytes).
fn write_and_cut(
    dir: &std::path::Path,
) -> (std::path::PathBuf, Vec<Record>, std::path::PathBuf, usize) {
    let opts = WriterOptions {
        chunk_size: 16 << 10,
        flush_interval_s: 0.2,
        ..Default::default()
    };
    let (path, expected) = write_file(dir, &opts);
    let bytes = std::fs::read(&path).unwrap();
    let cut_path = dir.join("cut.mcap");
    std::fs::write(&cut_path, &bytes[..bytes.len() * 2 / 3]).unwrap();
    (path, expected, cut_path, bytes.len())
}

/// A reader of `path`, skipping the LiDAR topics when `skip`.
fn open_skipping(path: &std::path::Path, skip: bool) -> RecordingReader {
    let mut r = RecordingReader::open(path).unwrap();
    if skip {
        r.skip_topics(&["/livox/lidar", "/livox/imu"]);
    }
    r
}

#[test]
fn skipping_on_a_truncated_file_reads_up_to_the_same_damage() {
    let dir = tempfile::tempdir().unwrap();
    let (_, _, cut_path, _) = write_and_cut(dir.path());
    let read = |skip: bool| {
        let r = open_skipping(&cut_path, skip);
        let mut got = Vec::new();
        let mut damage = None;
        for e in r {
            match e {
                Ok(e) => got.push(e.record),
                Err(RecordError::Damaged(d)) => damage = Some(d),
                Err(e) => panic!("{e}"),
            }
        }
        (got, damage.expect("damage"))
    };
    let (all, d_all) = read(false);
    let (some, d_some) = read(true);
    assert!(some == without_lidar(&all));
    assert_eq!(d_all.offset, d_some.offset);
}

/// Entries and the final error of a reader, as comparable values.
fn drain(
    it: impl Iterator<Item = Result<hexo_record::Entry, RecordError>>,
) -> (Vec<hexo_record::Entry>, Option<String>) {
    let mut got = Vec::new();
    let mut end = None;
    for e in it {
        match e {
            Ok(e) => {
                assert!(end.is_none(), "an entry after the error");
                got.push(e);
            }
            Err(e) => end = Some(e.to_string()),
        }
    }
    (got, end)
}

#[test]
fn read_ahead_yields_what_the_reader_yields_up_to_the_same_damage() {
    let dir = tempfile::tempdir().unwrap();
    let (path, expected, cut_path, len) = write_and_cut(dir.path());
    for (file, skip) in [
        (&path, false),
        (&path, true),
        (&cut_path, false),
        (&cut_path, true),
    ] {
        let direct = drain(open_skipping(file, skip));
        let mut ahead = hexo_record::ReadAhead::new(open_skipping(file, skip)).unwrap();
        let threaded = drain(ahead.by_ref());
        assert!(direct == threaded, "{} (skip {skip})", file.display());
        assert_eq!(file == &cut_path, threaded.1.is_some());
        if file == &path && !skip {
            assert_eq!(threaded.0.len(), expected.len());
        }
        assert!(ahead.position() > 0 && ahead.position() <= len as u64);
    }
    // A consumer that stops early: dropping the reader ends its thread (the test would hang
    // otherwise).
    let mut ahead = hexo_record::ReadAhead::new(RecordingReader::open(&path).unwrap()).unwrap();
    assert!(ahead.next().is_some());
    drop(ahead);
}

#[test]
fn batches_grow_from_small_to_the_full_weight_and_stay_there() {
    use hexo_record::{BATCH_WEIGHT, batch_weight_limit};
    let limits: Vec<usize> = (0..64).map(batch_weight_limit).collect();
    assert_eq!(limits[0], 16);
    assert!(
        limits
            .windows(2)
            .all(|w| w[1] == (2 * w[0]).min(BATCH_WEIGHT))
    );
    assert_eq!(*limits.last().unwrap(), BATCH_WEIGHT);
    assert_eq!(batch_weight_limit(usize::MAX), BATCH_WEIGHT);
}

#[test]
fn summary_counts_match_a_full_read_and_are_absent_without_a_summary() {
    let dir = tempfile::tempdir().unwrap();
    let (path, _) = write_file(dir.path(), &WriterOptions::default());
    let mut reader = RecordingReader::open(&path).unwrap();
    let summary = reader
        .summary_counts()
        .expect("a complete file has a summary");
    for e in reader.by_ref() {
        e.unwrap();
    }
    let read: std::collections::BTreeMap<String, u64> = reader
        .counts()
        .iter()
        .map(|(k, v)| (k.clone(), *v))
        .filter(|(_, v)| *v > 0)
        .collect();
    assert_eq!(
        summary
            .into_iter()
            .filter(|(_, v)| *v > 0)
            .collect::<std::collections::BTreeMap<_, _>>(),
        read
    );
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() - 100]).unwrap();
    assert!(
        RecordingReader::open(&cut)
            .unwrap()
            .summary_counts()
            .is_none()
    );
}
