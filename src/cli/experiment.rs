//! Experiments: the course's comparison of splitting with Russian roulette by efficiency.
//!
//! The course measures a strategy by its **efficiency** ε = 1 / (σ² · t) ([`stats::efficiency`]).
//! [`run_roulette`] reproduces its two tables on specula's assets, in RGB mode (the course
//! framework's):
//! * the golden bunny (`models/bunny-gold.toml`, 10 spp): Russian roulette without splitting,
//!   and splitting on the first 1 or 2 reflections followed by roulette — on a metal,
//!   "splitting" follows the one reflection weighted by R instead of by roulette with
//!   p = mean(R);
//! * the glass elephant on the flat background (`models/elephant-glass.toml`, 1 spp): no
//!   roulette with splitting on 5 or 10 bounces (paths end there), and roulette without
//!   splitting.
//!
//! Each strategy is rendered `repetitions` times with independent seeds (the same seeds for
//! every strategy: common random numbers, so the film positions agree between rows). A row
//! reports the median render time (measured in-process around [`integrator::render`]) and two
//! variances:
//! * **MSE against a reference**: the mean over pixels of (L − L_ref)² of the luminance against
//!   a high-spp reference render (cached in the output folder), minus the reference's own
//!   variance, averaged over the repetitions. It includes the bias² of a biased strategy;
//! * **the per-pixel estimate**: the mean over pixels of Welford's s²/n of each pixel's
//!   luminance samples (what `specula render --stats` reports); at 1 spp a render has no
//!   within-pixel estimate, so the sample variance of each pixel across the repetitions is used.
//!
//! and the efficiency from each, absolute and relative to the row of roulette without
//! splitting. The experiment also runs the course's check that roulette is right: a lossless
//! glass elephant in a constant environment converges to the background as the maximum depth
//! grows ([`disappearance`]).

use glam::Vec3;
use serde::{Deserialize, Serialize};
use specula::accel::{Accel, Backend, Traverse};
use specula::error::{Error, Result};
use specula::film::{self, Welford};
use specula::integrator::{self, RenderControl, RenderOutput};
use specula::scene::{Mode, RenderSettings, Scene};
use specula::stats;
pub use specula::stats::median;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Seed of the first repetition of every row (repetition k uses `ROW_SEED + k`).
pub const ROW_SEED: u64 = 1;
/// Seed of the reference renders: independent of every row's samples.
pub const REFERENCE_SEED: u64 = 0x5eed_0000_0000_0001;
/// Seed of the disappearance renders.
pub const DISAPPEAR_SEED: u64 = 0x5eed_0000_0000_0002;

/// One rendering strategy: splitting on the first `split` bounces, then roulette or the end of
/// the path.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Strategy {
    pub label: String,
    pub split: u32,
    pub roulette: bool,
}

impl Strategy {
    pub fn new(label: &str, split: u32, roulette: bool) -> Self {
        Strategy {
            label: label.into(),
            split,
            roulette,
        }
    }

    /// `base` with this strategy's split and roulette.
    pub fn settings(&self, base: &RenderSettings) -> RenderSettings {
        RenderSettings {
            split: self.split,
            roulette: self.roulette,
            ..base.clone()
        }
    }
}

/// One of the course's demos: a scene, its samples per pixel, the strategies compared and the
/// strategy of its reference render.
#[derive(Debug, Clone, PartialEq)]
pub struct Demo {
    /// Short name (the scene file's stem), used in file names.
    pub name: String,
    pub title: String,
    pub scene: PathBuf,
    pub spp: u32,
    pub strategies: Vec<Strategy>,
    /// Index into `strategies` of roulette without splitting, the baseline of the relative
    /// efficiencies.
    pub baseline: usize,
    /// How the reference is rendered (an unbiased strategy).
    pub reference: Strategy,
    /// An environment map replacing the scene file's background (relative to the scene file).
    pub environment: Option<String>,
}

impl Demo {
    /// The golden bunny, 10 spp: roulette without splitting, splitting on 1 and on 2
    /// reflections followed by roulette. In [`COURSE_ENVIRONMENT`]: the scene file's city.exr
    /// has a small, very bright sun whose reflections make the variance estimates heavy-tailed
    /// (four seeds at 128×128 gave mean variances from 0.6 to 850), so no table made with it
    /// is reproducible.
    pub fn golden_bunny(models: &Path) -> Demo {
        Demo {
            name: "bunny-gold".into(),
            title: "Golden bunny (courtyard.exr), 10 spp".into(),
            scene: models.join("bunny-gold.toml"),
            spp: 10,
            strategies: vec![
                Strategy::new("RR, no splitting", 0, true),
                Strategy::new("split 1 reflection + RR", 1, true),
                Strategy::new("split 2 reflections + RR", 2, true),
            ],
            baseline: 0,
            reference: Strategy::new("split 2 + RR", 2, true),
            environment: Some(COURSE_ENVIRONMENT.into()),
        }
    }

    /// The glass elephant, 1 spp: no roulette with splitting on 5 and on 10 bounces, roulette
    /// without splitting. In [`COURSE_ENVIRONMENT`]: on the scene file's flat background every
    /// roulette path returns exactly the background (see [`Demo::glass_elephant_flat`]).
    pub fn glass_elephant(models: &Path) -> Demo {
        Demo {
            name: "elephant-glass".into(),
            title: "Glass elephant (courtyard.exr), 1 spp".into(),
            scene: models.join("elephant-glass.toml"),
            spp: 1,
            strategies: vec![
                Strategy::new("no RR, split 5 bounces", 5, false),
                Strategy::new("no RR, split 10 bounces", 10, false),
                Strategy::new("RR, no splitting", 0, true),
            ],
            baseline: 2,
            reference: Strategy::new("split 2 + RR", 2, true),
            environment: Some(COURSE_ENVIRONMENT.into()),
        }
    }

