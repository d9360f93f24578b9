//! The environment: radiance arriving from infinitely far away, looked up by direction.
//!
//! An [`Environment`] is built once (from a colour, an image in memory, or an OpenEXR /
//! Radiance `.hdr` file), is immutable and `Sync`, and answers [`Environment::radiance`] for
//! any direction without allocating. Lat-long maps can be importance sampled
//! ([`Environment::sample`], [`Environment::pdf`]) for lighting diffuse surfaces.
//!
//! # Conventions
//!
//! World space is right-handed with +Y up. Directions point **from the scene towards the
//! environment** (the direction a ray escapes in). Two image mappings:
//!
//! * [`Mapping::LatLong`] (equirectangular), see [`latlong`]: the top row (v = 0) is +Y, the
//!   bottom row (v = 1) is −Y; the image centre (u = ½, v = ½) looks along −Z, u = ¾ along +X,
//!   u = ¼ along −X, and u = 0 ≡ 1 along +Z (the seam is behind). Seen from inside the sphere
//!   looking along −Z the image is not mirrored.
//! * [`Mapping::Angular`] (Debevec light probe), see [`angular`]: the image centre looks along
//!   −Z, the circle inscribed in the image is +Z, right is +X and up is +Y.
//!
//! Texel (x, y) covers u ∈ [x/w, (x+1)/w], v ∈ [y/h, (y+1)/h] (row 0 at the top, as stored in
//! the file). Lookups are bilinear between texel centres; lat-long maps wrap in u and clamp in
//! v, angular maps clamp in both.
//!
//! Rotation turns the map about +Y by `rotation_deg` (right-hand rule: a positive angle takes
//! −Z towards −X, seen from above counter-clockwise); `intensity` multiplies every texel.
//! Texel values are linear RGB; negative values are clamped to zero, non-finite ones are an
//! error.

use std::fmt;
use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3, Vec3A, Vec4};

use crate::{Error, Result};

use distribution::Distribution2D;

const PI: f32 = std::f32::consts::PI;
const INV_4PI: f32 = 1.0 / (4.0 * PI);

/// How an environment image maps to directions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mapping {
    /// Equirectangular latitude-longitude map (usually twice as wide as high); see [`latlong`].
    #[default]
    LatLong,
    /// Debevec's angular light-probe map (square); see [`angular`].
    Angular,
}

/// Everything needed to load an environment map from a file.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvSettings {
    /// An OpenEXR (`.exr`) or Radiance (`.hdr`, `.pic`) image.
    pub path: PathBuf,
    pub mapping: Mapping,
    /// Rotation about +Y, degrees (right-hand rule: positive takes −Z towards −X).
    pub rotation_deg: f32,
    /// Scalar multiplier on the radiance.
    pub intensity: f32,
}

impl EnvSettings {
    /// A lat-long map, unrotated, at unit intensity.
    pub fn new(path: impl Into<PathBuf>) -> Self {
        EnvSettings {
            path: path.into(),
            mapping: Mapping::LatLong,
            rotation_deg: 0.0,
            intensity: 1.0,
        }
    }
}

/// The equirectangular (latitude-longitude) mapping.
///
/// θ = acos(d.y) ∈ [0, π] is measured from +Y, φ = atan2(d.x, −d.z) ∈ (−π, π] from −Z towards
/// +X, and **u = ½ + φ / 2π, v = θ / π**. So v = 0 (the top row) is +Y, the image centre
/// (u = ½) looks along −Z, u = ¾ along +X, u = 0 ≡ 1 along +Z.
pub mod latlong {
    use super::PI;
    use glam::{Vec2, Vec3};

    /// Direction (any length > 0) → (u, v) ∈ [0, 1]². θ is taken as atan2(√(x² + z²), y),
    /// which is accurate at the poles (unlike acos), both angles by the crate's polynomial `atan2`.
    #[inline(always)]
    pub fn dir_to_uv(d: Vec3) -> Vec2 {
        let phi = super::atan2(d.x, -d.z);
        let theta = super::atan2((d.x * d.x + d.z * d.z).sqrt(), d.y);
        Vec2::new(0.5 + phi * (0.5 / PI), theta * (1.0 / PI))
    }

    /// (u, v) → unit direction: φ = 2π (u − ½), θ = π v,
    /// d = (sin θ sin φ, cos θ, −sin θ cos φ).
    pub fn uv_to_dir(uv: Vec2) -> Vec3 {
        let (sin_phi, cos_phi) = (2.0 * PI * (uv.x - 0.5)).sin_cos();
        let (sin_theta, cos_theta) = (PI * uv.y).sin_cos();
        Vec3::new(sin_theta * sin_phi, cos_theta, -sin_theta * cos_phi)
    }
}

/// Debevec's angular map ("light probe") mapping.
///
/// From Paul Debevec's light probe page (<https://www.pauldebevec.com/Probes/>): with image
/// coordinates (a, b) ∈ [−1, 1]² centred on the image, a direction (Dx, Dy, Dz) lies at
/// **(a, b) = (Dx·r, Dy·r), r = (1/π)·acos(−Dz) / √(Dx² + Dy²)**: the image centre looks
/// straight forward (−Z), the distance from the centre is proportional to the angle from
/// forward (θ = π·√(a² + b²)), and the circumference of the inscribed circle is straight back
/// (+Z). (The page's formula is written with acos(Dz); its prose puts "forward" at −Z, which
/// needs acos(−Dz) — we follow the prose.) +a is right (+X), +b is up (+Y), and in image
/// coordinates **u = (1 + a)/2, v = (1 − b)/2** (rows go down).
pub mod angular {
    use super::PI;
    use glam::{Vec2, Vec3};

    /// Direction (any length > 0) → (u, v) ∈ [0, 1]², inside the inscribed disk.
    #[inline]
    pub fn dir_to_uv(d: Vec3) -> Vec2 {
        let s = (d.x * d.x + d.y * d.y).sqrt();
        let r = super::atan2(s, -d.z) * (1.0 / PI); // angle from −Z, in [0, 1]
        let (a, b) = if s > 0.0 {
            (d.x / s * r, d.y / s * r)
        } else {
            (r, 0.0)
        };
        Vec2::new(0.5 * (1.0 + a), 0.5 * (1.0 - b))
    }

    /// (u, v) → unit direction, `None` outside the inscribed disk.
    pub fn uv_to_dir(uv: Vec2) -> Option<Vec3> {
        let (a, b) = (2.0 * uv.x - 1.0, 1.0 - 2.0 * uv.y);
        let r = a.hypot(b);
        if r > 1.0 || !r.is_finite() {
            return None;
        }
        if r == 0.0 {
            return Some(Vec3::NEG_Z);
        }
        let (sin_theta, cos_theta) = (PI * r).sin_cos();
        Some(Vec3::new(sin_theta * a / r, sin_theta * b / r, -cos_theta))
    }
}

/// `atan2(y, x)` in [−π, π], to within 4·10⁻⁷ rad (the polynomial's 1.3·10⁻⁷ plus f32
/// rounding; an ulp of π is 2.4·10⁻⁷): the octant is
/// reduced to a = min(|x|, |y|) / max(|x|, |y|) ∈ [0, 1], where
/// atan(a) ≈ a·P(a²) with P a degree-7 polynomial fitted to minimise the largest error on
/// [0, 1] (fitted for specula by iteratively reweighted least squares; the test measures the
/// error against libm); then atan2 = π/2 − atan(a) when
/// |y| > |x|, π − that when x < 0, and the sign of y. atan2(0, 0) = 0. libm's `atan2f` costs
/// several times more and is called for every environment lookup.
///
/// Branch-free (the cases are selects) and without `mul_add` (a libm call without FMA in the
/// target, baseline x86-64), so that a loop of lookups vectorises: Estrin's scheme for the
/// polynomial, a shorter dependency chain than Horner's. NaN in either argument gives NaN.
#[inline(always)]
pub(crate) fn atan2(y: f32, x: f32) -> f32 {
    let c = ATAN_COEFFICIENTS;
    let (ax, ay) = (x.abs(), y.abs());
    let steep = ay > ax;
    let (lo, hi) = if steep { (ax, ay) } else { (ay, ax) };
    let both_zero = (ax == 0.0) & (ay == 0.0);
    let a = lo / if both_zero { 1.0 } else { hi };
    let s = a * a;
    let (s2, s4) = (s * s, s * s * s * s);
    let p01 = c[0] + c[1] * s;
    let p23 = c[2] + c[3] * s;
    let p45 = c[4] + c[5] * s;
    let p67 = c[6] + c[7] * s;
    let p = (p01 + p23 * s2) + (p45 + p67 * s2) * s4;
    let mut r = a * p;
    r = if steep {
        std::f32::consts::FRAC_PI_2 - r
    } else {
        r
    };
    r = if x < 0.0 { PI - r } else { r };
    if both_zero {
        0.0
    } else {
        r.copysign(y)
    }
}

/// The coefficients of [`atan2`]'s polynomial: atan(a) ≈ a·Σ C_k a^(2k) on [0, 1].
const ATAN_COEFFICIENTS: [f32; 8] = [
    0.999_999_34,
    -0.333_298_6,
    0.199_465_65,
    -0.139_086_26,
    0.096_421_89,
    -0.055_912_214,
    0.021_862_881,
    -0.004_054_546,
];

/// A linear-RGB image held in memory, row 0 at the top. Every texel is finite and ≥ 0.
///
/// Texels are stored as four floats (R, G, B, 0: 16 bytes) so that a texel is one SIMD load
/// for the bilinear lerps, and one channel one gathered float for the block lookups.
#[derive(Clone, PartialEq)]
pub struct EnvImage {
    width: usize,
    height: usize,
    /// `width` and `height` as f32, for the lookups.
    size: Vec2,
    texels: Vec<[f32; 4]>,
}

impl fmt::Debug for EnvImage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "EnvImage({}x{})", self.width, self.height)
    }
}

/// Largest image accepted (2²⁸ texels, 4 GiB as the lookups store them), so that a corrupt
/// header cannot ask for an absurd allocation, and so that a texel's index fits an `i32`
/// ([`LatLongBlock`] computes them in 32-bit lanes).
const MAX_TEXELS: usize = 1 << 28;

impl EnvImage {
    /// An image from row-major texels (row 0 at the top). Errors if the size does not match,
    /// is empty, or a texel is not finite; negative components are clamped to zero.
    pub fn new(width: usize, height: usize, texels: Vec<Vec3>) -> Result<Self> {
        let image = Self::checked(width, height, texels).map_err(Error::invalid)?;
        Ok(image)
    }

    /// An image whose texel (x, y) is `f(x, y)`.
    pub fn from_fn(
        width: usize,
        height: usize,
        mut f: impl FnMut(usize, usize) -> Vec3,
    ) -> Result<Self> {
        let texels = (0..height)
            .flat_map(|y| (0..width).map(move |x| (x, y)))
            .map(|(x, y)| f(x, y))
            .collect();
        Self::new(width, height, texels)
    }

