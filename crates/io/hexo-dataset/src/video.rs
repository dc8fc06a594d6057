//! Camera streams → mp4 with LeRobot's conventions (`video_utils.encode_video_frames`): AV1 via
//! SVT-AV1 (`libsvtav1`) at preset 12, `yuv420p`, GOP 2, CRF 30, constant frame rate, presentation times
//! `frame_index / fps` from 0. Each camera's frames are piped to an `ffmpeg` process, which encodes
//! on its own threads, so the three cameras encode in parallel with the rest of the
//! conversion; the JPEGs are decoded on a feeder thread per camera and reach ffmpeg raw
//! ([`VideoEncoder`] says why). `ffmpeg` is the one on PATH: `scripts/env.sh` puts the static FFmpeg 9 of
//! `scripts/setup.d/55-ffmpeg-static.sh` first (it starts in 0.01 CPU-s against Debian's 0.13, and
//! its SVT-AV1 4.2 encodes with 1.5–1.9× less CPU than Debian's 1.4.1); Debian's ffmpeg works too.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, SyncSender};

use hexo_core::Time;

use crate::error::DatasetError;
use crate::stats::{ImageHistograms, sampled_for_stats};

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
    /// Threads per encoder process; 0 (the default): the cores shared among the encoders that run
    /// at once (one per camera), at least 1. Measured here (2 cores, 3 cameras at 320 × 240):
    /// ffmpeg's own choice (all cores for each encoder) took 20 % more CPU in SVT-AV1.
    pub threads: u32,
}

