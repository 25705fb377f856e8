//! Frame sources: a directory of TIFF/PNG/JPEG frames (sorted by name), a multipage TIFF, a
//! single image, or any video OpenCV reads (feature `video`). Every source yields grey `f32`
//! frames scaled to 0–1 (8- and 16-bit, grey or colour), one at a time, so memory does not grow
//! with the movie's length; [`stream`] decodes on its own thread, overlapped with computation.

use ndarray::Array2;
use std::cmp::Ordering;
use std::fmt;
use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::mpsc::{sync_channel, Receiver};
use std::thread::JoinHandle;

/// One decoded frame: its 0-based index in the source and its grey image (rows × columns,
/// values 0–1).
#[derive(Debug, Clone)]
pub struct Frame {
    pub index: usize,
    pub image: Array2<f32>,
}

/// Why a source or a frame could not be read.
#[derive(Debug, Clone, thiserror::Error)]
pub enum FrameError {
    /// The input as a whole is unusable (missing, empty, unreadable, truncated, mixed sizes).
    #[error("{}: {msg}", path.display())]
    Input { path: PathBuf, msg: String },
    /// One frame could not be decoded; the frames around it can.
    #[error("{}: frame {index}: {msg}", path.display())]
    Corrupt {
        path: PathBuf,
        index: usize,
        msg: String,
    },
}

impl FrameError {
    fn input(path: &Path, msg: impl Into<String>) -> Self {
        FrameError::Input {
            path: path.to_path_buf(),
            msg: msg.into(),
        }
    }

    fn corrupt(path: &Path, index: usize, msg: impl fmt::Display) -> Self {
        FrameError::Corrupt {
            path: path.to_path_buf(),
            index,
            msg: msg.to_string(),
        }
    }

    /// True for a single bad frame that can be skipped.
    pub fn is_recoverable(&self) -> bool {
        matches!(self, FrameError::Corrupt { .. })
    }
}

/// Frames `start..end` (0-based, end exclusive; `None` = to the end of the source).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FrameRange {
    pub start: usize,
    pub end: Option<usize>,
}

impl FrameRange {
    /// Every frame.
    pub fn all() -> Self {
        Self::default()
    }

    /// Whether frame `i` lies in the range.
    pub fn contains(&self, i: usize) -> bool {
        i >= self.start && self.end.is_none_or(|e| i < e)
    }

    /// Number of frames of a source of `len` frames that fall in the range.
    pub fn count_in(&self, len: usize) -> usize {
        self.end
            .map_or(len, |e| e.min(len))
            .saturating_sub(self.start)
    }
}

impl FromStr for FrameRange {
    type Err = String;

    /// `A..B` (end exclusive), `A..=B`, `A..`, `..B` or a single frame `N`.
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || {
            format!("invalid frame range `{s}`: expected A..B (end exclusive), A..=B, A.. or ..B, with frame numbers ≥ 0")
        };
        let num = |t: &str| t.trim().parse::<usize>().map_err(|_| bad());
        let (start, end) = if let Some((a, b)) = s.split_once("..=") {
            let a = if a.trim().is_empty() { 0 } else { num(a)? };
            (a, Some(num(b)?.checked_add(1).ok_or_else(bad)?))
        } else if let Some((a, b)) = s.split_once("..") {
            let a = if a.trim().is_empty() { 0 } else { num(a)? };
            let b = if b.trim().is_empty() {
                None
            } else {
                Some(num(b)?)
            };
            (a, b)
        } else {
            let n = num(s)?;
            (n, Some(n + 1))
        };
        if end.is_some_and(|e| e <= start) {
            return Err(format!("frame range `{s}` is empty"));
        }
        Ok(FrameRange { start, end })
    }
}

