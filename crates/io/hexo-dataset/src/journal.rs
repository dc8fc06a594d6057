//! Atomic, resumable episode commits, shared by every format.
//!
//! ```text
//! DIR/.hexo-staging/SESSION/    episode files being written, in a folder of the writer's own
//!                               (moved aside and removed when a writer opens DIR: encoders of
//!                               a killed conversion may still be writing into it)
//! DIR/meta/hexo/dataset.json    format, layout and the resolved conversion settings
//! DIR/meta/hexo/episodes/NNNNNN.json   one per committed episode: its key, task, source,
//!                               length, statistics and files (the commit point)
//! ```
//! Committing episode *n*: its files are complete in the staging folder and `episodes/n.json`
//! is written under a temporary name → all of them are synced at once → the files are renamed
//! to their final places → `episodes/n.json` is renamed (the commit point) → the format's own
//! metadata (info.json, episodes, tasks, stats) is rewritten, each file through a temporary name
//! and a rename, from the journal alone. The journal and the episode files are synced before
//! their renames; the metadata files, derived from the journal, are synced once when the writer
//! finishes (after a power loss in between, the next open writes them again). A writer killed
//! at any point leaves either a committed episode or files of an uncommitted one, which the
//! next open deletes; metadata is always regenerated from the journal, so it never disagrees
//! with the committed episodes.
//! Episodes are identified by a key (recording file name, size and episode number), so a rerun
//! skips what is committed: no duplicates.

use std::collections::BTreeMap;
use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use hexo_record::DataSource;

use crate::error::{DatasetError, io};
use crate::layout::Layout;
use crate::stats::FeatureStats;

/// Dataset format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum Format {
    /// LeRobot v3.0 (default).
    #[serde(rename = "lerobot-v3")]
    LeRobotV3,
    /// LeRobot v2.1.
    #[serde(rename = "lerobot-v2.1")]
    LeRobotV21,
    /// DexVLA / act-plus-plus HDF5, one file per episode.
    #[serde(rename = "dexvla-hdf5")]
    DexVlaHdf5,
}

impl Format {
    /// CLI name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Format::LeRobotV3 => "lerobot-v3",
            Format::LeRobotV21 => "lerobot-v2.1",
            Format::DexVlaHdf5 => "dexvla-hdf5",
        }
    }
}

/// What `meta/hexo/dataset.json` holds.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DatasetManifest {
    /// Format.
    pub format: Format,
    /// Layout (fps, cameras).
    pub layout: Layout,
    /// Writer settings as resolved (video codec etc.), for the record.
    pub settings: serde_json::Value,
    /// hexo version that created the dataset.
    pub created_by: String,
}

/// One committed episode.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeRecord {
    /// Dataset-wide episode index.
    pub index: usize,
    /// Identity of the input episode (for resume and de-duplication).
    pub key: String,
    /// Task text.
    pub task: String,
    /// Index of the task in the dataset's task list.
    pub task_index: usize,
    /// exo or teleop.
    pub source: DataSource,
    /// Number of frames.
    pub length: usize,
    /// Global index of the first frame.
    pub from_index: usize,
    /// Recording file name it came from.
    pub recording: String,
    /// Episode number inside that recording.
    pub recording_episode: u32,
    /// The operator's success verdict.
    pub success: bool,
    /// Frames with upstream quality flags set.
    pub flagged_frames: usize,
    /// Per-feature statistics (LeRobot keys).
    pub stats: BTreeMap<String, FeatureStats>,
    /// Files of the episode, relative to the dataset root.
    pub files: Vec<String>,
}

/// The journal of a dataset folder.
pub struct Journal {
    root: PathBuf,
    manifest: DatasetManifest,
    episodes: Vec<EpisodeRecord>,
    /// This writer's own name under the staging folder (process id and start time), so an
    /// encoder left running by a killed conversion never writes where this one does.
    session: String,
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), DatasetError> {
    replace(path, bytes, true)
}

/// Writes `bytes` to a temporary file beside `path` (synced first when `sync`), then renames it
/// over `path`: readers see the old file or the new one, never a part.
fn replace(path: &Path, bytes: &[u8], sync: bool) -> Result<(), DatasetError> {
    let tmp = write_temporary(path, bytes, sync)?;
    fs::rename(&tmp, path).map_err(io(path))?;
    Ok(())
}