    /// Reads an OpenEXR (`.exr`: the first layer with R, G, B channels; f16, f32 or u32
    /// samples; alpha ignored) or Radiance (`.hdr`, `.pic`) image. Every failure is an error
    /// naming the file: missing or unreadable, unknown extension, corrupt or truncated content,
    /// a non-finite texel.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let format = ImageFileFormat::from_path(path)?;
        let file = File::open(path).map_err(|e| Error::io(path, e))?;
        let reader = BufReader::new(file);
        let decoded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match format {
            ImageFileFormat::Exr => decode_exr(reader),
            ImageFileFormat::Hdr => decode_hdr(reader),
        }));
        let (width, height, texels) = match decoded {
            Ok(result) => result.map_err(|msg| Error::parse(path, None, msg))?,
            Err(_) => {
                return Err(Error::parse(
                    path,
                    None,
                    "the image decoder failed on this file",
                ))
            }
        };
        Self::checked(width, height, texels).map_err(|msg| Error::parse(path, None, msg))
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    /// Texel (x, y), row 0 at the top; `None` outside the image.
    pub fn texel(&self, x: usize, y: usize) -> Option<Vec3> {
        (x < self.width && y < self.height)
            .then(|| Vec4::from_array(self.texels[y * self.width + x]).truncate())
    }

    fn checked(width: usize, height: usize, texels: Vec<Vec3>) -> Result<Self, String> {
        if width == 0 || height == 0 {
            return Err(format!("image has no texels ({width}x{height})"));
        }
        let count = width.checked_mul(height).filter(|&n| n <= MAX_TEXELS);
        let Some(count) = count else {
            return Err(format!(
                "{width}x{height} image is larger than the {MAX_TEXELS} texels accepted"
            ));
        };
        if count != texels.len() {
            return Err(format!(
                "{width}x{height} image needs {count} texels, got {}",
                texels.len()
            ));
        }
        if let Some(i) = texels.iter().position(|t| !t.is_finite()) {
            let (x, y) = (i % width, i / width);
            return Err(format!("texel ({x}, {y}) is not finite: {}", texels[i]));
        }
        Ok(EnvImage {
            width,
            height,
            size: Vec2::new(width as f32, height as f32),
            texels: texels
                .into_iter()
                .map(|t| t.max(Vec3::ZERO).extend(0.0).to_array())
                .collect(),
        })
    }

    /// Bilinear interpolation between texel centres at (u, v); wraps in u if `wrap_u`, clamps
    /// otherwise, and clamps in v. Expects finite (u, v) in about [0, 1]² (what the mappings
    /// give); anything else is clamped to the image.
    #[inline]
    fn bilinear(&self, uv: Vec2, wrap_u: bool) -> Vec3 {
        self.fetch(&self.taps(uv * self.size - 0.5, wrap_u)).into()
    }

    /// The taps of [`bilinear`](Self::bilinear) at texel coordinates `p = uv · size − ½`
    /// (scale 1).
    #[inline]
    fn taps(&self, p: Vec2, wrap_u: bool) -> Taps {
        let (w, h) = (self.width as i64, self.height as i64);
        // floor(p) for p ≥ −1 without libm's floorf (baseline x86-64 has no roundss): shift by
        // one, truncate, shift back. `as` saturates, so huge or NaN inputs stay in range.
        let (xi, yi) = ((p.x + 1.0) as i32 as i64 - 1, (p.y + 1.0) as i32 as i64 - 1);
        let (tx, ty) = (p.x - xi as f32, p.y - yi as f32);
        let (x0, x1) = if wrap_u {
            let x0 = if (0..w).contains(&xi) {
                xi
            } else {
                xi.rem_euclid(w)
            };
            (x0, if x0 + 1 == w { 0 } else { x0 + 1 })
        } else {
            (xi.clamp(0, w - 1), (xi + 1).clamp(0, w - 1))
        };
        let (y0, y1) = (yi.clamp(0, h - 1), (yi + 1).clamp(0, h - 1));
        // In range of i32: an image has at most `MAX_TEXELS` texels.
        Taps {
            x0: x0 as i32,
            x1: x1 as i32,
            y0: y0 as i32,
            y1: y1 as i32,
            tx,
            ty,
            scale: 1.0,
        }
    }

    /// The bilinear blend of the four texels of `tap` ([`tap_texels`](Self::tap_texels)), times
    /// its scale.
    #[inline]
    fn fetch(&self, tap: &Taps) -> Vec3A {
        let [a, b, c, d] = self.tap_texels(tap).map(Vec4::from_array);
        let (top, bottom) = (a.lerp(b, tap.tx), c.lerp(d, tap.tx));
        Vec3A::from_vec4(tap.scale * top.lerp(bottom, tap.ty))
    }

    /// The four texels of `tap` — (x0, y0), (x1, y0), (x0, y1), (x1, y1). Columns and rows are
    /// clamped to the image once more, in integers (taps computed from f32 texel coordinates
    /// are not exact beyond 2²⁴ texels a side), and the index to the texels.
    #[inline(always)]
    fn tap_texels(&self, tap: &Taps) -> [[f32; 4]; 4] {
        let (w, h) = (self.width, self.height);
        let row = |y: i32| (y as u32 as usize).min(h - 1) * w;
        let column = |x: i32| (x as u32 as usize).min(w - 1);
        let (r0, r1) = (row(tap.y0), row(tap.y1));
        let (c0, c1) = (column(tap.x0), column(tap.x1));
        let at = |k: usize| self.texel_at(k);
        [at(r0 + c0), at(r0 + c1), at(r1 + c0), at(r1 + c1)]
    }

    /// Texel `k` of the row-major texels, the index clamped to the last one: a guard, which
    /// also spares the loops of lookups their bounds checks.
    #[inline(always)]
    fn texel_at(&self, k: usize) -> [f32; 4] {
        self.texels[k.min(self.texels.len().saturating_sub(1))]
    }
}

#[derive(Debug, Clone, Copy)]
enum ImageFileFormat {
    Exr,
    Hdr,
}

impl ImageFileFormat {
    fn from_path(path: &Path) -> Result<Self> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("exr") => Ok(ImageFileFormat::Exr),
            Some("hdr") | Some("pic") => Ok(ImageFileFormat::Hdr),
            other => Err(Error::invalid(format!(
                "{}: unknown environment map format {}; expected .exr or .hdr",
                path.display(),
                other.map_or("(no extension)".to_string(), |e| format!("'.{e}'")),
            ))),
        }
    }
}

type Decoded = (usize, usize, Vec<Vec3>);

fn decode_exr(reader: BufReader<File>) -> Result<Decoded, String> {
    use exr::prelude::{read, ReadChannels, ReadLayers};
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgba_channels(
            |size, _channels| {
                let (w, h) = (size.width(), size.height());
                let n = w.checked_mul(h).filter(|&n| n <= MAX_TEXELS).unwrap_or(0);
                (w, h, vec![Vec3::ZERO; n])
            },
            |(w, _, texels): &mut (usize, usize, Vec<Vec3>),
             pos,
             (r, g, b, _a): (f32, f32, f32, f32)| {
                if let Some(t) = texels.get_mut(pos.y() * *w + pos.x()) {
                    *t = Vec3::new(r, g, b);
                }
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(reader)
        .map_err(|e| format!("cannot read OpenEXR image: {e}"))?;
    let (w, h, texels) = image.layer_data.channel_data.pixels;
    if texels.len() != w * h {
        return Err(format!("OpenEXR image too large ({w}x{h})"));
    }
    Ok((w, h, texels))
}

fn decode_hdr(reader: BufReader<File>) -> Result<Decoded, String> {
    let decoded = image::ImageReader::with_format(reader, image::ImageFormat::Hdr)
        .decode()
        .map_err(|e| format!("cannot read Radiance HDR image: {e}"))?;
    let rgb = decoded.into_rgb32f();
    let (w, h) = (rgb.width() as usize, rgb.height() as usize);
    let texels = rgb.pixels().map(|p| Vec3::new(p[0], p[1], p[2])).collect();
    Ok((w, h, texels))
}

/// One importance sample of the environment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvSample {
    /// Unit world direction towards the environment.
    pub dir: Vec3,
    /// [`Environment::radiance`] in `dir`.
    pub radiance: Vec3,
    /// Solid-angle density of `dir`, equal to [`Environment::pdf`]`(dir)`; positive and finite.
    pub pdf: f32,
}

/// Radiance from infinitely far away. Built once; cheap, allocation-free lookups.
#[derive(Debug, Clone)]
pub enum Environment {
    /// The same linear-RGB radiance in every direction (a background colour; black = none).
    Constant(Vec3),
    /// An image mapped onto the sphere of directions.
    Map(EnvMap),
}

impl Default for Environment {
    fn default() -> Self {
        Environment::Constant(Vec3::ZERO)
    }
}

/// Directions per block of [`Environment::radiance_many`].
pub const LOOKUP_BLOCK: usize = 64;

/// An image environment: the image, its mapping and orientation, and its sampling tables.
#[derive(Debug, Clone)]
pub struct EnvMap {
    image: EnvImage,
    mapping: Mapping,
    rotation_deg: f32,
    intensity: f32,
    /// (sin, cos) of the rotation.
    rotation: (f32, f32),
    sampler: Sampler,
    /// The vector instructions [`Environment::radiance_many`] runs on (detected once).
    simd: pulp::Arch,
}

/// 2²³: a whole number 0 ≤ v < 2²³ plus this is exact, with v in the low bits of its mantissa.
const WHOLE_BIAS: f32 = 8_388_608.0;

/// A whole number 0 ≤ v < [`WHOLE_BIAS`] (a texel column or row) as an integer: the bits of
/// v + 2²³ minus those of 2²³. Exact, and two vector instructions where `as`, with its
/// saturation and NaN rules, costs several.
#[inline(always)]
fn whole_to_i32(v: f32) -> i32 {
    (v + WHOLE_BIAS).to_bits() as i32 - WHOLE_BIAS.to_bits() as i32
}

/// Images up to this many texels a side take [`Environment::radiance_many`]'s block lookups
/// (2²²: [`floor_small`] is exact below it, and [`whole_to_i32`] below 2²³).
const BLOCK_SIDE_LIMIT: f32 = 4_194_304.0;

/// floor(v) for |v| < 2²², exactly: v + 1.5·2²³ lies in [2²³, 2²⁴), where floats are the whole
/// numbers, so the sum rounds v to a nearest whole number r (and r = sum − 1.5·2²³ exactly);
/// then a step down where r > v. Baseline x86-64 has no rounding instruction (`f32::floor` is
/// a libm call there) and `as i32` saturates lane by lane; this is three vector operations.
#[inline(always)]
fn floor_small(v: f32) -> f32 {
    const SHIFT: f32 = 12_582_912.0;
    let r = (v + SHIFT) - SHIFT;
    if r > v {
        r - 1.0
    } else {
        r
    }
}

/// The four texels (columns x0, x1, rows y0, y1) and weights of one bilinear lookup, and the
/// factor on its result (1 for [`EnvImage::bilinear`]; in a lat-long block the intensity, or 0
/// for an invalid direction).
#[derive(Debug, Clone, Copy, Default)]
struct Taps {
    x0: i32,
    x1: i32,
    y0: i32,
    y1: i32,
    tx: f32,
    ty: f32,
    scale: f32,
}

/// A block of lat-long lookups — [`EnvMap::latlong_tap`] and [`EnvImage::fetch`] of each
/// direction — as a [`pulp::WithSimd`] operation: [`pulp::Arch::dispatch`] runs it compiled for
/// the widest vector instructions the CPU has (AVX-512 or AVX2 with FMA, detected at run time;
/// else the baseline's SSE2), where its loops vectorise 16, 8 or 4 lookups wide (the texels
/// gathered). The same arithmetic in every lane and on every path (no FMA contraction), so the
/// result is the same bits on any CPU.
struct LatLongBlock<'a> {
    map: &'a EnvMap,
    /// At most [`LOOKUP_BLOCK`] directions, and their radiance.
    dirs: &'a [Vec3],
    out: &'a mut [Vec3],
}