/// A sequential reader of frames.
pub trait FrameDecoder: Send {
    /// The file or directory read.
    fn path(&self) -> &Path;
    /// Frame size (width, height) in px.
    fn size(&self) -> (usize, usize);
    /// Number of frames, when the container states it.
    fn frame_count(&self) -> Option<usize>;
    /// Frame rate (Hz), when the container states it (videos; frame folders and TIFFs do not).
    fn fps(&self) -> Option<f64> {
        None
    }
    /// Passes over `n` frames, decoding as little as the format allows.
    fn skip(&mut self, n: usize) -> Result<(), FrameError>;
    /// The next frame; `None` at the end. A [`FrameError::Corrupt`] may be followed by more
    /// frames; a [`FrameError::Input`] ends the source.
    fn next_frame(&mut self) -> Option<Result<Frame, FrameError>>;
}

/// Opens a video file, a directory of frames, a (multipage) TIFF or a single image.
pub fn open(path: &Path) -> Result<Box<dyn FrameDecoder>, FrameError> {
    let meta = std::fs::metadata(path)
        .map_err(|e| FrameError::input(path, format!("cannot open input: {e}")))?;
    if meta.is_dir() {
        return Ok(Box::new(ImageDir::open(path)?));
    }
    if meta.len() == 0 {
        return Err(FrameError::input(path, "file is empty"));
    }
    match extension(path).as_deref() {
        Some("tif" | "tiff") => Ok(Box::new(MultiTiff::open(path)?)),
        Some("png" | "jpg" | "jpeg") => Ok(Box::new(ImageDir::from_files(
            path,
            vec![path.to_path_buf()],
        )?)),
        _ => open_video(path),
    }
}

#[cfg(feature = "video")]
fn open_video(path: &Path) -> Result<Box<dyn FrameDecoder>, FrameError> {
    Ok(Box::new(video::Video::open(path)?))
}

#[cfg(not(feature = "video"))]
fn open_video(path: &Path) -> Result<Box<dyn FrameDecoder>, FrameError> {
    Err(FrameError::input(
        path,
        "not a directory of frames or a TIFF/PNG/JPEG, and this build has no video support \
         (feature `video`)",
    ))
}

fn extension(path: &Path) -> Option<String> {
    path.extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
}

fn is_frame_file(path: &Path) -> bool {
    matches!(
        extension(path).as_deref(),
        Some("tif" | "tiff" | "png" | "jpg" | "jpeg")
    )
}

/// Compares names so that `frame9` sorts before `frame10` (runs of digits by value).
pub fn natural_cmp(a: &str, b: &str) -> Ordering {
    let (mut ia, mut ib) = (a.char_indices().peekable(), b.char_indices().peekable());
    loop {
        match (ia.peek().copied(), ib.peek().copied()) {
            (None, None) => return a.cmp(b),
            (None, Some(_)) => return Ordering::Less,
            (Some(_), None) => return Ordering::Greater,
            (Some((pa, ca)), Some((pb, cb))) => {
                if ca.is_ascii_digit() && cb.is_ascii_digit() {
                    let ea = digits_end(a, pa);
                    let eb = digits_end(b, pb);
                    let (da, db) = (
                        a[pa..ea].trim_start_matches('0'),
                        b[pb..eb].trim_start_matches('0'),
                    );
                    let ord = da.len().cmp(&db.len()).then_with(|| da.cmp(db));
                    if ord != Ordering::Equal {
                        return ord;
                    }
                    while ia.peek().is_some_and(|&(p, _)| p < ea) {
                        ia.next();
                    }
                    while ib.peek().is_some_and(|&(p, _)| p < eb) {
                        ib.next();
                    }
                } else {
                    if ca != cb {
                        return ca.cmp(&cb);
                    }
                    ia.next();
                    ib.next();
                }
            }
        }
    }
}

fn digits_end(s: &str, from: usize) -> usize {
    s[from..]
        .find(|c: char| !c.is_ascii_digit())
        .map_or(s.len(), |n| from + n)
}

