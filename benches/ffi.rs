//! FFI overhead: specula's Embree backend against a minimal C program that calls
//! `rtcIntersect1` / `rtcOccluded1` on the same rays (`benches/c/rtc_bench.c`).
//!
//! ```text
//! cargo bench --bench ffi                       # bunny00 and refined_elephant
//! cargo bench --bench ffi -- models/assets/armadillo.off ...
//! ```
//! Environment: `SPECULA_FFI_ROUNDS` (timed passes per side, default 15), `SPECULA_FFI_THREADS`
//! (default `1,<cores>`), `SPECULA_FFI_SIZE` (camera resolution, default 1024),
//! `SPECULA_FFI_TABLE` (also write the table to this file), `EMBREE_DIR` (as for `build.rs`).
//!
//! How: the C program is compiled here with the C compiler the `cc` crate finds (`$CC`,
//! else `cc`), against the Embree headers the crate's bindings came from, and linked with
//! `-lembree3` (or 4). For each mesh, ray set (camera, incoherent, shadow; see
//! [`bench`]) and thread count specula writes the mesh and the rays to a file
//! ([`crate::bench::write_rtc_input`]), starts the C program on it (same Embree device and
//! build settings, same chunks of 4096 rays per thread) and then alternates: one C pass, one
//! specula pass, `rounds` times (A B A B …, both warmed up). Reported: median Mrays/s of each
//! side, the ratio of the medians (specula / C), the median of the per-round ratios and the
//! ratio of the median process CPU times (which a busy machine disturbs least); the hit counts
//! of both sides must agree.

// The ray sets and the timing of `specula bench`, which is part of the program, not the library.
#[allow(dead_code)]
#[path = "../src/cli/bench/suite.rs"]
mod bench;
#[cfg(not(feature = "embree"))]
fn main() {
    eprintln!("ffi: specula was built without the `embree` feature: nothing to compare");
}

#[cfg(feature = "embree")]
fn main() {
    if let Err(e) = ffi::main() {
        eprintln!("ffi: error: {e:#}");
        std::process::exit(1);
    }
}

#[cfg(feature = "embree")]
mod ffi {
    use crate::bench::{self, median, Mesh, RayKind};
    use anyhow::{bail, Context, Result};
    use specula::accel::embree::{BuildQuality, EmbreeAccel, Options};
    use specula::accel::Ray;
    use std::fmt::Write as _;
    use std::io::{BufRead, BufReader, Write};
    use std::path::{Path, PathBuf};
    use std::process::{Command, Stdio};

    /// The scene settings of `c/rtc_bench.c` (`RTC_SCENE_FLAG_NONE`, `RTC_BUILD_QUALITY_MEDIUM`),
    /// so that both sides trace the same BVH whatever `Options::DEFAULT` says.
    const AS_THE_C_REFERENCE: Options = Options {
        robust: false,
        quality: BuildQuality::Medium,
        ..Options::DEFAULT
    };

    fn env_or<T: std::str::FromStr>(name: &str, default: T) -> Result<T> {
        match std::env::var(name) {
            Ok(v) => v
                .trim()
                .parse()
                .map_err(|_| anyhow::anyhow!("{name}: cannot parse '{v}'")),
            Err(_) => Ok(default),
        }
    }

    /// The target triple to hand to `cc` (which normally reads it from a build script's
    /// environment).
    fn triple() -> String {
        if let Ok(t) = std::env::var("TARGET") {
            return t;
        }
        let arch = std::env::consts::ARCH;
        match std::env::consts::OS {
            "macos" => format!("{arch}-apple-darwin"),
            "windows" => format!("{arch}-pc-windows-msvc"),
            _ => format!("{arch}-unknown-linux-gnu"),
        }
    }

    /// Compiles `benches/c/rtc_bench.c` into the target folder and returns the executable.
    fn compile_c() -> Result<PathBuf> {
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/c/rtc_bench.c");
        let exe = Path::new(env!("CARGO_TARGET_TMPDIR")).join("rtc_bench");
        let header = Path::new(bench::EMBREE_HEADER);
        let header_dir = header.parent().context("the Embree header has no folder")?;
        let include = header_dir
            .parent()
            .context("the Embree header folder has no parent")?;
        let embree4 = header_dir.file_name().is_some_and(|n| n == "embree4");
        let t = triple();
        let tool = cc::Build::new()
            .target(&t)
            .host(&t)
            .opt_level(2)
            .cargo_metadata(false)
            .cargo_warnings(false)
            .try_get_compiler()
            .context("cc: no C compiler found")?;
        let mut cmd = tool.to_command();
        cmd.arg("-std=gnu11")
            .arg("-Wall")
            .arg(format!("-I{}", include.display()));
        if embree4 {
            cmd.arg("-DRTC_BENCH_EMBREE4");
        }
        cmd.arg(&src).arg("-o").arg(&exe);
        if let Ok(dir) = std::env::var("EMBREE_DIR") {
            for lib in ["lib", "lib64"] {
                let d = Path::new(&dir).join(lib);
                cmd.arg(format!("-L{}", d.display()))
                    .arg(format!("-Wl,-rpath,{}", d.display()));
            }
        }
        cmd.arg(if embree4 { "-lembree4" } else { "-lembree3" })
            .arg("-lpthread")
            .arg("-lm");
        let status = cmd
            .status()
            .with_context(|| format!("cannot run the C compiler {:?}", tool.path()))?;
        if !status.success() {
            bail!("compiling {} failed ({status})", src.display());
        }
        let args: Vec<String> = cmd
            .get_args()
            .map(|a| a.to_string_lossy().into_owned())
            .collect();
        eprintln!(
            "ffi: compiled {}: {} {}",
            exe.display(),
            cmd.get_program().to_string_lossy(),
            args.join(" ")
        );
        Ok(exe)
    }