impl pulp::WithSimd for LatLongBlock<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        const B: usize = LOOKUP_BLOCK;
        // The directions as coordinate arrays padded with +Z, so that the loops below run a
        // whole block: a fixed count of lanes, whole vectors, no remainder.
        let (mut xs, mut ys, mut zs) = ([0.0; B], [0.0; B], [1.0; B]);
        for ((d, x), (y, z)) in self
            .dirs
            .iter()
            .zip(&mut xs)
            .zip(ys.iter_mut().zip(&mut zs))
        {
            (*x, *y, *z) = (d.x, d.y, d.z);
        }
        // The taps, field by field, and the texels' indices: rows and columns are whole
        // numbers within the image (`latlong_tap`), so row · width + column is below the
        // texel count, at most `MAX_TEXELS` = 2²⁸ (`EnvImage::checked`).
        let image = &self.map.image;
        let w = image.width as i32;
        let (mut k00, mut k01, mut k10, mut k11) = ([0i32; B], [0i32; B], [0i32; B], [0i32; B]);
        let (mut tx, mut ty, mut scale) = ([0.0f32; B], [0.0f32; B], [0.0f32; B]);
        for i in 0..B {
            let tap = self.map.latlong_tap(Vec3::new(xs[i], ys[i], zs[i]));
            let (r0, r1) = (tap.y0 * w, tap.y1 * w);
            (k00[i], k01[i], k10[i], k11[i]) = (r0 + tap.x0, r0 + tap.x1, r1 + tap.x0, r1 + tap.x1);
            (tx[i], ty[i], scale[i]) = (tap.tx, tap.ty, tap.scale);
        }
        // The bilinear blends, channel by channel: EnvImage::fetch, lane-parallel.
        if image.texels.is_empty() {
            return;
        }
        let at = |k: i32| image.texel_at(k as u32 as usize);
        let (mut r, mut g, mut b) = ([0.0f32; B], [0.0f32; B], [0.0f32; B]);
        for i in 0..B {
            let (fx, fy, s) = (tx[i], ty[i], scale[i]);
            let [a, p, c, d] = [at(k00[i]), at(k01[i]), at(k10[i]), at(k11[i])];
            let lerp = |u: f32, v: f32, f: f32| u * (1.0 - f) + v * f;
            let blend =
                |u: f32, v: f32, q: f32, t: f32| s * lerp(lerp(u, v, fx), lerp(q, t, fx), fy);
            (r[i], g[i], b[i]) = (
                blend(a[0], p[0], c[0], d[0]),
                blend(a[1], p[1], c[1], d[1]),
                blend(a[2], p[2], c[2], d[2]),
            );
        }
        for (j, o) in self.out.iter_mut().enumerate().take(B) {
            *o = Vec3::new(r[j], g[j], b[j]);
        }
    }
}

/// Importance sampling tables, in the map's own (unrotated) frame: a piecewise-constant
/// density over the lat-long parametrisation, mixed with a uniform-sphere density with weight
/// `uniform_fraction`.
#[derive(Debug, Clone)]
struct Sampler {
    distribution: Option<Distribution2D>,
    uniform_fraction: f32,
}

/// Fraction of samples drawn uniformly for angular maps, whose sampling grid is built by point
/// lookups and could otherwise miss a feature smaller than a grid cell (biasing the estimate).
const ANGULAR_UNIFORM_FRACTION: f32 = 0.1;

impl Environment {
    /// A constant background.
    pub fn constant(radiance: Vec3) -> Self {
        Environment::Constant(radiance)
    }

    /// Loads the image named by `settings` and builds the environment.
    pub fn load(settings: &EnvSettings) -> Result<Self> {
        let image = EnvImage::load(&settings.path)?;
        Self::from_image(
            image,
            settings.mapping,
            settings.rotation_deg,
            settings.intensity,
        )
        .map_err(|e| match e {
            Error::Invalid(msg) => Error::invalid(format!("{}: {msg}", settings.path.display())),
            other => other,
        })
    }

    /// Builds an environment from an image in memory. `intensity` must be finite and ≥ 0 and
    /// `rotation_deg` finite.
    pub fn from_image(
        image: EnvImage,
        mapping: Mapping,
        rotation_deg: f32,
        intensity: f32,
    ) -> Result<Self> {
        if !(intensity.is_finite() && intensity >= 0.0) {
            return Err(Error::invalid(format!(
                "environment intensity must be a finite number >= 0, got {intensity}"
            )));
        }
        if !rotation_deg.is_finite() {
            return Err(Error::invalid(format!(
                "environment rotation must be finite, got {rotation_deg}"
            )));
        }
        let sampler = Sampler::new(&image, mapping);
        Ok(Environment::Map(EnvMap {
            image,
            mapping,
            rotation_deg,
            intensity,
            rotation: rotation_deg.to_radians().sin_cos(),
            sampler,
            simd: pulp::Arch::new(),
        }))
    }

    /// Linear-RGB radiance arriving from direction `dir` (pointing away from the scene; any
    /// length > 0). A zero or non-finite direction gives black.
    pub fn radiance(&self, dir: Vec3) -> Vec3 {
        match self {
            Environment::Constant(c) => *c,
            Environment::Map(map) => {
                if !dir.is_finite() || dir == Vec3::ZERO {
                    return Vec3::ZERO;
                }
                map.radiance_local(map.world_to_local(dir))
            }
        }
    }

    /// [`radiance`](Self::radiance) of every direction of `dirs` into `out` (of the same
    /// length). Lat-long maps (below 2²² texels a side) work in blocks of [`LOOKUP_BLOCK`]:
    /// the bilinear taps of the whole block (rotation, validity, (u, v), texel columns and rows
    /// with their wrapping and clamping, weights), then its bilinear blends (the texels
    /// gathered: independent loads, so that the processor overlaps their cache misses — the
    /// texels of a large map are rarely in cache for scattered directions) are computed as
    /// loops run as wide as the CPU's vectors go, chosen at run time (AVX-512, AVX2 or the
    /// baseline's SSE2; the same bits on each). The result equals `radiance` up to f32
    /// rounding.
    pub fn radiance_many(&self, dirs: &[Vec3], out: &mut [Vec3]) {
        assert_eq!(dirs.len(), out.len(), "one output per direction");
        let map = match self {
            Environment::Constant(c) => return out.fill(*c),
            Environment::Map(map)
                if map.mapping == Mapping::LatLong
                    && map.image.size.max_element() < BLOCK_SIDE_LIMIT =>
            {
                map
            }
            Environment::Map(_) => {
                for (d, o) in dirs.iter().zip(out.iter_mut()) {
                    *o = self.radiance(*d);
                }
                return;
            }
        };
        for (dirs, out) in dirs.chunks(LOOKUP_BLOCK).zip(out.chunks_mut(LOOKUP_BLOCK)) {
            map.simd.dispatch(LatLongBlock { map, dirs, out });
        }
    }

    /// Draws a direction with density roughly proportional to the radiance from two uniform
    /// numbers in [0, 1). Lat-long maps: a texel is chosen with probability proportional to
    /// its (filtered) luminance times its solid angle, then a direction uniformly within the
    /// texel's solid angle (see [`pdf`](Self::pdf)); angular maps: the same on a lat-long grid
    /// of lookups, mixed with 10 % uniform sampling; constant environments: uniformly.
    pub fn sample(&self, u1: f32, u2: f32) -> EnvSample {
        match self {
            Environment::Constant(c) => EnvSample {
                dir: uniform_sphere(u1, u2),
                radiance: *c,
                pdf: INV_4PI,
            },
            Environment::Map(map) => map.sample(u1, u2),
        }
    }

    /// Solid-angle density with which [`sample`](Self::sample) draws `dir`. For a lat-long
    /// texel (i, j) of a `w × h` map chosen with probability P_ij, pdf = P_ij / Ω_ij with
    /// Ω_ij = (2π / w)(cos θ_j − cos θ_{j+1}): piecewise constant in solid angle, the sin θ
    /// Jacobian integrated exactly over each row (so the density stays bounded at the poles).
    pub fn pdf(&self, dir: Vec3) -> f32 {
        match self {
            Environment::Constant(_) => INV_4PI,
            Environment::Map(map) => map.sampler.pdf(map.world_to_local(dir)),
        }
    }

    /// Mean radiance over the sphere of directions, (1/4π) ∫ L(ω) dω, by the midpoint rule on an
    /// equal-area grid at least as fine as the image. For tests and diagnostics (not cheap).
    pub fn mean_radiance(&self) -> Vec3 {
        match self {
            Environment::Constant(c) => *c,
            Environment::Map(map) => {
                let rows = (2 * map.image.height).clamp(64, 2048);
                mean_over_sphere(rows, |d| map.radiance_local(d))
            }
        }
    }
}

impl EnvMap {
    pub fn image(&self) -> &EnvImage {
        &self.image
    }

    pub fn mapping(&self) -> Mapping {
        self.mapping
    }

    pub fn rotation_deg(&self) -> f32 {
        self.rotation_deg
    }

    pub fn intensity(&self) -> f32 {
        self.intensity
    }