/// A directory of image files, one frame each, in natural name order.
pub struct ImageDir {
    path: PathBuf,
    files: Vec<PathBuf>,
    size: (usize, usize),
    next: usize,
}

impl ImageDir {
    /// Lists the TIFF/PNG/JPEG files of `dir` and checks that they share one size.
    pub fn open(dir: &Path) -> Result<Self, FrameError> {
        let entries = std::fs::read_dir(dir)
            .map_err(|e| FrameError::input(dir, format!("cannot list directory: {e}")))?;
        let mut files: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_file() && is_frame_file(p))
            .collect();
        if files.is_empty() {
            return Err(FrameError::input(
                dir,
                "directory holds no frames (expected .tif, .tiff, .png, .jpg or .jpeg files)",
            ));
        }
        files.sort_by(|a, b| {
            let name = |p: &PathBuf| p.file_name().map(|n| n.to_string_lossy().into_owned());
            natural_cmp(&name(a).unwrap_or_default(), &name(b).unwrap_or_default())
        });
        Self::from_files(dir, files)
    }

    /// A sequence of the given files; their headers fix (and must agree on) the frame size.
    pub fn from_files(path: &Path, files: Vec<PathBuf>) -> Result<Self, FrameError> {
        let mut size: Option<(usize, usize, PathBuf)> = None;
        for f in &files {
            // Unreadable headers are reported as corrupt frames when reached.
            let Ok(dims) = image_dimensions(f) else {
                continue;
            };
            match &size {
                None => size = Some((dims.0, dims.1, f.clone())),
                Some((w, h, first)) if (*w, *h) != dims => {
                    return Err(FrameError::input(
                        path,
                        format!(
                            "frames of mixed size: {} is {}×{} px but {} is {w}×{h} px",
                            f.display(),
                            dims.0,
                            dims.1,
                            first.display()
                        ),
                    ));
                }
                Some(_) => {}
            }
        }
        let Some((w, h, _)) = size else {
            return Err(FrameError::input(
                path,
                "no readable frame (every file failed to decode)",
            ));
        };
        Ok(ImageDir {
            path: path.to_path_buf(),
            files,
            size: (w, h),
            next: 0,
        })
    }
}

fn image_dimensions(path: &Path) -> Result<(usize, usize), String> {
    let reader = image::ImageReader::open(path)
        .and_then(|r| r.with_guessed_format())
        .map_err(|e| e.to_string())?;
    let (w, h) = reader.into_dimensions().map_err(|e| e.to_string())?;
    Ok((w as usize, h as usize))
}

impl FrameDecoder for ImageDir {
    fn path(&self) -> &Path {
        &self.path
    }
    fn size(&self) -> (usize, usize) {
        self.size
    }
    fn frame_count(&self) -> Option<usize> {
        Some(self.files.len())
    }
    fn skip(&mut self, n: usize) -> Result<(), FrameError> {
        self.next = (self.next + n).min(self.files.len());
        Ok(())
    }
    fn next_frame(&mut self) -> Option<Result<Frame, FrameError>> {
        let index = self.next;
        let file = self.files.get(index)?;
        self.next += 1;
        let decoded = image::ImageReader::open(file)
            .and_then(|r| r.with_guessed_format())
            .map_err(|e| e.to_string())
            .and_then(|r| r.decode().map_err(|e| e.to_string()));
        Some(match decoded {
            Err(e) => Err(FrameError::corrupt(file, index, e)),
            Ok(img) => {
                let (w, h) = (img.width() as usize, img.height() as usize);
                if (w, h) != self.size {
                    Err(FrameError::corrupt(
                        file,
                        index,
                        format!("{w}×{h} px, expected {}×{} px", self.size.0, self.size.1),
                    ))
                } else {
                    let grey = img.to_luma32f().into_raw();
                    Array2::from_shape_vec((h, w), grey)
                        .map(|image| Frame { index, image })
                        .map_err(|e| FrameError::corrupt(file, index, e))
                }
            }
        })
    }
}

