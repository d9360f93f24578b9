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

/// Direction numbers of Sobol' dimension `d` (1: the Pascal matrix mod 2, from x + 1; 2: from
/// x² + x + 1 with m₁ = 1, m₂ = 3), each bit-reversed (what the scramble takes): vₖ = mₖ/2ᵏ with
/// mₖ = 2mₖ₋₁ ⊕ mₖ₋₁ (d = 1) and mₖ = 2mₖ₋₁ ⊕ 4mₖ₋₂ ⊕ mₖ₋₂ (d = 2), in 32 bits.
const fn sobol_reversed(d: u32) -> [u32; 32] {
    let mut m = [0u64; 33];
    m[1] = 1;
    m[2] = 3;
    let mut k = 2;
    while k <= 32 {
        if d == 1 {
            m[k] = (2 * m[k - 1]) ^ m[k - 1];
        } else if k >= 3 {
            m[k] = (2 * m[k - 1]) ^ (4 * m[k - 2]) ^ m[k - 2];
        }
        k += 1;
    }
    let mut v = [0u32; 32];
    let mut b = 0;
    while b < 32 {
        // Index bit b has direction number m_{b+1} / 2^(b+1): its bits from the top.
        v[b] = ((m[b + 1] << (31 - b)) as u32).reverse_bits();
        b += 1;
    }
    v
}

/// The direction numbers (bit-reversed) of the film's second dimension and the hero
/// wavelength's: Sobol' dimensions 1 and 2.
pub const SOBOL_1: [u32; 32] = sobol_reversed(1);
pub const SOBOL_2: [u32; 32] = sobol_reversed(2);

/// The bits the points need for the indices below `end`: the bit length of `end − 1`.
#[inline]
pub fn index_bits(end: u32) -> u32 {
    32 - end.saturating_sub(1).leading_zeros()
}

/// Sobol' dimension 1 or 2 (`directions`: [`SOBOL_1`], [`SOBOL_2`]) of index `i`, bit-reversed:
/// the XOR of the direction numbers of `i`'s set bits. The render computes it a bit at a time
/// for all its lanes together; this is the same for one index.
#[inline]
pub fn sobol(i: u32, directions: &[u32; 32]) -> u32 {
    let mut x = 0;
    for (b, v) in directions.iter().enumerate() {
        x ^= v & 0u32.wrapping_sub((i >> b) & 1);
    }
    x
}

/// The x of a film point: the Owen-scrambled van der Corput point of `i` (dimension 0).
/// nested_uniform_scramble(reverse(i)) = reverse(LK(i)): the point's reversal cancels the
/// scramble's first one.
#[inline(always)]
pub fn film_x(i: u32, seed: u32) -> u32 {
    laine_karras(i, seed).reverse_bits()
}

/// A scrambled point of dimension 1 or 2 from its [`sobol`] value (bit-reversed): the y of a
/// film point, or the hero wavelength's sample.
#[inline(always)]
pub fn scrambled(sobol_reversed: u32, seed: u32) -> u32 {
    laine_karras(sobol_reversed, seed).reverse_bits()
}

/// Point `i` of a pixel: the film position within the pixel and the hero wavelength's sample,
/// the Owen-scrambled 3D Sobol' point of `i` (the render computes the same in lanes).
pub fn point(i: u32, seeds: &PixelSeeds) -> (u32, u32, u32) {
    (
        film_x(i, seeds.film_x),
        scrambled(sobol(i, &SOBOL_1), seeds.film_y),
        scrambled(sobol(i, &SOBOL_2), seeds.hero),
    )
}

/// The seeds of one pixel's points: a scramble per dimension.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PixelSeeds {
    pub film_x: u32,
    pub film_y: u32,
    pub hero: u32,
}

impl PixelSeeds {
    /// The seeds of pixel `pixel` (row-major index) under the render's `seed`.
    #[inline]
    pub fn new(seed: u64, pixel: u64) -> Self {
        let a = super::mix64(pixel ^ seed.rotate_left(17) ^ 0x0e4e_5eed_0000_0000);
        let b = super::mix64(a ^ 0x5851_f42d_4c95_7f2d);
        PixelSeeds {
            film_x: a as u32,
            film_y: (a >> 32) as u32,
            hero: b as u32,
        }
    }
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
                let pts: Vec<(u32, u32, u32)> = (0..n).map(|i| point(i, &s)).collect();
                for bx in 0..=k {
                    let by = k - bx;
                    let mut seen = vec![false; n as usize];
                    for &(x, y, _) in &pts {
                        let cx = if bx == 0 { 0 } else { x >> (32 - bx) };
                        let cy = if by == 0 { 0 } else { y >> (32 - by) };
                        let cell = ((cx << by) | cy) as usize;
                        assert!(!seen[cell], "pixel {pixel}, 2^{k} points, {bx}x{by}");
                        seen[cell] = true;
                    }
                }
                let mut strata = vec![false; n as usize];
                for &(_, _, h) in &pts {
                    let cell = if k == 0 { 0 } else { (h >> (32 - k)) as usize };
                    assert!(!strata[cell], "pixel {pixel}, hero, 2^{k}");
                    strata[cell] = true;
                }
            }
        }
    }

    /// The direction numbers are those of Sobol' dimensions 1 and 2 (their first ones).
    #[test]
    fn direction_numbers() {
        let top = |v: u32| v.reverse_bits() >> 28;
        // m = 1, 3, 5, 15 and 1, 3, 3, 9 over 2, 4, 8, 16: the top 4 bits.
        assert_eq!([0, 1, 2, 3].map(|b| top(SOBOL_1[b])), [8, 12, 10, 15]);
        assert_eq!([0, 1, 2, 3].map(|b| top(SOBOL_2[b])), [8, 12, 6, 9]);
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
