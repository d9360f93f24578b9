//! Traversal benchmarks: the shared ray sets, a timed runner, the table and the chart of
//! `specula bench`, reused by the criterion benches in `benches/`.
//!
//! # Ray sets
//! All generators are deterministic (fixed seeds), so every backend and the C reference
//! program (`benches/c/rtc_bench.c`) trace exactly the same rays.
//! - **camera** ([`camera_rays`]): one ray through each pixel centre of the automatic camera
//!   ([`Camera::auto`], 40° vertical field of view), 1024 × 1024 by default. Rays are ordered in
//!   16 × 16 pixel tiles, row-major tile order, and in Morton (Z) order inside a tile, so every
//!   aligned run of 4, 16, 64 or 256 rays is a square block of pixels: packets of 4/16 are
//!   2 × 2 / 4 × 4 blocks, packets of 8 are 4 × 2 blocks, and a thread's chunk
//!   ([`CHUNK`] = 16 tiles) is a coherent strip of tiles.
//! - **incoherent** ([`incoherent_rays`]): origins uniform on the mesh's bounding sphere (centre
//!   and radius of the bounding box, [`Bounds::radius`]), each aimed at a point uniform in the
//!   bounding box; directions normalised; `t` in `[0, ∞)`. Neighbouring rays are unrelated.
//! - **shadow** ([`shadow_rays`]): occlusion queries from the hit points of the camera rays
//!   (misses are dropped) towards points uniform on the bounding sphere, as segments
//!   `p + t (q − p)` with `t` in `[10⁻⁴, 1 − 10⁻⁴]`; roughly half leave the surface on its
//!   visible side.
//!
//! # Measurements
//! [`measure`] times full passes over a ray set on a rayon pool of a given size; the pool
//! takes the rays in chunks of [`CHUNK`] consecutive rays. [`run`] interleaves the backends
//! pass by pass (A B C A B C …, one warm-up pass each) so that they see the same machine load,
//! and reports the median of the timed passes. Build settings: Embree with
//! [`Options::DEFAULT`](specula::accel::embree::Options::DEFAULT) (build quality medium, not
//! robust); obvhs with [`BUILD_PARAMS`] (its medium preset);
//! the Rust code with whatever `-C target-cpu` the build used ([`rust_target`] says).

use glam::Vec3;
use rayon::prelude::*;
use specula::accel::bvh::{BvhAccel, BvhLayout, BUILD_PARAMS};
#[cfg(feature = "embree")]
use specula::accel::embree::{EmbreeAccel, Options, PacketSize};
use specula::accel::{Hit, Ray, Shape, Traverse};
use specula::camera::{Bounds, Camera, AUTO_FOV_DEG};
use specula::error::{Error, Result};
use specula::rng::Rng;
use specula::sampling::uniform_sphere;
pub use specula::stats::median;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Rays a thread takes at a time (16 tiles of 16 × 16 camera rays).
pub const CHUNK: usize = 4096;

/// Side of the square camera-ray tiles.
pub const TILE: u32 = 16;

/// Default camera resolution (`SIZE × SIZE` rays).
pub const SIZE: u32 = 1024;

/// Seeds of the random ray sets.
pub const INCOHERENT_SEED: u64 = 0x1C0;
pub const SHADOW_SEED: u64 = 0x5AD;

/// The ray sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RayKind {
    /// Closest hits of primary rays from the automatic camera.
    Camera,
    /// Closest hits of random rays from the bounding sphere into the bounding box.
    Incoherent,
    /// Occlusion (any-hit) rays from the camera hits towards the bounding sphere.
    Shadow,
}

impl RayKind {
    pub const ALL: [RayKind; 3] = [RayKind::Camera, RayKind::Incoherent, RayKind::Shadow];

    pub fn name(self) -> &'static str {
        match self {
            RayKind::Camera => "camera",
            RayKind::Incoherent => "incoherent",
            RayKind::Shadow => "shadow",
        }
    }

    /// Whether the rays ask for occlusion rather than the closest hit.
    pub fn occlusion(self) -> bool {
        self == RayKind::Shadow
    }
}