    /// The bilinear taps of the lat-long lookup of a world direction: the map's rotation,
    /// [`latlong::dir_to_uv`], texel coordinates p = uv · size − ½, then the four texels around
    /// p, wrapped in u and clamped in v (whole numbers in [0, size), made integers by
    /// [`whole_to_i32`]; the image is below [`BLOCK_SIDE_LIMIT`] texels a side), and the
    /// weights. A zero or non-finite direction gets scale 0 (black) and the taps of the image
    /// centre.
    /// Branch-free, so that [`LatLongBlock`]'s loops over a block of lookups vectorise.
    #[inline(always)]
    fn latlong_tap(&self, d: Vec3) -> Taps {
        let (x, y, z) = (d.x, d.y, d.z);
        let finite = x.is_finite() & y.is_finite() & z.is_finite();
        let null = (x == 0.0) & (y == 0.0) & (z == 0.0);
        let valid = finite & !null;
        let (lx, lz) = self.rotate_to_local(x, z);
        let uv = latlong::dir_to_uv(Vec3::new(lx, y, lz));
        let (u, v) = if valid { (uv.x, uv.y) } else { (0.5, 0.5) };
        let (w, h) = (self.image.size.x, self.image.size.y);
        let (px, py) = (u * w - 0.5, v * h - 0.5);
        let (fx, fy) = (floor_small(px), floor_small(py));
        let (tx, ty) = (px - fx, py - fy);
        // p ∈ [−½, size − ½]: the column left of p is −1 (wrapping to w − 1) up to w − 1.
        let x0 = if fx < 0.0 { fx + w } else { fx };
        let x1 = x0 + 1.0;
        let x1 = if x1 >= w { x1 - w } else { x1 };
        let top = h - 1.0;
        // max(·, 0) then min(·, top), as selects (no NaN here: p is finite).
        let rows = |v: f32| {
            let v = if v > 0.0 { v } else { 0.0 };
            if v < top {
                v
            } else {
                top
            }
        };
        let (y0, y1) = (rows(fy), rows(fy + 1.0));
        Taps {
            x0: whole_to_i32(x0),
            x1: whole_to_i32(x1),
            y0: whole_to_i32(y0),
            y1: whole_to_i32(y1),
            tx,
            ty,
            scale: if valid { self.intensity } else { 0.0 },
        }
    }

    /// World → map frame: rotate by −rotation about +Y.
    fn world_to_local(&self, d: Vec3) -> Vec3 {
        let (x, z) = self.rotate_to_local(d.x, d.z);
        Vec3::new(x, d.y, z)
    }

    /// [`world_to_local`](Self::world_to_local)'s rotation of the (x, z) coordinates, of one
    /// direction (`f32`) or of four in lanes (`Vec4`).
    #[inline]
    fn rotate_to_local<T>(&self, x: T, z: T) -> (T, T)
    where
        T: Copy
            + std::ops::Mul<f32, Output = T>
            + std::ops::Add<Output = T>
            + std::ops::Sub<Output = T>,
    {
        let (s, c) = self.rotation;
        (x * c - z * s, x * s + z * c)
    }

    /// Map frame → world: rotate by +rotation about +Y.
    fn local_to_world(&self, d: Vec3) -> Vec3 {
        let (s, c) = self.rotation;
        Vec3::new(c * d.x + s * d.z, d.y, -s * d.x + c * d.z)
    }

    /// Radiance for a direction in the map's frame.
    fn radiance_local(&self, d: Vec3) -> Vec3 {
        self.intensity * lookup(&self.image, self.mapping, d)
    }

    fn sample(&self, u1: f32, u2: f32) -> EnvSample {
        let local = self.sampler.sample(u1, u2);
        EnvSample {
            dir: self.local_to_world(local),
            radiance: self.radiance_local(local),
            pdf: self.sampler.pdf(local),
        }
    }
}

/// The filtered image value in direction `d` (map frame), before intensity.
fn lookup(image: &EnvImage, mapping: Mapping, d: Vec3) -> Vec3 {
    match mapping {
        Mapping::LatLong => image.bilinear(latlong::dir_to_uv(d), true),
        Mapping::Angular => image.bilinear(angular::dir_to_uv(d), false),
    }
}

/// Rec. 709 / sRGB luminance of linear RGB.
fn luminance(c: Vec3) -> f32 {
    c.dot(Vec3::new(0.2126, 0.7152, 0.0722))
}

/// Uniform direction on the unit sphere from [0, 1)².
fn uniform_sphere(u1: f32, u2: f32) -> Vec3 {
    let z = 1.0 - 2.0 * u1;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let (s, c) = (2.0 * PI * u2).sin_cos();
    Vec3::new(r * c, r * s, z)
}

/// (1/4π) ∫ f dω by the midpoint rule on `rows` bands of equal cos θ and 2·`rows` equal φ
/// sectors (all cells have the same solid angle).
fn mean_over_sphere(rows: usize, f: impl Fn(Vec3) -> Vec3) -> Vec3 {
    let cols = 2 * rows;
    let mut sum = glam::DVec3::ZERO;
    for j in 0..rows {
        let z = 1.0 - 2.0 * (j as f32 + 0.5) / rows as f32;
        let r = (1.0 - z * z).max(0.0).sqrt();
        for i in 0..cols {
            let (s, c) = (2.0 * PI * (i as f32 + 0.5) / cols as f32).sin_cos();
            sum += f(Vec3::new(r * c, z, r * s)).as_dvec3();
        }
    }
    (sum / (rows * cols) as f64).as_vec3()
}

/// The lat-long row of `rows` containing v ∈ [0, 1].
fn row_of(v: f32, rows: usize) -> usize {
    ((v * rows as f32) as usize).min(rows - 1)
}

/// The direction for a point (u, v) of the sampling grid, keeping u but moving v within its
/// row so that, for v uniform in the row, the direction is uniform in solid angle over the
/// cell: cos θ is interpolated linearly between the row's bounds.
/// (In f64: near the poles f32 cannot resolve cos θ finely enough.)
fn equal_area_in_cell(uv: Vec2, rows: usize) -> Vec3 {
    let y = uv.y as f64 * rows as f64;
    let j = (y as usize).min(rows - 1);
    let top = (std::f64::consts::PI * j as f64 / rows as f64).cos();
    let cos_theta = top - (y - j as f64).clamp(0.0, 1.0) * band_height(j, rows);
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt() as f32;
    let (sin_phi, cos_phi) = (2.0 * PI * (uv.x - 0.5)).sin_cos();
    Vec3::new(sin_theta * sin_phi, cos_theta as f32, -sin_theta * cos_phi)
}

/// cos θ_top − cos θ_bottom of lat-long row `j` of `rows` (its solid angle over 2π), as
/// 2 sin(θ_mid) sin(Δθ / 2) to stay accurate near the poles.
fn band_height(j: usize, rows: usize) -> f64 {
    let dtheta = std::f64::consts::PI / rows as f64;
    let mid = (j as f64 + 0.5) * dtheta;
    2.0 * mid.sin() * (0.5 * dtheta).sin()
}

impl Sampler {
    fn new(image: &EnvImage, mapping: Mapping) -> Self {
        let (weights, width, height, uniform_fraction) = match mapping {
            Mapping::LatLong => {
                let (w, h) = (image.width, image.height);
                (latlong_weights(image), w, h, 0.0)
            }
            Mapping::Angular => {
                let rows = (image.height / 2).clamp(16, 1024);
                (
                    angular_weights(image, 2 * rows, rows),
                    2 * rows,
                    rows,
                    ANGULAR_UNIFORM_FRACTION,
                )
            }
        };
        let total: f64 = weights.iter().map(|&w| w as f64).sum();
        if total > 0.0 && total.is_finite() {
            Sampler {
                distribution: Some(Distribution2D::new(&weights, width, height)),
                uniform_fraction,
            }
        } else {
            Sampler {
                distribution: None,
                uniform_fraction: 1.0,
            }
        }
    }

    /// A direction in the map frame.
    fn sample(&self, u1: f32, u2: f32) -> Vec3 {
        match &self.distribution {
            Some(dist) if u1 >= self.uniform_fraction => {
                let u1 = (u1 - self.uniform_fraction) / (1.0 - self.uniform_fraction);
                equal_area_in_cell(dist.sample(u1, u2), dist.height())
            }
            _ => {
                let u1 = if self.uniform_fraction > 0.0 {
                    (u1 / self.uniform_fraction).min(1.0)
                } else {
                    u1
                };
                uniform_sphere(u1, u2)
            }
        }
    }

    /// Solid-angle density of a direction in the map frame, mixed with the uniform 1/4π: a
    /// cell (i, j) of a `w × h` grid is drawn with probability P = p(u, v) / (w h) and then a
    /// direction uniformly in its solid angle Ω = (2π / w)(cos θ_top − cos θ_bottom), so
    /// **pdf(ω) = P / Ω = p(u, v) / (2π h (cos θ_top − cos θ_bottom))** — the sin θ Jacobian
    /// integrated exactly over each row, which keeps the density bounded at the poles.
    fn pdf(&self, d: Vec3) -> f32 {
        let uniform = self.uniform_fraction * INV_4PI;
        let Some(dist) = &self.distribution else {
            return uniform;
        };
        if !d.is_finite() || d == Vec3::ZERO {
            return 0.0;
        }
        let uv = latlong::dir_to_uv(d);
        let rows = dist.height();
        let band = band_height(row_of(uv.y, rows), rows);
        let cell_density =
            (dist.pdf(uv) as f64 / (2.0 * std::f64::consts::PI * rows as f64 * band)) as f32;
        uniform + (1.0 - self.uniform_fraction) * cell_density
    }
}

/// Per-texel sampling weights of a lat-long map: the luminance of the bilinear reconstruction
/// averaged over each texel (a separable [1/8, 3/4, 1/8] filter, wrapping in u and clamping in
/// v — exactly the box average of the bilinear lookup, so any texel whose neighbourhood is lit
/// has a positive weight), times the texel's solid angle ∝ (cos θ_top − cos θ_bottom).
fn latlong_weights(image: &EnvImage) -> Vec<f32> {
    let (w, h) = (image.width, image.height);
    let tent = |a: f32, b: f32, c: f32| 0.125 * a + 0.75 * b + 0.125 * c;
    // The filter in two passes, in the order of the 3×3 sum's terms: across each row
    // (wrapping), then down the columns of the row sums (clamping).
    let mut across = vec![0.0f32; w * h];
    let mut lum = vec![0.0f32; w];
    for (texels, out) in image.texels.chunks_exact(w).zip(across.chunks_exact_mut(w)) {
        for (l, t) in lum.iter_mut().zip(texels) {
            *l = luminance(Vec4::from_array(*t).truncate());
        }
        for (x, o) in out.iter_mut().enumerate() {
            let left = lum[if x == 0 { w - 1 } else { x - 1 }];
            let right = lum[if x + 1 == w { 0 } else { x + 1 }];
            *o = tent(left, lum[x], right);
        }
    }
    let row = |y: usize| &across[y * w..(y + 1) * w];
    let mut weights = Vec::with_capacity(w * h);
    for y in 0..h {
        let band = band_height(y, h) as f32;
        let (above, this, below) = (row(y.saturating_sub(1)), row(y), row((y + 1).min(h - 1)));
        weights.extend(
            above
                .iter()
                .zip(this)
                .zip(below)
                .map(|((&a, &b), &c)| tent(a, b, c) * band),
        );
    }
    weights
}