impl VideoOptions {
    /// Threads for each of `encoders` encoders running at once ([`Self::threads`]).
    #[must_use]
    pub fn threads_per_encoder(&self, encoders: usize) -> u32 {
        if self.threads > 0 {
            return self.threads;
        }
        let cores = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
        u32::try_from(cores / encoders.max(1))
            .unwrap_or(u32::MAX)
            .max(1)
    }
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

/// What an encoder hands back once its episode is complete.
pub struct Encoded {
    /// Frames encoded.
    pub frames: u64,
    /// The image statistics of the frames [`sampled_for_stats`] picks.
    pub image_stats: ImageHistograms,
}

/// One running encoder writing one mp4 file: a feeder thread decodes the camera's JPEGs
/// (`zune-jpeg`), adds the sampled ones to the image statistics, converts them to `yuv420p`
/// (BT.601, limited range; [`rgb_to_yuv420p`]) and pipes them raw to an `ffmpeg` process.
///
/// Why not pipe the JPEGs to ffmpeg, as before: its mjpeg decoder plus the range and
/// 4:4:4 → 4:2:0 conversion of `scale` cost ~0.9 ms a 320 × 240 frame here (0.6 + 0.3 ms, timed
/// alone), against ~0.45 ms for zune-jpeg (0.43 ms) and the conversion (0.02 ms); and the writer
/// decoded the sampled frames a second time for the statistics. Converting two simulated-wearer
/// recordings (3 cameras, H.264) took 19 % less time (median wall, 6 interleaved runs) and 12 %
/// less CPU. The feeder also keeps the converting thread from waiting on a full pipe.
pub struct VideoEncoder {
    child: Child,
    frames_in: Option<SyncSender<(Arc<Vec<u8>>, Time)>>,
    feeder: Option<std::thread::JoinHandle<Result<Encoded, DatasetError>>>,
    path: PathBuf,
}

/// JPEG frames queued per camera (bounded: memory stays flat).
const QUEUED_FRAMES: usize = 8;

impl VideoEncoder {
    /// Starts `ffmpeg` writing `path` (mp4) from `width` × `height` JPEG frames at `fps`, one of
    /// `encoders` running at once (they share the cores, [`VideoOptions::threads`]).
    ///
    /// # Errors
    /// [`DatasetError::Ffmpeg`] if ffmpeg cannot be started (not installed?).
    pub fn start(
        path: &Path,
        width: u32,
        height: u32,
        fps: u32,
        options: &VideoOptions,
        encoders: usize,
    ) -> Result<Self, DatasetError> {
        let threads = options.threads_per_encoder(encoders).to_string();
        let mut cmd = Command::new(&options.ffmpeg);
        cmd.args(["-hide_banner", "-loglevel", "error", "-nostdin", "-y"])
            .args(["-f", "rawvideo", "-pix_fmt", "yuv420p"])
            .args(["-s", &format!("{width}x{height}")])
            .args(["-framerate", &fps.to_string(), "-i", "-"]);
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
                cmd.args(["-svtav1-params", &format!("lp={threads}")]);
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
                .args(["-threads", &threads]);
            }
        }
        cmd.args(["-g", &options.gop.to_string(), "-pix_fmt", "yuv420p"])
            .args(["-color_range", "tv", "-colorspace", "bt470bg"])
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
        let Some(stdin) = child.stdin.take() else {
            let _ = child.kill();
            let _ = child.wait();
            return Err(DatasetError::Ffmpeg {
                path: path.to_owned(),
                reason: "no stdin pipe".to_owned(),
            });
        };
        let (tx, rx) = std::sync::mpsc::sync_channel::<(Arc<Vec<u8>>, Time)>(QUEUED_FRAMES);
        let out = path.to_owned();
        let feeder = match std::thread::Builder::new()
            .name("hexo-video-feed".to_owned())
            .spawn(move || feed(&rx, stdin, width, height, &out))
        {
            Ok(f) => f,
            Err(e) => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(DatasetError::Ffmpeg {
                    path: path.to_owned(),
                    reason: format!("cannot start the feeder thread ({e})"),
                });
            }
        };
        Ok(Self {
            child,
            frames_in: Some(tx),
            feeder: Some(feeder),
            path: path.to_owned(),
        })
    }

    /// Appends one JPEG frame of recording time `time` (queued; decoded and encoded on the
    /// encoder's threads).
    ///
    /// # Errors
    /// The feeder's error once it has stopped: [`DatasetError::Stage`] (`video`, with the time
    /// of the frame) for a JPEG that does not decode or an image of another size,
    /// [`DatasetError::Ffmpeg`] with ffmpeg's message when it died.
    pub fn push_jpeg(&mut self, jpeg: &Arc<Vec<u8>>, time: Time) -> Result<(), DatasetError> {
        let sent = self
            .frames_in
            .as_ref()
            .is_some_and(|tx| tx.send((Arc::clone(jpeg), time)).is_ok());
        if sent {
            return Ok(());
        }
        // The feeder stopped: its error says why.
        self.frames_in = None;
        match self.join_feeder() {
            Err(e) => Err(e),
            Ok(_) => Err(DatasetError::Ffmpeg {
                path: self.path.clone(),
                reason: "the encoder stopped taking frames".to_owned(),
            }),
        }
    }

    /// The feeder's result; a failed write gets ffmpeg's message.
    fn join_feeder(&mut self) -> Result<Encoded, DatasetError> {
        let res = match self.feeder.take().map(std::thread::JoinHandle::join) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err(DatasetError::Ffmpeg {
                path: self.path.clone(),
                reason: "the feeder thread panicked".to_owned(),
            }),
            None => Err(DatasetError::Ffmpeg {
                path: self.path.clone(),
                reason: "the encoder was stopped".to_owned(),
            }),
        };
        match res {
            Err(DatasetError::Ffmpeg { path, reason }) => {
                let msg = self.child.wait_with_output_ref().unwrap_or_default();
                Err(DatasetError::Ffmpeg {
                    path,
                    reason: format!("{reason}: {msg}"),
                })
            }
            r => r,
        }
    }

    /// Closes the input and waits for the file to be complete.
    ///
    /// # Errors
    /// The feeder's errors; [`DatasetError::Ffmpeg`] when ffmpeg exits with an error.
    pub fn finish(mut self) -> Result<Encoded, DatasetError> {
        self.frames_in = None;
        let encoded = self.join_feeder()?;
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
        Ok(encoded)
    }
}

impl Drop for VideoEncoder {
    fn drop(&mut self) {
        // An aborted episode: stop ffmpeg (its output is in the staging area), then the feeder,
        // whose writes now fail.
        if self.feeder.is_some() {
            let _ = self.child.kill();
            self.frames_in = None;
            if let Some(f) = self.feeder.take() {
                let _ = f.join();
            }
            let _ = self.child.wait();
        }
    }
}

/// The feeder thread: JPEGs in from `rx` until it closes, raw `yuv420p` frames out to ffmpeg.
fn feed(
    rx: &Receiver<(Arc<Vec<u8>>, Time)>,
    mut stdin: ChildStdin,
    width: u32,
    height: u32,
    path: &Path,
) -> Result<Encoded, DatasetError> {
    let mut image_stats = ImageHistograms::default();
    let mut frames = 0u64;
    let mut yuv = Vec::new();
    let camera = path
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let bad_frame = |time: Time, reason: String| DatasetError::Stage {
        stage: "video",
        time,
        reason: format!("{camera}: {reason}"),
    };
    while let Ok((jpeg, time)) = rx.recv() {
        let rgb =
            hexo_record::jpeg::decode_jpeg(&jpeg).map_err(|e| bad_frame(time, e.to_string()))?;
        if (rgb.width, rgb.height) != (width, height) {
            return Err(bad_frame(
                time,
                format!(
                    "a {} × {} image in a {width} × {height} stream",
                    rgb.width, rgb.height
                ),
            ));
        }
        #[allow(clippy::cast_possible_truncation)]
        if sampled_for_stats(frames as usize) {
            image_stats.add(&rgb.data, width, height);
        }
        rgb_to_yuv420p(&rgb.data, width, height, &mut yuv)
            .map_err(|e| bad_frame(time, e.to_string()))?;
        stdin.write_all(&yuv).map_err(|e| DatasetError::Ffmpeg {
            path: path.to_owned(),
            reason: format!("write failed ({e})"),
        })?;
        frames += 1;
    }
    // Dropping stdin ends ffmpeg's input.
    drop(stdin);
    Ok(Encoded {
        frames,
        image_stats,
    })
}

