//! Full-render benchmarks of the two demo scenes, and traversal-only replays of their rays.
//!
//! * `render/{bunny,elephant}/{spectral,rgb}/t{1,2}`: one complete render of
//!   `models/bunny-gold.toml` (depth 8) or `models/elephant-glass-city.toml` (depth 16) with
//!   Embree, as `specula render` does it after loading (the acceleration structure is built once
//!   outside the timing). Throughput is reported in rays (criterion's "elem/s" = rays/s).
//! * `traverse/...`: the exact rays that render traced — recorded once by wrapping the backend in
//!   a [`Traverse`] that logs every call — replayed through Embree alone: the path tracer's
//!   waves (the camera rays traced — not those of batches out of the scene's view, which the
//!   render answers without a traversal —, then each bounce's rays) in the same batches and calls
//!   (`intersect_coherent` for the camera rays: packets; `intersect_many` for the others:
//!   packets where coherent), any single rays (`intersect`) and the shadow rays (`occluded`)
//!   one by one, on the same number of threads. This is the
//!   render's traversal-only cost, so render Mrays/s ÷ traversal Mrays/s is the fraction of the
//!   time that is *not* shading, sampling and film work (the target: ≥ 0.7).
//!   The ratio report also replays **all** of the render's rays — recorded from the same
//!   render with [`RenderControl::trace_out_of_view`], so with the camera rays the film mask
//!   answers, traced as packets —: render Mrays/s over those rays ÷ Embree's rate on them, the
//!   render's speed against tracing its rays with nothing else to do.
//!
//! Sizes: `SPECULA_BENCH_SIZE` (default 512: 512×512), `SPECULA_BENCH_SPP` (default 16);
//! `SPECULA_BENCH_SPLIT` sets the splitting depth (default: the scene's — 2 for the bunny, 0,
//! roulette on every bounce as Mitsuba's path tracer does, for the elephant; 2 splits the
//! elephant's first two bounces).
//! Scenes need the assets of `scripts/setup.sh`; a missing asset skips that scene.
//!
//! `SPECULA_RATIO_JSON=FILE cargo bench --bench render` skips criterion and writes, per scene,
//! mode and thread count, the median of `SPECULA_RATIO_REPEATS` (default 3) renders and replays:
//! render s, traversal-only s, both Mrays/s and their ratio, for the traced rays and for all
//! rays (used by `scripts/render-bench.sh`).
//!
//! `SPECULA_WAVES=1 cargo bench --bench render` skips criterion and prints, per scene and mode,
//! a table of the render's waves (camera rays, then each bounce) traced by Embree as single
//! rays, as packets of 16, and as the renderer traces them (packets where coherent).
//!
//! `SPECULA_RAYS_DIR=DIR cargo bench --bench render` skips criterion and writes every demo's
//! RGB-mode rays to `DIR/{bunny,elephant}.rays` (per ray 8 little-endian f32: origin, direction,
//! tnear, tfar; in the order traced), then prints the traversal-only replay's median time
//! (`SPECULA_RATIO_REPEATS`) on 1 and 2 threads — for `benches/mitsuba/traverse.py`, which
//! traces the same file with Mitsuba's own Embree.

use criterion::{BenchmarkId, Criterion, Throughput};
use specula::accel::{Accel, Backend, Hit, Ray, Traverse};
use specula::integrator::{self, RenderControl, RenderOutput};
use specula::scene::{Mode, Scene};
use specula::stats::median;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use rayon::prelude::*;

struct Demo {
    name: &'static str,
    file: &'static str,
    depth: u32,
}

const DEMOS: [Demo; 2] = [
    Demo {
        name: "bunny",
        file: "models/bunny-gold.toml",
        depth: 8,
    },
    Demo {
        name: "elephant",
        file: "models/elephant-glass-city.toml",
        depth: 16,
    },
];

const MODES: [(Mode, &str); 2] = [(Mode::Spectral, "spectral"), (Mode::Rgb, "rgb")];
const THREADS: [usize; 2] = [1, 2];

