//! Checks before the allocations whose size an input decides (the film of a `--size`, the
//! texels an image header claims): refused with an estimate, rather than aborted on when the
//! allocator fails, or left to the kernel's out-of-memory killer.

/// Bytes available for new allocations: `MemAvailable` of `/proc/meminfo` (Linux), `None`
/// where the system does not say.
pub fn available() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let kib: u64 = text
        .lines()
        .find_map(|l| l.strip_prefix("MemAvailable:"))?
        .trim()
        .strip_suffix("kB")?
        .trim()
        .parse()
        .ok()?;
    kib.checked_mul(1024)
}

/// Whether `bytes` more can be allocated: not more than [`available`] (where known), and
/// reservable at all — a limit on the address space (`ulimit -v`), which `MemAvailable` does
/// not show, refuses the reservation, as does the kernel for more than memory and swap hold.
/// The reservation is released at once (untouched, it costs no memory). The error says why,
/// to follow "would need about 3.1 GiB of memory, ".
pub fn check(bytes: u64) -> Result<(), String> {
    if let Some(free) = available() {
        if bytes > free {
            return Err(format!(
                "more than the {} available (MemAvailable in /proc/meminfo)",
                size(free)
            ));
        }
    }
    let fits = usize::try_from(bytes)
        .ok()
        .is_some_and(|n| Vec::<u8>::new().try_reserve_exact(n).is_ok());
    if !fits {
        return Err("which cannot be allocated (a memory limit such as ulimit -v?)".into());
    }
    Ok(())
}

/// `bytes` for a message: `3.1 GiB`, `12.0 MiB`, `512 bytes`.
pub fn size(bytes: u64) -> String {
    const KIB: f64 = 1024.0;
    let b = bytes as f64;
    if b >= KIB * KIB * KIB {
        format!("{:.1} GiB", b / (KIB * KIB * KIB))
    } else if b >= KIB * KIB {
        format!("{:.1} MiB", b / (KIB * KIB))
    } else if b >= KIB {
        format!("{:.1} KiB", b / KIB)
    } else {
        format!("{bytes} bytes")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_amounts_pass_and_impossible_ones_are_refused() {
        assert_eq!(check(1 << 20), Ok(()));
        let e = check(u64::MAX / 2).unwrap_err();
        assert!(
            e.starts_with("more than the ") || e.starts_with("which cannot"),
            "{e}"
        );
        if cfg!(target_os = "linux") {
            assert!(available().is_some_and(|b| b > 0));
        }
    }

    #[test]
    fn sizes_read_as_people_write_them() {
        assert_eq!(size(512), "512 bytes");
        assert_eq!(size(3 << 29), "1.5 GiB");
        assert_eq!(size(12 << 20), "12.0 MiB");
        assert_eq!(size(8 * 1024 + 200), "8.2 KiB");
    }
}
