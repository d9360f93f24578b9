//! The path tracer of the reflection/transmission course: Fresnel reflection and refraction at
//! every interface, metals with complex indices, Beer–Lambert absorption inside media,
//! splitting on the first bounces and Russian roulette after them.
//!
//! A path carries four *lanes* of radiance (a [`Vec4`]). In RGB mode the lanes are R, G, B at
//! the course framework's wavelengths 700, 550, 425 nm (the fourth lane is unused); in spectral
//! mode they are four wavelengths of one hero-wavelength sample. Media are evaluated at the
//! lanes' wavelengths when a path first needs them ([`PathMedia`], [`MediumSample`]). What
//! arrives from the environment is not looked up here: escaping rays are recorded
//! ([`Escape`]) and looked up per batch of paths by the render loop.
//!
//! Paths are traced as a *wavefront*: the render loop traces a whole wave of rays (first the
//! camera rays of a batch of pixel samples, then every continuation ray they spawned) with one
//! call of the backend — [`Traverse::intersect_coherent`] for the camera rays,
//! [`Traverse::intersect_many`] (packets on Embree where the rays agree in direction) for the
//! others — and shades each hit with
//! [`PathTracer::shade`], which adds what the vertex emits to the path's radiance and queues
//! the path's next rays ([`Segment`]s, carrying their full throughput from the camera) for the
//! next wave. A split dielectric queues both branches, so splitting needs no recursion.
//!
//! Depth counts bounces: the camera ray has depth 0 and the rays leaving the `d`-th surface hit
//! depth `d + 1`. At a hit of depth `d`:
//! * `d < split`: **splitting** — a dielectric follows both reflection and refraction, weighted
//!   by R and (n_i/n_t)²(1 − R); metals, mirrors and diffuse surfaces follow their one
//!   direction weighted by their reflectance;
//! * `d ≥ split`, roulette on: **Russian roulette** — a dielectric reflects with probability
//!   p = R (the lanes' mean where they differ), else refracts, each weighted by its event weight
//!   over its probability (1 when R is the same in every lane); a metal continues with
//!   p = mean(R), weight R/p; an absorbing segment survives with p = luminance of its
//!   transmittance, weight Tr/p; diffuse surfaces and mirrors with p = max(albedo);
//! * `d ≥ split`, roulette off: the path ends here.
//!
//! Paths also end at `max_depth`.

use crate::accel::Hit;
use crate::accel::{Ray, Traverse};
use crate::integrator::RayCounts;
use crate::optics;
use crate::rng::Rng;
use crate::sampling::cosine_hemisphere;
use crate::scene::{Mode, RenderSettings, Scene, Surface, SurfaceHit};
use crate::spectrum::LUMINANCE;
use crate::spectrum::{lanes::hero_lane, LaneSample, LaneTable};
use glam::{Vec3, Vec3A, Vec4};
use num_complex::Complex64;

/// Index of the air medium in [`Scene::media`].
pub const AIR: u16 = 0;

/// How deep media may nest (a glass of wine in water in …). Deeper nesting keeps the innermost
/// entries: the oldest are forgotten.
pub const MEDIA_STACK_DEPTH: usize = 8;

/// The media a path is inside, innermost last. Copy, no allocation: a split path copies it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MediaStack {
    ids: [u16; MEDIA_STACK_DEPTH],
    len: u8,
}

impl Default for MediaStack {
    fn default() -> Self {
        MediaStack {
            ids: [AIR; MEDIA_STACK_DEPTH],
            len: 0,
        }
    }
}

impl MediaStack {
    /// The medium the path travels in (air when empty).
    #[inline]
    pub fn current(&self) -> u16 {
        if self.len == 0 {
            AIR
        } else {
            self.ids[self.len as usize - 1]
        }
    }

    /// The stack after entering `m`.
    #[inline]
    pub fn entered(mut self, m: u16) -> Self {
        if self.len as usize == MEDIA_STACK_DEPTH {
            self.ids.copy_within(1.., 0);
            self.len -= 1;
        }
        self.ids[self.len as usize] = m;
        self.len += 1;
        self
    }

    /// The stack after leaving the current medium, and the medium the path then travels in:
    /// the one below on the stack, or `outside` if the stack does not know (the path started
    /// inside, or the scene's nesting is inconsistent).
    #[inline]
    pub fn left(mut self, outside: u16) -> (Self, u16) {
        if self.len > 0 {
            self.len -= 1;
        }
        let next = if self.len == 0 {
            outside
        } else {
            self.ids[self.len as usize - 1]
        };
        (self, next)
    }
}

