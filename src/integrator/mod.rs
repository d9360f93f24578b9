//! The render loop: passes of samples over tiles scheduled by rayon, camera rays traced in
//! batches (packets on Embree), deterministic per-sample random numbers, interruption at tile
//! boundaries; and, in [`path`], the radiance estimate of one camera path.
//!
//! **Modes.** In RGB mode (what the course framework did) a path carries R, G, B and media are
//! evaluated at 700, 550, 425 nm. In spectral mode (the default) a path carries four
//! wavelengths — a hero wavelength, stratified over the pixel's samples, and three rotated
//! companions ([`crate::spectrum::Wavelengths`]); media are evaluated at those wavelengths, RGB
//! inputs are upsampled (Smits 1999; illuminants × D65), and each path's radiance goes through
//! the CIE 1931 colour-matching functions to XYZ and then linear sRGB.

pub mod path;

use crate::accel::{Hit, Ray, Traverse};
use crate::film::{Film, ShiftedSums, Welford, Welford3};
use crate::rng::Rng;
use crate::scene::{Mode, RenderSettings, Scene};
use crate::spectrum::{self, LaneBasis, Wavelengths};
use glam::DVec3;
use glam::{Vec3, Vec4};

use path::{Colour, Escape, MediaStack, MediaTable, MediumSample, PathMedia, PathTracer};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Rec. 709 / sRGB luminance weights of linear R, G, B.
pub const LUMINANCE: Vec3 = Vec3::new(0.2126, 0.7152, 0.0722);

/// Edge length of the square tiles the image is rendered in.
pub const TILE: u32 = 16;

/// Counters of one render.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct RayCounts {
    pub camera: u64,
    pub reflection: u64,
    pub refraction: u64,
    pub shadow: u64,
    /// Samples rejected because they were NaN or infinite.
    pub non_finite: u64,
}

impl RayCounts {
    pub fn total(&self) -> u64 {
        self.camera + self.reflection + self.refraction + self.shadow
    }
    fn add(&mut self, o: &RayCounts) {
        self.camera += o.camera;
        self.reflection += o.reflection;
        self.refraction += o.refraction;
        self.shadow += o.shadow;
        self.non_finite += o.non_finite;
    }
}

/// The result of a render.
#[derive(Debug, Clone)]
pub struct RenderOutput {
    pub film: Film,
    pub rays: RayCounts,
    pub render_time: Duration,
    /// False when the render was interrupted: some pixels have fewer samples than asked.
    pub complete: bool,
    /// Pixel samples rendered, and asked for.
    pub samples_done: u64,
    pub samples_total: u64,
}

/// Controls of a running render: a cancel flag checked at every tile boundary and a progress
/// callback called with the number of pixel samples of each finished tile pass.
pub struct RenderControl<'a> {
    pub cancel: &'a AtomicBool,
    pub progress: &'a (dyn Fn(u64) + Sync),
}

/// Samples per pixel rendered in one pass over the image. Interrupts take effect at the next
/// tile of a pass, so this bounds how long a Ctrl-C waits; every pixel sample keeps its own
/// random numbers, so the pass size does not change the image.
pub const PASS_SPP: u32 = 8;

/// The RGB mode's wavelengths for the lanes R, G, B (the course framework's), lane 3 unused.
pub const RGB_LANE_WAVELENGTHS: [f32; 4] = [700.0, 550.0, 425.0, 550.0];

struct TileResult {
    sum: Vec<Vec3>,
    luminance: Vec<ShiftedSums<f64>>,
    channels: Vec<ShiftedSums<DVec3>>,
    rays: RayCounts,
}

/// A tile's share of the film, accumulated over the passes.
struct TileFilm {
    x0: u32,
    y0: u32,
    w: u32,
    h: u32,
    sum: Vec<Vec3>,
    luminance: Vec<Welford>,
    channels: Vec<Welford3>,
    rays: RayCounts,
    /// Pixel samples rendered (non-finite ones included).
    samples: u64,
}