/// Sampling weights on a `cols × rows` lat-long grid for an angular map: the largest luminance
/// among 3×3 lookups in each cell times the cell's solid angle. (Features smaller than a cell
/// may be missed; the sampler mixes in uniform sampling so the estimate stays unbiased.)
fn angular_weights(image: &EnvImage, cols: usize, rows: usize) -> Vec<f32> {
    let mut weights = Vec::with_capacity(cols * rows);
    for j in 0..rows {
        let band = band_height(j, rows) as f32;
        for i in 0..cols {
            let mut peak = 0.0f32;
            for (a, b) in (0..3).flat_map(|a| (0..3).map(move |b| (a, b))) {
                let uv = Vec2::new(
                    (i as f32 + 0.5 * a as f32) / cols as f32,
                    (j as f32 + 0.5 * b as f32) / rows as f32,
                );
                peak = peak.max(luminance(lookup(
                    image,
                    Mapping::Angular,
                    latlong::uv_to_dir(uv),
                )));
            }
            weights.push(peak * band);
        }
    }
    weights
}

/// Piecewise-constant distributions on [0, 1] and [0, 1]².
mod distribution {
    use glam::Vec2;

    const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

    /// A piecewise-constant density on [0, 1] with `n` equal cells.
    #[derive(Debug, Clone)]
    pub(super) struct Distribution1D {
        func: Vec<f32>,
        /// n + 1 entries, 0 … 1.
        cdf: Vec<f32>,
        /// ∫₀¹ of the (unnormalised) function.
        integral: f64,
    }

    impl Distribution1D {
        /// `func` must be non-empty, finite and ≥ 0. An all-zero function gives the uniform
        /// density.
        pub(super) fn new(func: &[f32]) -> Self {
            let n = func.len();
            let mut running = Vec::with_capacity(n + 1);
            let mut acc = 0.0f64;
            running.push(0.0);
            for &f in func {
                acc += f.max(0.0) as f64 / n as f64;
                running.push(acc);
            }
            let cdf = if acc > 0.0 {
                running.iter().map(|&c| (c / acc) as f32).collect()
            } else {
                (0..=n).map(|i| i as f32 / n as f32).collect()
            };
            Distribution1D {
                func: func.to_vec(),
                cdf,
                integral: acc,
            }
        }

        pub(super) fn integral(&self) -> f64 {
            self.integral
        }

        pub(super) fn len(&self) -> usize {
            self.func.len()
        }

        /// The cell containing x ∈ [0, 1].
        fn cell(&self, x: f32) -> usize {
            ((x * self.len() as f32) as usize).min(self.len() - 1)
        }

        /// Density at x ∈ [0, 1].
        pub(super) fn pdf(&self, x: f32) -> f32 {
            if self.integral > 0.0 {
                (self.func[self.cell(x)] as f64 / self.integral) as f32
            } else {
                1.0
            }
        }

        /// Inverts the CDF: (x ∈ [0, 1), cell index) for u ∈ [0, 1).
        pub(super) fn sample(&self, u: f32) -> (f32, usize) {
            let u = u.clamp(0.0, ONE_MINUS_EPSILON);
            let i = (self.cdf.partition_point(|&c| c <= u) - 1).min(self.len() - 1);
            let width = self.cdf[i + 1] - self.cdf[i];
            let du = if width > 0.0 {
                ((u - self.cdf[i]) / width).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let x = ((i as f32 + du) / self.len() as f32).min(ONE_MINUS_EPSILON);
            (x, i)
        }
    }

    /// A piecewise-constant density on [0, 1]² over a `width × height` grid (row-major, row 0
    /// at v = 0): a marginal over rows and a conditional per row.
    #[derive(Debug, Clone)]
    pub(super) struct Distribution2D {
        conditional: Vec<Distribution1D>,
        marginal: Distribution1D,
    }

    impl Distribution2D {
        pub(super) fn new(func: &[f32], width: usize, height: usize) -> Self {
            let conditional: Vec<Distribution1D> = func
                .chunks(width)
                .take(height)
                .map(Distribution1D::new)
                .collect();
            let row_integrals: Vec<f32> = conditional.iter().map(|c| c.integral() as f32).collect();
            Distribution2D {
                marginal: Distribution1D::new(&row_integrals),
                conditional,
            }
        }

        /// Number of rows.
        pub(super) fn height(&self) -> usize {
            self.marginal.len()
        }

        /// (u, v) ∈ [0, 1)² from two uniform numbers: u1 picks the column, u2 the row.
        pub(super) fn sample(&self, u1: f32, u2: f32) -> Vec2 {
            let (v, row) = self.marginal.sample(u2);
            let (u, _) = self.conditional[row].sample(u1);
            Vec2::new(u, v)
        }

        /// Density at (u, v) ∈ [0, 1]².
        pub(super) fn pdf(&self, uv: Vec2) -> f32 {
            let row = self.marginal.cell(uv.y);
            self.marginal.pdf(uv.y) * self.conditional[row].pdf(uv.x)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    const BRIGHT: Vec3 = Vec3::new(100.0, 50.0, 25.0);

    /// A deterministic uniform generator for tests (SplitMix64).
    struct TestRng(u64);

    impl TestRng {
        fn next_f32(&mut self) -> f32 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z >> 40) as f32 / (1u64 << 24) as f32
        }

        fn dir(&mut self) -> Vec3 {
            uniform_sphere(self.next_f32(), self.next_f32())
        }
    }

    fn assert_vec_close(a: Vec3, b: Vec3, tol: f32, what: &str) {
        assert!((a - b).abs().max_element() <= tol, "{what}: {a} != {b}");
    }

    fn one_texel(width: usize, height: usize, at: (usize, usize), value: Vec3) -> EnvImage {
        EnvImage::from_fn(
            width,
            height,
            |x, y| if (x, y) == at { value } else { Vec3::ZERO },
        )
        .unwrap()
    }

    fn texel_centre(image: &EnvImage, x: usize, y: usize) -> Vec2 {
        Vec2::new(
            (x as f32 + 0.5) / image.width() as f32,
            (y as f32 + 0.5) / image.height() as f32,
        )
    }

    fn map(image: EnvImage, mapping: Mapping, rotation_deg: f32) -> Environment {
        Environment::from_image(image, mapping, rotation_deg, 1.0).unwrap()
    }

    /// The sampling weights computed texel by texel, as the 3×3 sum of the filter's doc
    /// comment: the reference for [`latlong_weights`]' two passes.
    fn latlong_weights_direct(image: &EnvImage) -> Vec<f32> {
        let (w, h) = (image.width as i64, image.height as i64);
        let lum = |x: i64, y: i64| {
            let t = image.texels[(y.clamp(0, h - 1) * w + x.rem_euclid(w)) as usize];
            luminance(Vec4::from_array(t).truncate())
        };
        let tent =
            |f: &dyn Fn(i64) -> f32, i: i64| 0.125 * f(i - 1) + 0.75 * f(i) + 0.125 * f(i + 1);
        let mut weights = Vec::new();
        for y in 0..h {
            let band = band_height(y as usize, h as usize) as f32;
            for x in 0..w {
                weights.push(tent(&|yy| tent(&|xx| lum(xx, yy), x), y) * band);
            }
        }
        weights
    }

    #[test]
    fn latlong_weights_equal_the_direct_sum() {
        let mut rng = TestRng(7);
        for (w, h) in [(1, 1), (1, 4), (2, 1), (3, 2), (5, 7), (64, 32)] {
            let image = EnvImage::from_fn(w, h, |_, _| {
                Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 10.0
            })
            .unwrap();
            let (fast, direct) = (latlong_weights(&image), latlong_weights_direct(&image));
            assert_eq!(fast.len(), w * h);
            let same = fast
                .iter()
                .zip(&direct)
                .all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same, "{w}x{h}: {fast:?} != {direct:?}");
        }
    }

    // ---- mappings ----

    #[test]
    fn latlong_conventions() {
        let uv = |d: Vec3| latlong::dir_to_uv(d);
        assert!((uv(Vec3::NEG_Z) - Vec2::new(0.5, 0.5)).length() < 1e-6);
        assert!((uv(Vec3::X) - Vec2::new(0.75, 0.5)).length() < 1e-6);
        assert!((uv(Vec3::NEG_X) - Vec2::new(0.25, 0.5)).length() < 1e-6);
        assert!((uv(Vec3::Z).x - 1.0).abs() < 1e-6 || uv(Vec3::Z).x.abs() < 1e-6);
        assert!(uv(Vec3::Y).y.abs() < 1e-6, "v = 0 is +Y");
        assert!((uv(Vec3::NEG_Y).y - 1.0).abs() < 1e-6);
        assert_vec_close(
            latlong::uv_to_dir(Vec2::new(0.5, 0.5)),
            Vec3::NEG_Z,
            1e-6,
            "centre",
        );
        assert_vec_close(
            latlong::uv_to_dir(Vec2::new(0.75, 0.5)),
            Vec3::X,
            1e-6,
            "u = 3/4",
        );
        assert_vec_close(
            latlong::uv_to_dir(Vec2::new(0.3, 0.0)),
            Vec3::Y,
            1e-6,
            "top row",
        );
        // Direction length does not matter.
        assert!(
            (uv(Vec3::new(3.0, 1.0, -2.0)) - uv(Vec3::new(3.0, 1.0, -2.0).normalize())).length()
                < 1e-6
        );
    }

    /// The polynomial atan2 against libm's, on a dense grid of angles and the special cases.
    #[test]
    fn fast_atan2_is_within_4e7_rad_of_libm() {
        let mut worst = 0.0f64;
        for i in 0..=200_000 {
            let a = -std::f64::consts::PI + i as f64 * (2.0 * std::f64::consts::PI / 200_000.0);
            for r in [1e-3f64, 1.0, 7.5e3] {
                let (y, x) = ((a.sin() * r) as f32, (a.cos() * r) as f32);
                let err = (super::atan2(y, x) as f64 - (y as f64).atan2(x as f64)).abs();
                // ±π are the same angle.
                let err = err.min((err - 2.0 * std::f64::consts::PI).abs());
                worst = worst.max(err);
            }
        }
        assert!(worst < 4e-7, "worst error {worst:e} rad");
        assert_eq!(super::atan2(0.0, 0.0), 0.0);
        assert_eq!(super::atan2(0.0, 1.0), 0.0);
        assert!((super::atan2(1.0, 0.0) - PI / 2.0).abs() < 1e-7);
        assert!((super::atan2(-1.0, 0.0) + PI / 2.0).abs() < 1e-7);
        assert!((super::atan2(0.0, -1.0) - PI).abs() < 1e-7);
        assert!(super::atan2(f32::NAN, 1.0).is_nan());
        assert!(super::atan2(f32::NAN, 0.0).is_nan() && super::atan2(0.0, f32::NAN).is_nan());
    }

    /// A 64 × 32 image whose texels differ from each of their neighbours.
    fn ramp_image() -> EnvImage {
        EnvImage::from_fn(64, 32, |x, y| {
            Vec3::new(x as f32, y as f32, ((x * 7 + y * 3) % 5) as f32)
        })
        .unwrap()
    }