    /// [`Demo::glass_elephant`] on the scene file's flat background (0.8, 0.9, 1.0). A lossless
    /// dielectric in a constant environment makes roulette with p = R a zero-variance
    /// estimator: every path that escapes carries weight exactly 1 and returns the background.
    pub fn glass_elephant_flat(models: &Path) -> Demo {
        Demo {
            name: "elephant-glass-flat".into(),
            title: "Glass elephant (flat background), 1 spp".into(),
            environment: None,
            ..Demo::glass_elephant(models)
        }
    }
}

/// The environment map of the efficiency tables (relative to `models/`): Blender's CC0
/// "courtyard", a sky without a sun disc.
pub const COURSE_ENVIRONMENT: &str = "assets/env/courtyard.exr";

/// Sizes of the roulette experiment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Config {
    pub quick: bool,
    /// Where `roulette.md`, `roulette.png`, `roulette.json` and the cached references go.
    pub out_dir: PathBuf,
    /// The folder of the demo scenes (`models/`).
    pub models_dir: PathBuf,
    pub width: u32,
    pub height: u32,
    /// Independent renders per strategy.
    pub repetitions: u32,
    /// Samples per pixel of the references.
    pub reference_spp: u32,
    /// Samples per pixel of the disappearance renders.
    pub disappear_spp: u32,
    /// Maximum depths of the disappearance check.
    pub disappear_depths: Vec<u32>,
    #[serde(serialize_with = "backend_name")]
    pub backend: Backend,
    /// Progress lines on stderr.
    pub verbose: bool,
}

fn backend_name<S: serde::Serializer>(b: &Backend, s: S) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_str(b.name())
}

impl Config {
    /// The full experiment: 512×512, 16 repetitions, 1024-spp references (minutes; the
    /// references are cached).
    pub fn full(out_dir: impl Into<PathBuf>) -> Config {
        Config {
            quick: false,
            out_dir: out_dir.into(),
            models_dir: default_models_dir(),
            width: 512,
            height: 512,
            repetitions: 16,
            reference_spp: 1024,
            disappear_spp: 64,
            disappear_depths: vec![1, 2, 4, 8, 16, 64, 200],
            backend: Backend::default(),
            verbose: true,
        }
    }

    /// A small version: 64×64, 4 repetitions, 256-spp references (seconds).
    pub fn quick(out_dir: impl Into<PathBuf>) -> Config {
        Config {
            quick: true,
            width: 64,
            height: 64,
            repetitions: 4,
            reference_spp: 256,
            disappear_spp: 16,
            ..Config::full(out_dir)
        }
    }

    /// The course's two demos, and the glass elephant on the flat background.
    pub fn demos(&self) -> Vec<Demo> {
        vec![
            Demo::golden_bunny(&self.models_dir),
            Demo::glass_elephant(&self.models_dir),
            Demo::glass_elephant_flat(&self.models_dir),
        ]
    }
}

/// `./models` when it holds the demo scenes, else the source tree's `models/`.
pub fn default_models_dir() -> PathBuf {
    let local = PathBuf::from("models");
    if local.join("bunny-gold.toml").exists() {
        local
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("models")
    }
}

/// A scene loaded and its acceleration structure built.
pub struct Prepared {
    pub scene: Scene,
    pub accel: Accel,
    /// The scene file's text (part of the reference cache key).
    pub source: String,
}

impl Prepared {
    /// Loads `path` and builds `backend` over it.
    pub fn load(path: &Path, backend: Backend) -> Result<Prepared> {
        Prepared::load_with(path, None, backend)
    }

    /// Loads `path` with its background replaced by the environment map `environment`
    /// (relative to the scene file) when given, and builds `backend` over it.
    pub fn load_with(path: &Path, environment: Option<&str>, backend: Backend) -> Result<Prepared> {
        let mut source = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let mut file = specula::scene::file::SceneFile::parse(&source, path)?;
        if let Some(env) = environment {
            file.background.environment = Some(env.into());
            source.push_str(&format!("\n# experiment: environment = {env:?}\n"));
        }
        let base = path.parent().unwrap_or(Path::new("."));
        let scene = Scene::build(&file, base, path).map_err(|e| {
            Error::invalid(format!("{e} (the demo assets come from scripts/setup.sh)"))
        })?;
        Prepared::new(scene, source, backend)
    }

    /// Builds `backend` over a scene built elsewhere.
    pub fn new(scene: Scene, source: String, backend: Backend) -> Result<Prepared> {
        let accel = Accel::build(backend, &scene.shapes())?;
        Ok(Prepared {
            scene,
            accel,
            source,
        })
    }

    /// The scene's settings in RGB mode at `width × height`, `spp` samples per pixel.
    pub fn base_settings(&self, width: u32, height: u32, spp: u32) -> RenderSettings {
        RenderSettings {
            mode: Mode::Rgb,
            width,
            height,
            spp,
            ..self.scene.settings.clone()
        }
    }