impl std::fmt::Display for RayKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A triangle mesh to benchmark.
#[derive(Debug, Clone)]
pub struct Mesh {
    /// File stem, with "_x16" etc. appended when subdivided.
    pub name: String,
    pub positions: Vec<Vec3>,
    pub indices: Vec<[u32; 3]>,
    /// The files it was read from: the mesh file and its MTL libraries (none for a mesh made
    /// in memory). No output may replace them.
    pub inputs: Vec<PathBuf>,
}

impl Mesh {
    /// Loads an OFF or OBJ file (all its triangles, materials ignored) and applies
    /// `subdivisions` rounds of [`subdivide`].
    pub fn load(path: &Path, subdivisions: u32) -> Result<Mesh> {
        let mesh = specula::scene::mesh::load_mesh(path)?;
        let name = path.file_stem().map_or_else(
            || path.display().to_string(),
            |s| s.to_string_lossy().into(),
        );
        let mut inputs = vec![path.to_path_buf()];
        inputs.extend(mesh.sources);
        Ok(Mesh {
            inputs,
            ..Mesh::new(name, mesh.positions, mesh.indices).subdivided(subdivisions)
        })
    }

    pub fn new(name: impl Into<String>, positions: Vec<Vec3>, indices: Vec<[u32; 3]>) -> Mesh {
        Mesh {
            name: name.into(),
            positions,
            indices,
            inputs: Vec::new(),
        }
    }

    /// `rounds` rounds of [`subdivide`]; the name gets "_x" and 4^rounds appended.
    pub fn subdivided(mut self, rounds: u32) -> Mesh {
        for _ in 0..rounds {
            (self.positions, self.indices) = subdivide(&self.positions, &self.indices);
        }
        if rounds > 0 {
            self.name = format!("{}_x{}", self.name, 4u64.pow(rounds));
        }
        self
    }

    pub fn shape(&self) -> Shape<'_> {
        Shape::Triangles {
            positions: &self.positions,
            indices: &self.indices,
        }
    }

    /// The bounding box of the vertices that triangles use.
    pub fn bounds(&self) -> Bounds {
        let mut b = Bounds::EMPTY;
        for tri in &self.indices {
            for &i in tri {
                b.extend(self.positions[i as usize]);
            }
        }
        b
    }

    pub fn triangles(&self) -> usize {
        self.indices.len()
    }
}