    /// The texel columns and rows of a block lookup go from f32 to integers through the bits of
    /// v + 2²³: exact for every whole number below 2²³.
    #[test]
    fn whole_numbers_below_2_to_the_23_convert_exactly() {
        let top = (1u32 << 23) - 1;
        let mut rng = crate::rng::Rng::new(7, 1);
        let mut values: Vec<u32> = vec![0, 1, 2, 3, 1023, 1024, 4095, top - 1, top];
        values.extend((0..4000).map(|_| rng.next_u32() & top));
        for v in values.chunks(4) {
            let v: [u32; 4] = std::array::from_fn(|i| v.get(i).copied().unwrap_or(5));
            let got = v.map(|x| whole_to_i32(x as f32));
            assert_eq!(got, v.map(|x| x as i32));
        }
    }

    /// A block of lookups gives the same bits whichever vector instructions compute it — the
    /// baseline's, AVX2 and AVX-512 where this CPU has them — equal to
    /// [`EnvMap::latlong_tap`] and [`EnvImage::fetch`] of each direction alone; invalid
    /// directions and the seam included, and blocks shorter than [`LOOKUP_BLOCK`].
    #[test]
    fn latlong_blocks_are_the_same_on_every_instruction_set() {
        let env = map(ramp_image(), Mapping::LatLong, 73.0);
        let Environment::Map(map) = &env else {
            unreachable!()
        };
        let mut rng = TestRng(11);
        let mut dirs: Vec<Vec3> = (0..LOOKUP_BLOCK).map(|_| rng.dir() * 2.5).collect();
        dirs[3] = Vec3::ZERO;
        dirs[9] = Vec3::new(f32::NAN, 0.0, 1.0);
        dirs[10] = Vec3::new(0.0, f32::INFINITY, 0.0);
        dirs[20] = Vec3::NEG_Y;
        dirs[21] = Vec3::new(1e-6, 0.3, 1.0);
        dirs[22] = Vec3::new(-1e-6, -0.3, 1.0);
        let bits = |v: &[Vec3]| -> Vec<[u32; 3]> {
            v.iter().map(|c| c.to_array().map(f32::to_bits)).collect()
        };
        for n in [LOOKUP_BLOCK, 37, 1] {
            let dirs = &dirs[..n];
            let alone: Vec<Vec3> = dirs
                .iter()
                .map(|d| map.image.fetch(&map.latlong_tap(*d)).into())
                .collect();
            assert!(alone.iter().any(|c| *c != alone[0]) || n == 1);
            let run = |f: &dyn Fn(LatLongBlock<'_>)| {
                let mut out = vec![Vec3::splat(-1.0); n];
                f(LatLongBlock {
                    map,
                    dirs,
                    out: &mut out,
                });
                bits(&out)
            };
            let alone = bits(&alone);
            assert_same_on_every_instruction_set!(run, alone, map.simd, "{n}");
        }
    }

    /// Lookups four at a time equal single lookups, invalid directions included, for every
    /// mapping.
    #[test]
    fn radiance_many_of_four_equals_radiance() {
        let image = ramp_image();
        let mut rng = TestRng(9);
        for (mapping, rotation) in [
            (Mapping::LatLong, 0.0),
            (Mapping::LatLong, 73.0),
            (Mapping::Angular, 10.0),
        ] {
            let env = map(image.clone(), mapping, rotation);
            for i in 0..2000 {
                let mut dirs = [rng.dir(), rng.dir() * 3.0, rng.dir(), rng.dir()];
                match i % 7 {
                    0 => dirs[1] = Vec3::ZERO,
                    1 => dirs[2] = Vec3::new(f32::NAN, 0.0, 1.0),
                    2 => dirs[3] = Vec3::Y,
                    3 => dirs[0] = Vec3::new(0.0, 0.0, -1.0),
                    4 => dirs[1] = Vec3::new(0.0, f32::NEG_INFINITY, 0.0),
                    // Both sides of the lat-long seam (u = 0 ≡ 1, +Z) and the bottom pole.
                    5 => {
                        dirs[0] = Vec3::new(1e-6, 0.3, 1.0);
                        dirs[2] = Vec3::new(-1e-6, -0.3, 1.0);
                        dirs[3] = Vec3::NEG_Y;
                    }
                    _ => {}
                }
                let mut four = [Vec3::ZERO; 4];
                env.radiance_many(&dirs, &mut four);
                for (d, got) in dirs.iter().zip(four) {
                    let want = env.radiance(*d);
                    assert!(
                        (got - want).abs().max_element() <= 1e-4 * (1.0 + want.max_element()),
                        "{mapping:?} {d}: {got} vs {want}"
                    );
                }
            }
        }
        let c = Environment::constant(Vec3::splat(0.5));
        let mut out = [Vec3::ZERO; 4];
        c.radiance_many(&[Vec3::X; 4], &mut out);
        assert_eq!(out, [Vec3::splat(0.5); 4]);
    }