    struct Line {
        mesh: String,
        kind: RayKind,
        rays: usize,
        threads: usize,
        /// Wall-clock seconds per pass.
        c: Vec<f64>,
        rust: Vec<f64>,
        /// Process CPU seconds per pass.
        c_cpu: Vec<f64>,
        rust_cpu: Vec<f64>,
        c_hits: usize,
        rust_hits: usize,
    }

    impl Line {
        fn mrays(&self, secs: &[f64]) -> f64 {
            self.rays as f64 / median(secs) / 1e6
        }
        /// specula's rate over C's: the ratio of the median times.
        fn ratio(&self) -> f64 {
            median(&self.c) / median(&self.rust)
        }
        fn ratio_cpu(&self) -> f64 {
            median(&self.c_cpu) / median(&self.rust_cpu)
        }
        /// The median of the ratios of the rounds (each C pass with the specula pass after it).
        fn round_ratio(&self) -> f64 {
            let r: Vec<f64> = self.c.iter().zip(&self.rust).map(|(c, r)| c / r).collect();
            median(&r)
        }
    }

    /// Alternates C and specula passes over `rays` on `threads` threads.
    #[allow(clippy::too_many_arguments)]
    fn compare(
        exe: &Path,
        file: &Path,
        accel: &EmbreeAccel,
        mesh: &Mesh,
        kind: RayKind,
        rays: &[Ray],
        threads: usize,
        rounds: usize,
    ) -> Result<Line> {
        let mut cmd = Command::new(exe);
        cmd.arg(file).arg(threads.to_string());
        if kind.occlusion() {
            cmd.arg("-o");
        }
        let mut child = cmd
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .with_context(|| format!("cannot start {}", exe.display()))?;
        let mut stdin = child.stdin.take().context("no stdin")?;
        let mut stdout = BufReader::new(child.stdout.take().context("no stdout")?);
        let mut line = String::new();
        stdout.read_line(&mut line)?;
        if line.trim() != format!("ready {}", rays.len()) {
            bail!("the C program said '{}'", line.trim());
        }

        let pool = bench::pool(threads)?;
        let mut hits = vec![None; rays.len()];
        let mut occluded = vec![false; rays.len()];
        let rust_pass = |hits: &mut Vec<_>, occluded: &mut Vec<bool>| -> (bench::Pass, usize) {
            if kind.occlusion() {
                let t = bench::time_pass(&pool, rays, occluded, &|r: &[Ray], o: &mut [bool]| {
                    bench::embree_occluded(accel, r, o)
                });
                (t, occluded.iter().filter(|&&o| o).count())
            } else {
                let t = bench::time_pass(&pool, rays, hits, &|r: &[Ray], h: &mut [_]| {
                    bench::embree_closest(accel, r, h)
                });
                (t, hits.iter().filter(|h| h.is_some()).count())
            }
        };
        rust_pass(&mut hits, &mut occluded); // warm-up (the C program has had its own)

        let mut out = Line {
            mesh: mesh.name.clone(),
            kind,
            rays: rays.len(),
            threads,
            c: Vec::new(),
            rust: Vec::new(),
            c_cpu: Vec::new(),
            rust_cpu: Vec::new(),
            c_hits: 0,
            rust_hits: 0,
        };
        for _ in 0..rounds {
            writeln!(stdin, "run")?;
            stdin.flush()?;
            line.clear();
            stdout.read_line(&mut line)?;
            let w: Vec<&str> = line.split_whitespace().collect();
            let [wall, cpu, n] = w[..] else {
                bail!("the C program said '{}'", line.trim());
            };
            out.c.push(wall.parse()?);
            out.c_cpu.push(cpu.parse()?);
            out.c_hits = n.parse()?;
            let (p, n) = rust_pass(&mut hits, &mut occluded);
            out.rust.push(p.wall);
            out.rust_cpu.push(p.cpu);
            out.rust_hits = n;
        }
        drop(stdin);
        let status = child.wait()?;
        if !status.success() {
            bail!("the C program failed: {status}");
        }
        Ok(out)
    }