/// The temporary file beside `path` that is renamed over it (`.NAME.tmp`), its folder created.
///
/// # Errors
/// [`DatasetError::Io`] when the folder cannot be created.
pub(crate) fn temporary_path(path: &Path) -> Result<PathBuf, DatasetError> {
    let parent = path.parent().unwrap_or(Path::new("."));
    fs::create_dir_all(parent).map_err(io(parent))?;
    Ok(parent.join(format!(
        ".{}.tmp",
        path.file_name().and_then(|n| n.to_str()).unwrap_or("file")
    )))
}

/// Writes `bytes` to the temporary file beside `path` (synced when `sync`) and returns its path.
fn write_temporary(path: &Path, bytes: &[u8], sync: bool) -> Result<PathBuf, DatasetError> {
    let tmp = temporary_path(path)?;
    let mut f = fs::File::create(&tmp).map_err(io(&tmp))?;
    f.write_all(bytes).map_err(io(&tmp))?;
    if sync {
        f.sync_all().map_err(io(&tmp))?;
    }
    Ok(tmp)
}

/// Writes `bytes` to `path` through a temporary file, synced, and a rename: durable once it
/// returns.
///
/// # Errors
/// [`DatasetError::Io`].
pub fn write_file_atomic(path: &Path, bytes: &[u8]) -> Result<(), DatasetError> {
    write_atomic(path, bytes)
}

/// Writes a file derived from the journal (the format's metadata) through a temporary file and
/// a rename, without syncing it: a killed process leaves the old file or the new one, and after
/// a power loss the next writer to open the dataset writes it again from the journal (which is
/// synced). [`sync_files`] makes such files durable (the writer does it when it finishes).
/// Returns `path`.
///
/// # Errors
/// [`DatasetError::Io`].
pub fn write_file_derived(path: &Path, bytes: &[u8]) -> Result<PathBuf, DatasetError> {
    replace(path, bytes, false)?;
    Ok(path.to_owned())
}

/// Syncs files and the folders that hold them (so their renames are durable too). The syncs
/// run concurrently, so the file system can commit them together: a LeRobot dataset's 6
/// metadata files and 2 folders took ~1 ms here, against ~2.3 ms one after the other.
///
/// # Errors
/// [`DatasetError::Io`] (the first failure).
pub fn sync_files(paths: &[PathBuf]) -> Result<(), DatasetError> {
    let mut dirs: Vec<&Path> = Vec::new();
    for p in paths {
        if let Some(d) = p.parent()
            && !dirs.contains(&d)
        {
            dirs.push(d);
        }
    }
    let files: Vec<&Path> = paths.iter().map(PathBuf::as_path).collect();
    sync_concurrently(&files, &dirs)
}

/// Syncs `files` and `folders`, all at once: the first on this thread, each other one on a
/// thread of its own.
fn sync_concurrently(files: &[&Path], folders: &[&Path]) -> Result<(), DatasetError> {
    // Syncing a folder is how POSIX makes a rename durable; a file system that refuses to open
    // folders for it loses nothing the file syncs did not already promise.
    let sync = |(p, folder): (&Path, bool)| match fs::File::open(p) {
        Ok(f) => f.sync_all().map_err(io(p)),
        Err(_) if folder => Ok(()),
        Err(e) => Err(io(p)(e)),
    };
    let mut all = files
        .iter()
        .map(|&p| (p, false))
        .chain(folders.iter().map(|&d| (d, true)));
    let Some(first) = all.next() else {
        return Ok(());
    };
    std::thread::scope(|scope| {
        let handles: Vec<_> = all.map(|job| scope.spawn(move || sync(job))).collect();
        let mut result = sync(first);
        for h in handles {
            let r = h.join().unwrap_or_else(|_| {
                Err(DatasetError::Io {
                    path: PathBuf::from("<sync thread>"),
                    source: std::io::Error::other("a sync thread panicked"),
                })
            });
            if result.is_ok() {
                result = r;
            }
        }
        result
    })
}