    /// Lookups of any number of directions (several blocks, a partial last group of four)
    /// equal single lookups.
    #[test]
    fn radiance_many_equals_radiance() {
        let image = ramp_image();
        let mut rng = TestRng(4);
        let env = map(image, Mapping::LatLong, 31.0);
        for n in [
            0,
            1,
            3,
            4,
            5,
            LOOKUP_BLOCK - 1,
            LOOKUP_BLOCK,
            2 * LOOKUP_BLOCK + 3,
        ] {
            let mut dirs: Vec<Vec3> = (0..n).map(|_| rng.dir()).collect();
            if n > 2 {
                dirs[2] = Vec3::ZERO;
            }
            let mut out = vec![Vec3::ONE; n];
            env.radiance_many(&dirs, &mut out);
            for (d, got) in dirs.iter().zip(&out) {
                let want = env.radiance(*d);
                assert!(
                    (*got - want).abs().max_element() <= 1e-4 * (1.0 + want.max_element()),
                    "{n} {d}: {got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn latlong_round_trips() {
        let mut rng = TestRng(1);
        for _ in 0..10_000 {
            let d = rng.dir();
            let back = latlong::uv_to_dir(latlong::dir_to_uv(d));
            assert_vec_close(back, d, 2e-6, "dir -> uv -> dir");
            let uv = Vec2::new(rng.next_f32(), 0.001 + 0.998 * rng.next_f32());
            let again = latlong::dir_to_uv(latlong::uv_to_dir(uv));
            assert!((again - uv).length() < 1e-4, "{uv} -> {again}");
        }
    }

    #[test]
    fn angular_conventions() {
        let uv = |d: Vec3| angular::dir_to_uv(d);
        assert!(
            (uv(Vec3::NEG_Z) - Vec2::new(0.5, 0.5)).length() < 1e-6,
            "centre is -Z"
        );
        // 90° from forward lies halfway to the rim.
        assert!(
            (uv(Vec3::X) - Vec2::new(0.75, 0.5)).length() < 1e-6,
            "+X right"
        );
        assert!(
            (uv(Vec3::Y) - Vec2::new(0.5, 0.25)).length() < 1e-6,
            "+Y up"
        );
        assert!((uv(Vec3::NEG_Y) - Vec2::new(0.5, 0.75)).length() < 1e-6);
        // Straight back is on the inscribed circle.
        let back = uv(Vec3::new(1e-4, 0.0, 1.0));
        assert!(((back - Vec2::splat(0.5)).length() - 0.5).abs() < 1e-4);
        assert!(((uv(Vec3::Z) - Vec2::splat(0.5)).length() - 0.5).abs() < 1e-6);
        // Debevec's formula: (a, b) = (Dx r, Dy r), r = acos(-Dz) / (π √(Dx² + Dy²)).
        let d = Vec3::new(0.3, -0.5, 0.2).normalize();
        let r = (-d.z).acos() / (PI * d.x.hypot(d.y));
        let expected = Vec2::new(0.5 * (1.0 + d.x * r), 0.5 * (1.0 - d.y * r));
        assert!((uv(d) - expected).length() < 1e-6);
        assert_vec_close(
            angular::uv_to_dir(Vec2::splat(0.5)).unwrap(),
            Vec3::NEG_Z,
            1e-6,
            "centre",
        );
        assert!(
            angular::uv_to_dir(Vec2::new(0.0, 0.0)).is_none(),
            "corner is outside the disk"
        );
    }

    #[test]
    fn angular_round_trips() {
        let mut rng = TestRng(2);
        for _ in 0..10_000 {
            let d = rng.dir();
            if d.z > 0.999 {
                continue; // near the rim singularity every point of the circle is "back"
            }
            let back = angular::uv_to_dir(angular::dir_to_uv(d)).unwrap();
            assert_vec_close(back, d, 1e-5, "dir -> uv -> dir");
        }
    }

    // ---- lookups ----

    #[test]
    fn constant_environment() {
        let env = Environment::constant(Vec3::new(0.1, 0.2, 0.3));
        assert_eq!(env.radiance(Vec3::X), Vec3::new(0.1, 0.2, 0.3));
        assert_eq!(env.mean_radiance(), Vec3::new(0.1, 0.2, 0.3));
        assert!((env.pdf(Vec3::Y) - INV_4PI).abs() < 1e-9);
        let s = env.sample(0.3, 0.8);
        assert!((s.dir.length() - 1.0).abs() < 1e-6 && s.pdf == INV_4PI);
        assert_eq!(Environment::default().radiance(Vec3::Y), Vec3::ZERO);
    }

    /// Where the direction of maximum radiance is, by scanning the sphere.
    fn brightest_direction(env: &Environment) -> Vec3 {
        let mut best = (f32::MIN, Vec3::ZERO);
        let rows = 400;
        for j in 0..rows {
            for i in 0..2 * rows {
                let uv = Vec2::new(
                    (i as f32 + 0.5) / (2 * rows) as f32,
                    (j as f32 + 0.5) / rows as f32,
                );
                let d = latlong::uv_to_dir(uv);
                let l = luminance(env.radiance(d));
                if l > best.0 {
                    best = (l, d);
                }
            }
        }
        best.1
    }

    #[test]
    fn latlong_bright_texel_is_seen_in_the_predicted_direction() {
        let image = one_texel(16, 8, (12, 3), BRIGHT);
        // Texel (12, 3): u = 12.5/16, v = 3.5/8 → φ = 101.25°, θ = 78.75°.
        let (phi, theta) = (101.25f32.to_radians(), 78.75f32.to_radians());
        let predicted = Vec3::new(
            theta.sin() * phi.sin(),
            theta.cos(),
            -theta.sin() * phi.cos(),
        );
        assert_vec_close(
            latlong::uv_to_dir(texel_centre(&image, 12, 3)),
            predicted,
            1e-6,
            "texel centre",
        );
        let env = map(image, Mapping::LatLong, 0.0);
        assert_vec_close(
            env.radiance(predicted),
            BRIGHT,
            1e-3,
            "radiance at the texel centre",
        );
        assert_eq!(env.radiance(-predicted), Vec3::ZERO);
        assert!(brightest_direction(&env).dot(predicted) > 0.999);
    }

    #[test]
    fn latlong_rotation_turns_the_map_about_y() {
        // 17×9: texel (8, 4) is centred exactly on −Z.
        let image = one_texel(17, 9, (8, 4), BRIGHT);
        let env = map(image.clone(), Mapping::LatLong, 0.0);
        assert_vec_close(env.radiance(Vec3::NEG_Z), BRIGHT, 1e-3, "unrotated: -Z");
        let turned = map(image.clone(), Mapping::LatLong, 90.0);
        assert_vec_close(
            turned.radiance(Vec3::NEG_X),
            BRIGHT,
            1e-3,
            "+90°: -Z goes to -X",
        );
        assert_eq!(turned.radiance(Vec3::NEG_Z), Vec3::ZERO);
        let back = map(image, Mapping::LatLong, -90.0);
        assert_vec_close(back.radiance(Vec3::X), BRIGHT, 1e-3, "-90°: -Z goes to +X");
    }

    #[test]
    fn bilinear_wraps_in_u_and_clamps_in_v() {
        // Left column 1, right column 3: across the seam (u = 0) the value is their mean.
        let image = EnvImage::from_fn(4, 2, |x, _| {
            Vec3::splat(if x == 0 {
                1.0
            } else if x == 3 {
                3.0
            } else {
                0.0
            })
        })
        .unwrap();
        let env = map(image, Mapping::LatLong, 0.0);
        assert_vec_close(
            env.radiance(Vec3::new(0.0, 0.0, 1.0)),
            Vec3::splat(2.0),
            1e-5,
            "seam",
        );
        // Top row is clamped: towards +Y the column value is kept.
        let near_pole = latlong::uv_to_dir(Vec2::new(0.125, 0.001));
        assert_vec_close(
            env.radiance(near_pole),
            Vec3::splat(1.0),
            1e-4,
            "clamped in v",
        );
    }

    #[test]
    fn angular_bright_texel_is_seen_in_the_predicted_direction() {
        let image = one_texel(17, 17, (12, 8), BRIGHT);
        // Texel (12, 8): a = 2·12.5/17 − 1 = 8/17, b = 0 → θ = 8π/17 from −Z towards +X.
        let theta = 8.0 * PI / 17.0;
        let predicted = Vec3::new(theta.sin(), 0.0, -theta.cos());
        let env = map(image.clone(), Mapping::Angular, 0.0);
        assert_vec_close(env.radiance(predicted), BRIGHT, 1e-3, "angular texel");
        assert!(brightest_direction(&env).dot(predicted) > 0.999);
        // Rotated by +90° about +Y: x' = x cos + z sin, z' = -x sin + z cos.
        let turned = map(image, Mapping::Angular, 90.0);
        let rotated = Vec3::new(predicted.z, 0.0, -predicted.x);
        assert_vec_close(
            turned.radiance(rotated),
            BRIGHT,
            1e-3,
            "rotated angular texel",
        );
        let centre = map(one_texel(17, 17, (8, 8), BRIGHT), Mapping::Angular, 0.0);
        assert_vec_close(
            centre.radiance(Vec3::NEG_Z),
            BRIGHT,
            1e-3,
            "centre texel is -Z",
        );
    }

    #[test]
    fn intensity_scales_and_mean_radiance_is_solid_angle_weighted() {
        let flat = EnvImage::from_fn(8, 4, |_, _| Vec3::splat(2.0)).unwrap();
        let env = Environment::from_image(flat, Mapping::LatLong, 30.0, 1.5).unwrap();
        assert_vec_close(
            env.radiance(Vec3::new(0.2, -0.7, 0.1)),
            Vec3::splat(3.0),
            1e-6,
            "intensity",
        );
        assert_vec_close(
            env.mean_radiance(),
            Vec3::splat(3.0),
            1e-5,
            "constant map mean",
        );
        // Upper hemisphere lit: the mean is 1/2 (the bilinear blur at the horizon is symmetric).
        let sky =
            EnvImage::from_fn(16, 8, |_, y| Vec3::splat(if y < 4 { 1.0 } else { 0.0 })).unwrap();
        let env = map(sky, Mapping::LatLong, 0.0);
        assert_vec_close(env.mean_radiance(), Vec3::splat(0.5), 2e-3, "sky mean");
        // The top row covers much less solid angle than an equator row.
        let cap =
            EnvImage::from_fn(16, 8, |_, y| Vec3::splat(if y == 0 { 1.0 } else { 0.0 })).unwrap();
        let m = map(cap, Mapping::LatLong, 0.0).mean_radiance().x;
        assert!(m < 0.05, "polar row mean {m}");
    }

    #[test]
    fn invalid_images_and_settings_are_errors() {
        assert!(EnvImage::new(0, 4, vec![]).is_err());
        assert!(EnvImage::new(2, 2, vec![Vec3::ONE; 3]).is_err());
        // Above `MAX_TEXELS` (the block lookups' indices are 32-bit), or a texel count that
        // overflows: refused by size, before the texels are counted; 2²⁸ itself is not.
        for (w, h) in [(1 << 15, (1 << 13) + 1), (usize::MAX, 2)] {
            let err = EnvImage::new(w, h, vec![]).unwrap_err().to_string();
            assert!(err.contains("larger than the 268435456 texels"), "{err}");
        }
        let err = EnvImage::new(1 << 14, 1 << 14, vec![])
            .unwrap_err()
            .to_string();
        assert!(err.contains("needs 268435456 texels, got 0"), "{err}");
        let err = EnvImage::new(
            2,
            2,
            vec![
                Vec3::ONE,
                Vec3::ONE,
                Vec3::new(0.0, f32::NAN, 0.0),
                Vec3::ONE,
            ],
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("texel (0, 1)"), "{err}");
        let image = EnvImage::new(1, 1, vec![Vec3::new(-1.0, 2.0, 3.0)]).unwrap();
        assert_eq!(
            image.texel(0, 0),
            Some(Vec3::new(0.0, 2.0, 3.0)),
            "negatives clamp to 0"
        );
        assert_eq!(image.texel(1, 0), None);
        for bad in [-1.0, f32::NAN, f32::INFINITY] {
            assert!(Environment::from_image(image.clone(), Mapping::LatLong, 0.0, bad).is_err());
        }
        assert!(Environment::from_image(image, Mapping::LatLong, f32::NAN, 1.0).is_err());
    }

    #[test]
    fn environment_is_send_and_sync() {
        fn check<T: Send + Sync>() {}
        check::<Environment>();
    }

    // ---- files ----

    fn write_exr(path: &Path, image: &EnvImage) {
        let (w, h) = (image.width(), image.height());
        exr::prelude::write_rgb_file(path, w, h, |x, y| {
            let t = image.texel(x, y).unwrap();
            (t.x, t.y, t.z)
        })
        .unwrap();
    }

    fn write_hdr(path: &Path, image: &EnvImage) {
        let pixels: Vec<image::Rgb<f32>> = image
            .texels
            .iter()
            .map(|t| image::Rgb([t[0], t[1], t[2]]))
            .collect();
        let file = std::io::BufWriter::new(File::create(path).unwrap());
        image::codecs::hdr::HdrEncoder::new(file)
            .encode(&pixels, image.width(), image.height())
            .unwrap();
    }

    fn truncate(path: &Path, keep_fraction: f64) {
        let bytes = std::fs::read(path).unwrap();
        let keep = (bytes.len() as f64 * keep_fraction) as usize;
        std::fs::write(path, &bytes[..keep]).unwrap();
    }

    fn one_line_naming(err: &Error, path: &Path) -> String {
        let msg = err.to_string();
        assert!(
            msg.contains(&path.display().to_string()),
            "error does not name the file: {msg}"
        );
        assert!(!msg.contains('\n'), "error is not one line: {msg}");
        msg
    }

    #[test]
    fn exr_file_round_trip_and_lookup() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("probe.exr");
        let image = one_texel(16, 8, (12, 3), BRIGHT);
        write_exr(&path, &image);
        assert_eq!(EnvImage::load(&path).unwrap(), image);
        let settings = EnvSettings {
            rotation_deg: 90.0,
            ..EnvSettings::new(&path)
        };
        let env = Environment::load(&settings).unwrap();
        let local = latlong::uv_to_dir(texel_centre(&image, 12, 3));
        let world = Vec3::new(local.z, local.y, -local.x); // +90° about +Y
        assert_vec_close(env.radiance(world), BRIGHT, 1e-3, "EXR texel, rotated");
    }

    #[test]
    fn exr_half_float_channels_are_read() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("half.exr");
        let half = exr::prelude::f16::from_f32;
        exr::prelude::write_rgba_file(&path, 4, 2, |x, y| {
            let v = (x + 4 * y) as f32;
            (half(v), half(0.5), half(2.0), half(1.0))
        })
        .unwrap();
        let image = EnvImage::load(&path).unwrap();
        assert_eq!((image.width(), image.height()), (4, 2));
        assert_eq!(image.texel(3, 1), Some(Vec3::new(7.0, 0.5, 2.0)));
    }

    #[test]
    fn hdr_file_round_trip_and_angular_lookup() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("probe.hdr");
        let image = one_texel(17, 17, (12, 8), Vec3::new(64.0, 32.0, 16.0)); // exact in RGBE
        write_hdr(&path, &image);
        let loaded = EnvImage::load(&path).unwrap();
        assert_eq!(loaded, image);
        let settings = EnvSettings {
            mapping: Mapping::Angular,
            intensity: 0.5,
            ..EnvSettings::new(&path)
        };
        let env = Environment::load(&settings).unwrap();
        let theta = 8.0 * PI / 17.0;
        let d = Vec3::new(theta.sin(), 0.0, -theta.cos());
        assert_vec_close(
            env.radiance(d),
            Vec3::new(32.0, 16.0, 8.0),
            1e-3,
            "HDR angular texel",
        );
    }

    fn fixture(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/env")
            .join(name)
    }

    fn fixture_images() -> [(&'static str, EnvImage); 2] {
        [
            (
                "one_texel_latlong_16x8.exr",
                one_texel(16, 8, (12, 3), BRIGHT),
            ),
            (
                "one_texel_angular_17x17.hdr",
                one_texel(17, 17, (12, 8), Vec3::new(64.0, 32.0, 16.0)),
            ),
        ]
    }

    /// Rewrites the committed fixtures: `cargo test --no-default-features -- --ignored
    /// regenerate_env_fixtures`.
    #[test]
    #[ignore]
    fn regenerate_env_fixtures() {
        std::fs::create_dir_all(fixture("")).unwrap();
        for (name, image) in fixture_images() {
            if name.ends_with(".exr") {
                write_exr(&fixture(name), &image);
            } else {
                write_hdr(&fixture(name), &image);
            }
        }
    }

    #[test]
    fn committed_fixtures_load_and_show_the_texel_where_documented() {
        for (name, image) in fixture_images() {
            assert_eq!(EnvImage::load(fixture(name)).unwrap(), image, "{name}");
        }
        let latlong =
            Environment::load(&EnvSettings::new(fixture("one_texel_latlong_16x8.exr"))).unwrap();
        let (phi, theta) = (101.25f32.to_radians(), 78.75f32.to_radians());
        let d = Vec3::new(
            theta.sin() * phi.sin(),
            theta.cos(),
            -theta.sin() * phi.cos(),
        );
        assert_vec_close(latlong.radiance(d), BRIGHT, 1e-3, "lat-long fixture");
        let settings = EnvSettings {
            mapping: Mapping::Angular,
            ..EnvSettings::new(fixture("one_texel_angular_17x17.hdr"))
        };
        let angular = Environment::load(&settings).unwrap();
        let theta = 8.0 * PI / 17.0;
        let d = Vec3::new(theta.sin(), 0.0, -theta.cos());
        assert_vec_close(
            angular.radiance(d),
            Vec3::new(64.0, 32.0, 16.0),
            1e-3,
            "angular fixture",
        );
    }

    #[test]
    fn missing_file_is_an_io_error_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("nowhere.exr");
        let err = EnvImage::load(&path).unwrap_err();
        assert!(matches!(err, Error::Io { .. }), "{err:?}");
        one_line_naming(&err, &path);
        let err = Environment::load(&EnvSettings::new(dir.path().join("nowhere.hdr"))).unwrap_err();
        assert!(matches!(err, Error::Io { .. }), "{err:?}");
    }

