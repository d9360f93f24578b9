//! The film: per-pixel accumulation of linear RGB radiance and image output.
//!
//! Samples are summed per pixel together with their count, so a partially rendered image is
//! still normalised correctly per pixel. Output goes to PNG (exposure, sRGB transfer, 8 bits,
//! clamped) or OpenEXR (linear 32-bit float RGB), through [`output`]: a regular file by way of
//! a temporary file in the destination folder that is renamed into place only when it is
//! complete (a failed or interrupted write never leaves a broken file behind), a device or FIFO
//! written in place, never replaced.

pub mod output;
pub mod state;

use crate::error::{Error, Result};
use glam::{DVec3, Vec3};
use std::path::Path;

/// Accumulated radiance of a `width × height` image, row-major from the top-left pixel.
#[derive(Debug, Clone)]
pub struct Film {
    pub width: u32,
    pub height: u32,
    /// Sum of the samples of each pixel, in f64: a pixel's sum is then the same (to far below
    /// an f32 mean's last bit) in whatever groups its samples were added — passes, a render's
    /// parts merged ([`state`]), a render resumed.
    pub sum: Vec<DVec3>,
    /// Number of samples of each pixel (the finite ones: those in `sum`).
    pub count: Vec<u32>,
    /// Number of samples rendered of each pixel, the non-finite ones included: its samples
    /// from the first sample number of the render on ([`state`]).
    pub done: Vec<u32>,
    /// Per pixel: running mean and sum of squared deviations of the samples' luminance
    /// (Welford's algorithm).
    pub luminance: Vec<Welford>,
    /// Per pixel: the same statistics per R, G, B channel (for the variance image); empty if
    /// the film was made without them.
    pub channels: Vec<Welford3>,
}

/// Welford's online mean and variance of `T` (a number, or a vector per channel): for each new
/// x, n += 1, δ = x − mean, mean += δ/n, m2 += δ·(x − mean); the sample variance is
/// m2/(n − 1).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RunningStats<T> {
    pub n: u32,
    pub mean: T,
    pub m2: T,
}

/// Running statistics of one value (the samples' luminance).
pub type Welford = RunningStats<f64>;

/// Running statistics of the three channels at once.
pub type Welford3 = RunningStats<glam::DVec3>;

impl<T> RunningStats<T>
where
    T: Copy
        + Default
        + std::ops::Add<Output = T>
        + std::ops::Sub<Output = T>
        + std::ops::Mul<Output = T>
        + std::ops::Mul<f64, Output = T>
        + std::ops::Div<f64, Output = T>
        + std::ops::AddAssign,
{
    #[inline]
    pub fn add(&mut self, x: T) {
        self.n += 1;
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (x - self.mean);
    }

    /// Merges the statistics of a later batch of samples (Chan et al.'s parallel update:
    /// δ = mean_b − mean_a, n = n_a + n_b, mean = mean_a + δ n_b/n,
    /// m2 = m2_a + m2_b + δ² n_a n_b / n).
    pub fn merge(&mut self, b: &Self) {
        if b.n == 0 {
            return;
        }
        if self.n == 0 {
            *self = *b;
            return;
        }
        let n = (self.n + b.n) as f64;
        let d = b.mean - self.mean;
        self.mean += d * b.n as f64 / n;
        self.m2 += b.m2 + d * d * self.n as f64 * b.n as f64 / n;
        self.n += b.n;
    }

    /// The unbiased sample variance s² = m2/(n − 1) (0 for fewer than two samples).
    pub fn sample_variance(&self) -> T {
        if self.n < 2 {
            T::default()
        } else {
            self.m2 / (self.n - 1) as f64
        }
    }

    /// The variance of the mean of the samples, s²/n: how noisy the pixel value is.
    pub fn variance_of_mean(&self) -> T {
        if self.n < 2 {
            T::default()
        } else {
            self.sample_variance() / self.n as f64
        }
    }
}

/// Sums for the mean and variance of a short run of samples without a division per sample (the
/// render loop's per-tile accumulator): the sums of `x − K` and `(x − K)²`, shifted by the
/// first sample `K` so that they do not cancel catastrophically ("shifted data" algorithm);
/// [`stats`](Self::stats) turns them into [`RunningStats`] (mean = K + Σ/n,
/// m2 = Σ² − (Σ)²/n), which merge across tiles and passes.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ShiftedSums<T> {
    pub n: u32,
    shift: T,
    sum: T,
    sum_sq: T,
}