    pub fn main() -> Result<()> {
        let rounds: usize = env_or("SPECULA_FFI_ROUNDS", 15)?;
        let size: u32 = env_or("SPECULA_FFI_SIZE", bench::SIZE)?;
        let threads: Vec<usize> = match std::env::var("SPECULA_FFI_THREADS") {
            Ok(v) => v
                .split(',')
                .map(|t| t.trim().parse())
                .collect::<Result<_, _>>()
                .context("SPECULA_FFI_THREADS")?,
            Err(_) => bench::default_threads(),
        };
        let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/assets");
        let mut paths: Vec<PathBuf> = std::env::args()
            .skip(1)
            .filter(|a| !a.starts_with('-'))
            .map(PathBuf::from)
            .collect();
        if paths.is_empty() {
            paths = ["bunny00", "refined_elephant"]
                .iter()
                .map(|m| assets.join(format!("{m}.off")))
                .collect();
        }
        let exe = compile_c()?;
        let tmp = tempfile::tempdir()?;
        let load_before = bench::load_average();
        let mut lines = Vec::new();
        for path in &paths {
            if !path.exists() {
                bail!(
                    "{}: no such mesh (scripts/setup.sh --no-apt fetches the test meshes)",
                    path.display()
                );
            }
            let mesh = Mesh::load(path, 0)?;
            let accel = EmbreeAccel::build_with(&[mesh.shape()], AS_THE_C_REFERENCE)?;
            let bounds = mesh.bounds();
            let camera = bench::camera_rays(&bounds, size, size);
            for kind in RayKind::ALL {
                let rays = match kind {
                    RayKind::Camera => camera.clone(),
                    RayKind::Incoherent => {
                        bench::incoherent_rays(&bounds, camera.len(), bench::INCOHERENT_SEED)
                    }
                    RayKind::Shadow => {
                        let mut hits = vec![None; camera.len()];
                        bench::embree_closest(&accel, &camera, &mut hits);
                        bench::shadow_rays(&bounds, &camera, &hits, bench::SHADOW_SEED)
                    }
                };
                let file = tmp.path().join("rays.bin");
                bench::write_rtc_input(&file, &mesh, &rays)?;
                for &t in &threads {
                    eprintln!(
                        "ffi: {} {} ({} rays), {t} thread(s), {rounds} rounds",
                        mesh.name,
                        kind.name(),
                        rays.len()
                    );
                    let line = compare(&exe, &file, &accel, &mesh, kind, &rays, t, rounds)?;
                    lines.push(line);
                }
            }
        }

        let mut s = String::new();
        writeln!(s, "Machine: {}", bench::machine())?;
        writeln!(
            s,
            "Load average (1/5/15 min): {load_before} before, {} after",
            bench::load_average()
        )?;
        writeln!(s, "Embree: {}", specula::accel::embree::version())?;
        writeln!(
            s,
            "{rounds} rounds of one C pass then one specula pass (Embree single rays, not robust, build quality Medium on both sides).\n"
        )?;
        writeln!(
            s,
            "| mesh | rays | threads | C Mrays/s | specula Mrays/s | specula / C | median of round ratios | specula / C (CPU time) | hits C / specula |"
        )?;
        writeln!(s, "|---|---|---:|---:|---:|---:|---:|---:|---|")?;
        let mut mismatch = false;
        for l in &lines {
            mismatch |= l.c_hits != l.rust_hits;
            writeln!(
                s,
                "| {} | {} {} | {} | {:.2} | {:.2} | {:.3} | {:.3} | {:.3} | {} / {} |",
                l.mesh,
                l.kind.name(),
                l.rays,
                l.threads,
                l.mrays(&l.c),
                l.mrays(&l.rust),
                l.ratio(),
                l.round_ratio(),
                l.ratio_cpu(),
                l.c_hits,
                l.rust_hits
            )?;
        }
        for (what, f) in [
            ("wall clock", Line::ratio as fn(&Line) -> f64),
            ("CPU time", Line::ratio_cpu),
        ] {
            let all: Vec<f64> = lines.iter().map(f).collect();
            let lo = all.iter().copied().fold(f64::INFINITY, f64::min);
            writeln!(
                s,
                "specula / C over all lines ({what}): median {:.3}, lowest {lo:.3}",
                median(&all)
            )?;
        }
        print!("{s}");
        if let Ok(path) = std::env::var("SPECULA_FFI_TABLE") {
            std::fs::write(&path, &s).with_context(|| path.clone())?;
        }
        if mismatch {
            bail!("the C program and specula disagree on the hit counts");
        }
        Ok(())
    }
}