/// One medium evaluated at a path's four lane wavelengths.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MediumSample {
    /// The real parts n of the complex index n + ik, per lane.
    pub n: Vec4,
    /// The imaginary parts k, per lane.
    pub k: Vec4,
    /// Absorption coefficient σa = 4πk/λ per lane, in 1/scene unit.
    pub sigma_a: Vec4,
    /// Whether σa > 0 in some lane (Beer–Lambert applies along segments inside).
    pub absorbing: bool,
    /// Whether the index differs between the lanes (dispersion).
    pub dispersive: bool,
}

impl MediumSample {
    /// Evaluates `medium` at `lambdas_nm`; σa is converted with `unit_m` metres per scene unit.
    pub fn new(medium: &crate::media::Medium, lambdas_nm: [f32; 4], unit_m: f64) -> Self {
        let eta = lambdas_nm.map(|l| medium.ior(l as f64));
        let sa = lambdas_nm.map(|l| (medium.sigma_a(l as f64) * unit_m) as f32);
        let dispersive = eta.iter().any(|e| (e.re - eta[0].re).abs() > 1e-12);
        Self::from_parts(
            Vec4::from_array(eta.map(|e| e.re as f32)),
            Vec4::from_array(eta.map(|e| e.im as f32)),
            Vec4::from_array(sa),
            dispersive,
        )
    }

    #[inline]
    fn from_parts(n: Vec4, k: Vec4, sigma_a: Vec4, dispersive: bool) -> Self {
        MediumSample {
            n,
            k,
            sigma_a,
            absorbing: sigma_a.cmpgt(Vec4::ZERO).any(),
            dispersive,
        }
    }

    /// The complex index n + ik of lane `l`.
    pub fn eta(&self, l: usize) -> Complex64 {
        Complex64::new(self.n[l] as f64, self.k[l] as f64)
    }
}

/// The scene's media tabulated for spectral mode per knot interval of the wavelength sampler
/// ([`LaneSample`]): n, k and σa at the lanes' wavelengths at both ends of the interval, so
/// that a path evaluates its four wavelengths with one 4-wide interpolation per quantity
/// (the weight is the same in every lane) instead of searching each medium's own samples.
/// Within an interval (0.06–1.06 nm) the wavelength is linear in that weight and each medium is
/// interpolated linearly between its values at the ends; the media's own data are piecewise
/// linear on coarser grids, so this departs from them only in the intervals that contain one
/// of their sample points.
#[derive(Debug, Clone)]
pub struct MediaTable {
    /// Per medium, per knot interval: `[n₀, Δn, k₀, Δk, σa₀, Δσa]` across the lanes (σa in
    /// 1/scene unit); empty for a constant medium.
    rows: Vec<Vec<[Vec4; 6]>>,
    /// Per medium: its values at the first interval's start (what a constant medium has at
    /// every wavelength).
    first: Vec<MediumSample>,
    /// Per medium: whether its real index varies with wavelength (dispersion).
    dispersive: Vec<bool>,
    /// Per medium: whether it absorbs (σa > 0) at some wavelength.
    absorbing: Vec<bool>,
}

impl MediaTable {
    /// Tabulates `media`; σa is converted with `unit_m` metres per scene unit.
    pub fn new(media: &[crate::media::Medium], unit_m: f64) -> Self {
        let n_rows = LaneSample::INTERVALS;
        let mut rows = Vec::with_capacity(media.len());
        let mut first = Vec::with_capacity(media.len());
        let mut dispersive = Vec::with_capacity(media.len());
        let mut absorbing = Vec::with_capacity(media.len());
        for m in media {
            let at = |e: usize, end: bool| {
                let l = LaneSample::interval_lambda(e, end).to_array();
                MediumSample::new(m, l, unit_m)
            };
            let ends: Vec<(MediumSample, MediumSample)> =
                (0..n_rows).map(|e| (at(e, false), at(e, true))).collect();
            let first_sample = ends[0].0;
            // Constant: the same in every lane of the first sample, and every sample equal to it.
            let s = &first_sample;
            let uniform = s.n == Vec4::splat(s.n.x)
                && s.k == Vec4::splat(s.k.x)
                && s.sigma_a == Vec4::splat(s.sigma_a.x);
            let equal = |t: &MediumSample| t.n == s.n && t.k == s.k && t.sigma_a == s.sigma_a;
            let constant = uniform && ends.iter().all(|(a, b)| equal(a) && equal(b));
            dispersive.push(ends.iter().any(|(a, b)| a.dispersive || b.dispersive));
            absorbing.push(ends.iter().any(|(a, b)| a.absorbing || b.absorbing));
            first.push(first_sample);
            rows.push(if constant {
                Vec::new()
            } else {
                ends.iter()
                    .map(|(a, b)| {
                        [
                            a.n,
                            b.n - a.n,
                            a.k,
                            b.k - a.k,
                            a.sigma_a,
                            b.sigma_a - a.sigma_a,
                        ]
                    })
                    .collect()
            });
        }
        MediaTable {
            rows,
            first,
            dispersive,
            absorbing,
        }
    }