impl TileFilm {
    fn new(x0: u32, y0: u32, w: u32, h: u32) -> Self {
        let n = (w * h) as usize;
        TileFilm {
            x0,
            y0,
            w,
            h,
            sum: vec![Vec3::ZERO; n],
            luminance: vec![Welford::default(); n],
            channels: vec![Welford3::default(); n],
            rays: RayCounts::default(),
            samples: 0,
        }
    }

    /// Adds one pass over the tile.
    fn merge(&mut self, pass: &TileResult, spp: u32) {
        self.rays.add(&pass.rays);
        self.samples += self.sum.len() as u64 * spp as u64;
        for k in 0..self.sum.len() {
            self.sum[k] += pass.sum[k];
            self.luminance[k].merge(&pass.luminance[k].stats());
            self.channels[k].merge(&pass.channels[k].stats());
        }
    }
}

/// Per-thread scratch buffers of a tile pass, allocated once per tile pass (never per ray).
struct Batch<'m> {
    rays: Vec<Ray>,
    hits: Vec<Option<Hit>>,
    rngs: Vec<Rng>,
    /// Per camera ray of the batch, the stratum of its hero wavelength: the sample index
    /// permuted per pixel, so that the wavelength is independent of the film stratum.
    wavelength_strata: Vec<u32>,
    media: PathMedia<'m>,
    /// Per path of the batch: its radiance so far (lanes), and in spectral mode its
    /// wavelengths and lane basis.
    radiance: Vec<Vec4>,
    wavelengths: Vec<Wavelengths>,
    lanes: Vec<LaneBasis>,
    /// The batch's rays that escaped to the environment, looked up together at its end.
    escapes: Vec<Escape>,
}

/// Renders `scene` with backend `accel`.
///
/// The image is rendered in passes of [`PASS_SPP`] samples; each pass renders all
/// [`TILE`]² tiles in parallel. Within a tile, the camera rays of one sample index are traced
/// as one batch ([`Traverse::intersect_many`]: packets on Embree), their paths followed one by
/// one (secondary rays singly: Embree's packets are slower on incoherent rays), and the
/// batch's rays that escaped to the environment are looked up together, four at a time
/// ([`crate::environment::Environment::radiance4`]). Every pixel sample draws
/// from its own generator keyed by (seed, pixel, sample) and pixels add their samples in
/// sample order, so the image is bit-identical for any number of threads.
pub fn render<T: Traverse>(
    scene: &Scene,
    accel: &T,
    settings: &RenderSettings,
    control: &RenderControl<'_>,
) -> RenderOutput {
    if settings.mode == Mode::Spectral {
        // One-time set-up outside the render clock, like the scene's loading.
        LaneBasis::prepare();
        Wavelengths::prepare();
    }
    let start = Instant::now();
    let (w, h) = (settings.width, settings.height);
    // The film is kept tile by tile during the render, so that every pass merges its samples
    // in parallel (no serial step between passes); it is assembled once at the end.
    let mut tiles: Vec<TileFilm> = (0..h.div_ceil(TILE))
        .flat_map(|ty| (0..w.div_ceil(TILE)).map(move |tx| (tx * TILE, ty * TILE)))
        .map(|(x0, y0)| TileFilm::new(x0, y0, TILE.min(w - x0), TILE.min(h - y0)))
        .collect();
    let rgb_media: Vec<MediumSample> = scene
        .media
        .iter()
        .map(|m| MediumSample::new(m, RGB_LANE_WAVELENGTHS, scene.unit_m))
        .collect();
    let ctx = Context {
        scene,
        accel,
        settings,
        raygen: scene.camera.rays(w, h),
        strata: ((settings.spp as f64).sqrt() as u32).max(1),
        offset_floor: 1e-6 * scene.bounds().radius().max(1e-3),
        rgb_media: &rgb_media,
        media_table: match settings.mode {
            Mode::Spectral => Some(MediaTable::new(&scene.media, scene.unit_m)),
            Mode::Rgb => None,
        },
    };

    let mut complete = true;
    let mut s0 = 0;
    while s0 < settings.spp && complete {
        let s1 = (s0 + PASS_SPP).min(settings.spp);
        let done = tiles
            .par_iter_mut()
            .map(|tile| {
                if control.cancel.load(Ordering::Relaxed) {
                    return 0;
                }
                let result = ctx.render_tile(tile.x0, tile.y0, s0..s1);
                tile.merge(&result, s1 - s0);
                (control.progress)((tile.w * tile.h * (s1 - s0)) as u64);
                1
            })
            .sum::<usize>();
        complete = done == tiles.len();
        s0 = s1;
    }
    let mut film = Film::new(w, h);
    let mut rays = RayCounts::default();
    let mut samples_done = 0u64;
    for t in &tiles {
        rays.add(&t.rays);
        samples_done += t.samples;
        for j in 0..t.h {
            for i in 0..t.w {
                let k = (j * t.w + i) as usize;
                let p = ((t.y0 + j) * w + t.x0 + i) as usize;
                film.sum[p] = t.sum[k];
                film.count[p] = t.luminance[k].n;
                film.luminance[p] = t.luminance[k];
                film.channels[p] = t.channels[k];
            }
        }
    }
    RenderOutput {
        film,
        rays,
        render_time: start.elapsed(),
        complete,
        samples_done,
        samples_total: w as u64 * h as u64 * settings.spp as u64,
    }
}