    /// Renders with `settings` (to completion; no interruption).
    pub fn render(&self, settings: &RenderSettings) -> RenderOutput {
        render_with(&self.scene, &self.accel, settings)
    }
}

/// Renders `scene` on `accel` with `settings` to completion.
pub fn render_with(scene: &Scene, accel: &Accel, settings: &RenderSettings) -> RenderOutput {
    let cancel = AtomicBool::new(false);
    let progress = |_: u64| {};
    let control = RenderControl {
        cancel: &cancel,
        progress: &progress,
        trace_out_of_view: false,
    };
    specula::with_traverse!(accel, a => run_render(scene, a, settings, &control))
}

fn run_render<T: Traverse>(
    scene: &Scene,
    accel: &T,
    settings: &RenderSettings,
    control: &RenderControl<'_>,
) -> RenderOutput {
    integrator::render(scene, accel, settings, control)
}

/// Luminance of linear RGB.
#[inline]
pub fn luminance(p: Vec3) -> f64 {
    specula::spectrum::luminance(p) as f64
}

/// The mean squared error of the luminance of `pixels` against `reference`: the mean over
/// pixels of (L − L_ref)². Against the exact expected image this is the image's mean variance
/// plus its mean squared bias.
pub fn luminance_mse(pixels: &[Vec3], reference: &[Vec3]) -> f64 {
    assert_eq!(pixels.len(), reference.len(), "image sizes differ");
    let n = pixels.len().max(1) as f64;
    pixels
        .iter()
        .zip(reference)
        .map(|(&p, &r)| (luminance(p) - luminance(r)).powi(2))
        .sum::<f64>()
        / n
}

/// Per-pixel variance across independent renders: Welford over the renders of each pixel's
/// luminance. [`across_variance`] turns it into the image's mean variance.
#[derive(Debug, Clone)]
pub struct AcrossRenders {
    pub pixels: Vec<Welford>,
}

impl AcrossRenders {
    pub fn new(n: usize) -> Self {
        AcrossRenders {
            pixels: vec![Welford::default(); n],
        }
    }

    /// Adds one render's pixel values.
    pub fn add(&mut self, pixels: &[Vec3]) {
        for (w, &p) in self.pixels.iter_mut().zip(pixels) {
            w.add(luminance(p));
        }
    }

    /// The mean over pixels of the sample variance of the pixel's value across the renders
    /// (the variance of one render's pixel estimate; 0 with fewer than two renders).
    pub fn mean_variance(&self) -> f64 {
        across_variance(&self.pixels)
    }
}

/// The mean over pixels of the sample variance s² of each [`Welford`] accumulator.
pub fn across_variance(w: &[Welford]) -> f64 {
    w.iter().map(Welford::sample_variance).sum::<f64>() / w.len().max(1) as f64
}

/// Mean and standard error of the mean of `v` (SE is NaN for fewer than two values).
pub fn mean_se(v: &[f64]) -> (f64, f64) {
    let mut w = Welford::default();
    for &x in v {
        w.add(x);
    }
    let se = if w.n < 2 {
        f64::NAN
    } else {
        w.variance_of_mean().sqrt()
    };
    (w.mean, se)
}

/// A high-spp render that the rows are compared against.
#[derive(Debug, Clone)]
pub struct Reference {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<Vec3>,
    pub info: ReferenceInfo,
    /// Where it is cached (None: not cached).
    pub path: Option<PathBuf>,
    /// Whether it was read from the cache.
    pub cached: bool,
}

/// What the sidecar JSON of a cached reference records.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReferenceInfo {
    /// The cache key: scene file text, settings and specula version (the hash in the name).
    pub key: String,
    pub spp: u32,
    pub settings: String,
    /// The reference's own mean variance (per-pixel s²/n of the luminance).
    pub mean_variance: f64,
    pub mean_luminance: f64,
    pub render_seconds: f64,
}

impl Reference {
    /// A reference from a finished render.
    pub fn from_render(out: &RenderOutput, key: String, settings: &RenderSettings) -> Reference {
        let pixels = out.film.pixels();
        let mean_luminance = mean_luminance(&pixels);
        Reference {
            width: out.film.width,
            height: out.film.height,
            pixels,
            info: ReferenceInfo {
                key,
                spp: settings.spp,
                settings: format!("{settings:?}"),
                mean_variance: out.film.mean_variance(),
                mean_luminance,
                render_seconds: out.render_time.as_secs_f64(),
            },
            path: None,
            cached: false,
        }
    }

    /// The mean squared error against this reference of `pixels`, minus the reference's own
    /// variance (its expected contribution), so that it estimates the image's variance plus
    /// its squared bias.
    pub fn mse(&self, pixels: &[Vec3]) -> f64 {
        luminance_mse(pixels, &self.pixels) - self.info.mean_variance
    }
}

/// The mean luminance of an image.
pub fn mean_luminance(pixels: &[Vec3]) -> f64 {
    pixels.iter().map(|&p| luminance(p)).sum::<f64>() / pixels.len().max(1) as f64
}

