use super::*;

#[test]
fn deterministic_and_distinct_streams() {
    let a: Vec<u32> = (0..8)
        .map({
            let mut r = Rng::new(1, 2);
            move |_| r.next_u32()
        })
        .collect();
    let b: Vec<u32> = (0..8)
        .map({
            let mut r = Rng::new(1, 2);
            move |_| r.next_u32()
        })
        .collect();
    let c: Vec<u32> = (0..8)
        .map({
            let mut r = Rng::new(1, 3);
            move |_| r.next_u32()
        })
        .collect();
    let d: Vec<u32> = (0..8)
        .map({
            let mut r = Rng::new(2, 2);
            move |_| r.next_u32()
        })
        .collect();
    assert_eq!(a, b);
    assert_ne!(a, c);
    assert_ne!(a, d);
}

#[test]
fn permute_is_a_permutation() {
    for n in [1u32, 2, 3, 7, 16, 64, 100, 1000] {
        for key in [0u32, 1, 0xdead_beef, 12345] {
            let mut seen = vec![false; n as usize];
            for i in 0..n {
                let j = Permutation::new(n, key).get(i);
                assert!(j < n && !seen[j as usize], "n {n} key {key}");
                seen[j as usize] = true;
            }
        }
    }
    // Near u32::MAX the rotation must not overflow: distinct values below n.
    for n in [u32::MAX, u32::MAX - 1, (1 << 31) + 1] {
        let p = Permutation::new(n, u32::MAX - 7);
        let v: Vec<u32> = (0..64).map(|i| p.get(i)).collect();
        assert!(v.iter().all(|&j| j < n), "n {n}");
        let mut d = v.clone();
        d.sort_unstable();
        d.dedup();
        assert_eq!(d.len(), v.len(), "n {n}");
    }
    // Different keys give different orders.
    let a: Vec<u32> = (0..16).map(|i| Permutation::new(16, 1).get(i)).collect();
    let b: Vec<u32> = (0..16).map(|i| Permutation::new(16, 2).get(i)).collect();
    assert_ne!(a, b);
}

/// The branch-free form for powers of two is the permutation itself.
#[test]
fn permutation_pow2_equals_get() {
    let mut rng = Rng::new(5, 6);
    for shift in 0..=12 {
        let n = 1u32 << shift;
        for _ in 0..50 {
            let key = rng.next_u32();
            let p = Permutation::new(n, key);
            for i in 0..n.min(256) {
                assert_eq!(
                    permutation_pow2(i, key, n - 1),
                    p.get(i),
                    "n {n} key {key} i {i}"
                );
            }
        }
    }
}

#[test]
fn uniform_mean_and_variance() {
    let mut r = Rng::for_sample(42, 17, 3);
    let n = 200_000;
    let (mut s, mut s2) = (0.0f64, 0.0f64);
    for _ in 0..n {
        let x = r.uniform() as f64;
        assert!((0.0..1.0).contains(&x));
        s += x;
        s2 += x * x;
    }
    let mean = s / n as f64;
    let var = s2 / n as f64 - mean * mean;
    // Standard error of the mean is sqrt(1/12/n) ≈ 6.5e-4.
    assert!(
        (mean - 0.5).abs() < 4.0 * (1.0f64 / 12.0 / n as f64).sqrt(),
        "mean {mean}"
    );
    assert!((var - 1.0 / 12.0).abs() < 2e-3, "var {var}");
}
