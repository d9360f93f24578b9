//! The bad-input suite: every case of `tests/bad_inputs/cases.toml` runs `specula` on a
//! malformed or hostile input in a temporary copy of its folder and must fail cleanly:
//!
//! * the expected exit code (1 for a bad input, 2 for a command line clap rejects);
//! * exactly one line on stderr, `specula: error: …`, containing every expected substring — the
//!   file name, and the line where the loader knows it (for exit code 2, clap's message);
//! * no panic message;
//! * no file created (no image, no `*.tmp` leftover) and every input file byte-for-byte unchanged.
//!
//! Cases run on the pure-Rust BVH (`--accel bvh`); those marked `embree = true` run again on
//! Embree when this build has it. A case's `generate` names an input written into its folder
//! before the run ([`generate`]: large or binary files), and `ulimit_v_kib` a limit on the
//! program's address space (`ulimit -v`, set by `sh`).

mod common;

use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    /// Arguments after `render` for cases that give none.
    defaults: Vec<String>,
    #[serde(rename = "case")]
    cases: Vec<Case>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    /// The folder under `tests/bad_inputs/`.
    name: String,
    /// The command: `render` (the default; `--accel` is added to its arguments) or `merge`.
    #[serde(default = "render")]
    command: String,
    /// Arguments after the command (the manifest's `defaults` when absent).
    args: Option<Vec<String>>,
    /// Substrings the one error line must contain.
    expect: Vec<String>,
    #[serde(default = "exit_one")]
    exit: i32,
    /// Also run on the Embree backend.
    #[serde(default)]
    embree: bool,
    /// An input that [`generate`] writes into the case's folder.
    generate: Option<String>,
    /// Run under this limit on the address space, in KiB.
    ulimit_v_kib: Option<u64>,
}

fn exit_one() -> i32 {
    1
}

fn render() -> String {
    "render".into()
}

fn suite_dir() -> PathBuf {
    common::root().join("tests/bad_inputs")
}

fn manifest() -> Manifest {
    let path = suite_dir().join("cases.toml");
    let text = std::fs::read_to_string(&path).expect("read cases.toml");
    toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Every file under `dir` (relative path → content).
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(base: &Path, dir: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                walk(base, &path, out);
            } else {
                let rel = path.strip_prefix(base).unwrap().to_path_buf();
                out.insert(rel, std::fs::read(&path).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.path().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), target).unwrap();
        }
    }
}

/// Runs one case on one backend; returns a description of every way it failed.
fn run_case(case: &Case, defaults: &[String], backend: &str) -> Vec<String> {
    let source = suite_dir().join(&case.name);
    if !source.is_dir() {
        return vec![format!("no folder {}", source.display())];
    }
    let dir = common::temp_dir(&format!("bad-{}-{backend}", case.name));
    copy_dir(&source, &dir);
    // Placeholder files keep otherwise empty folders in git; they are not inputs.
    let _ = std::fs::remove_file(dir.join(".keep"));
    if let Some(what) = &case.generate {
        generate(what, &dir);
    }
    let before = snapshot(&dir);

    let mut args = vec![case.command.clone()];
    args.extend(case.args.clone().unwrap_or_else(|| defaults.to_vec()));
    if case.command == "render" {
        args.extend(["--accel".to_string(), backend.to_string()]);
    }
    let mut command = match case.ulimit_v_kib {
        None => Command::new(env!("CARGO_BIN_EXE_specula")),
        Some(kib) => {
            let mut sh = Command::new("sh");
            sh.args(["-c", &format!("ulimit -v {kib} && exec \"$0\" \"$@\"")])
                .arg(env!("CARGO_BIN_EXE_specula"));
            sh
        }
    };
    let o: Output = command
        .args(&args)
        .current_dir(&dir)
        .output()
        .expect("run specula");
    let err = String::from_utf8_lossy(&o.stderr).into_owned();

    let mut problems = Vec::new();
    if o.status.code() != Some(case.exit) {
        problems.push(format!(
            "exit status {:?}, expected {}",
            o.status.code(),
            case.exit
        ));
    }
    // Both kinds (a bad input, and a command line clap rejects): one `specula: error: ` line.
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    if lines.len() != 1 {
        problems.push(format!("{} stderr lines, expected 1", lines.len()));
    }
    let error_line = match lines.first() {
        Some(l) if l.starts_with("specula: error: ") => l,
        Some(l) => {
            problems.push(format!(
                "the line does not start with `specula: error: `: {l}"
            ));
            l
        }
        None => "",
    };
    for want in &case.expect {
        if !error_line.contains(want.as_str()) {
            problems.push(format!("`{want}` missing from the error line"));
        }
    }
    if err.contains("panicked") || err.contains("RUST_BACKTRACE") {
        problems.push("a panic".into());
    }
    let after = snapshot(&dir);
    for (file, content) in &after {
        match before.get(file) {
            None => problems.push(format!("created {}", file.display())),
            Some(old) if old != content => problems.push(format!("modified {}", file.display())),
            Some(_) => {}
        }
    }
    for file in before.keys().filter(|f| !after.contains_key(*f)) {
        problems.push(format!("deleted {}", file.display()));
    }
    if problems.is_empty() {
        let _ = std::fs::remove_dir_all(&dir);
    } else {
        problems.push(format!("args: {args:?}"));
        problems.push(format!("stderr: {err}"));
    }
    problems
}