/// FNV-1a, 64 bits: a stable hash for cache file names.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// The reference of `scene` rendered with `settings`, read from `dir` when a matching one is
/// cached there (`reference-NAME-HASH.exr` and `.json`; the hash covers the scene file's text,
/// the settings and the specula version), else rendered and cached.
pub fn reference(
    prepared: &Prepared,
    settings: &RenderSettings,
    dir: &Path,
    name: &str,
) -> Result<Reference> {
    let key = format!(
        "specula {}\n{settings:?}\n{}",
        env!("CARGO_PKG_VERSION"),
        prepared.source
    );
    let stem = format!("reference-{name}-{:016x}", fnv1a(key.as_bytes()));
    let exr = dir.join(format!("{stem}.exr"));
    let json = dir.join(format!("{stem}.json"));
    if let Some(r) = read_cached(&exr, &json, &key, settings) {
        return Ok(r);
    }
    film::output::check_outputs(&[&exr, &json], &prepared.scene.inputs)?;
    let out = prepared.render(settings);
    let mut r = Reference::from_render(&out, key, settings);
    film::write_image_with(
        &exr,
        r.width,
        r.height,
        &r.pixels,
        film::PngOptions::default(),
        &film::Metadata {
            partial: None,
            spp: settings.spp,
            seed: settings.seed,
        },
    )?;
    let text = serde_json::to_string_pretty(&r.info)
        .map_err(|e| Error::invalid(format!("{}: {e}", json.display())))?;
    film::write_atomic(&json, (text + "\n").as_bytes())?;
    r.path = Some(exr);
    Ok(r)
}

fn read_cached(exr: &Path, json: &Path, key: &str, s: &RenderSettings) -> Option<Reference> {
    let text = std::fs::read_to_string(json).ok()?;
    let info: ReferenceInfo = serde_json::from_str(&text).ok()?;
    if info.key != key {
        return None;
    }
    let (w, h, pixels) = film::read_exr(exr).ok()?;
    if (w, h) != (s.width, s.height) {
        return None;
    }
    Some(Reference {
        width: w,
        height: h,
        pixels,
        info,
        path: Some(exr.to_path_buf()),
        cached: true,
    })
}

/// Where a row's per-pixel variance estimate comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum VarianceSource {
    /// Welford s²/n of each render's own samples, averaged over the repetitions.
    WithinRender,
    /// The sample variance of each pixel across the repetitions (1 spp).
    AcrossRenders,
}

/// One strategy measured: times, variances, efficiencies and the image mean.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    pub strategy: Strategy,
    pub spp: u32,
    pub max_depth: u32,
    pub repetitions: u32,
    /// Median render time, seconds.
    pub seconds: f64,
    /// Every repetition's render time.
    pub seconds_all: Vec<f64>,
    /// Rays traced per pixel (all kinds, mean over the repetitions).
    pub rays_per_pixel: f64,
    /// MSE of the luminance against the reference minus the reference's variance, mean over
    /// the repetitions (NaN without a reference).
    pub mse: f64,
    /// Standard error of `mse` over the repetitions.
    pub mse_se: f64,
    /// The per-pixel variance estimate (see `variance_source`).
    pub variance: f64,
    pub variance_source: VarianceSource,
    /// Welford s²/n within each render, mean over the repetitions (0 at 1 spp).
    pub variance_within: f64,
    /// Sample variance across the repetitions (0 with one repetition).
    pub variance_across: f64,
    /// 1 / (mse × seconds).
    pub efficiency_mse: f64,
    /// 1 / (variance × seconds).
    pub efficiency_variance: f64,
    /// Efficiencies over the demo's baseline row's (set by [`DemoReport::new`]; NaN before).
    pub relative_mse: f64,
    pub relative_variance: f64,
    /// Mean luminance of the image, mean over the repetitions.
    pub mean_luminance: f64,
    /// Image mean minus the reference's (NaN without a reference), and its standard error.
    pub bias: f64,
    pub bias_se: f64,
}

/// Renders `strategy` `repetitions` times (seeds `ROW_SEED + k`) with `base` and measures it
/// against `reference`.
pub fn measure(
    prepared: &Prepared,
    base: &RenderSettings,
    strategy: &Strategy,
    repetitions: u32,
    reference: Option<&Reference>,
) -> Row {
    let settings = strategy.settings(base);
    let n_px = settings.width as usize * settings.height as usize;
    let mut across = AcrossRenders::new(n_px);
    let (mut times, mut mses, mut within, mut means) = (vec![], vec![], vec![], vec![]);
    let mut rays = 0u64;
    for k in 0..repetitions.max(1) {
        let s = RenderSettings {
            seed: ROW_SEED + k as u64,
            ..settings.clone()
        };
        let out = prepared.render(&s);
        let px = out.film.pixels();
        times.push(out.render_time.as_secs_f64());
        within.push(out.film.mean_variance());
        means.push(mean_luminance(&px));
        rays += out.rays.total();
        if let Some(r) = reference {
            mses.push(r.mse(&px));
        }
        across.add(&px);
    }
    let reps = times.len();
    let seconds = median(&times);
    let (mse, mse_se) = if mses.is_empty() {
        (f64::NAN, f64::NAN)
    } else {
        mean_se(&mses)
    };
    let variance_within = within.iter().sum::<f64>() / reps as f64;
    let variance_across = across.mean_variance();
    let (variance, variance_source) = if settings.spp >= 2 {
        (variance_within, VarianceSource::WithinRender)
    } else {
        (variance_across, VarianceSource::AcrossRenders)
    };
    let mean_lum = means.iter().sum::<f64>() / reps as f64;
    let (bias, bias_se) = match reference {
        Some(r) => {
            // SE of an image mean: sqrt(mean pixel variance / pixels), over the repetitions.
            let se_row = (variance / n_px as f64 / reps as f64).sqrt();
            let se_ref = (r.info.mean_variance / n_px as f64).sqrt();
            (
                mean_lum - r.info.mean_luminance,
                (se_row * se_row + se_ref * se_ref).sqrt(),
            )
        }
        None => (f64::NAN, (variance / n_px as f64 / reps as f64).sqrt()),
    };
    Row {
        strategy: strategy.clone(),
        spp: settings.spp,
        max_depth: settings.max_depth,
        repetitions: reps as u32,
        seconds,
        seconds_all: times,
        rays_per_pixel: rays as f64 / reps as f64 / n_px as f64,
        mse,
        mse_se,
        variance,
        variance_source,
        variance_within,
        variance_across,
        efficiency_mse: stats::efficiency(mse, seconds),
        efficiency_variance: stats::efficiency(variance, seconds),
        relative_mse: f64::NAN,
        relative_variance: f64::NAN,
        mean_luminance: mean_lum,
        bias,
        bias_se,
    }
}