fn env_u32(name: &str, default: u32) -> u32 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The scene with the benchmark's size, spp, depth and mode; `None` when its assets are absent.
fn load(demo: &Demo, mode: Mode) -> Option<Scene> {
    let path = root().join(demo.file);
    let mut scene = match Scene::load(&path) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("render bench: skipping {}: {e}", demo.name);
            return None;
        }
    };
    let size = env_u32("SPECULA_BENCH_SIZE", 512);
    let s = &mut scene.settings;
    s.width = size;
    s.height = size;
    s.spp = env_u32("SPECULA_BENCH_SPP", 16);
    s.split = env_u32("SPECULA_BENCH_SPLIT", s.split);
    s.max_depth = demo.depth;
    s.mode = mode;
    scene.validate_settings().expect("valid settings");
    Some(scene)
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool")
}

/// Renders `scene` as `specula render` does; `trace_out_of_view`: also trace the camera rays
/// the film mask answers ([`RenderControl::trace_out_of_view`]; the same image).
fn render_with<T: Traverse>(scene: &Scene, accel: &T, trace_out_of_view: bool) -> RenderOutput {
    let cancel = AtomicBool::new(false);
    let progress = |_: u64| {};
    let control = RenderControl {
        cancel: &cancel,
        progress: &progress,
        trace_out_of_view,
    };
    integrator::render(scene, accel, &scene.settings, &control)
}

fn render(scene: &Scene, accel: &Accel) -> RenderOutput {
    specula::with_traverse!(accel, a => render_with(scene, a, false))
}

/// A backend wrapper that records every ray it is asked to trace.
struct Recorder<'a, T> {
    inner: &'a T,
    log: Mutex<RayLog>,
}

#[derive(Default)]
struct RayLog {
    /// Waves (camera rays, then each bounce's rays), as passed to `intersect_coherent` (the
    /// camera rays) or `intersect_many`.
    batches: Vec<Vec<Ray>>,
    /// Per wave: whether it came through `intersect_coherent`.
    coherent: Vec<bool>,
    /// Single closest-hit rays (`intersect`), in the order traced. The path tracer traces its
    /// continuation rays in waves, so for the demos this holds none.
    closest: Vec<Ray>,
    /// Shadow rays.
    shadow: Vec<Ray>,
}

impl RayLog {
    fn push_wave(&mut self, rays: &[Ray], coherent: bool) {
        self.batches.push(rays.to_vec());
        self.coherent.push(coherent);
    }

    /// The waves, each with whether it came through `intersect_coherent` (for the Embree-only
    /// waves report).
    #[cfg(feature = "embree")]
    fn waves(&self) -> impl Iterator<Item = (&[Ray], bool)> {
        self.batches
            .iter()
            .map(Vec::as_slice)
            .zip(self.coherent.iter().copied())
    }

    fn total(&self) -> u64 {
        (self.batches.iter().map(Vec::len).sum::<usize>() + self.closest.len() + self.shadow.len())
            as u64
    }
}

impl<T: Traverse> Traverse for Recorder<'_, T> {
    fn intersect(&self, ray: &Ray) -> Option<Hit> {
        self.log.lock().unwrap().closest.push(*ray);
        self.inner.intersect(ray)
    }
    fn occluded(&self, ray: &Ray) -> bool {
        self.log.lock().unwrap().shadow.push(*ray);
        self.inner.occluded(ray)
    }
    fn intersect_many(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        self.log.lock().unwrap().push_wave(rays, false);
        self.inner.intersect_many(rays, hits)
    }
    fn intersect_coherent(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        self.log.lock().unwrap().push_wave(rays, true);
        self.inner.intersect_coherent(rays, hits)
    }
    fn name(&self) -> &'static str {
        "recorder"
    }
}

/// Renders once on one thread (so each path's rays stay in the order the render traced them)
/// and returns every ray traced; with `trace_out_of_view`, the camera rays out of the scene's
/// view included (every ray of the render).
fn record(scene: &Scene, accel: &Accel, trace_out_of_view: bool) -> RayLog {
    specula::with_traverse!(accel, a => {
        let rec = Recorder { inner: a, log: Mutex::new(RayLog::default()) };
        let out = pool(1).install(|| render_with(scene, &rec, trace_out_of_view));
        let log = rec.log.into_inner().unwrap();
        assert_eq!(log.total(), out.rays.traced(), "the recorder saw every ray traced");
        log
    })
}