impl Journal {
    /// Opens the journal of `root`, creating it for a new dataset. An existing dataset must have
    /// the same format and layout. Wipes the staging folder and deletes files of uncommitted
    /// episodes (found under `data/`, `videos/` and `episodes/` by their trailing index).
    ///
    /// # Errors
    /// [`DatasetError::Incompatible`] when `root` holds something else or another layout.
    pub fn open(root: &Path, manifest: DatasetManifest) -> Result<Self, DatasetError> {
        let mpath = root.join("meta/hexo/dataset.json");
        let manifest = if mpath.exists() {
            let text = fs::read(&mpath).map_err(io(&mpath))?;
            let old: DatasetManifest =
                serde_json::from_slice(&text).map_err(|source| DatasetError::Json {
                    path: mpath.clone(),
                    source,
                })?;
            if old.format != manifest.format {
                return Err(DatasetError::Incompatible {
                    path: root.to_owned(),
                    reason: format!(
                        "dataset is {}, not {}",
                        old.format.name(),
                        manifest.format.name()
                    ),
                });
            }
            if old.layout != manifest.layout {
                return Err(DatasetError::Incompatible {
                    path: root.to_owned(),
                    reason: format!(
                        "dataset layout {} differs from the new episodes' {}",
                        serde_json::to_string(&old.layout).unwrap_or_default(),
                        serde_json::to_string(&manifest.layout).unwrap_or_default()
                    ),
                });
            }
            old
        } else {
            if root.exists() && fs::read_dir(root).map_err(io(root))?.next().is_some() {
                return Err(DatasetError::Incompatible {
                    path: root.to_owned(),
                    reason: "folder is not empty and is not a hexo dataset".to_owned(),
                });
            }
            let bytes =
                serde_json::to_vec_pretty(&manifest).map_err(|source| DatasetError::Json {
                    path: mpath.clone(),
                    source,
                })?;
            write_atomic(&mpath, &bytes)?;
            manifest
        };
        let mut episodes = Vec::new();
        let edir = root.join("meta/hexo/episodes");
        if edir.exists() {
            let mut names: Vec<PathBuf> = fs::read_dir(&edir)
                .map_err(io(&edir))?
                .filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "json"))
                .collect();
            names.sort();
            for p in names {
                let text = fs::read(&p).map_err(io(&p))?;
                let rec: EpisodeRecord =
                    serde_json::from_slice(&text).map_err(|source| DatasetError::Json {
                        path: p.clone(),
                        source,
                    })?;
                episodes.push(rec);
            }
        }
        for (i, e) in episodes.iter().enumerate() {
            if e.index != i {
                return Err(DatasetError::Incompatible {
                    path: edir.clone(),
                    reason: format!("journal has episode {} where {i} was expected", e.index),
                });
            }
        }
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        let this = Self {
            root: root.to_owned(),
            manifest,
            episodes,
            session: format!("{}-{nanos}", std::process::id()),
        };
        let staging = this.staging_root();
        if staging.exists() {
            // The encoders of a killed conversion may still be writing there (each ends once it
            // sees its input closed), so removing the folder could fail: it is moved aside.
            let aside = root.join(format!("{OLD_STAGING_PREFIX}{}", this.session));
            fs::rename(&staging, &aside).map_err(io(&staging))?;
        }
        remove_old_staging(root);
        this.delete_uncommitted()?;
        Ok(this)
    }

    fn delete_uncommitted(&self) -> Result<(), DatasetError> {
        let committed: std::collections::HashSet<PathBuf> = self
            .episodes
            .iter()
            .flat_map(|e| e.files.iter().map(|f| self.root.join(f)))
            .collect();
        for sub in ["data", "videos", "exo", "teleop"] {
            let dir = self.root.join(sub);
            if dir.exists() {
                delete_files_not_in(&dir, &committed)?;
            }
        }
        Ok(())
    }

    /// Dataset root.
    #[must_use]
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The manifest.
    #[must_use]
    pub fn manifest(&self) -> &DatasetManifest {
        &self.manifest
    }

    /// Committed episodes in index order.
    #[must_use]
    pub fn episodes(&self) -> &[EpisodeRecord] {
        &self.episodes
    }

    /// Whether an episode with this key is committed.
    #[must_use]
    pub fn contains(&self, key: &str) -> bool {
        self.episodes.iter().any(|e| e.key == key)
    }

    /// Index the next episode gets.
    #[must_use]
    pub fn next_index(&self) -> usize {
        self.episodes.len()
    }

    /// Global frame index the next episode starts at.
    #[must_use]
    pub fn next_frame_index(&self) -> usize {
        self.episodes.last().map_or(0, |e| e.from_index + e.length)
    }

    /// Tasks in order of first appearance (task_index order).
    #[must_use]
    pub fn tasks(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for e in &self.episodes {
            if e.task_index == out.len() {
                out.push(e.task.clone());
            }
        }
        out
    }

    /// The task index a task gets (existing or next).
    #[must_use]
    pub fn task_index(&self, task: &str) -> usize {
        let tasks = self.tasks();
        tasks.iter().position(|t| t == task).unwrap_or(tasks.len())
    }

    /// `DIR/.hexo-staging`.
    #[must_use]
    pub fn staging_root(&self) -> PathBuf {
        self.root.join(".hexo-staging")
    }

    /// An empty staging folder for the next episode: this writer's own, reused (a commit moves
    /// its files out, and removing and creating a folder per episode cost 0.3 ms).
    ///
    /// # Errors
    /// [`DatasetError::Io`].
    pub fn staging_dir(&self) -> Result<PathBuf, DatasetError> {
        let d = self.staging_root().join(&self.session);
        match fs::read_dir(&d) {
            Ok(entries) => {
                for entry in entries {
                    let p = entry.map_err(io(&d))?.path();
                    if p.is_dir() {
                        fs::remove_dir_all(&p).map_err(io(&p))?;
                    } else {
                        fs::remove_file(&p).map_err(io(&p))?;
                    }
                }
            }
            Err(_) => fs::create_dir_all(&d).map_err(io(&d))?,
        }
        Ok(d)
    }

    /// Commits an episode: moves `(staged, final relative path)` files into place, then writes
    /// the episode record (the commit point). The staged files and the record are synced
    /// together, before any rename; the record's rename comes last.
    ///
    /// # Errors
    /// [`DatasetError::Io`].
    pub fn commit(
        &mut self,
        mut record: EpisodeRecord,
        moves: &[(PathBuf, String)],
    ) -> Result<(), DatasetError> {
        record.index = self.next_index();
        record.files = moves.iter().map(|(_, rel)| rel.clone()).collect();
        let path = self
            .root
            .join(format!("meta/hexo/episodes/{:06}.json", record.index));
        let bytes = serde_json::to_vec_pretty(&record).map_err(|source| DatasetError::Json {
            path: path.clone(),
            source,
        })?;
        let entry = write_temporary(&path, &bytes, false)?;
        let mut synced: Vec<&Path> = moves.iter().map(|(staged, _)| staged.as_path()).collect();
        synced.push(&entry);
        sync_concurrently(&synced, &[])?;
        for (staged, rel) in moves {
            let dest = self.root.join(rel);
            let parent = dest.parent().unwrap_or(&self.root).to_owned();
            fs::create_dir_all(&parent).map_err(io(&parent))?;
            fs::rename(staged, &dest).map_err(io(&dest))?;
        }
        fs::rename(&entry, &path).map_err(io(&path))?;
        self.episodes.push(record);
        Ok(())
    }
}