/// One demo's table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DemoReport {
    pub name: String,
    pub title: String,
    pub scene: String,
    /// The environment map replacing the scene's background, if any.
    pub environment: Option<String>,
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub reference_strategy: Strategy,
    pub reference_spp: u32,
    pub reference_file: Option<String>,
    pub reference_cached: bool,
    pub reference_seconds: f64,
    pub reference_mean_variance: f64,
    pub reference_mean_luminance: f64,
    pub baseline: usize,
    pub rows: Vec<Row>,
}

impl DemoReport {
    /// The table of `demo`, with the rows' efficiencies relative to the baseline row.
    pub fn new(demo: &Demo, reference: &Reference, mut rows: Vec<Row>) -> DemoReport {
        let (b_mse, b_var) = (
            rows[demo.baseline].efficiency_mse,
            rows[demo.baseline].efficiency_variance,
        );
        for r in &mut rows {
            r.relative_mse = r.efficiency_mse / b_mse;
            r.relative_variance = r.efficiency_variance / b_var;
        }
        DemoReport {
            name: demo.name.clone(),
            title: demo.title.clone(),
            scene: demo.scene.display().to_string(),
            environment: demo.environment.clone(),
            width: reference.width,
            height: reference.height,
            spp: demo.spp,
            reference_strategy: demo.reference.clone(),
            reference_spp: reference.info.spp,
            reference_file: reference.path.as_ref().map(|p| p.display().to_string()),
            reference_cached: reference.cached,
            reference_seconds: reference.info.render_seconds,
            reference_mean_variance: reference.info.mean_variance,
            reference_mean_luminance: reference.info.mean_luminance,
            baseline: demo.baseline,
            rows,
        }
    }
}

/// One maximum depth of the disappearance check.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DisappearRow {
    pub max_depth: u32,
    /// Mean over the elephant's pixels of |L − L_background|.
    pub mean_abs_diff: f64,
    /// What `mean_abs_diff` is for an unbiased image of this noise: √(2/π) × the mean per-pixel
    /// standard deviation (of a Gaussian error).
    pub noise_level: f64,
    /// Mean over the elephant's pixels of L − L_background (signed), and its standard error.
    pub mean_diff: f64,
    pub mean_diff_se: f64,
    pub seconds: f64,
}

/// The course's check that roulette is right.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Disappearance {
    pub scene: String,
    pub spp: u32,
    pub background_luminance: f64,
    /// Pixels entirely covered by the object (every camera sample hits it).
    pub object_pixels: usize,
    pub rows: Vec<DisappearRow>,
}

/// A lossless object in a constant environment converges to the background as the maximum
/// depth grows (with roulette, no splitting): per depth, the mean difference of the object's
/// pixels to the background. The object's pixels are those whose every camera sample hits it
/// (found by a render of depth 0, which is black there; the same seed gives the same film
/// positions).
pub fn disappearance(
    prepared: &Prepared,
    width: u32,
    height: u32,
    spp: u32,
    depths: &[u32],
) -> Result<Disappearance> {
    let specula::environment::Environment::Constant(bg) = prepared.scene.environment else {
        return Err(Error::invalid(
            "the disappearance check needs a constant background",
        ));
    };
    let l_bg = luminance(bg);
    let base = RenderSettings {
        seed: DISAPPEAR_SEED,
        split: 0,
        roulette: true,
        ..prepared.base_settings(width, height, spp)
    };
    let mask_out = prepared.render(&RenderSettings {
        max_depth: 0,
        ..base.clone()
    });
    let mask: Vec<usize> = mask_out
        .film
        .sum
        .iter()
        .enumerate()
        .filter(|(i, s)| **s == glam::DVec3::ZERO && mask_out.film.count[*i] > 0)
        .map(|(i, _)| i)
        .collect();
    if mask.is_empty() {
        return Err(Error::invalid("the object covers no pixel entirely"));
    }
    let m = mask.len() as f64;
    let mut rows = Vec::new();
    for &d in depths {
        let out = prepared.render(&RenderSettings {
            max_depth: d,
            ..base.clone()
        });
        let px = out.film.pixels();
        let (mut abs, mut signed, mut sd, mut var) = (0.0, 0.0, 0.0, 0.0);
        for &i in &mask {
            let diff = luminance(px[i]) - l_bg;
            abs += diff.abs();
            signed += diff;
            let v = out.film.luminance[i].variance_of_mean();
            sd += v.sqrt();
            var += v;
        }
        rows.push(DisappearRow {
            max_depth: d,
            mean_abs_diff: abs / m,
            noise_level: (2.0 / std::f64::consts::PI).sqrt() * sd / m,
            mean_diff: signed / m,
            mean_diff_se: var.sqrt() / m,
            seconds: out.render_time.as_secs_f64(),
        });
    }
    Ok(Disappearance {
        scene: String::new(),
        spp,
        background_luminance: l_bg,
        object_pixels: mask.len(),
        rows,
    })
}