/// Traces the recorded rays with the backend alone (on the current rayon pool): the waves
/// through the calls the render made, the rest in chunks of 256 single rays. Returns a checksum so
/// nothing is optimised away.
fn replay(log: &RayLog, accel: &Accel) -> u64 {
    specula::with_traverse!(accel, a => replay_with(log, a))
}

fn replay_with<T: Traverse>(log: &RayLog, a: &T) -> u64 {
    let cam: u64 = log
        .batches
        .par_iter()
        .zip(&log.coherent)
        .map_init(
            Vec::new,
            |hits: &mut Vec<Option<Hit>>, (rays, &coherent)| {
                hits.clear();
                hits.resize(rays.len(), None);
                if coherent {
                    a.intersect_coherent(rays, hits);
                } else {
                    a.intersect_many(rays, hits);
                }
                hits.iter().filter(|h| h.is_some()).count() as u64
            },
        )
        .sum();
    let closest: u64 = log
        .closest
        .par_chunks(256)
        .map(|c| c.iter().filter(|r| a.intersect(r).is_some()).count() as u64)
        .sum();
    let shadow: u64 = log
        .shadow
        .par_chunks(256)
        .map(|c| c.iter().filter(|r| a.occluded(r)).count() as u64)
        .sum();
    cam + closest + shadow
}

fn build(scene: &Scene) -> Accel {
    Accel::build(Backend::Embree, &scene.shapes()).expect("embree build")
}

/// Runs `f` for every demo whose assets are present in each of `modes`, on every thread
/// count: the scene, its Embree structure, the log of the rays its render traces, the thread
/// count and a pool of that many threads.
fn each_case(
    modes: &[(Mode, &str)],
    mut f: impl FnMut(&Demo, &str, &Scene, &Accel, &RayLog, usize, &rayon::ThreadPool),
) {
    for demo in &DEMOS {
        for &(mode, mode_name) in modes {
            let Some(scene) = load(demo, mode) else {
                continue;
            };
            let accel = build(&scene);
            let log = record(&scene, &accel, false);
            for threads in THREADS {
                f(
                    demo,
                    mode_name,
                    &scene,
                    &accel,
                    &log,
                    threads,
                    &pool(threads),
                );
            }
        }
    }
}

fn criterion_benches(c: &mut Criterion) {
    each_case(&MODES, |demo, mode_name, scene, accel, log, threads, p| {
        let rays = log.total();
        let id = format!("{}/{mode_name}", demo.name);
        let mut g = c.benchmark_group("render");
        g.sample_size(10)
            .measurement_time(Duration::from_secs(20))
            .warm_up_time(Duration::from_secs(1))
            .throughput(Throughput::Elements(rays));
        g.bench_function(BenchmarkId::new(&id, format!("t{threads}")), |b| {
            b.iter(|| p.install(|| render(scene, accel)).rays.traced())
        });
        g.finish();
        let mut g = c.benchmark_group("traverse");
        g.sample_size(10)
            .measurement_time(Duration::from_secs(10))
            .warm_up_time(Duration::from_secs(1))
            .throughput(Throughput::Elements(rays));
        g.bench_function(BenchmarkId::new(&id, format!("t{threads}")), |b| {
            b.iter(|| p.install(|| replay(log, accel)))
        });
        g.finish();
    });
}