/// One round of 1 → 4 midpoint subdivision: every triangle `(a, b, c)` becomes
/// `(a, ab, ca)`, `(ab, b, bc)`, `(ca, bc, c)` and `(ab, bc, ca)`, where `ab` is the midpoint of
/// edge `a b`. Midpoints are shared between the triangles of an edge, so a watertight mesh stays
/// watertight; the surface is unchanged (the new triangles are coplanar with the old ones).
/// refined_elephant (88,928 triangles) subdivided twice has 1,422,848.
pub fn subdivide(positions: &[Vec3], indices: &[[u32; 3]]) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut pos = positions.to_vec();
    let mut mid: HashMap<(u32, u32), u32> = HashMap::with_capacity(indices.len() * 3 / 2 + 1);
    let mut out = Vec::with_capacity(indices.len() * 4);
    let mut midpoint = |a: u32, b: u32, pos: &mut Vec<Vec3>| -> u32 {
        *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
            let p = 0.5 * (pos[a as usize] + pos[b as usize]);
            pos.push(p);
            (pos.len() - 1) as u32
        })
    };
    for &[a, b, c] in indices {
        let ab = midpoint(a, b, &mut pos);
        let bc = midpoint(b, c, &mut pos);
        let ca = midpoint(c, a, &mut pos);
        out.extend_from_slice(&[[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
    }
    (pos, out)
}

/// The pixel of the `k`-th ray inside a tile (Morton order): even bits give x, odd bits y.
pub(crate) fn morton_xy(k: u32) -> (u32, u32) {
    let compact = |mut v: u32| {
        v &= 0x5555_5555;
        v = (v | (v >> 1)) & 0x3333_3333;
        v = (v | (v >> 2)) & 0x0F0F_0F0F;
        v = (v | (v >> 4)) & 0x00FF_00FF;
        v = (v | (v >> 8)) & 0x0000_FFFF;
        v
    };
    (compact(k), compact(k >> 1))
}

/// Primary rays of `Camera::auto(bounds, 40°, width / height)` through every pixel centre, in
/// tile order (see the module documentation). Each pixel appears exactly once.
pub fn camera_rays(bounds: &Bounds, width: u32, height: u32) -> Vec<Ray> {
    let camera = Camera::auto(bounds, AUTO_FOV_DEG, width as f32 / height as f32);
    let gen = camera.rays(width, height);
    let mut rays = Vec::with_capacity(width as usize * height as usize);
    for ty in (0..height).step_by(TILE as usize) {
        for tx in (0..width).step_by(TILE as usize) {
            for k in 0..TILE * TILE {
                let (dx, dy) = morton_xy(k);
                let (x, y) = (tx + dx, ty + dy);
                if x < width && y < height {
                    rays.push(gen.ray(x as f32 + 0.5, y as f32 + 0.5));
                }
            }
        }
    }
    rays
}

/// `n` incoherent rays: origin uniform on the bounding sphere of `bounds`, aimed at a point
/// uniform in `bounds`, direction normalised (see the module documentation).
pub fn incoherent_rays(bounds: &Bounds, n: usize, seed: u64) -> Vec<Ray> {
    let mut rng = Rng::new(seed, 0);
    let (c, r) = (bounds.center(), bounds.radius().max(1e-6));
    let d = bounds.diagonal();
    (0..n)
        .map(|_| {
            let o = c + r * uniform_sphere(rng.uniform(), rng.uniform());
            let target = bounds.min + d * Vec3::new(rng.uniform(), rng.uniform(), rng.uniform());
            Ray::new(o, (target - o).normalize_or(Vec3::Z))
        })
        .collect()
}

/// Occlusion segments from the hits of `camera` (`hits[i]` of `camera[i]`; misses dropped)
/// towards points uniform on the bounding sphere of `bounds` (see the module documentation).
pub fn shadow_rays(bounds: &Bounds, camera: &[Ray], hits: &[Option<Hit>], seed: u64) -> Vec<Ray> {
    let mut rng = Rng::new(seed, 1);
    let (c, r) = (bounds.center(), bounds.radius().max(1e-6));
    camera
        .iter()
        .zip(hits)
        .filter_map(|(ray, hit)| hit.map(|h| ray.at(h.t)))
        .map(|p| {
            let q = c + r * uniform_sphere(rng.uniform(), rng.uniform());
            Ray::segment(p, q - p, 1e-4, 1.0 - 1e-4)
        })
        .collect()
}

/// A way of tracing rays: a backend, and for Embree single rays or a packet width.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variant {
    /// Embree, one ray per call (`rtcIntersect1` / `rtcOccluded1`).
    #[cfg(feature = "embree")]
    Embree,
    /// Embree packets (`rtcIntersect4/8/16`), closest hits only.
    #[cfg(feature = "embree")]
    EmbreePacket(PacketSize),
    /// The obvhs BVH in the given layout.
    Obvhs(BvhLayout),
}

impl Variant {
    /// The variants that trace `kind` (packets, if `packets`, for the closest-hit kinds: camera
    /// and incoherent rays).
    pub fn for_kind(kind: RayKind, packets: bool) -> Vec<Variant> {
        let mut v = Vec::new();
        #[cfg(feature = "embree")]
        {
            v.push(Variant::Embree);
            if kind != RayKind::Shadow && packets {
                for p in [PacketSize::X4, PacketSize::X8, PacketSize::X16] {
                    v.push(Variant::EmbreePacket(p));
                }
            }
        }
        let _ = (kind, packets);
        v.push(Variant::Obvhs(BvhLayout::Bvh2));
        v.push(Variant::Obvhs(BvhLayout::Cwbvh));
        v
    }

    /// "embree", "embree x16", "obvhs bvh2", "obvhs cwbvh".
    pub fn label(self) -> String {
        match self {
            #[cfg(feature = "embree")]
            Variant::Embree => "embree".into(),
            #[cfg(feature = "embree")]
            Variant::EmbreePacket(p) => format!("embree x{}", p as usize),
            Variant::Obvhs(BvhLayout::Bvh2) => "obvhs bvh2".into(),
            Variant::Obvhs(BvhLayout::Cwbvh) => "obvhs cwbvh".into(),
        }
    }
}

/// The backends built over one mesh.
pub struct Accels {
    #[cfg(feature = "embree")]
    pub embree: EmbreeAccel,
    pub bvh2: BvhAccel,
    pub cwbvh: BvhAccel,
    /// Build time in seconds per backend ("embree", "obvhs bvh2", "obvhs cwbvh").
    pub build_seconds: Vec<(&'static str, f64)>,
}

impl Accels {
    /// Builds Embree (`Options::DEFAULT`) and both obvhs layouts (`BUILD_PARAMS`), timing each.
    pub fn build(mesh: &Mesh) -> Result<Accels> {
        let shapes = [mesh.shape()];
        let mut build_seconds = Vec::new();
        let mut timed = |name, f: &mut dyn FnMut() -> Result<()>| -> Result<()> {
            let t = Instant::now();
            f()?;
            build_seconds.push((name, t.elapsed().as_secs_f64()));
            Ok(())
        };
        #[cfg(feature = "embree")]
        let mut embree = None;
        #[cfg(feature = "embree")]
        timed("embree", &mut || {
            embree = Some(EmbreeAccel::build_with(&shapes, Options::DEFAULT)?);
            Ok(())
        })?;
        let (mut bvh2, mut cwbvh) = (None, None);
        timed("obvhs bvh2", &mut || {
            bvh2 = Some(BvhAccel::build_with_layout(&shapes, BvhLayout::Bvh2)?);
            Ok(())
        })?;
        timed("obvhs cwbvh", &mut || {
            cwbvh = Some(BvhAccel::build_with_layout(&shapes, BvhLayout::Cwbvh)?);
            Ok(())
        })?;
        let missing = || Error::invalid("a backend was not built");
        Ok(Accels {
            #[cfg(feature = "embree")]
            embree: embree.ok_or_else(missing)?,
            bvh2: bvh2.ok_or_else(missing)?,
            cwbvh: cwbvh.ok_or_else(missing)?,
            build_seconds,
        })
    }

    /// Closest hits of `rays` into `hits` with `variant`, on the calling thread.
    pub fn closest(&self, variant: Variant, rays: &[Ray], hits: &mut [Option<Hit>]) {
        match variant {
            #[cfg(feature = "embree")]
            Variant::Embree => each(&self.embree, rays, hits),
            #[cfg(feature = "embree")]
            Variant::EmbreePacket(p) => self.embree.intersect_many_with(p, rays, hits),
            Variant::Obvhs(BvhLayout::Bvh2) => each(&self.bvh2, rays, hits),
            Variant::Obvhs(BvhLayout::Cwbvh) => each(&self.cwbvh, rays, hits),
        }
    }

    /// Occlusion of `rays` into `out` with `variant` (packet variants trace single rays: there
    /// are no occlusion packets here), on the calling thread.
    pub fn occluded(&self, variant: Variant, rays: &[Ray], out: &mut [bool]) {
        match variant {
            #[cfg(feature = "embree")]
            Variant::Embree | Variant::EmbreePacket(_) => each_occluded(&self.embree, rays, out),
            Variant::Obvhs(BvhLayout::Bvh2) => each_occluded(&self.bvh2, rays, out),
            Variant::Obvhs(BvhLayout::Cwbvh) => each_occluded(&self.cwbvh, rays, out),
        }
    }

    /// Traces `rays` of `kind` with `variant` in `out`, returning the number of hits.
    pub fn trace(&self, kind: RayKind, variant: Variant, rays: &[Ray], out: &mut Out) -> usize {
        match out {
            Out::Hits(h) if !kind.occlusion() => {
                self.closest(variant, rays, &mut h[..rays.len()]);
                h[..rays.len()].iter().filter(|h| h.is_some()).count()
            }
            Out::Occluded(o) if kind.occlusion() => {
                self.occluded(variant, rays, &mut o[..rays.len()]);
                o[..rays.len()].iter().filter(|&&o| o).count()
            }
            _ => panic!("output buffer does not match the ray kind"),
        }
    }
}

#[inline(always)]
fn each<T: Traverse>(t: &T, rays: &[Ray], hits: &mut [Option<Hit>]) {
    for (ray, hit) in rays.iter().zip(hits.iter_mut()) {
        *hit = t.intersect(ray);
    }
}

#[inline(always)]
fn each_occluded<T: Traverse>(t: &T, rays: &[Ray], out: &mut [bool]) {
    for (ray, o) in rays.iter().zip(out.iter_mut()) {
        *o = t.occluded(ray);
    }
}

/// An output buffer for one ray set: hits for closest-hit rays, flags for occlusion rays.
pub enum Out {
    Hits(Vec<Option<Hit>>),
    Occluded(Vec<bool>),
}

impl Out {
    pub fn for_kind(kind: RayKind, n: usize) -> Out {
        if kind.occlusion() {
            Out::Occluded(vec![false; n])
        } else {
            Out::Hits(vec![None; n])
        }
    }
}

/// A rayon pool of `threads` threads.
pub fn pool(threads: usize) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .map_err(|e| Error::invalid(format!("cannot start {threads} threads: {e}")))
}

/// The CPU time used so far by all threads of this process, in seconds: the sum of the
/// run times in `/proc/self/task/*/schedstat` (Linux; nanosecond resolution). `None` elsewhere.
///
/// Unlike wall-clock time this hardly depends on what else the machine runs, so it is the
/// better measure for comparing backends on a busy machine (see [`Timing::mrays_cpu`]).
pub fn cpu_seconds() -> Option<f64> {
    let mut ns = 0u64;
    for task in std::fs::read_dir("/proc/self/task").ok()? {
        let stat = std::fs::read_to_string(task.ok()?.path().join("schedstat")).ok()?;
        ns += stat.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(ns as f64 * 1e-9)
}

/// Wall-clock and process CPU seconds of one pass (CPU time NaN where unknown).
#[derive(Debug, Clone, Copy)]
pub struct Pass {
    pub wall: f64,
    pub cpu: f64,
}

/// One timed pass of `trace` over `rays` on `pool`, in chunks of [`CHUNK`] rays.
pub fn time_pass<O, F>(pool: &rayon::ThreadPool, rays: &[Ray], out: &mut [O], trace: &F) -> Pass
where
    O: Send,
    F: Fn(&[Ray], &mut [O]) + Sync,
{
    let cpu0 = cpu_seconds();
    let start = Instant::now();
    pool.install(|| {
        rays.par_chunks(CHUNK)
            .zip(out.par_chunks_mut(CHUNK))
            .for_each(|(r, o)| trace(r, o));
    });
    let wall = start.elapsed().as_secs_f64();
    let cpu = match (cpu0, cpu_seconds()) {
        (Some(a), Some(b)) => b - a,
        _ => f64::NAN,
    };
    Pass { wall, cpu }
}

/// The timed passes of one variant over one ray set.
#[derive(Debug, Clone, Default)]
pub struct Timing {
    pub rays: usize,
    /// Wall-clock seconds per pass.
    pub seconds: Vec<f64>,
    /// Process CPU seconds per pass (all threads).
    pub cpu_seconds: Vec<f64>,
}

impl Timing {
    pub fn push(&mut self, pass: Pass) {
        self.seconds.push(pass.wall);
        self.cpu_seconds.push(pass.cpu);
    }
    pub fn median_seconds(&self) -> f64 {
        median(&self.seconds)
    }
    /// Million rays per second of the median pass.
    pub fn mrays(&self) -> f64 {
        self.rays as f64 / self.median_seconds().max(1e-12) / 1e6
    }
    /// Million rays per CPU second (all threads together) of the median pass: about the
    /// single-thread rate, whatever the thread count and the machine's load.
    pub fn mrays_cpu(&self) -> f64 {
        self.rays as f64 / median(&self.cpu_seconds).max(1e-12) / 1e6
    }
    /// Slowest and fastest pass in Mrays/s.
    pub fn mrays_range(&self) -> (f64, f64) {
        let max_s = self.seconds.iter().copied().fold(0.0, f64::max);
        let min_s = self.seconds.iter().copied().fold(f64::INFINITY, f64::min);
        let r = |s: f64| self.rays as f64 / s.max(1e-12) / 1e6;
        (r(max_s), r(min_s))
    }
}

/// Times `reps` passes of `trace` over `rays` on `threads` threads after one warm-up pass.
/// The median Mrays/s is [`Timing::mrays`].
pub fn measure<O, F>(
    threads: usize,
    rays: &[Ray],
    out: &mut [O],
    reps: usize,
    trace: F,
) -> Result<Timing>
where
    O: Send,
    F: Fn(&[Ray], &mut [O]) + Sync,
{
    let pool = pool(threads)?;
    time_pass(&pool, rays, out, &trace);
    let mut timing = Timing {
        rays: rays.len(),
        ..Timing::default()
    };
    for _ in 0..reps {
        timing.push(time_pass(&pool, rays, out, &trace));
    }
    Ok(timing)
}

/// What [`run`] measures.
#[derive(Debug, Clone)]
pub struct Config {
    pub kinds: Vec<RayKind>,
    pub threads: Vec<usize>,
    /// Timed passes per variant (the median is reported).
    pub reps: usize,
    /// Camera resolution (`size × size`); the incoherent set has as many rays.
    pub size: u32,
    /// Embree packets 4/8/16 for camera rays.
    pub packets: bool,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            kinds: RayKind::ALL.to_vec(),
            threads: default_threads(),
            reps: 5,
            size: SIZE,
            packets: true,
        }
    }
}