/// RGB8 (`rgb` of shape (height, width, 3)) → planar `yuv420p`, BT.601 limited range (Y 16–235,
/// Cb/Cr 16–240), as ffmpeg's `scale` makes it from a JPEG: the chroma of each 2 × 2 block from
/// its mean colour. `out` is resized to `w·h + 2·⌈w/2⌉·⌈h/2⌉`.
///
/// `yuvutils-rs` does the work (AVX2/SSE): 20 µs a 320 × 240 frame here, where a plain Rust loop
/// took 170 µs, a third of the feeder's time.
///
/// # Errors
/// The converter's, e.g. when `rgb` is shorter than `w·h·3` bytes.
pub fn rgb_to_yuv420p(
    rgb: &[u8],
    w: u32,
    h: u32,
    out: &mut Vec<u8>,
) -> Result<(), yuvutils_rs::YuvError> {
    use yuvutils_rs::{
        BufferStoreMut, YuvConversionMode, YuvPlanarImageMut, YuvRange, YuvStandardMatrix,
    };
    let (wu, hu) = (w as usize, h as usize);
    let (cw, ch) = (w.div_ceil(2), h.div_ceil(2));
    let chroma = cw as usize * ch as usize;
    out.clear();
    out.resize(wu * hu + 2 * chroma, 0);
    if w == 0 || h == 0 {
        return Ok(());
    }
    let (y_plane, uv) = out.split_at_mut(wu * hu);
    let (u_plane, v_plane) = uv.split_at_mut(chroma);
    let mut image = YuvPlanarImageMut {
        y_plane: BufferStoreMut::Borrowed(y_plane),
        y_stride: w,
        u_plane: BufferStoreMut::Borrowed(u_plane),
        u_stride: cw,
        v_plane: BufferStoreMut::Borrowed(v_plane),
        v_stride: cw,
        width: w,
        height: h,
    };
    yuvutils_rs::rgb_to_yuv420(
        &mut image,
        rgb,
        w * 3,
        YuvRange::Limited,
        YuvStandardMatrix::Bt601,
        YuvConversionMode::Balanced,
    )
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

#[cfg(test)]
mod tests {
    use super::{VideoOptions, rgb_to_yuv420p};

    #[test]
    fn encoders_share_the_cores_unless_told_otherwise() {
        let cores = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
        let auto = VideoOptions::default();
        assert_eq!(auto.threads_per_encoder(1) as usize, cores);
        assert_eq!(auto.threads_per_encoder(3) as usize, (cores / 3).max(1));
        assert_eq!(auto.threads_per_encoder(0) as usize, cores);
        assert_eq!(auto.threads_per_encoder(cores + 1), 1);
        let set = VideoOptions {
            threads: 5,
            ..VideoOptions::default()
        };
        assert_eq!(set.threads_per_encoder(3), 5);
    }

    fn yuv_of(rgb: [u8; 3]) -> (u8, u8, u8) {
        let img: Vec<u8> = rgb.iter().copied().cycle().take(2 * 2 * 3).collect();
        let mut out = Vec::new();
        rgb_to_yuv420p(&img, 2, 2, &mut out).unwrap();
        assert_eq!(out.len(), 6);
        assert!(out[..4].iter().all(|&y| y == out[0]));
        (out[0], out[4], out[5])
    }

    #[test]
    fn colours_map_to_bt601_limited_range() {
        assert_eq!(yuv_of([0, 0, 0]), (16, 128, 128));
        assert_eq!(yuv_of([255, 255, 255]), (235, 128, 128));
        // Y = 16 + 65.481, Cb = 128 − 37.797, Cr = 128 + 112 (BT.601 on 0–1 RGB).
        assert_eq!(yuv_of([255, 0, 0]), (81, 90, 240));
        // Y = 16 + 128.553, Cb = 128 − 74.203, Cr = 128 − 93.786.
        assert_eq!(yuv_of([0, 255, 0]), (145, 54, 34));
        // Y = 16 + 24.966, Cb = 128 + 112, Cr = 128 − 18.214.
        assert_eq!(yuv_of([0, 0, 255]), (41, 240, 110));
        for v in 0..=255u8 {
            let (y, u, w) = yuv_of([v, v, v]);
            let want = 16.0 + f64::from(v) * 219.0 / 255.0;
            // Within one level of the rounded value: the converter works in fixed point.
            assert!(
                (f64::from(y) - want.round()).abs() <= 1.0,
                "grey {v}: Y {y}"
            );
            assert_eq!((u, w), (128, 128), "grey {v}");
        }
    }

    #[test]
    fn chroma_is_the_mean_of_each_block_and_odd_edges_repeat() {
        // 3 × 3: chroma planes are 2 × 2; the right column and the bottom row stand alone.
        let mut img = vec![0u8; 3 * 3 * 3];
        let mut set = |x: usize, y: usize, c: [u8; 3]| {
            img[(y * 3 + x) * 3..(y * 3 + x) * 3 + 3].copy_from_slice(&c);
        };
        // Top-left block: two red, two blue pixels → the chroma of their mean (127.5, 0, 127.5).
        set(0, 0, [255, 0, 0]);
        set(1, 1, [255, 0, 0]);
        set(1, 0, [0, 0, 255]);
        set(0, 1, [0, 0, 255]);
        // Right column, top block: red (x = 2, y = 0, 1).
        set(2, 0, [255, 0, 0]);
        set(2, 1, [255, 0, 0]);
        // Bottom row: blue.
        for x in 0..3 {
            set(x, 2, [0, 0, 255]);
        }
        let mut out = Vec::new();
        rgb_to_yuv420p(&img, 3, 3, &mut out).unwrap();
        assert_eq!(out.len(), 9 + 2 * 4);
        let (u, v) = (&out[9..13], &out[13..17]);
        let mean_u = 128.0 + (-37.797 + 112.0) / 2.0;
        let mean_v = 128.0 + (112.0 - 18.214) / 2.0;
        assert!((f64::from(u[0]) - mean_u).abs() <= 1.0, "{u:?}");
        assert!((f64::from(v[0]) - mean_v).abs() <= 1.0, "{v:?}");
        assert_eq!((u[1], v[1]), (90, 240), "right column: red");
        assert_eq!((u[2], v[2]), (240, 110), "bottom row: blue");
        assert_eq!((u[3], v[3]), (240, 110), "bottom-right corner: blue");
        assert_eq!(out[0], 81);
        assert_eq!(out[1], 41);
    }

    /// The BT.601 formulas in floating point, pixel by pixel, with the edge rule of the docs.
    fn reference(rgb: &[u8], w: usize, h: usize) -> Vec<u8> {
        let at = |x: usize, y: usize, k: usize| f64::from(rgb[(y * w + x) * 3 + k]) / 255.0;
        let mut out = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let (r, g, b) = (at(x, y, 0), at(x, y, 1), at(x, y, 2));
                out.push((16.0 + 65.481 * r + 128.553 * g + 24.966 * b).round() as u8);
            }
        }
        let (mut u, mut v) = (Vec::new(), Vec::new());
        for cy in 0..h.div_ceil(2) {
            for cx in 0..w.div_ceil(2) {
                let mut m = [0.0; 3];
                for (x, y) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let (x, y) = ((2 * cx + x).min(w - 1), (2 * cy + y).min(h - 1));
                    for (k, mk) in m.iter_mut().enumerate() {
                        *mk += at(x, y, k) / 4.0;
                    }
                }
                u.push((128.0 - 37.797 * m[0] - 74.203 * m[1] + 112.0 * m[2]).round() as u8);
                v.push((128.0 + 112.0 * m[0] - 93.786 * m[1] - 18.214 * m[2]).round() as u8);
            }
        }
        out.extend(u);
        out.extend(v);
        out
    }

    #[test]
    fn the_fast_conversion_matches_the_formulas_at_even_and_odd_sizes() {
        let mut state = 0x9e37_79b9_u32;
        for (w, h) in [(320, 240), (7, 5), (1, 1), (2, 3), (5, 2)] {
            let rgb: Vec<u8> = (0..w * h * 3)
                .map(|_| {
                    state ^= state << 13;
                    state ^= state >> 17;
                    state ^= state << 5;
                    (state >> 24) as u8
                })
                .collect();
            let mut out = Vec::new();
            #[allow(clippy::cast_possible_truncation)]
            rgb_to_yuv420p(&rgb, w as u32, h as u32, &mut out).unwrap();
            let want = reference(&rgb, w, h);
            assert_eq!(out.len(), want.len(), "{w} × {h}");
            let worst = out
                .iter()
                .zip(&want)
                .map(|(a, b)| a.abs_diff(*b))
                .max()
                .unwrap_or(0);
            assert!(worst <= 1, "{w} × {h}: off by {worst}");
        }
    }
}
