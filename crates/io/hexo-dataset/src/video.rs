//! Camera streams → mp4 with LeRobot's conventions (`video_utils.encode_video_frames`): AV1 via
//! SVT-AV1 (`libsvtav1`) at preset 12, `yuv420p`, GOP 2, CRF 30, constant frame rate, presentation times
//! `frame_index / fps` from 0. The JPEG frames are piped to an `ffmpeg` process, which decodes and
//! encodes on its own threads, so the three cameras encode in parallel with the rest of the
//! conversion. `ffmpeg` is the one on PATH: `scripts/env.sh` puts the static FFmpeg 9 of
//! `scripts/setup.d/55-ffmpeg-static.sh` first (it starts ~10× faster than Debian's, and its SVT-AV1
//! 4.2 encodes with about half the CPU of Debian's 1.4.1); Debian's ffmpeg works too.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};

use crate::error::DatasetError;

/// Video codec.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Codec {
    /// AV1 (`libsvtav1`), LeRobot's default.
    #[default]
    Av1,
    /// H.264 (`libx264`), accepted by LeRobot v2.1 and v3.0 readers; faster to encode.
    H264,
}

impl Codec {
    /// The `video.codec` value of LeRobot's `info.json`.
    #[must_use]
    pub fn info_name(self) -> &'static str {
        match self {
            Codec::Av1 => "av1",
            Codec::H264 => "h264",
        }
    }
}

/// Encoder settings.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VideoOptions {
    /// Codec (default: `av1`).
    pub codec: Codec,
    /// Constant rate factor (default: 30, LeRobot's).
    pub crf: u32,
    /// Group of pictures (default: 2, LeRobot's, for fast random access).
    pub gop: u32,
    /// Encoder speed preset: SVT-AV1 0–13 (default: 12, LeRobot's `_get_codec_options`) / x264
    /// name for h264 (default: `veryfast`; LeRobot leaves x264 at `medium`, which made 4 % smaller
    /// files of the wearer's head camera at 1.5× the encoding time).
    pub preset: Option<String>,
    /// The ffmpeg executable (default: `ffmpeg` on PATH).
    pub ffmpeg: String,
    /// Threads per encoder process, 0 = ffmpeg's choice (default: 0).
    pub threads: u32,
}

impl Default for VideoOptions {
    fn default() -> Self {
        Self {
            codec: Codec::Av1,
            crf: 30,
            gop: 2,
            preset: None,
            ffmpeg: "ffmpeg".to_owned(),
            threads: 0,
        }
    }
}

/// One running encoder writing one mp4 file.
pub struct VideoEncoder {
    child: Child,
    stdin: Option<ChildStdin>,
    path: PathBuf,
    frames: u64,
}

impl VideoEncoder {
    /// Starts `ffmpeg` writing `path` (mp4) from JPEG frames at `fps`.
    ///
    /// # Errors
    /// [`DatasetError::Ffmpeg`] if ffmpeg cannot be started (not installed?).
    pub fn start(path: &Path, fps: u32, options: &VideoOptions) -> Result<Self, DatasetError> {
        let mut cmd = Command::new(&options.ffmpeg);
        cmd.args(["-hide_banner", "-loglevel", "error", "-nostdin", "-y"])
            .args([
                "-f",
                "image2pipe",
                "-c:v",
                "mjpeg",
                "-framerate",
                &fps.to_string(),
                "-i",
                "-",
            ]);
        match options.codec {
            Codec::Av1 => {
                let preset = options.preset.clone().unwrap_or_else(|| "12".to_owned());
                cmd.args([
                    "-c:v",
                    "libsvtav1",
                    "-preset",
                    &preset,
                    "-crf",
                    &options.crf.to_string(),
                ]);
                if options.threads > 0 {
                    cmd.args(["-svtav1-params", &format!("lp={}", options.threads)]);
                }
            }
            Codec::H264 => {
                let preset = options
                    .preset
                    .clone()
                    .unwrap_or_else(|| "veryfast".to_owned());
                cmd.args([
                    "-c:v",
                    "libx264",
                    "-preset",
                    &preset,
                    "-crf",
                    &options.crf.to_string(),
                ])
                .args(["-threads", &options.threads.to_string()]);
            }
        }
        cmd.args(["-g", &options.gop.to_string(), "-pix_fmt", "yuv420p"])
            .args(["-vf", "scale=in_range=pc:out_range=tv,format=yuv420p"])
            .args(["-r", &fps.to_string(), "-fps_mode", "cfr", "-f", "mp4"])
            .arg(path)
            // SVT-AV1 logs its configuration to stderr at start; errors only.
            .env("SVT_LOG", "1")
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        let mut child = cmd.spawn().map_err(|e| DatasetError::Ffmpeg {
            path: path.to_owned(),
            reason: format!(
                "cannot start `{}` ({e}); install it with scripts/setup.sh",
                options.ffmpeg
            ),
        })?;
        let stdin = child.stdin.take();
        Ok(Self {
            child,
            stdin,
            path: path.to_owned(),
            frames: 0,
        })
    }

    /// Appends one JPEG frame.
    ///
    /// # Errors
    /// [`DatasetError::Ffmpeg`] if ffmpeg died (its message is in the error).
    pub fn push_jpeg(&mut self, jpeg: &[u8]) -> Result<(), DatasetError> {
        let res = match self.stdin.as_mut() {
            Some(s) => s.write_all(jpeg),
            None => Ok(()),
        };
        if let Err(e) = res {
            let msg = self.collect_stderr();
            return Err(DatasetError::Ffmpeg {
                path: self.path.clone(),
                reason: format!("write failed ({e}): {msg}"),
            });
        }
        self.frames += 1;
        Ok(())
    }

    fn collect_stderr(&mut self) -> String {
        self.stdin = None;
        match self.child.wait_with_output_ref() {
            Some(s) => s,
            None => String::new(),
        }
    }

    /// Closes the input and waits for the file to be complete.
    ///
    /// # Errors
    /// [`DatasetError::Ffmpeg`] when ffmpeg exits with an error.
    pub fn finish(mut self) -> Result<u64, DatasetError> {
        self.stdin = None;
        let status = self.child.wait().map_err(|e| DatasetError::Ffmpeg {
            path: self.path.clone(),
            reason: e.to_string(),
        })?;
        if !status.success() {
            let msg = self.child.wait_with_output_ref().unwrap_or_default();
            return Err(DatasetError::Ffmpeg {
                path: self.path.clone(),
                reason: format!("{status}: {msg}"),
            });
        }
        Ok(self.frames)
    }
}

impl Drop for VideoEncoder {
    fn drop(&mut self) {
        // An aborted episode: stop the encoder (its output is in the staging area).
        if self.stdin.take().is_some() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

trait StderrOf {
    fn wait_with_output_ref(&mut self) -> Option<String>;
}

impl StderrOf for Child {
    fn wait_with_output_ref(&mut self) -> Option<String> {
        use std::io::Read as _;
        let mut s = String::new();
        self.stderr.take()?.read_to_string(&mut s).ok()?;
        let _ = self.wait();
        Some(s.trim().to_owned())
    }
}

/// Whether `ffmpeg` runs and has the encoder of `codec`.
#[must_use]
pub fn ffmpeg_has(options: &VideoOptions) -> bool {
    let name = match options.codec {
        Codec::Av1 => "libsvtav1",
        Codec::H264 => "libx264",
    };
    Command::new(&options.ffmpeg)
        .args(["-hide_banner", "-encoders"])
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).contains(name))
        .unwrap_or(false)
}