/// 1 and all cores (just 1 on a single core).
pub fn default_threads() -> Vec<usize> {
    let n = std::thread::available_parallelism().map_or(1, |n| n.get());
    if n > 1 {
        vec![1, n]
    } else {
        vec![1]
    }
}

/// One measured line: a variant on a ray set of a mesh at a thread count.
#[derive(Debug, Clone)]
pub struct Row {
    pub mesh: String,
    pub triangles: usize,
    pub kind: RayKind,
    pub threads: usize,
    pub variant: String,
    pub timing: Timing,
    /// Hits (closest-hit rays) or occluded rays (shadow rays) in the last pass.
    pub hits: usize,
}

/// The build times of one mesh.
#[derive(Debug, Clone)]
pub struct Build {
    pub mesh: String,
    pub triangles: usize,
    pub seconds: Vec<(&'static str, f64)>,
}

/// Everything [`run`] measured, with the circumstances.
#[derive(Debug, Clone)]
pub struct Report {
    pub rows: Vec<Row>,
    pub builds: Vec<Build>,
    pub machine: String,
    pub load_before: String,
    pub load_after: String,
    pub settings: String,
    pub reps: usize,
}

/// Generates the ray sets of `kind` for a mesh (shadow rays need the camera hits, traced with
/// the first variant).
pub fn ray_set(accels: &Accels, bounds: &Bounds, kind: RayKind, size: u32) -> Vec<Ray> {
    match kind {
        RayKind::Camera => camera_rays(bounds, size, size),
        RayKind::Incoherent => {
            incoherent_rays(bounds, size as usize * size as usize, INCOHERENT_SEED)
        }
        RayKind::Shadow => {
            let camera = camera_rays(bounds, size, size);
            let mut hits = vec![None; camera.len()];
            let first = Variant::for_kind(RayKind::Camera, false)[0];
            camera
                .par_chunks(CHUNK)
                .zip(hits.par_chunks_mut(CHUNK))
                .for_each(|(r, h)| accels.closest(first, r, h));
            shadow_rays(bounds, &camera, &hits, SHADOW_SEED)
        }
    }
}

/// Measures every variant on every ray set of every mesh at every thread count, interleaving
/// the variants pass by pass. `log` receives progress lines.
pub fn run(meshes: &[Mesh], config: &Config, log: &mut dyn FnMut(&str)) -> Result<Report> {
    let load_before = load_average();
    let mut rows = Vec::new();
    let mut builds = Vec::new();
    let pools: Vec<(usize, rayon::ThreadPool)> = config
        .threads
        .iter()
        .map(|&t| pool(t).map(|p| (t, p)))
        .collect::<Result<_>>()?;
    for mesh in meshes {
        log(&format!(
            "{}: {} triangles, building",
            mesh.name,
            mesh.triangles()
        ));
        let accels = Accels::build(mesh)?;
        builds.push(Build {
            mesh: mesh.name.clone(),
            triangles: mesh.triangles(),
            seconds: accels.build_seconds.clone(),
        });
        let bounds = mesh.bounds();
        for &kind in &config.kinds {
            let rays = ray_set(&accels, &bounds, kind, config.size);
            let variants = Variant::for_kind(kind, config.packets);
            for (threads, pool) in &pools {
                log(&format!(
                    "{}: {} rays ({}), {} thread(s)",
                    mesh.name,
                    kind.name(),
                    rays.len(),
                    threads
                ));
                let mut outs: Vec<Out> = variants
                    .iter()
                    .map(|_| Out::for_kind(kind, rays.len()))
                    .collect();
                let mut timings = vec![Timing::default(); variants.len()];
                let mut hits = vec![0; variants.len()];
                for rep in 0..=config.reps {
                    for (i, &v) in variants.iter().enumerate() {
                        let p = pass(pool, &accels, kind, v, &rays, &mut outs[i]);
                        if rep > 0 {
                            timings[i].push(p);
                        }
                    }
                }
                for (i, &v) in variants.iter().enumerate() {
                    hits[i] = count(&outs[i]);
                    timings[i].rays = rays.len();
                    rows.push(Row {
                        mesh: mesh.name.clone(),
                        triangles: mesh.triangles(),
                        kind,
                        threads: *threads,
                        variant: v.label(),
                        timing: std::mem::take(&mut timings[i]),
                        hits: hits[i],
                    });
                }
            }
        }
    }
    Ok(Report {
        rows,
        builds,
        machine: machine(),
        load_before,
        load_after: load_average(),
        settings: settings(),
        reps: config.reps,
    })
}

/// One timed pass of `variant` over `rays` on `pool`.
fn pass(
    pool: &rayon::ThreadPool,
    accels: &Accels,
    kind: RayKind,
    variant: Variant,
    rays: &[Ray],
    out: &mut Out,
) -> Pass {
    match out {
        Out::Hits(h) if !kind.occlusion() => {
            time_pass(pool, rays, h, &|r: &[Ray], o: &mut [Option<Hit>]| {
                accels.closest(variant, r, o)
            })
        }
        Out::Occluded(f) if kind.occlusion() => {
            time_pass(pool, rays, f, &|r: &[Ray], o: &mut [bool]| {
                accels.occluded(variant, r, o)
            })
        }
        _ => panic!("output buffer does not match the ray kind"),
    }
}

fn count(out: &Out) -> usize {
    match out {
        Out::Hits(h) => h.iter().filter(|h| h.is_some()).count(),
        Out::Occluded(o) => o.iter().filter(|&&o| o).count(),
    }
}

/// The CPU model and core count (Linux: from /proc/cpuinfo).
pub fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!("{cpu}, {cores} cores ({})", std::env::consts::OS)
}

