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
//! Embree when this build has it.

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
    /// Arguments after `render` (the manifest's `defaults` when absent); `--accel` is added.
    args: Option<Vec<String>>,
    /// Substrings the one error line must contain.
    expect: Vec<String>,
    #[serde(default = "exit_one")]
    exit: i32,
    /// Also run on the Embree backend.
    #[serde(default)]
    embree: bool,
}

fn exit_one() -> i32 {
    1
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
    let before = snapshot(&dir);

    let mut args = vec!["render".to_string()];
    args.extend(case.args.clone().unwrap_or_else(|| defaults.to_vec()));
    args.extend(["--accel".to_string(), backend.to_string()]);
    let o: Output = Command::new(env!("CARGO_BIN_EXE_specula"))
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
