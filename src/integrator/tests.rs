use super::*;

/// The camera paths of a batch start the same bits whichever vector instructions compute
/// them — the baseline's, AVX2 and AVX-512 where this CPU has them — as one path alone:
/// [`Rng::for_keyed_sample`], its two jitter numbers, then [`RayGen::ray`]; in spectral
/// mode then the stratum (the pixel's [`Permutation`] of the spp strata, for an spp that
/// is a power of two and for one that is not) and the wavelengths.
///
/// [`RayGen::ray`]: crate::camera::RayGen::ray
/// [`Permutation`]: crate::rng::Permutation
#[test]
fn camera_lanes_are_the_same_on_every_instruction_set() {
    let raygen = crate::camera::oblique_test_camera().rays(640, 480);
    let seed = 0x5eed;
    let mut draw = Rng::new(1, 2);
    // (paths, spectral spp): RGB, then spectral with 16 and 12 spp.
    for (n, spp) in [(BATCH_PIXELS * MAX_PASS_SPP, None), (37, None), (1, None)]
        .into_iter()
        .chain([
            (256, Some(16u32)),
            (37, Some(16)),
            (200, Some(12)),
            (5, Some(12)),
        ])
    {
        let mut lanes = Box::<CameraLanes>::default();
        let mut alone = Vec::new();
        for k in 0..n {
            let (c, i) = (k / CAMERA_CHUNK, k % CAMERA_CHUNK);
            let key = Rng::pixel_key(draw.next_u32() as u64);
            let sample = (draw.next_u32() % spp.unwrap_or(64)) as u64;
            let (x, y) = (draw.uniform() * 640.0, draw.uniform() * 480.0);
            let size = 0.25 + draw.uniform();
            let strata_key = draw.next_u32();
            (lanes.key[c][i], lanes.sample[c][i]) = (key, sample);
            (lanes.x[c][i], lanes.y[c][i], lanes.size[c][i]) = (x, y, size);
            let mut rng = Rng::for_keyed_sample(seed, key, sample);
            let (jx, jy) = rng.uniform2();
            let dir = raygen.ray(x + jx * size, y + jy * size).dir;
            let wavelengths = spp.map(|spp| {
                let stratum = crate::rng::Permutation::new(spp, strata_key).get(sample as u32);
                // Each case gets only what start_paths gives it.
                if spp.is_power_of_two() {
                    lanes.strata_key[c][i] = strata_key;
                } else {
                    lanes.stratum[c][i] = stratum;
                }
                LaneSample::new((stratum as f32 + rng.uniform()) * (1.0 / spp as f32))
            });
            alone.push((
                rng.into_parts(),
                dir.to_array().map(f32::to_bits),
                wavelengths,
            ));
        }
        let spectral = spp.map(|spp| SpectralStart {
            pow2_mask: spp.is_power_of_two().then_some(spp - 1),
            inv_spp: 1.0 / spp as f32,
        });
        let run = |f: &dyn Fn(CameraStart<'_>), lanes: &mut CameraLanes| {
            f(CameraStart {
                raygen: &raygen,
                seed,
                chunks: n.div_ceil(CAMERA_CHUNK),
                lanes,
                spectral,
            });
            (0..n)
                .map(|k| {
                    let (c, i) = (k / CAMERA_CHUNK, k % CAMERA_CHUNK);
                    let d = [lanes.dx[c][i], lanes.dy[c][i], lanes.dz[c][i]];
                    let w = spp.map(|_| LaneSample::new(lanes.hero[c][i]));
                    ((lanes.state[c][i], lanes.inc[c][i]), d.map(f32::to_bits), w)
                })
                .collect::<Vec<_>>()
        };
        let mut run = |f: &dyn Fn(CameraStart<'_>)| run(f, &mut lanes);
        assert_same_on_every_instruction_set!(
            run,
            alone,
            pulp::Arch::new(),
            "{n} paths, spp {spp:?}"
        );
    }
}