/// Everything the roulette experiment measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RouletteReport {
    pub machine: String,
    pub command: String,
    pub config: Config,
    pub demos: Vec<DemoReport>,
    pub disappearance: Disappearance,
    pub total_seconds: f64,
}

/// The machine: CPU model, logical CPUs, render threads, OS and traversal backend.
pub fn machine_description(backend: Backend) -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    let os = std::fs::read_to_string("/etc/os-release")
        .ok()
        .and_then(|t| {
            t.lines()
                .find_map(|l| l.strip_prefix("PRETTY_NAME="))
                .map(|v| v.trim_matches('"').to_string())
        })
        .unwrap_or_else(|| std::env::consts::OS.to_string());
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!(
        "{cpu}, {cpus} logical CPU{}, {} render thread{}, {os}, {} backend",
        if cpus == 1 { "" } else { "s" },
        rayon::current_num_threads(),
        if rayon::current_num_threads() == 1 {
            ""
        } else {
            "s"
        },
        backend.name()
    )
}

/// Runs the roulette experiment (without writing its outputs; the cached references go to
/// `config.out_dir`, which must exist).
pub fn run_roulette(config: &Config) -> Result<RouletteReport> {
    let start = Instant::now();
    let log = |msg: String| {
        if config.verbose {
            eprintln!("specula experiment: {msg}");
        }
    };
    let mut demos = Vec::new();
    for demo in config.demos() {
        let prepared =
            Prepared::load_with(&demo.scene, demo.environment.as_deref(), config.backend)?;
        check_report_outputs(config, &prepared.scene.inputs)?;
        let base = prepared.base_settings(config.width, config.height, demo.spp);
        let ref_settings = RenderSettings {
            spp: config.reference_spp,
            seed: REFERENCE_SEED,
            ..demo.reference.settings(&base)
        };
        let t = Instant::now();
        let reference = reference(&prepared, &ref_settings, &config.out_dir, &demo.name)?;
        log(format!(
            "{}: reference {} spp {} ({:.1} s)",
            demo.name,
            reference.info.spp,
            if reference.cached {
                "read from the cache"
            } else {
                "rendered"
            },
            t.elapsed().as_secs_f64()
        ));
        let mut rows = Vec::new();
        for strategy in &demo.strategies {
            let row = measure(
                &prepared,
                &base,
                strategy,
                config.repetitions,
                Some(&reference),
            );
            log(format!(
                "{}: {}: {:.3} s, MSE {:.3e}, per-pixel variance {:.3e}",
                demo.name, strategy.label, row.seconds, row.mse, row.variance
            ));
            rows.push(row);
        }
        demos.push(DemoReport::new(&demo, &reference, rows));
    }
    let elephant = Demo::glass_elephant(&config.models_dir);
    let prepared = Prepared::load(&elephant.scene, config.backend)?;
    check_report_outputs(config, &prepared.scene.inputs)?;
    let mut disappearance = disappearance(
        &prepared,
        config.width,
        config.height,
        config.disappear_spp,
        &config.disappear_depths,
    )?;
    disappearance.scene = elephant.scene.display().to_string();
    log(format!(
        "disappearance: mean |L − L_bg| {}",
        disappearance
            .rows
            .iter()
            .map(|r| format!("{:.4}", r.mean_abs_diff))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    Ok(RouletteReport {
        machine: machine_description(config.backend),
        command: format!(
            "specula experiment roulette{} -o {}",
            if config.quick { " --quick" } else { "" },
            config.out_dir.display()
        ),
        config: config.clone(),
        demos,
        disappearance,
        total_seconds: start.elapsed().as_secs_f64(),
    })
}

/// The files [`roulette_command`] writes into `config.out_dir`.
fn report_outputs(config: &Config) -> [PathBuf; 3] {
    ["roulette.md", "roulette.png", "roulette.json"].map(|f| config.out_dir.join(f))
}

/// Refuses report outputs that would replace one of a demo scene's `inputs` (or each other),
/// before its renders are spent.
fn check_report_outputs(config: &Config, inputs: &[PathBuf]) -> Result<()> {
    let outputs = report_outputs(config);
    let outputs: Vec<&Path> = outputs.iter().map(PathBuf::as_path).collect();
    specula::film::output::check_outputs(&outputs, inputs)
}

/// Runs the roulette experiment and writes `roulette.md`, `roulette.png` and `roulette.json`
/// into `config.out_dir` (created if missing).
pub fn roulette_command(config: &Config) -> Result<RouletteReport> {
    std::fs::create_dir_all(&config.out_dir).map_err(|e| Error::io(&config.out_dir, e))?;
    let report = run_roulette(config)?;
    let [md, png, json] = report_outputs(config);
    specula::film::write_atomic(&md, report.markdown().as_bytes())?;
    write_chart(&report, &png)?;
    let text = serde_json::to_string_pretty(&report)
        .map_err(|e| Error::invalid(format!("{}: {e}", json.display())))?;
    specula::film::write_atomic(&json, (text + "\n").as_bytes())?;
    Ok(report)
}

/// A number in a table: 3 significant digits, "—" when not finite.
fn sci(x: f64) -> String {
    if !x.is_finite() {
        "—".into()
    } else if x != 0.0 && (x.abs() >= 1e4 || x.abs() < 1e-2) {
        format!("{x:.2e}")
    } else {
        format!("{x:.3}")
    }
}

impl RouletteReport {
    /// The tables as Markdown.
    pub fn markdown(&self) -> String {
        use std::fmt::Write;
        let c = &self.config;
        let mut s = String::new();
        let _ = writeln!(s, "# Russian roulette vs splitting: efficiency\n");
        let _ = writeln!(
            s,
            "Command: `{}`{}. Machine: {}. Total {:.0} s. Times are wall-clock render times \
             measured in-process around `render()`, the median of {} renders per row; the \
             machine was shared with other work, so they are noisy.\n",
            self.command,
            if c.quick { " (the quick version)" } else { "" },
            self.machine,
            self.total_seconds,
            c.repetitions
        );
        let _ = writeln!(
            s,
            "RGB mode (the course framework's: R, G, B at 700, 550, 425 nm), {}×{} pixels. \
             Each strategy is rendered {} times with seeds {}…{} (the same seeds for every \
             strategy). Variances are of the pixel luminance. **MSE** is the mean over pixels \
             of (L − L_ref)² against the reference, minus the reference's own variance, averaged \
             over the renders (± its standard error over them); it includes a biased strategy's \
             bias². **Per-pixel** is Welford's s²/n of each pixel's samples averaged over the \
             image (what `specula render --stats` reports); at 1 spp (marked ¹) it is the \
             sample variance of each pixel across the {} renders. Efficiency ε = 1/(σ² · t) \
             in 1/s; *rel.* is ε over the ε of roulette without splitting. *Mean − ref* is the \
             image's mean luminance minus the reference's (± its standard error).\n",
            c.width,
            c.height,
            c.repetitions,
            ROW_SEED,
            ROW_SEED + c.repetitions as u64 - 1,
            c.repetitions
        );
        for d in &self.demos {
            let _ = writeln!(s, "## {}\n", d.title);
            if d.environment.is_none() {
                let _ = writeln!(
                    s,
                    "On a constant background a lossless glass object makes roulette with p = R \
                     exact: every path that escapes has weight 1 and returns the background, so \
                     roulette's variance is rounding error and its efficiency unbounded, while \
                     the truncated splitting rows keep variance and lose light. This is why the \
                     table above uses an environment map.\n"
                );
            }
            let _ = writeln!(
                s,
                "Scene `{}`{}. Reference: {} ({} spp, {}, own variance {}, mean luminance {:.4}).\n",
                d.scene,
                match &d.environment {
                    Some(e) => format!(" with the environment `{e}`"),
                    None => String::new(),
                },
                d.reference_strategy.label,
                d.reference_spp,
                match (&d.reference_file, d.reference_cached) {
                    (Some(f), true) => format!("cached in `{f}`"),
                    (Some(f), false) =>
                        format!("rendered in {:.1} s, cached in `{f}`", d.reference_seconds),
                    (None, _) => "not cached".into(),
                },
                sci(d.reference_mean_variance),
                d.reference_mean_luminance
            );
            let _ = writeln!(
                s,
                "| strategy | time (s) | rays/pixel | MSE | per-pixel variance | ε (MSE) | ε (per-pixel) | rel. ε (MSE) | rel. ε (per-pixel) | mean − ref |"
            );
            let _ = writeln!(s, "|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|");
            for r in &d.rows {
                let mark = if r.variance_source == VarianceSource::AcrossRenders {
                    " ¹"
                } else {
                    ""
                };
                let _ = writeln!(
                    s,
                    "| {} | {:.3} | {:.2} | {} ± {} | {}{} | {} | {} | {:.2} | {:.2} | {:+.4} ± {:.4} |",
                    r.strategy.label,
                    r.seconds,
                    r.rays_per_pixel,
                    sci(r.mse),
                    sci(r.mse_se),
                    sci(r.variance),
                    mark,
                    sci(r.efficiency_mse),
                    sci(r.efficiency_variance),
                    r.relative_mse,
                    r.relative_variance,
                    r.bias,
                    r.bias_se
                );
            }
            let _ = writeln!(s);
        }
        let g = &self.disappearance;
        let _ = writeln!(s, "## Roulette check: the glass elephant disappears\n");
        let _ = writeln!(
            s,
            "A lossless glass elephant in a constant environment converges to the background as \
             the maximum depth grows (roulette, no splitting, {} spp, {}×{}). Over the {} pixels \
             the elephant covers entirely: the mean |L − L_bg| (background luminance {:.4}), \
             what that is for pure noise of the image's per-pixel variance (√(2/π) σ), and the \
             signed mean difference.\n",
            g.spp, c.width, c.height, g.object_pixels, g.background_luminance
        );
        let _ = writeln!(
            s,
            "| max depth | mean \\|L − L_bg\\| | noise level | mean L − L_bg | time (s) |"
        );
        let _ = writeln!(s, "|--:|--:|--:|--:|--:|");
        for r in &g.rows {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} ± {} | {:.2} |",
                r.max_depth,
                sci(r.mean_abs_diff),
                sci(r.noise_level),
                sci(r.mean_diff),
                sci(r.mean_diff_se),
                r.seconds
            );
        }
        s
    }
}

