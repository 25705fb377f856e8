//! Writing 8-bit grey frames as a movie: `movie.avi` (Motion-JPEG through OpenCV, behind the
//! `video` feature) or numbered frames `frames/000000.png` (or `.tiff`).

use ndarray::Array2;
use std::path::{Path, PathBuf};

/// The movie file name inside a movie directory.
pub const MOVIE_FILE: &str = "movie.avi";
/// The frames directory name inside a movie directory.
pub const FRAMES_DIR: &str = "frames";

/// Output container.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MovieFormat {
    /// `movie.avi`, Motion-JPEG (needs the `video` feature).
    Avi,
    /// `frames/000000.png`, … (8-bit grey PNG).
    Png,
    /// `frames/000000.tiff`, … (8-bit grey TIFF, uncompressed).
    Tiff,
}

impl MovieFormat {
    /// AVI where this build has video support, PNG frames otherwise.
    pub fn default_for_build() -> Self {
        if cfg!(feature = "video") {
            MovieFormat::Avi
        } else {
            MovieFormat::Png
        }
    }

    /// Names accepted by [`MovieFormat::parse`].
    pub const NAMES: &'static str = "avi, png or tiff";

    /// `avi`, `png`, `tiff` (or `tif`).
    pub fn parse(s: &str) -> Option<Self> {
        match s.to_ascii_lowercase().as_str() {
            "avi" => Some(MovieFormat::Avi),
            "png" => Some(MovieFormat::Png),
            "tiff" | "tif" => Some(MovieFormat::Tiff),
            _ => None,
        }
    }

    /// The file or directory this format writes inside a movie directory.
    pub fn artefact(self) -> &'static str {
        match self {
            MovieFormat::Avi => MOVIE_FILE,
            MovieFormat::Png | MovieFormat::Tiff => FRAMES_DIR,
        }
    }
}

/// An error writing a movie.
#[derive(Debug, thiserror::Error)]
pub enum MovieError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: cannot encode frame: {source}", path.display())]
    Image {
        path: PathBuf,
        source: image::ImageError,
    },
    #[error("{}: video: {message}", path.display())]
    Video { path: PathBuf, message: String },
    #[error("{0}")]
    Unsupported(String),
    #[error("frame of {got_w} × {got_h} px, expected {want_w} × {want_h} px")]
    Size {
        got_w: usize,
        got_h: usize,
        want_w: usize,
        want_h: usize,
    },
}

/// Something frames are written to, in order.
pub trait FrameSink: Send {
    /// Appends a frame (rows × columns, 8-bit grey, the size the sink was opened with).
    fn write_frame(&mut self, frame: &Array2<u8>) -> Result<(), MovieError>;
    /// Completes the file(s).
    fn finish(self: Box<Self>) -> Result<(), MovieError>;
}

/// Opens a sink for `format` inside the movie directory `dir` (which must exist).
pub fn create(
    format: MovieFormat,
    dir: &Path,
    width: u32,
    height: u32,
    fps: f64,
) -> Result<Box<dyn FrameSink>, MovieError> {
    match format {
        MovieFormat::Avi => open_avi(&dir.join(MOVIE_FILE), width, height, fps),
        MovieFormat::Png | MovieFormat::Tiff => Ok(Box::new(FramesDirWriter::create(
            &dir.join(FRAMES_DIR),
            format,
            width,
            height,
        )?)),
    }
}

fn check_size(frame: &Array2<u8>, width: u32, height: u32) -> Result<&[u8], MovieError> {
    let (h, w) = frame.dim();
    let size_error = || MovieError::Size {
        got_w: w,
        got_h: h,
        want_w: width as usize,
        want_h: height as usize,
    };
    if (w, h) != (width as usize, height as usize) {
        return Err(size_error());
    }
    frame.as_slice().ok_or_else(size_error)
}

/// Numbered PNG or TIFF frames in a directory: `000000.png`, `000001.png`, …
pub struct FramesDirWriter {
    dir: PathBuf,
    format: MovieFormat,
    width: u32,
    height: u32,
    next: u64,
}