/// The `SPECULA_RATIO_JSON` report: render vs traversal-only, alternating (render, replay,
/// render, replay, …) so that machine load hits both alike.
fn ratio_report(out: &Path) {
    let repeats = env_u32("SPECULA_RATIO_REPEATS", 3).max(1);
    let mut rows = Vec::new();
    // Every ray of the render, the camera rays the film mask answers included: recorded once
    // per scene and mode (each_case runs its thread counts one after the other).
    let mut all_log: Option<((&str, String), RayLog)> = None;
    each_case(&MODES, |demo, mode_name, scene, accel, log, threads, p| {
        let rays = log.total();
        let case = (demo.name, mode_name.to_string());
        if all_log.as_ref().is_none_or(|(c, _)| *c != case) {
            all_log = Some((case, record(scene, accel, true)));
        }
        let all = &all_log.as_ref().expect("recorded above").1;
        let all_rays = all.total();
        let (mut tr, mut tt, mut ta) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..repeats {
            let t0 = Instant::now();
            let o = p.install(|| render(scene, accel));
            tr.push(t0.elapsed().as_secs_f64());
            assert_eq!(o.rays.traced(), rays, "renders are deterministic");
            assert_eq!(
                o.rays.total(),
                all_rays,
                "the film mask only answers camera rays"
            );
            let t0 = Instant::now();
            std::hint::black_box(p.install(|| replay(log, accel)));
            tt.push(t0.elapsed().as_secs_f64());
            let t0 = Instant::now();
            std::hint::black_box(p.install(|| replay(all, accel)));
            ta.push(t0.elapsed().as_secs_f64());
        }
        let (r, t, a) = (median(&tr), median(&tt), median(&ta));
        let row = serde_json::json!({
            "scene": demo.name, "mode": mode_name, "threads": threads,
            "width": scene.settings.width, "height": scene.settings.height,
            "spp": scene.settings.spp, "max_depth": demo.depth,
            "rays": rays, "wave_rays": log.batches.iter().map(Vec::len).sum::<usize>(),
            "closest_rays": log.closest.len(), "shadow_rays": log.shadow.len(),
            "render_s": r, "traverse_s": t, "render_times_s": tr, "traverse_times_s": tt,
            "render_mrays_s": rays as f64 / r / 1e6,
            "traverse_mrays_s": rays as f64 / t / 1e6,
            "ratio": t / r,
            "all_rays": all_rays, "traverse_all_s": a, "traverse_all_times_s": ta,
            "render_all_mrays_s": all_rays as f64 / r / 1e6,
            "traverse_all_mrays_s": all_rays as f64 / a / 1e6,
            "ratio_all": a / r,
        });
        eprintln!(
            "{:8} {:8} t{threads}: render {r:.3} s; traced rays: traversal only {t:.3} s \
             ({:.2} Mrays/s), ratio {:.2}; all rays: traversal only {a:.3} s ({:.2} Mrays/s), \
             ratio {:.2}",
            demo.name,
            mode_name,
            rays as f64 / t / 1e6,
            t / r,
            all_rays as f64 / a / 1e6,
            a / r
        );
        rows.push(row);
    });
    std::fs::write(out, serde_json::to_string_pretty(&rows).unwrap()).expect("write ratio JSON");
}