impl<T> ShiftedSums<T>
where
    T: Copy + std::ops::Sub<Output = T> + std::ops::Mul<Output = T> + std::ops::AddAssign,
{
    #[inline]
    pub fn add(&mut self, x: T) {
        if self.n == 0 {
            self.shift = x;
        }
        self.n += 1;
        let d = x - self.shift;
        self.sum += d;
        self.sum_sq += d * d;
    }
}

impl ShiftedSums<glam::Vec4> {
    /// A run of samples (R, G, B, luminance) in f32 lanes as f64 statistics of the luminance.
    /// (The render loop's per-pass runs are a few samples long, so f32 sums of their shifted
    /// values lose nothing that matters to a variance.)
    pub fn stats_luminance(&self) -> Welford {
        ShiftedSums {
            n: self.n,
            shift: self.shift.w as f64,
            sum: self.sum.w as f64,
            sum_sq: self.sum_sq.w as f64,
        }
        .stats()
    }

    /// The same run as f64 statistics of the three channels.
    pub fn stats_channels(&self) -> Welford3 {
        let wide = |v: glam::Vec4| v.truncate().as_dvec3();
        ShiftedSums {
            n: self.n,
            shift: wide(self.shift),
            sum: wide(self.sum),
            sum_sq: wide(self.sum_sq),
        }
        .stats()
    }
}

impl<T> ShiftedSums<T>
where
    T: Copy
        + Default
        + ClampNegative
        + std::ops::Add<Output = T>
        + std::ops::Sub<Output = T>
        + std::ops::Mul<Output = T>
        + std::ops::Div<f64, Output = T>
        + std::ops::AddAssign,
{
    /// The run as mean and sum of squared deviations.
    pub fn stats(&self) -> RunningStats<T> {
        if self.n == 0 {
            return RunningStats::default();
        }
        let n = self.n as f64;
        RunningStats {
            n: self.n,
            mean: self.shift + self.sum / n,
            // Rounding may leave a tiny negative value where all samples are equal.
            m2: (self.sum_sq - self.sum * self.sum / n).clamp_negative(),
        }
    }
}

/// Negative components to zero.
pub trait ClampNegative {
    fn clamp_negative(self) -> Self;
}

impl ClampNegative for f64 {
    fn clamp_negative(self) -> Self {
        self.max(0.0)
    }
}

impl ClampNegative for glam::DVec3 {
    fn clamp_negative(self) -> Self {
        self.max(glam::DVec3::ZERO)
    }
}

impl Film {
    /// An empty film, with the per-channel statistics of the variance image if `channels`.
    /// Its buffers (≈ 40 bytes a pixel, 96 with the channels' statistics: 10 or 25 MiB at
    /// 512×512) are filled by the current rayon pool's threads together: the first touch of
    /// fresh memory is a page fault per 4 KiB, and on a VM those cost microseconds each.
    pub fn new(width: u32, height: u32, channels: bool) -> Self {
        use rayon::iter::{repeat_n, ParallelIterator};
        let n = width as usize * height as usize;
        Film {
            width,
            height,
            sum: repeat_n(DVec3::ZERO, n).collect(),
            count: repeat_n(0, n).collect(),
            done: repeat_n(0, n).collect(),
            luminance: repeat_n(Welford::default(), n).collect(),
            channels: repeat_n(Welford3::default(), if channels { n } else { 0 }).collect(),
        }
    }

    /// Whether the film keeps the per-channel statistics (made with `channels`).
    pub fn keeps_channels(&self) -> bool {
        self.channels.len() == self.luminance.len()
    }

    /// Per pixel and channel, the variance of the pixel's value (s²/n): the variance image;
    /// `None` for a film made without the channels' statistics.
    pub fn variance_image(&self) -> Option<Vec<Vec3>> {
        self.keeps_channels().then(|| {
            self.channels
                .iter()
                .map(|w| w.variance_of_mean().as_vec3())
                .collect()
        })
    }

    /// The image's mean variance: the mean over pixels of the variance of each pixel's value
    /// (the sample variance of its luminance samples over their count, s²/n).
    pub fn mean_variance(&self) -> f64 {
        let n = self.luminance.len().max(1) as f64;
        self.luminance
            .iter()
            .map(Welford::variance_of_mean)
            .sum::<f64>()
            / n
    }

    /// The mean of each pixel's samples (black where a pixel has none).
    pub fn pixels(&self) -> Vec<Vec3> {
        self.sum
            .iter()
            .zip(&self.count)
            .map(|(&s, &c)| mean_of(s, c))
            .collect()
    }