/// A tick label of a log axis: two decimals between 0.01 and 100, else a power of ten.
fn tick(v: f64) -> String {
    if (0.01..100.0).contains(&v) {
        let s = format!("{v:.2}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.0e}")
    }
}

/// Draws the chart: the efficiencies relative to roulette without splitting of both demos (log
/// scale), and the disappearance curve.
pub fn write_chart(report: &RouletteReport, path: &Path) -> Result<()> {
    use super::chart::FONT;
    use plotters::prelude::*;
    let e = |e: &dyn std::fmt::Display| e.to_string();
    super::chart::write_png_chart(path, 1500, 520, |root| {
        let areas = root.split_evenly((1, 3));
        let colours = [RGBColor(31, 119, 180), RGBColor(255, 127, 14)];
        for (area, d) in areas.iter().zip(report.demos.iter().take(2)) {
            let n = d.rows.len();
            let values: Vec<f64> = d
                .rows
                .iter()
                .flat_map(|r| [r.relative_mse, r.relative_variance])
                .filter(|v| v.is_finite() && *v > 0.0)
                .collect();
            let lo = values.iter().cloned().fold(1.0, f64::min) / 2.0;
            let hi = values.iter().cloned().fold(1.0, f64::max) * 2.0;
            let labels: Vec<String> = d.rows.iter().map(|r| r.strategy.label.clone()).collect();
            let mut chart = ChartBuilder::on(area)
                .caption(&d.title, (FONT, super::chart::TITLE))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d(-0.5f64..(n as f64 - 0.5), (lo..hi).log_scale())
                .map_err(|x| e(&x))?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(2 * n + 1)
                .x_label_formatter(&|x| {
                    let i = x.round();
                    if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < labels.len() {
                        labels[i as usize].clone()
                    } else {
                        String::new()
                    }
                })
                .y_label_formatter(&|v| tick(*v))
                .y_desc("efficiency relative to RR, no splitting")
                .label_style((FONT, super::chart::LABEL))
                .draw()
                .map_err(|x| e(&x))?;
            for (k, (name, colour)) in [("from the MSE", colours[0]), ("per-pixel", colours[1])]
                .into_iter()
                .enumerate()
            {
                let bars: Vec<_> = d
                    .rows
                    .iter()
                    .enumerate()
                    .filter_map(|(i, r)| {
                        let v = if k == 0 {
                            r.relative_mse
                        } else {
                            r.relative_variance
                        };
                        (v.is_finite() && v > 0.0).then(|| {
                            let x0 = i as f64 - 0.4 + 0.4 * k as f64;
                            Rectangle::new([(x0, lo), (x0 + 0.38, v)], colour.filled())
                        })
                    })
                    .collect();
                chart
                    .draw_series(bars)
                    .map_err(|x| e(&x))?
                    .label(name)
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 10, y + 5)], colour.filled())
                    });
            }
            chart
                .draw_series(LineSeries::new(
                    [(-0.5, 1.0), (n as f64 - 0.5, 1.0)],
                    BLACK.stroke_width(1),
                ))
                .map_err(|x| e(&x))?;
            chart
                .configure_series_labels()
                .label_font((FONT, super::chart::LABEL))
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperLeft)
                .draw()
                .map_err(|x| e(&x))?;
        }
        let g = &report.disappearance;
        let pts: Vec<(f64, f64, f64)> = g
            .rows
            .iter()
            .map(|r| (r.max_depth as f64, r.mean_abs_diff, r.noise_level))
            .filter(|p| p.1 > 0.0 && p.2 > 0.0)
            .collect();
        let ys = pts.iter().flat_map(|p| [p.1, p.2]);
        let lo = ys.clone().fold(f64::INFINITY, f64::min).min(1.0) / 2.0;
        let hi = ys.fold(0.0, f64::max).max(g.background_luminance) * 2.0;
        let xmax = pts.iter().map(|p| p.0).fold(1.0, f64::max) * 1.5;
        let mut chart = ChartBuilder::on(&areas[2])
            .caption(
                "Roulette check: the glass elephant disappears",
                (FONT, super::chart::TITLE),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d((0.8f64..xmax).log_scale(), (lo..hi).log_scale())
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| tick(*v))
            .x_desc("maximum depth")
            .y_desc("mean |L − L_background| over the elephant")
            .label_style((FONT, super::chart::LABEL))
            .draw()
            .map_err(|x| e(&x))?;
        for (k, (name, colour)) in [
            ("mean |L − L_bg|", colours[0]),
            ("noise level √(2/π)σ", colours[1]),
        ]
        .into_iter()
        .enumerate()
        {
            let line: Vec<(f64, f64)> = pts
                .iter()
                .map(|p| (p.0, if k == 0 { p.1 } else { p.2 }))
                .collect();
            chart
                .draw_series(LineSeries::new(line.clone(), colour.stroke_width(2)))
                .map_err(|x| e(&x))?
                .label(name)
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], colour));
            chart
                .draw_series(line.iter().map(|&p| Circle::new(p, 3, colour.filled())))
                .map_err(|x| e(&x))?;
        }
        chart
            .configure_series_labels()
            .label_font((FONT, super::chart::LABEL))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(|x| e(&x))?;
        Ok(())
    })
}