    /// Whether medium `id` is the same at every wavelength (air, a constant-index glass): one
    /// evaluation serves every path.
    #[inline]
    pub fn is_constant(&self, id: usize) -> bool {
        self.rows[id].is_empty()
    }

    /// Whether medium `id` absorbs (σa > 0) at some wavelength.
    pub fn absorbs(&self, id: usize) -> bool {
        self.absorbing[id]
    }

    /// Medium `id` at the four lane wavelengths of `s`.
    #[inline]
    pub fn sample(&self, id: usize, s: &LaneSample) -> MediumSample {
        let Some(r) = self.rows[id].get(s.interval()) else {
            return self.first[id];
        };
        let f = s.position();
        MediumSample::from_parts(
            r[0] + r[1] * f,
            r[2] + r[3] * f,
            r[4] + r[5] * f,
            self.dispersive[id],
        )
    }
}

/// Per medium of [`Scene::media`]: whether a path can travel in it — air, and the media on
/// either side of a dielectric (a path enters a medium only by refraction). A metal's inside
/// gives its index to Fresnel's equations but no path is ever in it.
pub fn travelled_media(scene: &Scene) -> Vec<bool> {
    let mut travelled = vec![false; scene.media.len()];
    if let Some(air) = travelled.get_mut(AIR as usize) {
        *air = true;
    }
    for m in &scene.materials {
        if matches!(
            m.surface,
            Surface::Dielectric | Surface::AbsorbingDielectric
        ) {
            for id in [m.inside, m.outside] {
                if let Some(t) = travelled.get_mut(id as usize) {
                    *t = true;
                }
            }
        }
    }
    travelled
}

/// The scene's media at the wavelengths of the path being traced, evaluated when the path first
/// needs them: a camera ray that misses everything evaluates none, and one that hits a gold
/// bunny evaluates air and gold only. Owned per tile, reused for every path of it (no
/// allocation per path).
#[derive(Debug, Clone)]
pub struct PathMedia<'a> {
    samples: Vec<MediumSample>,
    /// Spectral mode: the table to evaluate from, the path's wavelengths, and per medium the
    /// path (`epoch`) for which `samples` holds it. RGB mode: `None`, `samples` are final.
    table: Option<&'a MediaTable>,
    sample: LaneSample,
    evaluated: Vec<u32>,
    epoch: u32,
    /// Whether a path can travel in a medium that absorbs at some wavelength: if not, no
    /// segment needs its medium looked up for Beer–Lambert.
    absorbing: bool,
}

impl<'a> PathMedia<'a> {
    /// Media fixed for the whole render (RGB mode); `travelled` as [`travelled_media`] gives it.
    pub fn fixed(samples: &[MediumSample], travelled: &[bool]) -> Self {
        PathMedia {
            samples: samples.to_vec(),
            table: None,
            sample: LaneSample::default(),
            evaluated: Vec::new(),
            epoch: 0,
            absorbing: samples
                .iter()
                .zip(travelled)
                .any(|(m, &t)| t && m.absorbing),
        }
    }

    /// Media evaluated from `table` per path (spectral mode); the wavelength-independent ones
    /// are evaluated here, once. `travelled` as [`travelled_media`] gives it.
    pub fn lazy(table: &'a MediaTable, travelled: &[bool]) -> Self {
        PathMedia {
            samples: table.first.clone(),
            table: Some(table),
            sample: LaneSample::default(),
            evaluated: vec![u32::MAX; table.first.len()],
            epoch: 0,
            absorbing: table.absorbing.iter().zip(travelled).any(|(&a, &t)| t && a),
        }
    }

    /// Starts a path at wavelengths `sample`: earlier evaluations become stale.
    #[inline]
    pub fn start_path(&mut self, sample: LaneSample) {
        self.sample = sample;
        self.epoch = self.epoch.wrapping_add(1);
        if self.epoch == u32::MAX {
            // Never confuse a stale entry with the current path after wrapping around.
            self.evaluated.fill(u32::MAX);
            self.epoch = 0;
        }
    }

    /// σa of medium `id` at the current path's wavelengths, if it absorbs there (σa > 0 in
    /// some lane).
    #[inline(always)]
    pub fn absorption(&mut self, id: u16) -> Option<Vec4> {
        if !self.absorbing {
            return None;
        }
        let m = self.get(id);
        m.absorbing.then_some(m.sigma_a)
    }