/// What every tile of a render shares.
struct Context<'a, T: Traverse> {
    scene: &'a Scene,
    accel: &'a T,
    settings: &'a RenderSettings,
    raygen: crate::camera::RayGen,
    strata: u32,
    offset_floor: f32,
    rgb_media: &'a [MediumSample],
    /// Spectral mode: the media tabulated for fast evaluation at a path's wavelengths.
    media_table: Option<MediaTable>,
}

impl<T: Traverse> Context<'_, T> {
    /// Where sample `s` lies within its pixel: jittered strata on the first strata² samples
    /// (cell origin and size), the whole pixel after. The same for every pixel.
    fn stratum(&self, s: u32) -> (f32, f32, f32) {
        let n = self.strata;
        if (s as u64) < n as u64 * n as u64 {
            let size = 1.0 / n as f32;
            ((s % n) as f32 * size, (s / n) as f32 * size, size)
        } else {
            (0.0, 0.0, 1.0)
        }
    }

    fn render_tile(&self, x0: u32, y0: u32, samples: std::ops::Range<u32>) -> TileResult {
        let settings = self.settings;
        let w = settings.width;
        let (tw, th) = (TILE.min(w - x0), TILE.min(settings.height - y0));
        let n = (tw * th) as usize;
        let mut tile = TileResult {
            sum: vec![Vec3::ZERO; n],
            luminance: vec![ShiftedSums::default(); n],
            channels: vec![ShiftedSums::default(); n],
            rays: RayCounts::default(),
        };
        let mut batch = Batch {
            rays: Vec::with_capacity(n),
            hits: vec![None; n],
            rngs: Vec::with_capacity(n),
            wavelength_strata: Vec::with_capacity(n),
            media: match &self.media_table {
                Some(table) => PathMedia::lazy(table),
                None => PathMedia::fixed(self.rgb_media),
            },
            radiance: vec![Vec4::ZERO; n],
            wavelengths: match settings.mode {
                Mode::Spectral => vec![Wavelengths::sample(0.0); n],
                Mode::Rgb => Vec::new(),
            },
            lanes: match settings.mode {
                Mode::Spectral => vec![LaneBasis::default(); n],
                Mode::Rgb => Vec::new(),
            },
            escapes: Vec::with_capacity(2 * n),
        };
        for s in samples {
            // Camera rays of this sample index for the whole tile, traced as one batch.
            batch.rays.clear();
            batch.rngs.clear();
            batch.wavelength_strata.clear();
            let (ox, oy, size) = self.stratum(s);
            for y in y0..y0 + th {
                for x in x0..x0 + tw {
                    let pixel = y as u64 * w as u64 + x as u64;
                    let mut rng = Rng::for_sample(settings.seed, pixel, s as u64);
                    let (jx, jy) = rng.uniform2();
                    let (fx, fy) = (x as f32 + ox + jx * size, y as f32 + oy + jy * size);
                    batch.rays.push(self.raygen.ray(fx, fy));
                    batch.rngs.push(rng);
                    if settings.mode == Mode::Spectral {
                        let key = crate::rng::mix64(pixel ^ settings.seed.rotate_left(32)) as u32;
                        batch
                            .wavelength_strata
                            .push(crate::rng::permute(s, settings.spp, key));
                    }
                }
            }
            self.accel.intersect_many(&batch.rays, &mut batch.hits);
            tile.rays.camera += n as u64;
            batch.escapes.clear();
            for k in 0..n {
                batch.radiance[k] = self.sample(&mut batch, k, &mut tile.rays);
            }
            // The environment's share, four escapes at a time.
            let env = &self.scene.environment;
            for chunk in batch.escapes.chunks(4) {
                let mut dirs = [Vec3::Z; 4];
                for (d, e) in dirs.iter_mut().zip(chunk) {
                    *d = e.dir;
                }
                let rgb = env.radiance4(dirs);
                for (e, rgb) in chunk.iter().zip(rgb) {
                    let l = match settings.mode {
                        Mode::Rgb => Vec4::from((rgb, 0.0)),
                        Mode::Spectral => batch.lanes[e.path as usize].illuminant(rgb),
                    };
                    batch.radiance[e.path as usize] += e.weight * l;
                }
            }
            for k in 0..n {
                let l = batch.radiance[k];
                let rgb = match settings.mode {
                    Mode::Rgb => l.truncate(),
                    Mode::Spectral => spectrum::xyz_to_linear_srgb(
                        batch.lanes[k].to_xyz(l, &batch.wavelengths[k]),
                    ),
                };
                if rgb.is_finite() {
                    tile.sum[k] += rgb;
                    tile.luminance[k].add(LUMINANCE.dot(rgb) as f64);
                    tile.channels[k].add(rgb.as_dvec3());
                } else {
                    tile.rays.non_finite += 1;
                }
            }
        }
        tile
    }

    /// The radiance (lanes) of camera sample `k` of the batch, but for what its escaping rays
    /// bring from the environment (recorded in `batch.escapes`). In spectral mode it also
    /// records the path's wavelengths and lane basis (`batch.wavelengths[k]`, `batch.lanes[k]`).
    fn sample(&self, batch: &mut Batch<'_>, k: usize, counts: &mut RayCounts) -> Vec4 {
        let settings = self.settings;
        let ray = batch.rays[k];
        let hit = batch.hits[k];
        let rng = &mut batch.rngs[k];
        match settings.mode {
            Mode::Rgb => {
                let mut tracer = PathTracer::new(
                    self.scene,
                    self.accel,
                    &mut batch.media,
                    Colour::Rgb,
                    settings,
                    self.offset_floor,
                    counts,
                    rng,
                    &mut batch.escapes,
                    k as u32,
                );
                tracer.li_hit(ray, hit, 0, MediaStack::default(), Vec4::ONE)
            }
            Mode::Spectral => {
                // Hero wavelength stratified over the pixel's samples, in a per-pixel random
                // order of the strata (independent of the film position's stratum).
                let stratum = batch.wavelength_strata[k];
                let u = (stratum as f32 + rng.uniform()) / settings.spp as f32;
                let wl = Wavelengths::sample_visible(u);
                batch.media.start_path(wl.lambda());
                // Built in its slot of the batch (no copy of its 160 bytes).
                batch.lanes[k].set(&wl);
                let mut tracer = PathTracer::new(
                    self.scene,
                    self.accel,
                    &mut batch.media,
                    Colour::Spectral(&batch.lanes[k], wl),
                    settings,
                    self.offset_floor,
                    counts,
                    rng,
                    &mut batch.escapes,
                    k as u32,
                );
                let l = tracer.li_hit(ray, hit, 0, MediaStack::default(), Vec4::ONE);
                batch.wavelengths[k] = tracer.wavelengths().unwrap_or(wl);
                l
            }
        }
    }
}