/// The 1/5/15-minute load averages (Linux), or "unknown".
pub fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|| "unknown".into())
}

/// The SIMD features the Rust code (and so the obvhs traversal) was compiled for.
pub fn rust_target() -> String {
    let mut f = Vec::new();
    #[cfg(target_arch = "x86_64")]
    {
        if cfg!(target_feature = "sse4.2") {
            f.push("sse4.2");
        }
        if cfg!(target_feature = "avx") {
            f.push("avx");
        }
        if cfg!(target_feature = "avx2") {
            f.push("avx2");
        }
        if cfg!(target_feature = "fma") {
            f.push("fma");
        }
        if cfg!(target_feature = "avx512f") {
            f.push("avx512f");
        }
        if f.is_empty() {
            return "x86-64 baseline (SSE2; no -C target-cpu)".into();
        }
    }
    if f.is_empty() {
        return std::env::consts::ARCH.into();
    }
    f.join("+")
}

/// The build settings of the backends, in one line.
pub fn settings() -> String {
    let mut s = String::new();
    #[cfg(feature = "embree")]
    {
        let o = Options::DEFAULT;
        let _ = write!(
            s,
            "{}; build quality {:?}, robust {}; ",
            specula::accel::embree::version(),
            o.quality,
            o.robust
        );
    }
    let p = BUILD_PARAMS;
    let _ = write!(
        s,
        "obvhs 0.4 medium_build (PLOC search {:?}, reinsertion {}, max {} prims/leaf); Rust code for {}",
        p.ploc_search_distance,
        p.reinsertion_batch_ratio,
        p.max_prims_per_leaf,
        rust_target()
    );
    s
}