    /// Medium `id` at the current path's wavelengths.
    #[inline(always)]
    pub fn get(&mut self, id: u16) -> &MediumSample {
        let id = id as usize;
        if let Some(table) = self.table {
            if !table.is_constant(id) && self.evaluated[id] != self.epoch {
                self.samples[id] = table.sample(id, &self.sample);
                self.evaluated[id] = self.epoch;
            }
        }
        &self.samples[id]
    }
}

/// How RGB inputs become lane values, and which lanes carry radiance.
#[derive(Debug, Clone, Copy)]
pub enum Colour<'a> {
    /// Lanes are R, G, B (lane 3 unused): RGB inputs are used as they are.
    Rgb,
    /// Lanes are the four wavelengths of a [`LaneSample`] (quarter order): reflectance-type
    /// RGB becomes a bounded spectrum and illuminant-type RGB a spectrum × D65 ([`LaneTable`]).
    Spectral(&'a LaneTable, LaneSample),
}

/// The per-path state of a batch that shading reads and updates, indexed by a segment's
/// [`path`](Segment::path).
pub struct Paths<'a> {
    /// Each path's random numbers.
    pub rngs: &'a mut [Rng],
    /// The lanes that carry radiance: RGB (1, 1, 1, 0); spectral (1, 1, 1, 1), or the hero's
    /// lane alone once a dispersive refraction has terminated the secondary wavelengths.
    pub active: &'a mut [Vec4],
    /// The radiance gathered so far (lanes).
    pub radiance: &'a mut [Vec4],
    /// Spectral mode: the paths' wavelengths (unused in RGB mode).
    pub samples: &'a [LaneSample],
}

/// The shading of one wave: everything its segments need, borrowed for the wave, and the state
/// of the path being shaded.
pub struct PathTracer<'a, 'm, T: Traverse> {
    scene: &'a Scene,
    accel: &'a T,
    media: &'a mut PathMedia<'m>,
    /// Spectral mode: the spectra at the paths' wavelengths.
    lane_table: Option<&'a LaneTable>,
    paths: Paths<'a>,
    max_depth: u32,
    split: u32,
    roulette: bool,
    /// Offset scale for spawned rays (see [`spawn_offset`]).
    offset_floor: f32,
    counts: &'a mut RayCounts,
    /// Where escaping rays and the next wave's rays go.
    out: WaveOut<'a>,
    /// The path being shaded: its index in the batch, its colour and active lanes.
    path: u32,
    colour: Colour<'a>,
    active: Vec4,
    /// The path whose wavelengths `media` holds (spectral mode).
    media_path: u32,
}

/// A ray of a path waiting in a wave: traced with the rest of the wave, then shaded
/// ([`PathTracer::shade`]). The ray itself is kept apart, in the wave's list of rays that the
/// backend traces (see [`WaveOut`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// The path's index in the batch.
    pub path: u32,
    /// Bounces before this ray (0 for a camera ray).
    pub depth: u32,
    /// The media the ray travels in.
    pub stack: MediaStack,
    /// The throughput from the camera to the ray's origin (lanes).
    pub weight: Vec4,
}

impl Segment {
    /// The camera ray's segment of path `path`.
    pub fn camera(path: u32) -> Self {
        Segment {
            path,
            depth: 0,
            stack: MediaStack::default(),
            weight: Vec4::ONE,
        }
    }
}

/// Where a shading step puts what it produces: the escaping rays, and the next wave's
/// reflected and refracted rays — kept apart, so that the next wave lists the reflections
/// first, then the refractions, each in the order of this wave. Over the waves this sorts the
/// rays by their path's sequence of events, and neighbouring rays in a wave (the samples of one
/// pixel that took the same turns) travel alike: coherent packets. Each list of segments has
/// its list of rays, entry for entry.
pub struct WaveOut<'a> {
    pub escapes: &'a mut Vec<Escape>,
    /// The escaped rays' directions, entry for entry with `escapes`.
    pub escape_dirs: &'a mut Vec<Vec3>,
    pub reflected: &'a mut Vec<Segment>,
    pub reflected_rays: &'a mut Vec<Ray>,
    pub refracted: &'a mut Vec<Segment>,
    pub refracted_rays: &'a mut Vec<Ray>,
}

/// A ray of path `path` that escaped to the environment with throughput `weight` (the active
/// lanes only): its radiance is `weight × environment(dir)` (its direction in
/// [`WaveOut::escape_dirs`]), looked up later for a whole batch of paths at once
/// ([`PathTracer::shade`] does not) — independent lookups, whose cache misses the processor
/// overlaps instead of waiting for each in turn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Escape {
    pub path: u32,
    pub weight: Vec4,
}

/// The kind of a traced ray, for the statistics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RayKind {
    Reflection,
    Refraction,
}