fn run_all(backend: &str, only_embree_cases: bool) {
    let m = manifest();
    let mut failures = Vec::new();
    let mut ran = 0;
    for case in m.cases.iter().filter(|c| !only_embree_cases || c.embree) {
        ran += 1;
        let problems = run_case(case, &m.defaults, backend);
        if !problems.is_empty() {
            failures.push(format!(
                "{} [{backend}]:\n  {}",
                case.name,
                problems.join("\n  ")
            ));
        }
    }
    assert!(ran > 0, "no case ran");
    assert!(
        failures.is_empty(),
        "{} of {ran} bad-input cases failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn every_case_fails_cleanly_on_the_bvh_backend() {
    run_all("bvh", false);
}

#[cfg(feature = "embree")]
#[test]
fn embree_cases_fail_cleanly_on_the_embree_backend() {
    run_all("embree", true);
}

/// Renders parts 0 and 1 of 2 of a tiny render of the built-in scene into `dir` as
/// `part-0.exr` and `part-1.exr` (render states are binary and tied to the version).
fn render_two_parts(dir: &Path) {
    for k in 0..2 {
        let o = Command::new(env!("CARGO_BIN_EXE_specula"))
            .args([
                "render", "-q", "--size", "8x8", "--spp", "2", "--accel", "bvh",
            ])
            .args(["--part", &format!("{k}/2"), "-o", &format!("part-{k}.exr")])
            .current_dir(dir)
            .output()
            .expect("run specula");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
}

/// Writes the input `what` of a case into `dir`: files too large to commit, or binary.
fn generate(what: &str, dir: &Path) {
    match what {
        // Part 1's state cut in the middle of its pixels.
        "states_truncated" => {
            render_two_parts(dir);
            let path = dir.join("part-1.exr");
            let bytes = std::fs::read(&path).unwrap();
            std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
            return;
        }
        // Part 1's state as if written by another version (the same length of header).
        "states_other_version" => {
            render_two_parts(dir);
            let path = dir.join("part-1.exr");
            let mut bytes = std::fs::read(&path).unwrap();
            let from = format!("version={}", env!("CARGO_PKG_VERSION"));
            let to = format!("version={}", "9".repeat(env!("CARGO_PKG_VERSION").len()));
            let at = bytes
                .windows(from.len())
                .position(|w| w == from.as_bytes())
                .expect("the version field");
            bytes[at..at + to.len()].copy_from_slice(to.as_bytes());
            std::fs::write(&path, bytes).unwrap();
            return;
        }
        _ => {}
    }
    let (name, bytes) = match what {
        // A header claiming 16384² texels of ZIP (16 rows a block) with its offset table and
        // no data: 8 KiB.
        "exr_header_16k_zip" => ("sky.exr", exr(16384, 16384, 3, None)),
        // The same uncompressed (a row a block): 128 KiB of offsets.
        "exr_header_16k_raw" => ("sky.exr", exr(16384, 16384, 0, None)),
        "exr_texels_3e38" => ("sky.exr", exr(4, 2, 0, Some([3e38; 3]))),
        "exr_ones" => ("sky.exr", exr(4, 2, 0, Some([1.0; 3]))),
        "exr_image" => ("image.exr", exr(4, 2, 0, Some([1.0; 3]))),
        // Entities within roxmltree's limits (10 deep, 255 references from one): `b`, 255
        // references to 255 characters, referred to 65000 times: 196 KB that expand to 4 GB.
        "mpml_entity_bomb" => {
            let text = format!(
                "<?xml version=\"1.0\"?>\n<!DOCTYPE MPML [\n<!ENTITY a \"{}\">\n<!ENTITY b \"{}\">\n]>\n<MPML><Material name=\"{}\"/></MPML>\n",
                "a".repeat(255),
                "&a;".repeat(255),
                "&b;".repeat(65000)
            );
            ("media.mpml", text.into_bytes())
        }
        other => panic!("no generator {other:?}"),
    };
    std::fs::write(dir.join(name), bytes).unwrap();
}

/// A scanline OpenEXR file of `w × h` texels with channels B, G, R (32-bit float),
/// `compression` 0 (none, a row a block) or 3 (ZIP, 16 rows a block): with every texel
/// `rgb` (uncompressed), or with only the header and a table of zero offsets.
fn exr(w: i32, h: i32, compression: u8, rgb: Option<[f32; 3]>) -> Vec<u8> {
    fn attr(out: &mut Vec<u8>, name: &str, kind: &str, data: &[u8]) {
        for s in [name, kind] {
            out.extend(s.as_bytes());
            out.push(0);
        }
        out.extend((data.len() as i32).to_le_bytes());
        out.extend(data);
    }
    let ints = |v: &[i32]| v.iter().flat_map(|i| i.to_le_bytes()).collect::<Vec<u8>>();
    let mut channels = Vec::new();
    for c in ["B", "G", "R"] {
        channels.extend(c.as_bytes());
        channels.push(0);
        channels.extend(ints(&[2])); // FLOAT
        channels.extend([0, 0, 0, 0]); // pLinear, reserved
        channels.extend(ints(&[1, 1])); // sampling
    }
    channels.push(0);
    let mut out = vec![0x76, 0x2f, 0x31, 0x01, 2, 0, 0, 0];
    attr(&mut out, "channels", "chlist", &channels);
    attr(&mut out, "compression", "compression", &[compression]);
    attr(
        &mut out,
        "dataWindow",
        "box2i",
        &ints(&[0, 0, w - 1, h - 1]),
    );
    attr(
        &mut out,
        "displayWindow",
        "box2i",
        &ints(&[0, 0, w - 1, h - 1]),
    );
    attr(&mut out, "lineOrder", "lineOrder", &[0]);
    attr(&mut out, "pixelAspectRatio", "float", &1f32.to_le_bytes());
    attr(&mut out, "screenWindowCenter", "v2f", &[0; 8]);
    attr(&mut out, "screenWindowWidth", "float", &1f32.to_le_bytes());
    out.push(0);
    let rows = if compression == 3 { 16 } else { 1 };
    let blocks = (h + rows - 1) / rows;
    let Some(rgb) = rgb else {
        out.extend(std::iter::repeat_n(0u8, 8 * blocks as usize));
        return out;
    };
    assert_eq!(compression, 0, "texels are written uncompressed");
    let row: Vec<u8> = [rgb[2], rgb[1], rgb[0]]
        .iter()
        .flat_map(|c| std::iter::repeat_n(c.to_le_bytes(), w as usize).flatten())
        .collect();
    let block = |y: i32| [ints(&[y, row.len() as i32]), row.clone()].concat();
    let start = out.len() + 8 * blocks as usize;
    for y in 0..h {
        let offset = (start + y as usize * block(y).len()) as u64;
        out.extend(offset.to_le_bytes());
    }
    for y in 0..h {
        out.extend(block(y));
    }
    out
}

/// The manifest and the folders agree: every folder has a case, every case a folder, names are
/// unique, there are at least 30 cases, and every expectation names something.
#[test]
fn manifest_covers_every_folder() {
    let m = manifest();
    assert!(m.cases.len() >= 30, "only {} cases", m.cases.len());
    let mut names: Vec<&str> = m.cases.iter().map(|c| c.name.as_str()).collect();
    names.sort_unstable();
    let n = names.len();
    names.dedup();
    assert_eq!(names.len(), n, "duplicate case names");
    let mut folders: Vec<String> = std::fs::read_dir(suite_dir())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    folders.sort_unstable();
    assert_eq!(folders, names, "folders and cases differ");
    for c in &m.cases {
        assert!(
            c.expect.iter().any(|e| e.len() >= 4),
            "{}: no meaningful expected text",
            c.name
        );
        assert!(matches!(c.exit, 1 | 2), "{}: exit must be 1 or 2", c.name);
    }
}

/// Resident-set high-water mark of a running process, in KiB (Linux).
#[cfg(target_os = "linux")]
fn peak_rss_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
}

/// Runs a 4x4 render at `spp` samples per pixel for three seconds, then kills it; returns its
/// peak resident memory in KiB, or the stderr if it ended by itself.
#[cfg(target_os = "linux")]
fn peak_rss_of_long_render(spp: &str) -> Result<u64, String> {
    let dir = common::temp_dir(&format!("huge-spp-{spp}"));
    let mut child = Command::new(env!("CARGO_BIN_EXE_specula"))
        .args([
            "render",
            "-q",
            "--accel",
            "bvh",
            "--threads",
            "1",
            "--size",
            "4x4",
            "--spp",
            spp,
            "-o",
            "never.png",
        ])
        .current_dir(&dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    let mut peak = 0;
    for _ in 0..30 {
        std::thread::sleep(std::time::Duration::from_millis(100));
        if child.try_wait().unwrap().is_some() {
            break;
        }
        peak = peak.max(peak_rss_kib(pid).unwrap_or(0));
    }
    let still_running = child.try_wait().unwrap().is_none();
    let _ = child.kill();
    let o = child.wait_with_output().unwrap();
    assert!(!dir.join("never.png").exists());
    if !still_running {
        return Err(String::from_utf8_lossy(&o.stderr).into_owned());
    }
    assert!(peak > 0, "no memory reading");
    Ok(peak)
}

/// A huge sample count is a legitimate (if slow) request, not an error; what matters is that
/// nothing is allocated in proportion to it: the peak memory of a 4x4 render at 4·10⁹ spp
/// stays that of a small render (one byte per sample would be 4 GB per pixel).
#[cfg(target_os = "linux")]
#[test]
fn huge_spp_does_not_allocate_per_sample() {
    match peak_rss_of_long_render("4000000000") {
        Ok(peak) => assert!(peak < 256 * 1024, "peak RSS {peak} KiB"),
        Err(stderr) => panic!("the render ended early: {stderr}"),
    }
}

/// The largest `--spp` (u32::MAX): the film strata (`strata²` = 65536² = 2³², compared in u64)
/// and the per-pixel permutation of the wavelength strata (`rng::Permutation`) must not
/// overflow — a panic in this debug build.
#[cfg(target_os = "linux")]
#[test]
fn largest_spp_renders() {
    match peak_rss_of_long_render("4294967295") {
        Ok(peak) => assert!(peak < 256 * 1024, "peak RSS {peak} KiB"),
        Err(stderr) => panic!("the render ended early: {stderr}"),
    }
}

/// Finite samples whose squares overflow (a diffuse albedo of 10²⁸ under a sky of 10¹⁰: samples
/// of 10³⁸, four to a pixel): the image holds their mean (the film sums in f64), the variance
/// image's values that f32 cannot hold are written as 0, and the summary line, a warning and
/// the `--stats` JSON say how many — no `inf` reaches a file.
#[test]
fn overflowing_pixels_are_written_as_zero_and_counted() {
    let dir = common::temp_dir("overflow");
    std::fs::write(
        dir.join("scene.toml"),
        "[camera]\norigin = [0, 0, 2]\ntarget = [0, 0, 0]\nfov = 90\n\
         [render]\nmax_depth = 1\nmode = \"rgb\"\n\
         [background]\ncolor = [1e10, 1e10, 1e10]\n\
         [[material]]\nname = \"hot\"\nkd = [1e28, 1e28, 1e28]\n\
         [[sphere]]\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"hot\"\n",
    )
    .unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_specula"))
        .args([
            "render",
            "scene.toml",
            "--spp",
            "4",
            "--size",
            "8x8",
            "--accel",
            "bvh",
        ])
        .args([
            "-o",
            "out.exr",
            "--variance",
            "var.exr",
            "--stats",
            "stats.json",
        ])
        .current_dir(&dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("stats.json")).unwrap()).unwrap();
    let count = stats["non_finite_values"].as_u64().unwrap();
    // Channels of the pixels that see the sphere, in the image and the variance image.
    assert!(count > 0, "{count} non-finite values");
    assert!(
        err.contains(&format!(
            "out.exr: {count} pixel values were not finite (a sum overflowed) and were written as 0"
        )),
        "{err}"
    );
    assert!(
        err.contains(&format!("{count} non-finite pixel values written as 0")),
        "{err}"
    );
    for image in ["out.exr", "var.exr"] {
        let (_, _, px) = specula::film::read_exr(&dir.join(image)).unwrap();
        assert!(
            px.iter().all(|p| p.is_finite()),
            "{image} holds a non-finite value"
        );
    }
    let (_, _, px) = specula::film::read_exr(&dir.join("out.exr")).unwrap();
    // The sky is seen around the sphere, and the sphere.
    assert!(px.iter().any(|p| p.x == 1e10) && px.iter().any(|p| p.x > 1e37));
}