/// Name prefix of staging folders moved aside by [`Journal::open`].
const OLD_STAGING_PREFIX: &str = ".hexo-staging-old-";

/// Removes the staging folders that earlier opens moved aside, as far as it can: one that a
/// killed conversion's encoder still writes to is left for the next open.
pub(crate) fn remove_old_staging(root: &Path) {
    let Ok(entries) = fs::read_dir(root) else {
        return;
    };
    for entry in entries.flatten() {
        if entry
            .file_name()
            .to_str()
            .is_some_and(|n| n.starts_with(OLD_STAGING_PREFIX))
            && let Err(e) = fs::remove_dir_all(entry.path())
        {
            tracing::warn!("{} not removed yet: {e}", entry.path().display());
        }
    }
}

fn delete_files_not_in(
    dir: &Path,
    keep: &std::collections::HashSet<PathBuf>,
) -> Result<(), DatasetError> {
    for entry in fs::read_dir(dir).map_err(io(dir))? {
        let entry = entry.map_err(io(dir))?;
        let p = entry.path();
        if p.is_dir() {
            delete_files_not_in(&p, keep)?;
        } else if !keep.contains(&p) {
            tracing::warn!(
                "removing {} (left by an interrupted conversion)",
                p.display()
            );
            fs::remove_file(&p).map_err(io(&p))?;
        }
    }
    Ok(())
}