/// A TIFF file whose pages are the frames.
pub struct MultiTiff {
    path: PathBuf,
    decoder: tiff::decoder::Decoder<BufReader<File>>,
    pages: usize,
    size: (usize, usize),
    next: usize,
}

impl MultiTiff {
    /// Opens the file, counts its pages and checks that they share one size.
    pub fn open(path: &Path) -> Result<Self, FrameError> {
        let bad = |e: tiff::TiffError| {
            FrameError::input(
                path,
                format!("not a readable TIFF (corrupt or truncated): {e}"),
            )
        };
        let file = File::open(path)
            .map_err(|e| FrameError::input(path, format!("cannot open input: {e}")))?;
        let mut decoder = tiff::decoder::Decoder::new(BufReader::new(file)).map_err(bad)?;
        let first = decoder.dimensions().map_err(bad)?;
        let mut pages = 1;
        while decoder.more_images() {
            decoder.next_image().map_err(|e| {
                FrameError::input(
                    path,
                    format!("TIFF truncated or corrupt after page {pages}: {e}"),
                )
            })?;
            let dims = decoder.dimensions().map_err(bad)?;
            if dims != first {
                return Err(FrameError::input(
                    path,
                    format!(
                        "frames of mixed size: page {pages} is {}×{} px but page 0 is {}×{} px",
                        dims.0, dims.1, first.0, first.1
                    ),
                ));
            }
            pages += 1;
        }
        decoder.seek_to_image(0).map_err(bad)?;
        Ok(MultiTiff {
            path: path.to_path_buf(),
            decoder,
            pages,
            size: (first.0 as usize, first.1 as usize),
            next: 0,
        })
    }

    fn decode_current(&mut self) -> Result<Array2<f32>, String> {
        use tiff::decoder::DecodingResult as D;
        use tiff::ColorType as C;
        let (w, h) = self.size;
        let colour = self.decoder.colortype().map_err(|e| e.to_string())?;
        let channels = match colour {
            C::Gray(_) => 1,
            C::GrayA(_) => 2,
            C::RGB(_) => 3,
            C::RGBA(_) => 4,
            other => return Err(format!("unsupported TIFF colour type {other:?}")),
        };
        let data = self.decoder.read_image().map_err(|e| e.to_string())?;
        let grey: Vec<f32> = match data {
            D::U8(v) => to_grey(&v, channels, |s| f32::from(s) / 255.0),
            D::U16(v) => to_grey(&v, channels, |s| f32::from(s) / 65535.0),
            D::F32(v) => to_grey(&v, channels, |s| s),
            _ => return Err("unsupported TIFF sample format".into()),
        };
        Array2::from_shape_vec((h, w), grey).map_err(|e| e.to_string())
    }
}

/// Interleaved samples → grey (Rec. 601 luma for colour; alpha ignored).
fn to_grey<T: Copy>(samples: &[T], channels: usize, scale: impl Fn(T) -> f32) -> Vec<f32> {
    match channels {
        1 => samples.iter().map(|&s| scale(s)).collect(),
        2 => samples.chunks_exact(2).map(|p| scale(p[0])).collect(),
        _ => samples
            .chunks_exact(channels)
            .map(|p| 0.299 * scale(p[0]) + 0.587 * scale(p[1]) + 0.114 * scale(p[2]))
            .collect(),
    }
}

