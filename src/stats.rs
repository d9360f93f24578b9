//! Render statistics: times, ray counts, variance and efficiency.
//!
//! The course measures a rendering strategy by its **efficiency** ε = 1 / (σ² · t): σ² is the
//! image's mean variance (the mean over pixels of the variance of each pixel's estimate,
//! s²/n from Welford's running sample variance of the luminance samples) and t the render
//! time in seconds. Higher is better: halving the variance at equal time, or the time at equal
//! variance, doubles ε.

use crate::error::{Error, Result};
use crate::integrator::RayCounts;
use serde::Serialize;
use std::path::Path;

/// Efficiency ε = 1 / (variance × time); infinite when the variance is 0 (a noiseless image).
pub fn efficiency(mean_variance: f64, seconds: f64) -> f64 {
    1.0 / (mean_variance * seconds)
}

/// The share of a render's thread time spent on tiles: `tile_thread_seconds / (threads ×
/// render_seconds)`, 1 when every thread rendered from the first instant to the last. The
/// rest is the set-up and threads waiting for a pass's last tile. A render's scaling from
/// thread count a to b is thus `(b / a) · (busy_b / busy_a) / (tile_b / tile_a)`: more threads,
/// less their idle time, over how much more a tile cost on more threads.
pub fn busy_fraction(tile_thread_seconds: f64, threads: usize, render_seconds: f64) -> f64 {
    tile_thread_seconds / (threads as f64 * render_seconds)
}

/// Everything specula reports about one render.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RenderStats {
    pub scene: String,
    pub output: String,
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub backend: String,
    pub mode: String,
    pub threads: usize,
    /// Seconds spent reading and building the scene.
    pub load_seconds: f64,
    /// Seconds spent building the acceleration structure.
    pub build_seconds: f64,
    /// Seconds spent rendering.
    pub render_seconds: f64,
    /// The part of `render_seconds` before the first tile (the film and its mask).
    pub setup_seconds: f64,
    /// The threads' seconds on tiles (rendering and merging them), summed over the threads.
    pub tile_thread_seconds: f64,
    /// [`busy_fraction`]: `tile_thread_seconds / (threads × render_seconds)`.
    pub busy_fraction: f64,
    pub rays: RayCounts,
    /// Every ray of the render, the camera rays answered out of view included
    /// ([`RayCounts::total`]; [`RayCounts::traced`] leaves those out).
    pub total_rays: u64,
    /// `total_rays` per second of render time, in millions.
    pub mrays_per_second: f64,
    /// Mean over pixels of the variance of the pixel's luminance estimate (s²/n).
    pub mean_variance: f64,
    /// 1 / (mean_variance × render_seconds).
    pub efficiency: f64,
    /// Mean luminance of the image.
    pub mean_luminance: f64,
    /// Samples that were NaN or infinite and were rejected before reaching the film.
    pub non_finite_samples: u64,
    /// Pixel components of the image and the variance image that were NaN or infinite (a sum
    /// that overflowed) and were written as 0 ([`crate::film::zero_non_finite`]).
    pub non_finite_values: u64,
    /// False when the render was interrupted.
    pub complete: bool,
}

impl RenderStats {
    /// The one-line summary printed at the end of a render.
    pub fn summary(&self) -> String {
        format!(
            "{} {}x{} {} spp {} {}, {} thread{}: load {:.2} s, build {:.3} s, render {:.2} s, {} rays ({} traced; {:.2} Mrays/s), mean variance {:.3e}, efficiency {:.3e}, {} non-finite samples, {} non-finite pixel values written as 0{}",
            self.output,
            self.width,
            self.height,
            self.spp,
            self.mode,
            self.backend,
            self.threads,
            if self.threads == 1 { "" } else { "s" },
            self.load_seconds,
            self.build_seconds,
            self.render_seconds,
            self.total_rays,
            self.rays.traced(),
            self.mrays_per_second,
            self.mean_variance,
            self.efficiency,
            self.non_finite_samples,
            self.non_finite_values,
            if self.complete { "" } else { " (PARTIAL: interrupted)" }
        )
    }

    /// Writes the statistics as JSON, through a temporary file renamed into place.
    pub fn write_json(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self)
            .map_err(|e| Error::invalid(format!("{}: {e}", path.display())))?;
        crate::film::write_atomic(path, (text + "\n").as_bytes())
    }
}

/// The median of `v`: the middle value, or the mean of the two middle ones for an even count;
/// NaN when empty.
pub fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let m = s.len() / 2;
    if s.len() % 2 == 1 {
        s[m]
    } else {
        0.5 * (s[m - 1] + s[m])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::film::Welford;
    use crate::rng::Rng;

    /// A synthetic estimator with known variance: pixel values uniform on [0, 1) have
    /// σ² = 1/12 per sample, so a pixel mean of n samples has variance 1/(12 n).
    #[test]
    fn welford_matches_the_analytic_variance_of_a_uniform_estimator() {
        let (pixels, n) = (4000, 16u32);
        let mut sum = 0.0;
        let mut per_pixel = Vec::new();
        for p in 0..pixels {
            let mut w = Welford::default();
            for s in 0..n {
                w.add(Rng::for_sample(3, p, s as u64).uniform_f64());
            }
            sum += w.variance_of_mean();
            per_pixel.push(w.sample_variance());
        }
        let mean_var = sum / pixels as f64;
        let expected = 1.0 / (12.0 * n as f64);
        // Standard error of the mean of the per-pixel estimates of s²/n: sd(s²)/n/sqrt(pixels),
        // with Var(s²) = (μ4 − σ⁴ (n−3)/(n−1)) / n for the uniform (μ4 = 1/80).
        let sigma4 = (1.0f64 / 12.0).powi(2);
        let var_s2 = (1.0 / 80.0 - sigma4 * (n as f64 - 3.0) / (n as f64 - 1.0)) / n as f64;
        let se = var_s2.sqrt() / n as f64 / (pixels as f64).sqrt();
        assert!(
            (mean_var - expected).abs() < 3.0 * se,
            "{mean_var} vs {expected} ± {se}"
        );
        // Efficiency scales as 1/(variance × time).
        assert_eq!(efficiency(0.5, 2.0), 1.0);
        assert!((efficiency(mean_var, 1.0) * expected - 1.0).abs() < 0.05);
        let mean_s2 = per_pixel.iter().sum::<f64>() / pixels as f64;
        assert!((mean_s2 - 1.0 / 12.0).abs() < 3.0 * var_s2.sqrt() / (pixels as f64).sqrt());
    }
}