    /// The mean of the whole image (of each pixel's mean).
    pub fn mean(&self) -> Vec3 {
        let px = self.pixels();
        let sum = px.iter().fold(glam::DVec3::ZERO, |a, p| a + p.as_dvec3());
        (sum / px.len().max(1) as f64).as_vec3()
    }
}

/// A pixel's mean, sum / n (black for no sample), rounded once to f32.
#[inline]
pub fn mean_of(sum: DVec3, n: u32) -> Vec3 {
    if n == 0 {
        Vec3::ZERO
    } else {
        (sum / n as f64).as_vec3()
    }
}

/// The image formats specula writes, chosen by the file extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Png,
    Exr,
}

impl Format {
    /// The format for `path`'s extension (`.png` or `.exr`, case-insensitive).
    pub fn from_path(path: &Path) -> Result<Format> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .as_deref()
        {
            Some("png") => Ok(Format::Png),
            Some("exr") => Ok(Format::Exr),
            _ => Err(Error::invalid(format!(
                "{}: unknown output format (use a .png or .exr file name)",
                path.display()
            ))),
        }
    }
}

/// Options of the PNG tone mapping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PngOptions {
    /// Exposure in stops: pixel values are multiplied by 2^exposure before encoding.
    pub exposure: f32,
}

impl Default for PngOptions {
    fn default() -> Self {
        PngOptions { exposure: 0.0 }
    }
}

/// The sRGB transfer function (IEC 61966-2-1) from linear to encoded, for `x` in [0, 1]:
/// 12.92 x below 0.0031308, else 1.055 x^(1/2.4) − 0.055.
pub fn srgb_encode(x: f32) -> f32 {
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// The inverse sRGB transfer, from encoded to linear: x/12.92 below 0.04045, else
/// ((x + 0.055)/1.055)^2.4.
pub fn srgb_decode(x: f32) -> f32 {
    if x <= 0.040_45 {
        x / 12.92
    } else {
        ((x + 0.055) / 1.055).powf(2.4)
    }
}

/// Encodes linear RGB pixels as 8-bit sRGB: scale by 2^exposure, clamp to [0, 1], apply the
/// sRGB transfer and round.
pub fn to_srgb8(pixels: &[Vec3], opts: PngOptions) -> Vec<u8> {
    let scale = opts.exposure.exp2();
    let mut out = Vec::with_capacity(pixels.len() * 3);
    for p in pixels {
        for c in (*p * scale).to_array() {
            let c = if c.is_finite() {
                c.clamp(0.0, 1.0)
            } else {
                0.0
            };
            out.push((srgb_encode(c) * 255.0 + 0.5) as u8);
        }
    }
    out
}

/// What an image file records about its render (the EXR header attribute `specula`; PNG has
/// none).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Metadata {
    /// `Some(what was rendered)` when the render was interrupted.
    pub partial: Option<String>,
    pub spp: u32,
    pub seed: u64,
}

/// Writes `pixels` (`width × height`, linear RGB) to `path` in the format of its extension.
/// The file appears only once it is complete.
pub fn write_image(
    path: &Path,
    width: u32,
    height: u32,
    pixels: &[Vec3],
    png: PngOptions,
) -> Result<()> {
    write_image_with(path, width, height, pixels, png, &Metadata::default())
}

/// [`write_image`] with render metadata in the EXR header.
pub fn write_image_with(
    path: &Path,
    width: u32,
    height: u32,
    pixels: &[Vec3],
    png: PngOptions,
    meta: &Metadata,
) -> Result<()> {
    let format = Format::from_path(path)?;
    assert_eq!(
        pixels.len(),
        width as usize * height as usize,
        "pixel buffer size"
    );
    output::write_output(path, |w| match format {
        Format::Png => write_png(w, path, width, height, pixels, png),
        Format::Exr => write_exr(w, path, width, height, pixels, meta),
    })
}

/// Writes `bytes` to `path` as [`output::write_output`] does: a regular file through a
/// temporary file next to it that is renamed into place, so `path` is either complete or as it
/// was; a device or FIFO written in place.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    output::write_bytes(path, bytes)
}

fn write_png(
    w: &mut dyn output::WriteSeek,
    path: &Path,
    width: u32,
    height: u32,
    pixels: &[Vec3],
    opts: PngOptions,
) -> Result<()> {
    use image::ImageEncoder;
    use std::io::Write;
    let bytes = to_srgb8(pixels, opts);
    let mut buffered = std::io::BufWriter::new(w);
    image::codecs::png::PngEncoder::new(&mut buffered)
        .write_image(&bytes, width, height, image::ExtendedColorType::Rgb8)
        .map_err(|e| match e {
            image::ImageError::IoError(io) => Error::io(path, io),
            other => Error::invalid(format!("{}: {other}", path.display())),
        })?;
    buffered.flush().map_err(|e| Error::io(path, e))
}