impl FrameDecoder for MultiTiff {
    fn path(&self) -> &Path {
        &self.path
    }
    fn size(&self) -> (usize, usize) {
        self.size
    }
    fn frame_count(&self) -> Option<usize> {
        Some(self.pages)
    }
    fn skip(&mut self, n: usize) -> Result<(), FrameError> {
        let target = (self.next + n).min(self.pages);
        if target < self.pages {
            self.decoder
                .seek_to_image(target)
                .map_err(|e| FrameError::input(&self.path, format!("cannot seek: {e}")))?;
        }
        self.next = target;
        Ok(())
    }
    fn next_frame(&mut self) -> Option<Result<Frame, FrameError>> {
        let index = self.next;
        if index >= self.pages {
            return None;
        }
        let result = self.decode_current();
        self.next += 1;
        if self.next < self.pages {
            if let Err(e) = self.decoder.seek_to_image(self.next) {
                // The page chain was readable at open; treat a later failure as fatal.
                return Some(Err(FrameError::input(
                    &self.path,
                    format!("cannot reach page {}: {e}", self.next),
                )));
            }
        }
        Some(match result {
            Ok(image) => Ok(Frame { index, image }),
            Err(e) => Err(FrameError::corrupt(&self.path, index, e)),
        })
    }
}

#[cfg(feature = "video")]
mod video {
    use super::{Frame, FrameDecoder, FrameError};
    use ndarray::Array2;
    use opencv::core::{Mat, MatTraitConst, MatTraitConstManual};
    use opencv::imgproc;
    use opencv::videoio::{self, VideoCapture, VideoCaptureTrait, VideoCaptureTraitConst};
    use std::path::{Path, PathBuf};

    /// A video container read through OpenCV (FFmpeg or OpenCV's own MJPEG reader).
    pub struct Video {
        path: PathBuf,
        cap: VideoCapture,
        size: (usize, usize),
        declared: Option<usize>,
        fps: Option<f64>,
        pending: Option<Mat>,
        next: usize,
    }

    impl Video {
        /// Opens the file and decodes its first frame, so that an unreadable video fails here.
        pub fn open(path: &Path) -> Result<Self, FrameError> {
            let unreadable =
                |why: String| FrameError::input(path, format!("cannot read as a video: {why}"));
            // OpenCV's and FFmpeg's own log lines would repeat what the error says (FFmpeg reads
            // its level once, at its first use; a level the user set is kept).
            let _ = opencv::core::set_log_level(opencv::core::LogLevel::LOG_LEVEL_SILENT);
            if std::env::var_os("OPENCV_FFMPEG_LOGLEVEL").is_none() {
                std::env::set_var("OPENCV_FFMPEG_LOGLEVEL", "-8");
            }
            // FFmpeg (it reads nearly every container and codec), then OpenCV's own MJPEG AVI
            // reader. Not GStreamer: on files it adds nothing and prints to stderr.
            let mut cap = VideoCapture::from_file(path.as_os_str(), videoio::CAP_FFMPEG)
                .map_err(|e| unreadable(e.to_string()))?;
            if !cap.is_opened().unwrap_or(false) {
                cap = VideoCapture::from_file(path.as_os_str(), videoio::CAP_OPENCV_MJPEG)
                    .map_err(|e| unreadable(e.to_string()))?;
            }
            if !cap.is_opened().unwrap_or(false) {
                return Err(unreadable(
                    "not a video OpenCV can decode (unknown format, or a corrupt or truncated file)"
                        .into(),
                ));
            }
            let mut v = Video {
                path: path.to_path_buf(),
                cap,
                size: (0, 0),
                declared: None,
                fps: None,
                pending: None,
                next: 0,
            };
            let fps = v.cap.get(videoio::CAP_PROP_FPS).unwrap_or(0.0);
            if fps.is_finite() && fps > 0.0 {
                v.fps = Some(fps);
            }
            let count = v.cap.get(videoio::CAP_PROP_FRAME_COUNT).unwrap_or(0.0);
            if count.is_finite() && count >= 1.0 {
                v.declared = Some(count.round() as usize);
            }
            let first = v.read_mat().map_err(|e| unreadable(e.to_string()))?;
            let Some(first) = first else {
                return Err(unreadable(
                    "no frame could be decoded (empty, corrupt or truncated video)".into(),
                ));
            };
            v.size = (first.cols() as usize, first.rows() as usize);
            if v.size.0 == 0 || v.size.1 == 0 {
                return Err(unreadable("frames have zero size".into()));
            }
            v.pending = Some(first);
            Ok(v)
        }