    #[test]
    fn unknown_extension_is_an_error_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        for name in ["sky.png", "sky"] {
            let path = dir.path().join(name);
            std::fs::write(&path, b"not an image").unwrap();
            let err = EnvImage::load(&path).unwrap_err();
            let msg = one_line_naming(&err, &path);
            assert!(msg.contains("expected .exr or .hdr"), "{msg}");
        }
    }

    #[test]
    fn corrupt_and_truncated_files_are_parse_errors() {
        let dir = tempfile::tempdir().unwrap();
        let image = EnvImage::from_fn(64, 32, |x, y| Vec3::new(x as f32, y as f32, 1.0)).unwrap();
        for (name, keep) in [
            ("a.exr", 0.5),
            ("b.exr", 0.05),
            ("c.hdr", 0.5),
            ("d.hdr", 0.01),
        ] {
            let path = dir.path().join(name);
            if name.ends_with("exr") {
                write_exr(&path, &image);
            } else {
                write_hdr(&path, &image);
            }
            truncate(&path, keep);
            let err = EnvImage::load(&path).unwrap_err();
            assert!(matches!(err, Error::Parse { .. }), "{name}: {err:?}");
            one_line_naming(&err, &path);
        }
        for name in ["garbage.exr", "garbage.hdr", "empty.exr", "empty.hdr"] {
            let path = dir.path().join(name);
            let mut file = File::create(&path).unwrap();
            if name.starts_with("garbage") {
                file.write_all(&[0x76, 0x2f, 0x31, 0x01, 0xff, 0x00, 0x13, 0x37].repeat(64))
                    .unwrap();
            }
            drop(file);
            let err = EnvImage::load(&path).unwrap_err();
            assert!(matches!(err, Error::Parse { .. }), "{name}: {err:?}");
            one_line_naming(&err, &path);
        }
    }

    #[test]
    fn non_finite_texels_in_files_are_errors_naming_file_and_texel() {
        let dir = tempfile::tempdir().unwrap();
        for (name, bad) in [("nan.exr", f32::NAN), ("inf.exr", f32::INFINITY)] {
            let path = dir.path().join(name);
            exr::prelude::write_rgb_file(&path, 8, 4, |x, y| {
                if (x, y) == (5, 2) {
                    (1.0, bad, 0.0)
                } else {
                    (1.0, 1.0, 1.0)
                }
            })
            .unwrap();
            let err = EnvImage::load(&path).unwrap_err();
            let msg = one_line_naming(&err, &path);
            assert!(msg.contains("texel (5, 2)"), "{msg}");
        }
    }

    // ---- importance sampling ----

    /// ∫ pdf dω in the lat-long parametrisation, dω = 2π² sin θ du dv, by the midpoint rule
    /// on a `cols × rows` grid.
    fn pdf_integral_uv(env: &Environment, cols: usize, rows: usize) -> f64 {
        let mut sum = 0.0f64;
        for j in 0..rows {
            let v = (j as f32 + 0.5) / rows as f32;
            for i in 0..cols {
                let u = (i as f32 + 0.5) / cols as f32;
                let d = latlong::uv_to_dir(Vec2::new(u, v));
                sum += (env.pdf(d) * 2.0 * PI * PI * (PI * v).sin()) as f64;
            }
        }
        sum / (cols * rows) as f64
    }

    fn test_maps() -> Vec<(&'static str, Environment)> {
        let gradient = EnvImage::from_fn(32, 16, |x, y| {
            let base = Vec3::new(0.2 + x as f32 / 32.0, 0.5, 1.0 + (y as f32 / 4.0).sin());
            if (x, y) == (5, 3) || (x, y) == (20, 12) {
                base + Vec3::splat(200.0)
            } else {
                base
            }
        })
        .unwrap();
        let sun = one_texel(32, 16, (9, 2), BRIGHT);
        let probe = EnvImage::from_fn(32, 32, |x, y| {
            let (a, b) = (x as f32 / 16.0 - 1.0, y as f32 / 16.0 - 1.0);
            if a.hypot(b) > 1.0 {
                Vec3::ZERO
            } else if (x, y) == (22, 10) {
                Vec3::splat(300.0)
            } else {
                Vec3::splat(1.0 + a)
            }
        })
        .unwrap();
        vec![
            ("gradient", map(gradient, Mapping::LatLong, 37.0)),
            ("sun", map(sun, Mapping::LatLong, 0.0)),
            (
                "black",
                map(
                    EnvImage::from_fn(8, 4, |_, _| Vec3::ZERO).unwrap(),
                    Mapping::LatLong,
                    0.0,
                ),
            ),
            ("probe", map(probe, Mapping::Angular, -20.0)),
            ("constant", Environment::constant(Vec3::ONE)),
        ]
    }

    #[test]
    fn pdf_integrates_to_one() {
        for (name, env) in test_maps() {
            // Aligned with the sampling grid (exact up to rounding)…
            let exact = pdf_integral_uv(&env, 64 * 8, 32 * 8);
            assert!((exact - 1.0).abs() < 1e-3, "{name}: ∫pdf = {exact}");
            // …and over an unrelated equal-area grid of world directions.
            let mean = mean_over_sphere(1024, |d| Vec3::splat(env.pdf(d)));
            let total = 4.0 * PI as f64 * mean.x as f64;
            assert!(
                (total - 1.0).abs() < 5e-3,
                "{name}: ∫pdf (equal-area grid) = {total}"
            );
        }
    }

    #[test]
    fn samples_agree_with_pdf_and_radiance() {
        let mut rng = TestRng(3);
        for (name, env) in test_maps() {
            for _ in 0..2000 {
                let s = env.sample(rng.next_f32(), rng.next_f32());
                assert!((s.dir.length() - 1.0).abs() < 1e-5, "{name}: {}", s.dir);
                assert_vec_close(
                    s.radiance,
                    env.radiance(s.dir),
                    1e-3 * (1.0 + s.radiance.max_element()),
                    name,
                );
                let p = env.pdf(s.dir);
                assert!(s.pdf > 0.0, "{name}: zero pdf");
                assert!(
                    (s.pdf - p).abs() <= 1e-3 * p,
                    "{name}: sample pdf {} vs pdf(dir) {p}",
                    s.pdf
                );
            }
        }
    }

    /// Histogram of sampled directions on a coarse lat-long grid against ∫_bin pdf dω.
    #[test]
    fn sample_histogram_matches_pdf() {
        let (cols, rows, sub) = (8usize, 4usize, 32usize);
        let n = 200_000;
        let mut rng = TestRng(4);
        for (name, env) in test_maps() {
            let mut counts = vec![0usize; cols * rows];
            for _ in 0..n {
                let uv = latlong::dir_to_uv(env.sample(rng.next_f32(), rng.next_f32()).dir);
                let i = ((uv.x * cols as f32) as usize).min(cols - 1);
                let j = ((uv.y * rows as f32) as usize).min(rows - 1);
                counts[j * cols + i] += 1;
            }
            let mut chi2 = 0.0;
            let mut dof = 0;
            for j in 0..rows {
                for i in 0..cols {
                    // Expected probability of the bin by the midpoint rule on a fine subgrid.
                    let mut p = 0.0f64;
                    for jj in 0..sub {
                        let v = (j as f32 + (jj as f32 + 0.5) / sub as f32) / rows as f32;
                        for ii in 0..sub {
                            let u = (i as f32 + (ii as f32 + 0.5) / sub as f32) / cols as f32;
                            let d = latlong::uv_to_dir(Vec2::new(u, v));
                            p += (env.pdf(d) * 2.0 * PI * PI * (PI * v).sin()) as f64;
                        }
                    }
                    let expected = p / (sub * sub * cols * rows) as f64 * n as f64;
                    let observed = counts[j * cols + i] as f64;
                    if expected > 5.0 {
                        chi2 += (observed - expected).powi(2) / expected;
                        dof += 1;
                    } else {
                        assert!(
                            observed < 30.0,
                            "{name}: bin ({i}, {j}) expected {expected:.1}, got {observed}"
                        );
                    }
                }
            }
            // Very loose: the 99.99th percentile of χ² with ≤ 31 degrees of freedom is < 70.
            assert!(chi2 < 70.0, "{name}: chi2 = {chi2:.1} over {dof} bins");
        }
    }

    #[test]
    fn uniform_map_has_the_uniform_density_even_at_the_poles() {
        let flat = EnvImage::from_fn(1024, 512, |_, _| Vec3::splat(0.7)).unwrap();
        let env = map(flat, Mapping::LatLong, 10.0);
        let mut rng = TestRng(6);
        let near_pole = [
            Vec3::new(1e-4, 1.0, 0.0),
            Vec3::new(0.0, -1.0, 3e-4),
            Vec3::Y,
        ];
        let random = (0..1000).map(|_| rng.dir());
        for d in near_pole.into_iter().chain(random) {
            let p = env.pdf(d);
            assert!((p - INV_4PI).abs() < 1e-3 * INV_4PI, "pdf({d}) = {p}");
        }
        for _ in 0..1000 {
            let s = env.sample(rng.next_f32(), 1e-3 * rng.next_f32());
            assert!((s.pdf - INV_4PI).abs() < 1e-3 * INV_4PI, "{s:?}");
        }
    }

    #[test]
    fn sampling_concentrates_on_the_sun() {
        let image = one_texel(32, 16, (9, 2), BRIGHT);
        let sun = latlong::uv_to_dir(texel_centre(&image, 9, 2));
        let env = map(image, Mapping::LatLong, 0.0);
        let mut rng = TestRng(5);
        let near = (0..1000)
            .filter(|_| env.sample(rng.next_f32(), rng.next_f32()).dir.dot(sun) > 0.9)
            .count();
        assert_eq!(near, 1000, "every sample lands near the only lit texel");
    }
}