/// The distance by which a ray spawned at `p` is moved off the surface along the normal: a
/// scale-aware epsilon, 2⁻¹⁵ ≈ 3·10⁻⁵ of the position's largest coordinate, but at least
/// `floor` (10⁻⁶ of the scene's bounding radius). Positions come from barycentric interpolation
/// (or reprojection onto a sphere), whose floating-point error is a few ulps of the largest
/// coordinate (pbrt's error bounds give ≈ 7 ulps), so this clears it with a wide margin while
/// staying far below any feature of the scene.
#[inline]
pub fn spawn_offset(p: Vec3, floor: f32) -> f32 {
    (p.abs().max_element() * (1.0 / 32768.0)).max(floor)
}

/// A ray from surface point `p` (geometric normal `ng`) in direction `dir`, offset to the side
/// `dir` leaves on.
#[inline]
pub fn spawn(p: Vec3, ng: Vec3, dir: Vec3, floor: f32) -> Ray {
    let side = if dir.dot(ng) >= 0.0 { ng } else { -ng };
    let p = Vec3A::from(p);
    Ray::new((p + lift(p, side.into(), floor)).into(), dir)
}

/// How far a ray spawned at `p` starts from it: [`spawn_offset`] along the unit normal
/// `side`, the side the ray leaves on.
#[inline]
fn lift(p: Vec3A, side: Vec3A, floor: f32) -> Vec3A {
    spawn_offset(p.into(), floor) * side
}

/// The unit normal `n` turned to the side a ray arriving along `d` comes from, and
/// cos θ_i = −d·n with it, from `d_n` = d·n.
#[inline]
fn facing(n: Vec3A, d_n: f32) -> (Vec3A, f32) {
    if d_n < 0.0 {
        (n, -d_n)
    } else {
        (-n, d_n)
    }
}

/// Mirror reflection of a ray arriving along `d` about the shading normal, or about the
/// geometric normal where the shading normal would send it below the surface; and, as the ray
/// to continue, that direction leaving `sh.p` on the incident side of the geometric surface.
#[inline]
fn reflect_off(d: Vec3, sh: &SurfaceHit, floor: f32) -> Ray {
    let d = Vec3A::from(d);
    let (ng, cos_ng) = facing(sh.ng, d.dot(sh.ng));
    let r = optics::reflect_arriving(d, sh.ns, -d.dot(sh.ns));
    let dir = if r.dot(ng) > 0.0 {
        r
    } else {
        optics::reflect_arriving(d, ng, cos_ng)
    };
    Ray::new((sh.p + lift(sh.p, ng, floor)).into(), dir.into())
}

/// The lanes that carry radiance at the start of a path: R, G, B in RGB mode (lane 3 unused),
/// all four wavelengths in spectral mode.
#[inline]
pub fn initial_lanes(mode: Mode) -> Vec4 {
    match mode {
        Mode::Rgb => Vec4::new(1.0, 1.0, 1.0, 0.0),
        Mode::Spectral => Vec4::ONE,
    }
}