        fn read_mat(&mut self) -> opencv::Result<Option<Mat>> {
            let mut m = Mat::default();
            if self.cap.read(&mut m)? && !m.empty() {
                Ok(Some(m))
            } else {
                Ok(None)
            }
        }

        fn to_grey(&self, m: &Mat) -> Result<Array2<f32>, String> {
            let e = |e: opencv::Error| e.to_string();
            let grey = match m.channels() {
                1 => m.clone(),
                3 | 4 => {
                    let code = if m.channels() == 3 {
                        imgproc::COLOR_BGR2GRAY
                    } else {
                        imgproc::COLOR_BGRA2GRAY
                    };
                    let mut g = Mat::default();
                    imgproc::cvt_color(m, &mut g, code, 0).map_err(e)?;
                    g
                }
                c => return Err(format!("unsupported channel count {c}")),
            };
            let grey = if grey.is_continuous() {
                grey
            } else {
                grey.try_clone().map_err(e)?
            };
            let (w, h) = (grey.cols() as usize, grey.rows() as usize);
            if (w, h) != self.size {
                return Err(format!(
                    "{w}×{h} px, expected {}×{} px",
                    self.size.0, self.size.1
                ));
            }
            let data: Vec<f32> = match grey.depth() {
                opencv::core::CV_8U => grey
                    .data_typed::<u8>()
                    .map_err(e)?
                    .iter()
                    .map(|&v| f32::from(v) / 255.0)
                    .collect(),
                opencv::core::CV_16U => grey
                    .data_typed::<u16>()
                    .map_err(e)?
                    .iter()
                    .map(|&v| f32::from(v) / 65535.0)
                    .collect(),
                d => return Err(format!("unsupported pixel depth {d}")),
            };
            Array2::from_shape_vec((h, w), data).map_err(|e| e.to_string())
        }

        /// The end was reached after `self.next` frames: an error if far fewer than declared.
        fn check_complete(&self) -> Option<FrameError> {
            let declared = self.declared?;
            let missing = declared.saturating_sub(self.next);
            (missing > 2.max(declared / 100)).then(|| {
                FrameError::input(
                    &self.path,
                    format!(
                        "video truncated or corrupt: the container declares {declared} frames but \
                         decoding stopped after {}",
                        self.next
                    ),
                )
            })
        }
    }

    impl FrameDecoder for Video {
        fn path(&self) -> &Path {
            &self.path
        }
        fn size(&self) -> (usize, usize) {
            self.size
        }
        fn frame_count(&self) -> Option<usize> {
            self.declared
        }
        fn fps(&self) -> Option<f64> {
            self.fps
        }
        fn skip(&mut self, n: usize) -> Result<(), FrameError> {
            let mut n = n;
            if n > 0 && self.pending.take().is_some() {
                self.next += 1;
                n -= 1;
            }
            for _ in 0..n {
                match self.cap.grab() {
                    Ok(true) => self.next += 1,
                    Ok(false) => break,
                    Err(e) => return Err(FrameError::input(&self.path, e.to_string())),
                }
            }
            Ok(())
        }
        fn next_frame(&mut self) -> Option<Result<Frame, FrameError>> {
            let mat = match self.pending.take() {
                Some(m) => m,
                None => match self.read_mat() {
                    Ok(Some(m)) => m,
                    Ok(None) => return self.check_complete().map(Err),
                    Err(e) => {
                        return Some(Err(FrameError::input(
                            &self.path,
                            format!("decoding failed after frame {}: {e}", self.next),
                        )))
                    }
                },
            };
            let index = self.next;
            self.next += 1;
            Some(
                self.to_grey(&mat)
                    .map(|image| Frame { index, image })
                    .map_err(|e| FrameError::corrupt(&self.path, index, e)),
            )
        }
    }
}

