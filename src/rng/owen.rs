//! Progressive, prefix-stratified sample points: Owen-scrambled Sobol' points (Burley 2020,
//! "Practical Hash-based Owen Scrambling"), keyed per pixel.
//!
//! Point `i` of a pixel depends on `i` and the pixel's scrambling seeds only, never on how many
//! samples the render takes: every prefix of 2ᵏ points is stratified (a (0, k, 2)-net in 2D, 2ᵏ
//! strata in 1D), so a render continued from S to M samples ([`crate::integrator`]'s resume)
//! draws exactly the points of a straight M-sample render, and the sample slices of a render
//! split into parts are those of the whole.
//!
//! Points are `u32` binary fractions 0.b₃₁b₃₀…b₀ (the most significant bit first); [`to_unit`]
//! makes a float of one.

/// The Laine–Karras permutation with Burley's constants: `x + seed`, then four times
/// `x ^= x · c` with even `c`. Each output bit depends only on the input bits at and below it,
/// so on a bit-reversed fraction it is a nested uniform (Owen) scramble.
#[inline(always)]
fn laine_karras(mut x: u32, seed: u32) -> u32 {
    x = x.wrapping_add(seed);
    x ^= x.wrapping_mul(0x6c50_b47c);
    x ^= x.wrapping_mul(0xb82f_1e52);
    x ^= x.wrapping_mul(0xc7af_e638);
    x ^= x.wrapping_mul(0x8d22_f6e6);
    x
}

/// The nested uniform scramble of `x` for `seed`: reverse(LK(reverse(x))), so that each bit
/// of `x` is flipped by a hash of the bits above it. On an index it shuffles the points while
/// keeping each aligned block of 2ᵏ indices' low k bits a permutation (every prefix stays a
/// net); on a point it is Owen's scrambling (each prefix stays a net, now randomised).
#[inline(always)]
pub fn nested_uniform_scramble(x: u32, seed: u32) -> u32 {
    laine_karras(x.reverse_bits(), seed).reverse_bits()
}

/// Direction numbers of the second Sobol' dimension (the Pascal matrix mod 2): v₀ = 2³¹,
/// vₖ = vₖ₋₁ ⊕ (vₖ₋₁ ≫ 1).
const SOBOL_1: [u32; 32] = {
    let mut v = [0u32; 32];
    v[0] = 1 << 31;
    let mut k = 1;
    while k < 32 {
        v[k] = v[k - 1] ^ (v[k - 1] >> 1);
        k += 1;
    }
    v
};

/// The second Sobol' dimension of index `i`: the XOR of the direction numbers of `i`'s set
/// bits (branch-free, for lanes).
#[inline(always)]
fn sobol_1(i: u32) -> u32 {
    let mut x = 0;
    for (b, v) in SOBOL_1.iter().enumerate() {
        x ^= v & 0u32.wrapping_sub((i >> b) & 1);
    }
    x
}

/// The seeds of one pixel's points: an index shuffle and a scramble per dimension, the film
/// position's two dimensions and the hero wavelength's one shuffled apart (Burley's padding),
/// so that they are independent of each other.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PixelSeeds {
    pub film_shuffle: u32,
    pub film_x: u32,
    pub film_y: u32,
    pub hero_shuffle: u32,
    pub hero: u32,
}

impl PixelSeeds {
    /// The seeds of pixel `pixel` (row-major index) under the render's `seed`.
    #[inline]
    pub fn new(seed: u64, pixel: u64) -> Self {
        let a = super::mix64(pixel ^ seed.rotate_left(17) ^ 0x0e4e_5eed_0000_0000);
        let b = super::mix64(a ^ 0x5851_f42d_4c95_7f2d);
        let c = super::mix64(b);
        PixelSeeds {
            film_shuffle: a as u32,
            film_x: (a >> 32) as u32,
            film_y: b as u32,
            hero_shuffle: (b >> 32) as u32,
            hero: c as u32,
        }
    }
}

/// Point `i` of the pixel's film positions within the pixel: the Owen-scrambled 2D Sobol'
/// point (van der Corput, second dimension) of the shuffled index.
#[inline(always)]
pub fn film_point(i: u32, film_shuffle: u32, film_x: u32, film_y: u32) -> (u32, u32) {
    let j = nested_uniform_scramble(i, film_shuffle);
    // nested_uniform_scramble(reverse(j)) = reverse(LK(j)): the van der Corput point's
    // reversal cancels the scramble's first one.
    let x = laine_karras(j, film_x).reverse_bits();
    let y = nested_uniform_scramble(sobol_1(j), film_y);
    (x, y)
}

/// Point `i` of the pixel's hero wavelength samples: the Owen-scrambled van der Corput point
/// of the index shuffled on its own.
#[inline(always)]
pub fn hero_point(i: u32, hero_shuffle: u32, hero: u32) -> u32 {
    laine_karras(nested_uniform_scramble(i, hero_shuffle), hero).reverse_bits()
}

/// A fraction as a float in `[0, 1)`: its 24 leading bits (1.0 is never returned).
#[inline(always)]
pub fn to_unit(x: u32) -> f32 {
    (x >> 8) as f32 * (1.0 / 16_777_216.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each aligned prefix of 2ᵏ film points is a (0, k, 2)-net: every elementary interval of
    /// area 2⁻ᵏ holds one point; each prefix of 2ᵏ hero points one point per stratum.
    #[test]
    fn every_power_of_two_prefix_is_stratified() {
        for pixel in 0..20u64 {
            let s = PixelSeeds::new(7, pixel);
            for k in 0..=8u32 {
                let n = 1u32 << k;
                let pts: Vec<(u32, u32)> = (0..n)
                    .map(|i| film_point(i, s.film_shuffle, s.film_x, s.film_y))
                    .collect();
                for bx in 0..=k {
                    let by = k - bx;
                    let mut seen = vec![false; n as usize];
                    for &(x, y) in &pts {
                        let cx = if bx == 0 { 0 } else { x >> (32 - bx) };
                        let cy = if by == 0 { 0 } else { y >> (32 - by) };
                        let cell = ((cx << by) | cy) as usize;
                        assert!(!seen[cell], "pixel {pixel}, 2^{k} points, {bx}x{by}");
                        seen[cell] = true;
                    }
                }
                let mut strata = vec![false; n as usize];
                for i in 0..n {
                    let h = hero_point(i, s.hero_shuffle, s.hero);
                    let cell = if k == 0 { 0 } else { (h >> (32 - k)) as usize };
                    assert!(!strata[cell], "pixel {pixel}, hero, 2^{k}");
                    strata[cell] = true;
                }
            }
        }
    }

    /// The scramble is a bijection (here on 16-bit values with the rest fixed).
    #[test]
    fn the_scramble_is_a_permutation_of_each_block() {
        let mut seen = vec![false; 1 << 16];
        for i in 0..1u32 << 16 {
            let j = nested_uniform_scramble(i, 0x1234_5678);
            // Indices below 2¹⁶ keep their low 16 bits a permutation.
            let low = (j & 0xffff) as usize;
            assert!(!seen[low]);
            seen[low] = true;
        }
    }

    #[test]
    fn units_stay_below_one() {
        assert_eq!(to_unit(u32::MAX), 16_777_215.0 / 16_777_216.0);
        assert_eq!(to_unit(0), 0.0);
    }
}