impl<'a, 'm, T: Traverse> PathTracer<'a, 'm, T> {
    /// A tracer for one wave of the batch whose paths are `paths`; `lane_table` is `Some` in
    /// spectral mode.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        scene: &'a Scene,
        accel: &'a T,
        media: &'a mut PathMedia<'m>,
        lane_table: Option<&'a LaneTable>,
        paths: Paths<'a>,
        settings: &RenderSettings,
        offset_floor: f32,
        counts: &'a mut RayCounts,
        out: WaveOut<'a>,
    ) -> Self {
        PathTracer {
            scene,
            accel,
            media,
            lane_table,
            paths,
            max_depth: settings.max_depth,
            split: settings.split,
            roulette: settings.roulette,
            offset_floor,
            counts,
            out,
            path: 0,
            colour: Colour::Rgb,
            active: Vec4::ZERO,
            media_path: u32::MAX,
        }
    }

    /// The random numbers of the path being shaded.
    #[inline]
    fn rng(&mut self) -> &mut Rng {
        &mut self.paths.rngs[self.path as usize]
    }

    /// Illuminant-type RGB (environment, emission, lights) as lane values.
    #[inline]
    fn illuminant(&self, rgb: Vec3) -> Vec4 {
        match self.colour {
            Colour::Rgb => Vec4::from((rgb, 0.0)),
            Colour::Spectral(table, ref s) => table.illuminant(s, rgb),
        }
    }

    /// Reflectance-type RGB (albedo, mirror tint) as lane values.
    #[inline]
    fn albedo(&self, rgb: Vec3) -> Vec4 {
        match self.colour {
            Colour::Rgb => Vec4::from((rgb, 0.0)),
            Colour::Spectral(table, ref s) => table.albedo(s, rgb),
        }
    }

    /// The mean of `v` over the active lanes.
    #[inline]
    fn mean_active(&self, v: Vec4) -> f32 {
        (v * self.active).element_sum() / self.active.element_sum()
    }

    /// Queues a continuation ray of this path for the next wave.
    #[inline]
    fn push(&mut self, kind: RayKind, seg: Segment, ray: Ray) {
        match kind {
            RayKind::Reflection => {
                self.counts.reflection += 1;
                self.out.reflected.push(seg);
                self.out.reflected_rays.push(ray);
            }
            RayKind::Refraction => {
                self.counts.refraction += 1;
                self.out.refracted.push(seg);
                self.out.refracted_rays.push(ray);
            }
        }
    }

    /// Shades `seg`, whose closest hit is `hit`: adds the radiance the vertex adds to the path
    /// (emission, direct sunlight), weighted by the segment's throughput from the camera, to
    /// the path's radiance; records an escape if the ray left the scene (see [`Escape`]); queues
    /// the path's next rays (one, or both branches of a split dielectric) in the [`WaveOut`].
    #[inline]
    pub fn shade(&mut self, seg: &Segment, ray: &Ray, hit: Option<Hit>) {
        let k = seg.path as usize;
        self.path = seg.path;
        if self.lane_table.is_some() && seg.path != self.media_path {
            // The lazily evaluated media belong to one path at a time.
            self.media.start_path(self.paths.samples[k]);
            self.media_path = seg.path;
        }
        let Some(h) = hit else {
            // Escaping to the environment (the most common segment, kept short): through an
            // absorbing medium nothing arrives.
            if self.media.absorption(seg.stack.current()).is_none() {
                self.out.escapes.push(Escape {
                    path: seg.path,
                    weight: seg.weight * self.paths.active[k],
                });
                self.out.escape_dirs.push(ray.dir);
            }
            return;
        };
        self.active = self.paths.active[k];
        self.colour = match self.lane_table {
            None => Colour::Rgb,
            Some(table) => Colour::Spectral(table, self.paths.samples[k]),
        };
        let l = self.vertex(seg, ray, h);
        self.paths.active[k] = self.active;
        self.paths.radiance[k] += l;
    }

    /// The shading of [`shade`](Self::shade) for the path set up there, at its closest hit
    /// `h`: returns the radiance the vertex adds.
    fn vertex(&mut self, seg: &Segment, ray: &Ray, h: Hit) -> Vec4 {
        let (depth, stack) = (seg.depth, seg.stack);
        let mut beta = seg.weight;
        let sh = self.scene.shading(ray, &h);
        if let Some(sigma_a) = self.media.absorption(stack.current()) {
            // Beer–Lambert over the segment just travelled: Tr = exp(−σa d).
            let d = h.t * ray.dir.length();
            let tr = Vec4::from_array(
                sigma_a
                    .to_array()
                    .map(|s| optics::beer_lambert(s as f64, d as f64) as f32),
            );
            if depth >= self.split && self.roulette {
                // Survive with p = the luminance of Tr (RGB) or its lane mean (spectral).
                let p = match self.colour {
                    Colour::Rgb => LUMINANCE.dot(tr.truncate()),
                    Colour::Spectral(..) => self.mean_active(tr),
                }
                .clamp(0.0, 1.0);
                if p <= 0.0 || self.rng().uniform() >= p {
                    return Vec4::ZERO;
                }
                beta *= tr / p;
            } else {
                beta *= tr;
            }
        }
        let material = &self.scene.materials[sh.material as usize];
        let mut total = Vec4::ZERO;
        if material.ke != Vec3::ZERO {
            total += beta * self.illuminant(material.ke) * self.active;
        }
        if depth >= self.max_depth || (!self.roulette && depth >= self.split) {
            return total;
        }
        let at = Arrival { depth, stack, beta };
        let direct = match material.surface {
            Surface::Diffuse => self.diffuse(ray, &sh, material.kd, at),
            Surface::Mirror => {
                let next = reflect_off(ray.dir, &sh, self.offset_floor);
                let ks = self.albedo(material.ks);
                self.continue_with(ks, next, at);
                Vec4::ZERO
            }
            Surface::Metal => {
                self.metal(ray, &sh, at);
                Vec4::ZERO
            }
            Surface::Dielectric | Surface::AbsorbingDielectric => {
                self.dielectric(ray, &sh, at);
                Vec4::ZERO
            }
        };
        total += beta * direct;
        total
    }

    /// Queues the path's continuation `ray` (of `kind`, in the media `stack`) with throughput
    /// `at.beta × weight` (`weight`: the event's weight over its probability); nothing if that
    /// is zero.
    #[inline]
    fn follow(&mut self, at: Arrival, kind: RayKind, ray: Ray, weight: Vec4, stack: MediaStack) {
        let weight = at.beta * weight;
        if weight != Vec4::ZERO {
            let seg = Segment {
                path: self.path,
                depth: at.depth + 1,
                stack,
                weight,
            };
            self.push(kind, seg, ray);
        }
    }

    /// Follows a single continuation `ray` with reflectance `albedo`: weighted by it before the
    /// split depth, by roulette with p = max(albedo) after.
    fn continue_with(&mut self, albedo: Vec4, ray: Ray, at: Arrival) {
        let mut w = albedo * self.active;
        if at.depth >= self.split {
            let p = w.max_element().min(1.0);
            if p <= 0.0 || self.rng().uniform() >= p {
                return;
            }
            w /= p;
        }
        self.follow(at, RayKind::Reflection, ray, w, at.stack);
    }

    /// Lambertian reflection: the sun (with a shadow ray), returned as the radiance the vertex
    /// adds, and one cosine-weighted bounce.
    fn diffuse(&mut self, ray: &Ray, sh: &SurfaceHit, kd: Vec3, at: Arrival) -> Vec4 {
        // Shade on the side the ray arrives from.
        let (ns, ng) = (Vec3::from(sh.ns), Vec3::from(sh.ng));
        let n = if ns.dot(ray.dir) < 0.0 { ns } else { -ns };
        let ng = if ng.dot(n) < 0.0 { -ng } else { ng };
        let albedo = self.albedo(kd);
        let mut direct = Vec4::ZERO;
        if let Some(sun) = &self.scene.sun {
            let cos = n.dot(sun.direction);
            if cos > 0.0 && ng.dot(sun.direction) > 0.0 {
                self.counts.shadow += 1;
                let shadow = spawn(sh.p.into(), ng, sun.direction, self.offset_floor);
                if !self.accel.occluded(&shadow) {
                    direct = albedo
                        * self.illuminant(sun.irradiance)
                        * (cos / std::f32::consts::PI)
                        * self.active;
                }
            }
        }
        let (u1, u2) = self.rng().uniform2();
        let mut dir = cosine_hemisphere(n, u1, u2);
        if dir.dot(ng) <= 0.0 {
            // A shading normal tilted past the geometric one sent the sample below the surface:
            // mirror it across the geometric tangent plane.
            dir = (dir - 2.0 * dir.dot(ng) * ng).normalize();
        }
        let ray = spawn(sh.p.into(), sh.ng.into(), dir, self.offset_floor);
        self.continue_with(albedo, ray, at);
        direct
    }

    /// A metal: Fresnel reflectance of the complex index R(λ), reflection only.
    fn metal(&mut self, ray: &Ray, sh: &SurfaceHit, at: Arrival) {
        let material = &self.scene.materials[sh.material as usize];
        let (from, inside) = (at.stack.current(), material.inside);
        let (ni, ki) = {
            let m = self.media.get(from);
            (m.n, m.k)
        };
        let (nt, kt) = {
            let m = self.media.get(inside);
            (m.n, m.k)
        };
        let cos_i = sh.ns.dot(ray.dir.into()).abs().min(1.0);
        let r = if ki == Vec4::ZERO {
            // Seen from a non-absorbing medium (air): the real closed form, all lanes at once.
            optics::fresnel_conductor(cos_i, nt / ni, kt / ni)
        } else {
            let eta_i = *self.media.get(from);
            let eta_t = *self.media.get(inside);
            Vec4::from_array(std::array::from_fn(|l| {
                optics::fresnel_complex(cos_i as f64, eta_i.eta(l), eta_t.eta(l)).r as f32
            }))
        };
        let next = reflect_off(ray.dir, sh, self.offset_floor);
        let mut w = r * self.albedo(material.ks) * self.active;
        if at.depth >= self.split {
            // Roulette: continue with p = mean(R), weight R/p.
            let p = self.mean_active(w).min(1.0);
            if p <= 0.0 || self.rng().uniform() >= p {
                return;
            }
            w /= p;
        }
        self.follow(at, RayKind::Reflection, next, w, at.stack);
    }

    /// A dielectric interface: Fresnel reflection and refraction between the media on its
    /// two sides, radiance scaled by (n_i/n_t)² on refraction.
    /// Split branches are queued with the throughput from the camera to this vertex times their
    /// own weights.
    fn dielectric(&mut self, ray: &Ray, sh: &SurfaceHit, at: Arrival) {
        let Arrival { depth, stack, beta } = at;
        let material = &self.scene.materials[sh.material as usize];
        // In SIMD registers; the ray arrives along d (wo = −d).
        let d = Vec3A::from(ray.dir);
        let (ng, ns) = (sh.ng, sh.ns);
        let (d_ng, d_ns) = (d.dot(ng), d.dot(ns));
        let entering = d_ng < 0.0;
        let from = stack.current();
        let (next_stack, to) = if entering {
            (stack.entered(material.inside), material.inside)
        } else {
            stack.left(material.outside)
        };
        // The real indices per lane, and whether they differ between lanes.
        let (ni_lanes, di) = {
            let m = self.media.get(from);
            (m.n, m.dispersive)
        };
        let (nt_lanes, dt) = {
            let m = self.media.get(to);
            (m.n, m.dispersive)
        };
        // Dispersion in spectral mode: the refracted direction depends on the wavelength, so
        // only the hero wavelength can follow it (pbrt-v4's "terminate secondary").
        if di || dt {
            if let Colour::Spectral(_, ref s) = self.colour {
                // The render loop then counts the hero's lane alone, 4 times (pbrt-v4's
                // `TerminateSecondary` quartering its pdf).
                self.active = hero_lane(s);
            }
        }
        // The direction follows the mean real index ratio of the active lanes (one lane once
        // terminated; in RGB mode the three channels share a direction).
        let eta = (nt_lanes * self.active).element_sum() / (ni_lanes * self.active).element_sum();
        let inv_eta = (eta > 0.0 && eta.is_finite()).then(|| 1.0 / eta);
        // Normals on the incident side (towards wo): geometric, and shading if it is consistent
        // — its reflection must stay on the incident side of the geometric surface and its
        // refraction cross it; otherwise (an interpolated normal far from the facet's) the
        // geometric normal is used, so the media stack always matches the side the ray is on.
        // (cos θ_i = wo·n = −d·n on the incident side.)
        let ((ng, cos_ng), (ns, cos_ns)) = (facing(ng, d_ng), facing(ns, d_ns));
        let reflected_ns = optics::reflect_arriving(d, ns, cos_ns);
        let refracted_ns = inv_eta.and_then(|inv| optics::refract_arriving(d, ns, cos_ns, inv));
        let consistent = reflected_ns.dot(ng) > 0.0 && refracted_ns.is_none_or(|t| t.dot(ng) < 0.0);
        let (cos_i, reflected_dir, refracted) = if consistent {
            (cos_ns, reflected_ns, refracted_ns)
        } else {
            (
                cos_ng,
                optics::reflect_arriving(d, ng, cos_ng),
                inv_eta.and_then(|inv| optics::refract_arriving(d, ng, cos_ng, inv)),
            )
        };
        let cos_i = cos_i.clamp(0.0, 1.0);
        // Every lane at its own indices (all alike without dispersion).
        let r = match refracted {
            None => Vec4::ONE,
            Some(_) => optics::fresnel_dielectric_lanes(cos_i, ni_lanes, nt_lanes),
        } * self.active;
        let t = (Vec4::ONE - r) * self.active;
        let scale = optics::radiance_scale_on_transmission_lanes(ni_lanes, nt_lanes);
        // The reflection leaves on the incident side of the geometric surface, the refraction
        // on the other (as the normal was chosen to make them).
        let (pos, off) = (sh.p, lift(sh.p, ng, self.offset_floor));
        let reflected_ray = || Ray::new((pos + off).into(), reflected_dir.into());
        let refracted_ray = |t: Vec3A| Ray::new((pos - off).into(), t.into());
        if depth < self.split {
            // Splitting: L = R·L_r + (n_i/n_t)²·T·L_t, both branches traced.
            let path = self.path;
            let branch = |stack, weight| Segment {
                path,
                depth: depth + 1,
                stack,
                weight,
            };
            if r.max_element() > 0.0 {
                let seg = branch(stack, beta * r);
                self.push(RayKind::Reflection, seg, reflected_ray());
            }
            if let Some(dir) = refracted {
                if t.max_element() > 0.0 {
                    let seg = branch(next_stack, beta * t * scale);
                    self.push(RayKind::Refraction, seg, refracted_ray(dir));
                }
            }
            return;
        }
        // Russian roulette: reflect with probability p = R (mean over the lanes), else refract.
        let p = self.mean_active(r).clamp(0.0, 1.0);
        if self.rng().uniform() < p {
            let ray = reflected_ray();
            self.follow(at, RayKind::Reflection, ray, r / p, stack);
        } else if let Some(dir) = refracted {
            let ray = refracted_ray(dir);
            self.follow(
                at,
                RayKind::Refraction,
                ray,
                t * scale / (1.0 - p),
                next_stack,
            );
        }
    }
}

/// A path arriving at a vertex: its bounces so far, the media it travels in, and its
/// throughput from the camera (with the absorption of the segment just travelled).
#[derive(Debug, Clone, Copy)]
struct Arrival {
    depth: u32,
    stack: MediaStack,
    beta: Vec4,
}

#[cfg(test)]
mod tests;