fn write_exr(
    w: &mut dyn output::WriteSeek,
    path: &Path,
    width: u32,
    height: u32,
    pixels: &[Vec3],
    meta: &Metadata,
) -> crate::error::Result<()> {
    use exr::prelude::*;
    let wd = width as usize;
    let channels = SpecificChannels::rgb(|pos: Vec2<usize>| {
        let p = pixels[pos.y() * wd + pos.x()];
        (p.x, p.y, p.z)
    });
    // Tiles in increasing order: with the crate's default (unspecified order) its threads
    // write the tiles as they finish compressing, so the same pixels made different files.
    let encoding = Encoding {
        line_order: LineOrder::Increasing,
        ..Encoding::FAST_LOSSLESS
    };
    let layer = Layer::new(
        (wd, height as usize),
        LayerAttributes::default(),
        encoding,
        channels,
    );
    let mut image = Image::from_layer(layer);
    // One text attribute holding every field: the exr crate keeps custom attributes in a hash
    // map, so several attributes would be written in a different order on each run and the
    // files would not be byte-identical.
    let mut fields = vec![
        format!("software=specula {}", env!("CARGO_PKG_VERSION")),
        format!("spp={}", meta.spp),
        format!("seed={}", meta.seed),
        format!("complete={}", meta.partial.is_none()),
    ];
    if let Some(p) = &meta.partial {
        fields.push(format!("partial={p}"));
    }
    image.attributes.other.insert(
        Text::from(METADATA_ATTRIBUTE),
        AttributeValue::Text(Text::from(fields.join("; ").as_str())),
    );
    image.write().to_unbuffered(w).map_err(|e| match e {
        exr::error::Error::Io(io) => crate::error::Error::io(path, io),
        other => crate::error::Error::invalid(format!("{}: {other}", path.display())),
    })
}

/// The EXR header attribute in which specula records its render: `key=value` fields separated
/// by `; ` (software, spp, seed, complete, and partial for an interrupted render).
pub const METADATA_ATTRIBUTE: &str = "specula";

/// Reads the fields of the [`METADATA_ATTRIBUTE`] of an EXR file written by specula, as
/// `("specula:KEY", value)` pairs.
pub fn read_exr_metadata(path: &Path) -> crate::error::Result<Vec<(String, String)>> {
    let meta = exr::meta::MetaData::read_from_file(path, false)
        .map_err(|e| crate::error::Error::parse(path, None, format!("cannot read EXR: {e}")))?;
    let mut out = Vec::new();
    for header in &meta.headers {
        for (k, v) in header
            .shared_attributes
            .other
            .iter()
            .chain(header.own_attributes.other.iter())
        {
            if let exr::meta::attribute::AttributeValue::Text(t) = v {
                if k.eq(METADATA_ATTRIBUTE) {
                    for field in t.to_string().split("; ") {
                        if let Some((key, value)) = field.split_once('=') {
                            out.push((format!("specula:{key}"), value.to_string()));
                        }
                    }
                }
            }
        }
    }
    out.sort();
    out.dedup();
    Ok(out)
}

/// Reads a linear RGB OpenEXR image (first layer), e.g. to compare renders.
pub fn read_exr(path: &Path) -> crate::error::Result<(u32, u32, Vec<Vec3>)> {
    use exr::prelude::*;
    let image = read_first_rgba_layer_from_file(
        path,
        |res, _| (res.width(), vec![Vec3::ZERO; res.width() * res.height()]),
        |(w, px), pos, (r, g, b, _a): (f32, f32, f32, f32)| {
            px[pos.y() * *w + pos.x()] = Vec3::new(r, g, b)
        },
    )
    .map_err(|e| crate::error::Error::parse(path, None, format!("cannot read EXR: {e}")))?;
    let size = image.layer_data.size;
    Ok((
        size.width() as u32,
        size.height() as u32,
        image.layer_data.channel_data.pixels.1,
    ))
}

/// Writes 0 over every component of `pixels` that is not finite, and returns how many there
/// were: what specula writes holds no infinity or NaN (a PNG would show them black, an EXR
/// carry them on to whatever reads it), and says how many it replaced.
pub fn zero_non_finite(pixels: &mut [Vec3]) -> u64 {
    let mut count = 0;
    for p in pixels {
        for c in p.as_mut() {
            if !c.is_finite() {
                *c = 0.0;
                count += 1;
            }
        }
    }
    count
}

#[cfg(test)]
mod tests;