impl FramesDirWriter {
    /// Creates the directory (and its parents).
    pub fn create(
        dir: &Path,
        format: MovieFormat,
        width: u32,
        height: u32,
    ) -> Result<Self, MovieError> {
        if format == MovieFormat::Avi {
            return Err(MovieError::Unsupported(
                "a frames directory holds PNG or TIFF frames".into(),
            ));
        }
        std::fs::create_dir_all(dir).map_err(|source| MovieError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        Ok(FramesDirWriter {
            dir: dir.to_path_buf(),
            format,
            width,
            height,
            next: 0,
        })
    }

    /// The path frame `index` is written to.
    pub fn frame_path(&self, index: u64) -> PathBuf {
        let ext = if self.format == MovieFormat::Tiff {
            "tiff"
        } else {
            "png"
        };
        self.dir.join(format!("{index:06}.{ext}"))
    }
}

impl FrameSink for FramesDirWriter {
    fn write_frame(&mut self, frame: &Array2<u8>) -> Result<(), MovieError> {
        use image::ImageEncoder;
        let data = check_size(frame, self.width, self.height)?;
        let path = self.frame_path(self.next);
        let file = std::fs::File::create(&path).map_err(|source| MovieError::Io {
            path: path.clone(),
            source,
        })?;
        let out = std::io::BufWriter::new(file);
        let (w, h, color) = (self.width, self.height, image::ExtendedColorType::L8);
        let encoded = if self.format == MovieFormat::Tiff {
            image::codecs::tiff::TiffEncoder::new(out).write_image(data, w, h, color)
        } else {
            image::codecs::png::PngEncoder::new_with_quality(
                out,
                image::codecs::png::CompressionType::Fast,
                image::codecs::png::FilterType::Sub,
            )
            .write_image(data, w, h, color)
        };
        encoded.map_err(|source| MovieError::Image { path, source })?;
        self.next += 1;
        Ok(())
    }

    fn finish(self: Box<Self>) -> Result<(), MovieError> {
        Ok(())
    }
}

#[cfg(not(feature = "video"))]
fn open_avi(
    path: &Path,
    _width: u32,
    _height: u32,
    _fps: f64,
) -> Result<Box<dyn FrameSink>, MovieError> {
    Err(MovieError::Unsupported(format!(
        "{}: this build has no video support (cargo feature `video`); write PNG or TIFF frames instead",
        path.display()
    )))
}

#[cfg(feature = "video")]
fn open_avi(
    path: &Path,
    width: u32,
    height: u32,
    fps: f64,
) -> Result<Box<dyn FrameSink>, MovieError> {
    Ok(Box::new(AviWriter::create(path, width, height, fps)?))
}

/// Motion-JPEG AVI written through OpenCV's FFmpeg backend (libavcodec's MJPEG encoder, its
/// default quality: decoded frames are within ≈ 1.4 grey levels of the originals on average).
/// OpenCV's built-in MJPEG encoder is not used: its grey output is not decodable by FFmpeg
/// and its colour output is corrupt for some content (opencv/opencv#24171; seen here as
/// FFmpeg `error dc` on noisy frames).
#[cfg(feature = "video")]
pub struct AviWriter {
    path: PathBuf,
    writer: opencv::videoio::VideoWriter,
    width: u32,
    height: u32,
}

#[cfg(feature = "video")]
impl AviWriter {
    /// Opens `path` for writing.
    pub fn create(path: &Path, width: u32, height: u32, fps: f64) -> Result<Self, MovieError> {
        let writer = open_video(path, ['M', 'J', 'P', 'G'], width, height, fps, false)?;
        Ok(AviWriter {
            path: path.to_path_buf(),
            writer,
            width,
            height,
        })
    }
}

/// Opens an OpenCV (FFmpeg backend) video writer for `fourcc`, grey or BGR frames.
#[cfg(feature = "video")]
fn open_video(
    path: &Path,
    fourcc: [char; 4],
    width: u32,
    height: u32,
    fps: f64,
    color: bool,
) -> Result<opencv::videoio::VideoWriter, MovieError> {
    use opencv::prelude::*;
    use opencv::videoio::{VideoWriter, CAP_FFMPEG};
    let video = |e: opencv::Error| MovieError::Video {
        path: path.to_path_buf(),
        message: e.message,
    };
    let size = opencv::core::Size::new(width as i32, height as i32);
    let [a, b, c, d] = fourcc;
    let code = VideoWriter::fourcc(a, b, c, d).map_err(video)?;
    let writer =
        VideoWriter::new_with_backend(path.as_os_str(), CAP_FFMPEG, code, fps, size, color)
            .map_err(video)?;
    if !writer.is_opened().map_err(video)? {
        return Err(MovieError::Video {
            path: path.to_path_buf(),
            message: format!(
                "OpenCV (FFmpeg backend) could not open the file for writing with codec {}",
                fourcc.iter().collect::<String>()
            ),
        });
    }
    Ok(writer)
}

/// A colour video (8-bit RGB frames) in the container the file name asks for: `.mp4`, `.m4v`
/// or `.mov` with H.264 (`avc1`) where the system's FFmpeg has an encoder for it, else
/// MPEG-4 part 2 (`mp4v`); `.avi` with Motion-JPEG.
#[cfg(feature = "video")]
pub struct ColorVideoWriter {
    path: PathBuf,
    writer: opencv::videoio::VideoWriter,
    width: u32,
    height: u32,
    codec: &'static str,
}

/// Codecs tried, in order, for a file extension (lower case).
pub fn codecs_for(extension: &str) -> Option<&'static [(&'static str, [char; 4])]> {
    const MP4: &[(&str, [char; 4])] = &[
        ("H.264", ['a', 'v', 'c', '1']),
        ("MPEG-4 part 2", ['m', 'p', '4', 'v']),
    ];
    const AVI: &[(&str, [char; 4])] = &[("Motion-JPEG", ['M', 'J', 'P', 'G'])];
    match extension {
        "mp4" | "m4v" | "mov" => Some(MP4),
        "avi" => Some(AVI),
        _ => None,
    }
}

