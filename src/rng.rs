//! A small, seedable, counter-based random number generator.
//!
//! Every pixel sample gets its own generator, keyed by `(seed, pixel, sample)` through a hash, so
//! the random numbers a sample sees do not depend on which thread renders it or in which order:
//! the output is identical for any thread count. The generator itself is PCG32 (O'Neill 2014,
//! XSH-RR output), whose 64-bit state is seeded from a SplitMix64 hash of the key. A path's
//! film position and hero wavelength come from [`owen`] instead: points stratified over the
//! pixel's samples whatever their number.

pub mod owen;

/// SplitMix64 finaliser: a bijective 64-bit mix (Steele et al. 2014).
#[inline(always)]
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A pseudo-random permutation of `0..n` selected by `key` (Kensler 2013, "Correlated
/// Multi-Jittered Sampling": a bijective hash on the next power of two, cycle-walked into
/// `0..n`, then rotated by the key). What depends only on `n` and `key` is computed once in
/// [`new`](Self::new), so [`get`](Self::get) has no division.
#[derive(Debug, Clone, Copy)]
pub struct Permutation {
    n: u32,
    /// The next power of two minus 1.
    mask: u32,
    key: u32,
    /// The final rotation, `key mod n`.
    rotation: u32,
}

impl Permutation {
    /// The permutation of `0..n` for `key`; `n` 0 counts as 1.
    pub fn new(n: u32, key: u32) -> Self {
        let n = n.max(1);
        let mut mask = n - 1;
        for shift in [1, 2, 4, 8, 16] {
            mask |= mask >> shift;
        }
        Permutation {
            n,
            mask,
            key,
            rotation: key % n,
        }
    }

    /// Element `i` (`i < n`) of the permutation.
    #[inline]
    pub fn get(&self, mut i: u32) -> u32 {
        let (w, key, n) = (self.mask, self.key, self.n);
        loop {
            i = permutation_hash(i, key, w);
            if i < n {
                // (i + key) mod n, with i and the rotation both below n (and no overflow for
                // n ≥ 2³¹).
                let rest = n - self.rotation;
                return if i >= rest {
                    i - rest
                } else {
                    i + self.rotation
                };
            }
        }
    }
}

/// Kensler's bijective hash of `i` on `0..=w` (`w` = a power of two minus 1) for `key`.
#[inline(always)]
fn permutation_hash(mut i: u32, key: u32, w: u32) -> u32 {
    i ^= key;
    i = i.wrapping_mul(0xe170_893d);
    i ^= key >> 16;
    i ^= (i & w) >> 4;
    i ^= key >> 8;
    i = i.wrapping_mul(0x0929_eb3f);
    i ^= key >> 23;
    i ^= (i & w) >> 1;
    i = i.wrapping_mul(1 | key >> 27);
    i = i.wrapping_mul(0x6935_fa69);
    i ^= (i & w) >> 11;
    i = i.wrapping_mul(0x74dc_b303);
    i ^= (i & w) >> 2;
    i = i.wrapping_mul(0x9e50_1cc3);
    i ^= (i & w) >> 2;
    i = i.wrapping_mul(0xc860_a3df);
    i &= w;
    i ^= i >> 5;
    i
}

/// Element `i` of [`Permutation::new`]`(n, key)` for `n` a power of two (`mask` = n − 1):
/// the hash maps `0..n` onto itself, so there is no cycle walking, and the rotation is a mask.
/// Branch-free, for lanes.
#[inline(always)]
pub fn permutation_pow2(i: u32, key: u32, mask: u32) -> u32 {
    permutation_hash(i, key, mask).wrapping_add(key & mask) & mask
}

/// PCG32 with a per-stream increment.
#[derive(Debug, Clone)]
pub struct Rng {
    state: u64,
    inc: u64,
}

const MULT: u64 = 6_364_136_223_846_793_005;

impl Rng {
    /// A generator for `stream` under `seed`. Different `(seed, stream)` pairs give independent
    /// sequences.
    #[inline(always)]
    pub fn new(seed: u64, stream: u64) -> Self {
        let inc = (mix64(stream ^ 0xDA3E_39CB_94B9_5BDB) << 1) | 1;
        let mut rng = Rng { state: 0, inc };
        rng.next_u32();
        rng.state = rng
            .state
            .wrapping_add(mix64(seed.wrapping_add(stream.rotate_left(32))));
        rng.next_u32();
        rng
    }

    /// The generator for sample `sample` of pixel `pixel` under `seed`.
    pub fn for_sample(seed: u64, pixel: u64, sample: u64) -> Self {
        Rng::for_keyed_sample(seed, Rng::pixel_key(pixel), sample)
    }

    /// The part of [`for_sample`](Self::for_sample)'s key that depends on the pixel alone,
    /// computed once for all its samples.
    #[inline]
    pub fn pixel_key(pixel: u64) -> u64 {
        mix64(pixel)
    }

    /// [`for_sample`](Self::for_sample) of the pixel whose [`pixel_key`](Self::pixel_key) is
    /// `key`.
    #[inline(always)]
    pub fn for_keyed_sample(seed: u64, key: u64, sample: u64) -> Self {
        Rng::new(seed, key ^ sample.wrapping_mul(0x9E37_79B9_7F4A_7C15))
    }

    #[inline(always)]
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(MULT).wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// A uniform float in `[0, 1)` (24 random bits, so 1.0 is never returned).
    #[inline(always)]
    pub fn uniform(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    /// A uniform double in `[0, 1)`.
    #[inline]
    pub fn uniform_f64(&mut self) -> f64 {
        let hi = (self.next_u32() as u64) << 21;
        let lo = (self.next_u32() >> 11) as u64;
        (hi | lo) as f64 * (1.0 / 9_007_199_254_740_992.0)
    }

    /// The generator's state and stream increment ([`from_parts`](Self::from_parts) rebuilds
    /// it): for keeping generators in lanes, one array per part.
    #[inline(always)]
    pub fn into_parts(self) -> (u64, u64) {
        (self.state, self.inc)
    }

    /// The generator [`into_parts`](Self::into_parts) took apart.
    #[inline(always)]
    pub fn from_parts(state: u64, inc: u64) -> Self {
        Rng { state, inc }
    }

    /// Two uniform floats in `[0, 1)`.
    #[inline(always)]
    pub fn uniform2(&mut self) -> (f32, f32) {
        (self.uniform(), self.uniform())
    }
}

#[cfg(test)]
mod tests;