/// The meshes of `--suite`: (file stem, subdivisions).
pub const SUITE: [(&str, u32); 6] = [
    ("elephant", 0),
    ("bunny00", 0),
    ("refined_elephant", 0),
    ("armadillo", 0),
    ("ChineseDragon-10kv", 0),
    ("refined_elephant", 2),
];

/// Writes the input of the C reference program `benches/c/rtc_bench.c`: the mesh and the rays
/// in one little-endian file: `b"SPECRAYS"`, `u32` version (1), vertex, triangle and ray counts
/// (`u32` each), then `x y z` per vertex (`f32`), `i0 i1 i2` per triangle (`u32`) and
/// `ox oy oz tnear dx dy dz tfar` per ray (`f32`).
pub fn write_rtc_input(path: &Path, mesh: &Mesh, rays: &[Ray]) -> Result<()> {
    let too_many = || Error::invalid("too many vertices, triangles or rays for the file format");
    let n = |x: usize| u32::try_from(x).map_err(|_| too_many());
    let mut b = Vec::with_capacity(
        24 + 12 * mesh.positions.len() + 12 * mesh.indices.len() + 32 * rays.len(),
    );
    b.extend_from_slice(b"SPECRAYS");
    for v in [
        1,
        n(mesh.positions.len())?,
        n(mesh.indices.len())?,
        n(rays.len())?,
    ] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    for p in &mesh.positions {
        for c in p.to_array() {
            b.extend_from_slice(&c.to_le_bytes());
        }
    }
    for t in &mesh.indices {
        for i in t {
            b.extend_from_slice(&i.to_le_bytes());
        }
    }
    for r in rays {
        let o = r.origin;
        let d = r.dir;
        for c in [o.x, o.y, o.z, r.tnear, d.x, d.y, d.z, r.tfar] {
            b.extend_from_slice(&c.to_le_bytes());
        }
    }
    std::fs::write(path, b).map_err(|e| Error::io(path, e))
}

/// Closest hits of `rays` with Embree single rays (`rtcIntersect1`), as [`Variant::Embree`]
/// traces them: for the comparison with the C reference program.
#[cfg(feature = "embree")]
pub fn embree_closest(accel: &EmbreeAccel, rays: &[Ray], hits: &mut [Option<Hit>]) {
    each(accel, rays, hits);
}

/// Occlusion of `rays` with Embree single rays (`rtcOccluded1`).
#[cfg(feature = "embree")]
pub fn embree_occluded(accel: &EmbreeAccel, rays: &[Ray], out: &mut [bool]) {
    each_occluded(accel, rays, out);
}

/// The Embree header (`…/embree3/rtcore.h`) the bindings were generated from, for compiling the
/// C reference program against the same library.
#[cfg(feature = "embree")]
pub const EMBREE_HEADER: &str = env!("SPECULA_EMBREE_HEADER");