#[cfg(feature = "video")]
impl ColorVideoWriter {
    /// Opens `path` (its extension picks the container, see [`codecs_for`]); `codecs_of` is
    /// the name the extension is judged by (the final name when `path` is a temporary file).
    pub fn create(
        path: &Path,
        codecs_of: &Path,
        width: u32,
        height: u32,
        fps: f64,
    ) -> Result<Self, MovieError> {
        let ext = codecs_of
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        let Some(codecs) = codecs_for(&ext) else {
            return Err(MovieError::Unsupported(format!(
                "{}: expected a .mp4, .m4v, .mov or .avi file name",
                codecs_of.display()
            )));
        };
        let mut last = None;
        for (name, fourcc) in codecs {
            match open_video(path, *fourcc, width, height, fps, true) {
                Ok(writer) => {
                    return Ok(ColorVideoWriter {
                        path: path.to_path_buf(),
                        writer,
                        width,
                        height,
                        codec: name,
                    })
                }
                Err(e) => last = Some(e),
            }
        }
        Err(MovieError::Unsupported(format!(
            "{}: no encoder for this container on this system ({}); write an .avi (Motion-JPEG) instead",
            codecs_of.display(),
            last.map_or(String::new(), |e| e.to_string())
        )))
    }

    /// The codec in use.
    pub fn codec(&self) -> &'static str {
        self.codec
    }

    /// Appends a frame: `rgb` holds height × width × 3 bytes, row by row.
    pub fn write_rgb(&mut self, rgb: &[u8]) -> Result<(), MovieError> {
        use opencv::prelude::*;
        let want = (self.width * self.height * 3) as usize;
        if rgb.len() != want {
            return Err(MovieError::Size {
                got_w: rgb.len() / 3 / self.height.max(1) as usize,
                got_h: self.height as usize,
                want_w: self.width as usize,
                want_h: self.height as usize,
            });
        }
        let video = |e: opencv::Error| MovieError::Video {
            path: self.path.clone(),
            message: e.message,
        };
        let bgr: Vec<u8> = rgb
            .chunks_exact(3)
            .flat_map(|p| [p[2], p[1], p[0]])
            .collect();
        let flat = opencv::core::Mat::new_rows_cols_with_data(
            self.height as i32,
            (self.width * 3) as i32,
            &bgr,
        )
        .map_err(video)?;
        let mat = flat.reshape(3, self.height as i32).map_err(video)?;
        self.writer.write(&mat).map_err(video)
    }

    /// Completes the file.
    pub fn finish(mut self) -> Result<(), MovieError> {
        use opencv::prelude::*;
        let path = self.path.clone();
        self.writer.release().map_err(|e| MovieError::Video {
            path,
            message: e.message,
        })
    }
}

#[cfg(feature = "video")]
impl FrameSink for AviWriter {
    fn write_frame(&mut self, frame: &Array2<u8>) -> Result<(), MovieError> {
        use opencv::prelude::*;
        let data = check_size(frame, self.width, self.height)?;
        let video = |e: opencv::Error| MovieError::Video {
            path: self.path.clone(),
            message: e.message,
        };
        let grey =
            opencv::core::Mat::new_rows_cols_with_data(self.height as i32, self.width as i32, data)
                .map_err(video)?;
        self.writer.write(&grey).map_err(video)
    }

    fn finish(mut self: Box<Self>) -> Result<(), MovieError> {
        use opencv::prelude::*;
        let path = self.path.clone();
        self.writer.release().map_err(|e| MovieError::Video {
            path,
            message: e.message,
        })
    }
}