/// The `SPECULA_WAVES=1` report: per wave of the path tracer (wave 0 = camera rays, wave d
/// = the rays leaving the d-th bounce), the time Embree takes for the wave's rays as single
/// rays, as 16-wide packets throughout, as `intersect_many` traces them (packets where
/// [`specula::accel::coherent`]), and as the render traces them (the camera rays through
/// `intersect_coherent`: packets throughout); one thread, best of 3. The evidence for the
/// coherence test, and for skipping it on camera rays.
#[cfg(feature = "embree")]
fn wave_report() {
    use specula::accel::embree::PacketSize;
    each_case(&MODES, |demo, mode_name, scene, accel, log, threads, _| {
        if threads != 1 {
            return;
        }
        let Accel::Embree(e) = accel else {
            unreachable!("built with Embree")
        };
        // A wave whose rays all start at the camera begins a batch's wavefront.
        let eye = scene.camera.origin;
        let mut waves: Vec<Vec<(&[Ray], bool)>> = Vec::new();
        let mut d = 0;
        for (b, coherent) in log.waves() {
            d = if b.iter().all(|r| r.origin == eye) {
                0
            } else {
                d + 1
            };
            if waves.len() <= d {
                waves.resize(d + 1, Vec::new());
            }
            waves[d].push((b, coherent));
        }
        println!("\n{} {mode_name}, one thread (ms; best of 3)\n", demo.name);
        println!(
            "| wave | rays | single rays | packets of 16 | `intersect_many` | as rendered | single / packets |"
        );
        println!("|---:|---:|---:|---:|---:|---:|---:|");
        let longest = log.batches.iter().map(Vec::len).max().unwrap_or(0);
        let mut hits = vec![None; longest];
        let best = |f: &mut dyn FnMut()| {
            (0..3)
                .map(|_| {
                    let t0 = Instant::now();
                    f();
                    t0.elapsed().as_secs_f64() * 1e3
                })
                .fold(f64::INFINITY, f64::min)
        };
        for (d, batches) in waves.iter().enumerate() {
            let n: usize = batches.iter().map(|(b, _)| b.len()).sum();
            let single = best(&mut || {
                for r in batches.iter().flat_map(|(b, _)| b.iter()) {
                    std::hint::black_box(e.intersect(r));
                }
            });
            let packets = best(&mut || {
                for (b, _) in batches {
                    e.intersect_many_with(PacketSize::X16, b, &mut hits[..b.len()]);
                }
            });
            let many = best(&mut || {
                for (b, _) in batches {
                    e.intersect_many(b, &mut hits[..b.len()]);
                }
            });
            let rendered = best(&mut || {
                for &(b, coherent) in batches {
                    if coherent {
                        e.intersect_coherent(b, &mut hits[..b.len()]);
                    } else {
                        e.intersect_many(b, &mut hits[..b.len()]);
                    }
                }
            });
            println!(
                "| {d} | {n} | {single:.1} | {packets:.1} | {many:.1} | {rendered:.1} | {:.2} |",
                single / packets
            );
        }
    });
}

/// The `SPECULA_RAYS_DIR` report (see the module doc).
fn rays_report(dir: &Path) {
    let repeats = env_u32("SPECULA_RATIO_REPEATS", 3).max(1);
    std::fs::create_dir_all(dir).expect("create the rays directory");
    each_case(
        &[(Mode::Rgb, "rgb")],
        |demo, _, _, accel, log, threads, p| {
            let rays = log.total();
            let file = dir.join(format!("{}.rays", demo.name));
            if threads == 1 {
                let all = log
                    .batches
                    .iter()
                    .flatten()
                    .chain(&log.closest)
                    .chain(&log.shadow);
                let mut bytes = Vec::with_capacity(rays as usize * 32);
                for r in all {
                    let (o, d) = (r.origin, r.dir);
                    for x in [o.x, o.y, o.z, d.x, d.y, d.z, r.tnear, r.tfar] {
                        bytes.extend_from_slice(&x.to_le_bytes());
                    }
                }
                std::fs::write(&file, bytes).expect("write the rays");
            }
            let mut hits = 0;
            let times: Vec<f64> = (0..repeats)
                .map(|_| {
                    let t0 = Instant::now();
                    hits = std::hint::black_box(p.install(|| replay(log, accel)));
                    t0.elapsed().as_secs_f64()
                })
                .collect();
            let t = median(&times);
            println!(
            "{} t{threads}: {rays} rays, {hits} hits, traversal only {t:.3} s ({:.2} Mrays/s), {} wave / {} single / {} shadow rays -> {}",
            demo.name,
            rays as f64 / t / 1e6,
            log.batches.iter().map(Vec::len).sum::<usize>(),
            log.closest.len(),
            log.shadow.len(),
            file.display()
        );
        },
    );
}

fn main() {
    if let Ok(d) = std::env::var("SPECULA_RAYS_DIR") {
        rays_report(Path::new(&d));
        return;
    }
    if let Ok(p) = std::env::var("SPECULA_RATIO_JSON") {
        ratio_report(Path::new(&p));
        return;
    }
    #[cfg(feature = "embree")]
    if std::env::var_os("SPECULA_WAVES").is_some() {
        wave_report();
        return;
    }
    // No plots: criterion's plotters backend needs system fonts (it panics without them), and
    // the numbers are what matters here.
    let mut c = Criterion::default().without_plots().configure_from_args();
    criterion_benches(&mut c);
    c.final_summary();
}