/// Frames decoded on a separate thread and handed over through a bounded channel.
pub struct FrameStream {
    rx: Receiver<Result<Frame, FrameError>>,
    handle: Option<JoinHandle<()>>,
    size: (usize, usize),
    expected: Option<usize>,
    path: PathBuf,
}

impl FrameStream {
    /// Frame size (width, height) in px.
    pub fn size(&self) -> (usize, usize) {
        self.size
    }
    /// Number of frames the range should yield, when the source states its length.
    pub fn expected(&self) -> Option<usize> {
        self.expected
    }
    /// The input read.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// Starts decoding `range` of `decoder` on its own thread; at most `capacity` decoded frames
/// wait in the channel, so memory stays bounded whatever the movie's length.
pub fn stream(
    mut decoder: Box<dyn FrameDecoder>,
    range: FrameRange,
    capacity: usize,
) -> FrameStream {
    let size = decoder.size();
    let expected = decoder.frame_count().map(|n| range.count_in(n));
    let path = decoder.path().to_path_buf();
    let (tx, rx) = sync_channel(capacity.max(1));
    let handle = std::thread::Builder::new()
        .name("frame-decoder".into())
        .spawn(move || {
            if let Err(e) = decoder.skip(range.start) {
                let _ = tx.send(Err(e));
                return;
            }
            while let Some(item) = decoder.next_frame() {
                let index = match &item {
                    Ok(f) => f.index,
                    Err(FrameError::Corrupt { index, .. }) => *index,
                    Err(FrameError::Input { .. }) => usize::MAX,
                };
                if index != usize::MAX && !range.contains(index) {
                    break;
                }
                let fatal = matches!(item, Err(FrameError::Input { .. }));
                if tx.send(item).is_err() || fatal {
                    break;
                }
            }
        })
        .ok();
    FrameStream {
        rx,
        handle,
        size,
        expected,
        path,
    }
}

impl Iterator for FrameStream {
    type Item = Result<Frame, FrameError>;
    fn next(&mut self) -> Option<Self::Item> {
        match self.rx.recv() {
            Ok(item) => Some(item),
            Err(_) => {
                if let Some(h) = self.handle.take() {
                    if h.join().is_err() {
                        return Some(Err(FrameError::input(&self.path, "frame decoder panicked")));
                    }
                }
                None
            }
        }
    }
}

impl Drop for FrameStream {
    fn drop(&mut self) {
        // Closing the channel stops the decoder at its next send.
        let (_, dead) = sync_channel(0);
        self.rx = dead;
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_ranges_parse() {
        assert_eq!(
            "3..7".parse(),
            Ok(FrameRange {
                start: 3,
                end: Some(7)
            })
        );
        assert_eq!(
            "3..=7".parse(),
            Ok(FrameRange {
                start: 3,
                end: Some(8)
            })
        );
        assert_eq!(
            "10..".parse(),
            Ok(FrameRange {
                start: 10,
                end: None
            })
        );
        assert_eq!(
            "..5".parse(),
            Ok(FrameRange {
                start: 0,
                end: Some(5)
            })
        );
        assert_eq!(
            "4".parse(),
            Ok(FrameRange {
                start: 4,
                end: Some(5)
            })
        );
        assert!("7..3".parse::<FrameRange>().is_err());
        assert!("a..b".parse::<FrameRange>().is_err());
        assert_eq!(
            FrameRange {
                start: 2,
                end: Some(50)
            }
            .count_in(10),
            8
        );
    }

    #[test]
    fn natural_order_of_names() {
        let mut v = vec!["f10.png", "f9.png", "f100.png", "f09b.png", "a.png"];
        v.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(v, ["a.png", "f9.png", "f09b.png", "f10.png", "f100.png"]);
    }
}
