//! The command line end to end: renders of the default scene, and bad inputs that must give one
//! error line naming the file, a non-zero exit and no output file.

mod common;

use std::path::Path;
use std::process::{Command, Output};

fn specula(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_specula"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("run specula")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn default_scene_renders(backend: specula::accel::Backend) {
    let dir = common::temp_dir(&format!("default-{}", backend.name()));
    for (name, size) in [("a.png", "40x30"), ("a.exr", "24x20")] {
        let o = specula(
            &[
                "render",
                "-q",
                "--spp",
                "2",
                "--size",
                size,
                "--accel",
                backend.name(),
                "-o",
                name,
            ],
            &dir,
        );
        assert!(o.status.success(), "{}", stderr(&o));
        let path = dir.join(name);
        let (w, h): (u32, u32) = {
            let (w, h) = size.split_once('x').unwrap();
            (w.parse().unwrap(), h.parse().unwrap())
        };
        if name.ends_with(".png") {
            let img = image::open(&path).unwrap();
            assert_eq!((img.width(), img.height()), (w, h));
        } else {
            let (ew, eh, px) = specula::film::read_exr(&path).unwrap();
            assert_eq!((ew, eh), (w, h));
            assert!(px.iter().all(|p| p.is_finite() && p.min_element() >= 0.0));
            // The sky is visible: the image is not black.
            assert!(px.iter().any(|p| p.max_element() > 0.1));
        }
    }
}

on_each_backend!(default_scene_renders);

/// `--stats` accounts for the render's time: the set-up is part of it, and on one thread the
/// tiles take (almost) all the rest; on two, the busy fraction is their summed tile time over
/// twice the render time.
#[test]
fn stats_account_for_the_render_time() {
    let dir = common::temp_dir("stats-time");
    for threads in ["1", "2"] {
        let o = specula(
            &[
                "render",
                "-q",
                "--accel",
                "bvh",
                "--size",
                "64x48",
                "--spp",
                "16",
                "--threads",
                threads,
                "-o",
                "a.png",
                "--stats",
                "s.json",
            ],
            &dir,
        );
        assert!(o.status.success(), "{}", stderr(&o));
        let text = std::fs::read_to_string(dir.join("s.json")).unwrap();
        let s: serde_json::Value = serde_json::from_str(&text).unwrap();
        let get = |k: &str| s[k].as_f64().unwrap_or_else(|| panic!("{k} in {text}"));
        let (render, setup, tiles, busy) = (
            get("render_seconds"),
            get("setup_seconds"),
            get("tile_thread_seconds"),
            get("busy_fraction"),
        );
        let n: f64 = threads.parse().unwrap();
        assert!(setup > 0.0 && setup < render, "{text}");
        assert!(tiles > 0.0 && tiles <= n * (render - setup), "{text}");
        assert!((busy - tiles / (n * render)).abs() < 1e-12, "{text}");
        if n == 1.0 {
            assert!(tiles > 0.5 * (render - setup), "{text}");
        }
    }
}

#[test]
fn variance_image_is_written() {
    let dir = common::temp_dir("variance-image");
    let o = specula(
        &[
            "render",
            "-q",
            "--rgb",
            "--accel",
            "bvh",
            "--size",
            "32x24",
            "--spp",
            "8",
            "-o",
            "a.png",
            "--variance",
            "v.exr",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let (w, h, var) = specula::film::read_exr(&dir.join("v.exr")).unwrap();
    assert_eq!((w, h), (32, 24));
    assert!(var.iter().all(|v| v.is_finite() && v.min_element() >= 0.0));
    // In RGB mode the constant sky in the top row has no variance; the diffuse ground has some.
    assert!(
        var[..32].iter().all(|v| v.max_element() < 1e-10),
        "{:?}",
        &var[..4]
    );
    assert!(var[var.len() - 32..].iter().any(|v| v.max_element() > 1e-6));
    let o = specula(
        &[
            "render",
            "-q",
            "--accel",
            "bvh",
            "--size",
            "8x8",
            "--spp",
            "1",
            "-o",
            "b.png",
            "--variance",
            "v.png",
        ],
        &dir,
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(!dir.join("b.png").exists());
}

/// Runs `render` on a scene written to `scene.toml` (and other files), expecting failure with a
/// single stderr line that contains `expect`, and no output image.
fn expect_failure(files: &[(&str, &str)], extra: &[&str], expect: &str) {
    static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let dir = common::temp_dir(&format!(
        "bad-{}",
        N.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
    ));
    for (name, text) in files {
        std::fs::write(dir.join(name), text).unwrap();
    }
    let mut args = vec!["render", "scene.toml", "-q", "--accel", "bvh", "--spp", "1"];
    args.extend_from_slice(extra);
    if !extra.contains(&"--size") {
        args.extend(["--size", "8x8"]);
    }
    if !extra.contains(&"-o") {
        args.extend(["-o", "out.png"]);
    }
    let o = specula(&args, &dir);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "one line expected: {err}"
    );
    assert!(err.contains(expect), "expected '{expect}' in: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!dir.join("out.png").exists());
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty());
}

const TRI_OBJ: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";

/// A malformed command line: one line on stderr naming the problem, nothing on stdout, exit 2.
#[test]
fn usage_errors_are_one_line() {
    let dir = common::temp_dir("usage-errors");
    for (args, expect) in [
        (&["render", "--spp", "abc"][..], "'abc' for '--spp"),
        (&["render", "--bogus"][..], "'--bogus'"),
        (
            &["bench", "--rays", "foo"][..],
            "possible values: camera, incoherent, shadow",
        ),
        (&["frob"][..], "'frob'"),
        (&["media", "a", "b"][..], "'b'"),
    ] {
        let o = specula(args, &dir);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(expect), "{args:?}: {err}");
        assert!(o.stdout.is_empty(), "{args:?}");
    }
    // Help and version are not errors.
    let o = specula(&["--version"], &dir);
    assert_eq!(o.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("specula "));
}

#[test]
fn missing_scene_file() {
    expect_failure(&[], &[], "scene.toml: No such file");
}

#[test]
fn scene_with_unknown_key() {
    expect_failure(
        &[("scene.toml", "[render]\nspp = 2\nbogus = 1\n")],
        &[],
        "scene.toml:3: invalid scene: unknown field `bogus`",
    );
}

#[test]
fn scene_with_wrong_type() {
    expect_failure(
        &[("scene.toml", "[film]\nwidth = \"wide\"\n")],
        &[],
        "scene.toml:2: invalid scene",
    );
}

#[test]
fn scene_not_toml() {
    expect_failure(
        &[("scene.toml", "this is [ not toml\n")],
        &[],
        "scene.toml:1: invalid scene",
    );
}

#[test]
fn missing_mesh_file() {
    expect_failure(
        &[("scene.toml", "[[mesh]]\npath = \"nothere.obj\"\n")],
        &[],
        "nothere.obj: No such file",
    );
}

#[test]
fn obj_with_bad_vertex() {
    expect_failure(
        &[
            ("scene.toml", "[[mesh]]\npath = \"m.obj\"\n"),
            ("m.obj", "v 0 0 0\nv 1 zero 0\nv 0 1 0\nf 1 2 3\n"),
        ],
        &[],
        "m.obj:2: invalid OBJ",
    );
}

#[test]
fn obj_with_out_of_range_face() {
    expect_failure(
        &[
            ("scene.toml", "[[mesh]]\npath = \"m.obj\"\n"),
            ("m.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n"),
        ],
        &[],
        "m.obj:4:",
    );
}

#[test]
fn obj_with_nan_vertex() {
    expect_failure(
        &[
            ("scene.toml", "[[mesh]]\npath = \"m.obj\"\n"),
            ("m.obj", "v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n"),
        ],
        &[],
        "m.obj:3: vertex 3 is not finite",
    );
}

#[test]
fn obj_with_missing_mtl() {
    expect_failure(
        &[
            ("scene.toml", "[[mesh]]\npath = \"m.obj\"\n"),
            ("m.obj", &format!("mtllib gone.mtl\n{TRI_OBJ}")),
        ],
        &[],
        "gone.mtl: No such file",
    );
}

#[test]
fn mtl_with_garbage_values() {
    expect_failure(
        &[
            ("scene.toml", "[[mesh]]\npath = \"m.obj\"\n"),
            ("m.obj", &format!("mtllib m.mtl\nusemtl a\n{TRI_OBJ}")),
            ("m.mtl", "newmtl a\nKd 0.5 banana 0.5\n"),
        ],
        &[],
        "m.mtl:2: invalid MTL",
    );
}

#[test]
fn empty_mesh() {
    expect_failure(
        &[
            ("scene.toml", "[[mesh]]\npath = \"m.obj\"\n"),
            ("m.obj", "# nothing\n"),
        ],
        &[],
        "m.obj: the mesh has no triangles",
    );
}

#[test]
fn unknown_material() {
    expect_failure(
        &[(
            "scene.toml",
            "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"unobtainium\"\n",
        )],
        &[],
        "unknown material 'unobtainium'",
    );
}

#[test]
fn unwritable_output_folder() {
    expect_failure(
        &[("scene.toml", "")],
        &["-o", "no/such/dir/out.png"],
        "does not exist",
    );
}

#[test]
fn output_with_unknown_format() {
    expect_failure(
        &[("scene.toml", "")],
        &["-o", "scene.toml"],
        "unknown output format",
    );
}

#[test]
fn absurd_size_is_refused_with_estimate() {
    expect_failure(
        &[("scene.toml", "")],
        &["--size", "100000x100000"],
        "GiB of film memory",
    );
}

/// Sends SIGINT to a child process, as a Ctrl-C in its terminal would (no external `kill`:
/// the Debian 13 test root has none).
fn interrupt(running: &Running) {
    send(running, nix::sys::signal::Signal::SIGINT);
}

/// Sends `signal` to a running child process.
fn send(running: &Running, signal: nix::sys::signal::Signal) {
    let child = running.0.as_ref().expect("running child");
    let pid = nix::unistd::Pid::from_raw(child.id() as i32);
    nix::sys::signal::kill(pid, signal).unwrap_or_else(|e| panic!("send {signal}: {e}"));
}

/// The names of the temporary files (`*.tmp`) in `dir`.
fn temporaries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect()
}

/// Checks that `path` is a partial EXR of `w × h` finite pixels, said to be partial.
fn assert_partial_exr(path: &Path, size: (u32, u32)) {
    let (w, h, px) = specula::film::read_exr(path).expect("a valid EXR");
    assert_eq!((w, h), size);
    assert!(px.iter().all(|p| p.is_finite()));
    let meta = specula::film::read_exr_metadata(path).unwrap();
    assert!(
        meta.iter()
            .any(|(k, v)| k == "specula:complete" && v == "false"),
        "{meta:?}"
    );
    assert!(meta.iter().any(|(k, _)| k == "specula:partial"), "{meta:?}");
}

/// A child process that is killed if the test fails before it ends (no stray renders).
struct Running(Option<std::process::Child>);

impl Drop for Running {
    fn drop(&mut self) {
        if let Some(c) = self.0.as_mut() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Waits for a child at most `secs` seconds; kills it and fails the test if it takes longer.
fn wait_bounded(mut running: Running, secs: u64) -> Output {
    let start = std::time::Instant::now();
    loop {
        let child = running.0.as_mut().expect("running child");
        if child.try_wait().unwrap().is_some() {
            return running.0.take().unwrap().wait_with_output().unwrap();
        }
        if start.elapsed().as_secs() > secs {
            panic!("specula did not stop within {secs} s of the interrupt");
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
}

fn start_long_render(dir: &Path, out: &str) -> Running {
    Running(Some(
        Command::new(env!("CARGO_BIN_EXE_specula"))
            .args([
                "render", "--accel", "bvh", "--size", "320x240", "--spp", "1000000", "-o", out,
            ])
            .current_dir(dir)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap(),
    ))
}

#[test]
fn first_interrupt_writes_a_partial_image() {
    let dir = common::temp_dir("sigint-once");
    let child = start_long_render(&dir, "partial.exr");
    std::thread::sleep(std::time::Duration::from_millis(1500));
    interrupt(&child);
    let o = wait_bounded(child, 120);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("partial image"), "{err}");
    let path = dir.join("partial.exr");
    let (w, h, px) = specula::film::read_exr(&path).expect("a valid EXR");
    assert_eq!((w, h), (320, 240));
    assert!(px.iter().all(|p| p.is_finite()));
    let meta = specula::film::read_exr_metadata(&path).unwrap();
    assert!(
        meta.iter()
            .any(|(k, v)| k == "specula:complete" && v == "false"),
        "{meta:?}"
    );
    assert!(meta.iter().any(|(k, _)| k == "specula:partial"), "{meta:?}");
    assert!(std::fs::read_dir(&dir).unwrap().all(|e| !e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .ends_with(".tmp")));
}

#[test]
fn second_interrupt_aborts_without_output() {
    use nix::sys::signal::Signal;
    let dir = common::temp_dir("sigint-twice");
    // Every path is long here: the camera sits between two parallel perfect mirrors, so each
    // path bounces until max_depth (20000 rays per camera ray). The first signal stops the
    // render within a bounce wave; for the second to land before the partial image is written,
    // the process is stopped, sent two signals (SIGINT, then SIGTERM: two of one kind would
    // merge into one) and continued, so that it gets them back to back.
    std::fs::write(
        dir.join("slow.toml"),
        "[camera]\norigin = [0, 0, 0]\ntarget = [1, 0, 1]\nfov = 20\n\
         [render]\nmax_depth = 20000\n[[material]]\nname = \"m\"\nillum = 3\nks = [1, 1, 1]\n\
         [[quad]]\ncorner = [-1e6, -1e6, 1]\nedge1 = [2e6, 0, 0]\nedge2 = [0, 2e6, 0]\nmaterial = \"m\"\n\
         [[quad]]\ncorner = [-1e6, -1e6, -1]\nedge1 = [0, 2e6, 0]\nedge2 = [2e6, 0, 0]\nmaterial = \"m\"\n",
    )
    .unwrap();
    let child = Running(Some(
        Command::new(env!("CARGO_BIN_EXE_specula"))
            .args([
                "render",
                "slow.toml",
                "--accel",
                "bvh",
                "--size",
                "64x64",
                "--spp",
                "64",
                "-o",
                "never.png",
            ])
            .current_dir(&dir)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap(),
    ));
    std::thread::sleep(std::time::Duration::from_millis(1500));
    send(&child, Signal::SIGSTOP);
    send(&child, Signal::SIGINT);
    send(&child, Signal::SIGTERM);
    send(&child, Signal::SIGCONT);
    let o = wait_bounded(child, 120);
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("aborting without output"),
        "{}",
        stderr(&o)
    );
    assert!(!dir.join("never.png").exists());
    assert_eq!(temporaries(&dir), Vec::<String>::new());
}

/// SIGTERM — what `timeout` and batch schedulers send — is handled like a Ctrl-C: the render
/// stops, the partial image is written and said to be partial, exit status 130, no temporary
/// file left.
#[test]
fn sigterm_writes_a_partial_image() {
    let dir = common::temp_dir("sigterm");
    let child = start_long_render(&dir, "partial.exr");
    std::thread::sleep(std::time::Duration::from_millis(1500));
    send(&child, nix::sys::signal::Signal::SIGTERM);
    let o = wait_bounded(child, 120);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("partial image"), "{err}");
    assert_partial_exr(&dir.join("partial.exr"), (320, 240));
    assert_eq!(temporaries(&dir), Vec::<String>::new());
}

/// A closed box of perfect mirrors around the camera and the largest max_depth: roulette keeps
/// a mirror's path with p = max(albedo) = 1 (off, it would end every path at the split depth),
/// so no path ever ends, and no batch does. The first Ctrl-C must still stop the render within
/// seconds (the stop flag is checked per bounce wave), and the partial image holds only
/// completed samples (here none: every pixel black, none NaN).
#[test]
fn a_path_that_never_ends_stops_on_the_first_interrupt() {
    let dir = common::temp_dir("sigint-endless");
    let quads = [
        ([-1.01, -1.01, -1.0], [2.02, 0.0, 0.0], [0.0, 2.02, 0.0]),
        ([-1.01, -1.01, 1.0], [0.0, 2.02, 0.0], [2.02, 0.0, 0.0]),
        ([-1.01, -1.0, -1.01], [0.0, 0.0, 2.02], [2.02, 0.0, 0.0]),
        ([-1.01, 1.0, -1.01], [2.02, 0.0, 0.0], [0.0, 0.0, 2.02]),
        ([-1.0, -1.01, -1.01], [0.0, 2.02, 0.0], [0.0, 0.0, 2.02]),
        ([1.0, -1.01, -1.01], [0.0, 0.0, 2.02], [0.0, 2.02, 0.0]),
    ];
    let mut scene = String::from(
        "[camera]\norigin = [0, 0, 0]\ntarget = [1, 0.3, 0.2]\nfov = 60\n\
         [[material]]\nname = \"m\"\nillum = 3\nks = [1, 1, 1]\n",
    );
    for (c, e1, e2) in quads {
        scene.push_str(&format!(
            "[[quad]]\ncorner = {c:?}\nedge1 = {e1:?}\nedge2 = {e2:?}\nmaterial = \"m\"\n"
        ));
    }
    std::fs::write(dir.join("box.toml"), scene).unwrap();
    let child = Running(Some(
        Command::new(env!("CARGO_BIN_EXE_specula"))
            .args([
                "render",
                "box.toml",
                "--accel",
                "bvh",
                "--rgb",
                "--max-depth",
                "4294967295",
                "--size",
                "16x16",
                "--spp",
                "8",
                "-o",
                "box.exr",
            ])
            .current_dir(&dir)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap(),
    ));
    std::thread::sleep(std::time::Duration::from_millis(1500));
    interrupt(&child);
    let o = wait_bounded(child, 10);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("partial image"), "{err}");
    assert!(!err.contains("aborting"), "{err}");
    let path = dir.join("box.exr");
    assert_partial_exr(&path, (16, 16));
    let meta = specula::film::read_exr_metadata(&path).unwrap();
    assert!(
        meta.iter()
            .any(|(k, v)| k == "specula:partial" && v.starts_with("0 of 2048 ")),
        "{meta:?}"
    );
    assert_eq!(temporaries(&dir), Vec::<String>::new());
}

/// A second signal while the outputs are written aborts at once and removes the temporary file
/// in flight. The process is stopped (SIGSTOP) as soon as its temporary file appears, sent
/// SIGINT and SIGTERM, and continued: the first signal lets the write go on, the second aborts.
/// (Should the write win the race and rename its file into place, the image is complete; what
/// may never be left is the temporary file.)
#[test]
fn a_second_signal_during_the_write_leaves_no_temporary_file() {
    use nix::sys::signal::Signal;
    let dir = common::temp_dir("signal-write");
    let child = Running(Some(
        Command::new(env!("CARGO_BIN_EXE_specula"))
            .args([
                "render",
                "--accel",
                "bvh",
                "--size",
                "1024x1024",
                "--spp",
                "1",
                "-o",
                "big.png",
            ])
            .current_dir(&dir)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap(),
    ));
    let start = std::time::Instant::now();
    // The image's temporary file (not the probe of the output checks before the render).
    let writing = |dir: &Path| temporaries(dir).iter().any(|t| t.starts_with(".big.png."));
    let caught = loop {
        if writing(&dir) {
            send(&child, Signal::SIGSTOP);
            break writing(&dir);
        }
        let running = child.0.as_ref().unwrap().id();
        assert!(
            start.elapsed().as_secs() < 120,
            "no temporary file appeared (pid {running})"
        );
        std::thread::sleep(std::time::Duration::from_micros(200));
    };
    send(&child, Signal::SIGINT);
    send(&child, Signal::SIGTERM);
    send(&child, Signal::SIGCONT);
    let o = wait_bounded(child, 60);
    let err = stderr(&o);
    assert_eq!(temporaries(&dir), Vec::<String>::new(), "{err}");
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("aborting without output"), "{err}");
    if dir.join("big.png").exists() {
        assert!(!caught || image_is_complete(&dir.join("big.png")), "{err}");
    }
}

fn image_is_complete(path: &Path) -> bool {
    let bytes = std::fs::read(path).unwrap();
    bytes.ends_with(&[0x49, 0x45, 0x4e, 0x44, 0xae, 0x42, 0x60, 0x82])
}

/// A symlink to one of the scene's inputs, and a hard link of one, are that input: refused.
#[cfg(unix)]
#[test]
fn outputs_linked_to_an_input_are_refused() {
    let dir = common::temp_dir("linked-outputs");
    let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    std::fs::write(dir.join("m.obj"), obj).unwrap();
    let scene = "[[mesh]]\npath = \"m.obj\"\n";
    std::fs::write(dir.join("scene.toml"), scene).unwrap();
    std::os::unix::fs::symlink("scene.toml", dir.join("stats.json")).unwrap();
    std::fs::hard_link(dir.join("m.obj"), dir.join("out.png")).unwrap();
    let base = [
        "render",
        "scene.toml",
        "-q",
        "--accel",
        "bvh",
        "--size",
        "8x8",
    ];
    let o = specula(
        &[&base[..], &["--spp", "1", "--stats", "stats.json"]].concat(),
        &dir,
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_eq!(
        stderr(&o).trim(),
        "specula: error: stats.json: the output file is one of the input files (scene.toml)"
    );
    let o = specula(
        &[&base[..], &["--spp", "1", "-o", "out.png"]].concat(),
        &dir,
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_eq!(
        stderr(&o).trim(),
        "specula: error: out.png: the output file is one of the input files (m.obj)"
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("scene.toml")).unwrap(),
        scene
    );
    assert_eq!(std::fs::read_to_string(dir.join("m.obj")).unwrap(), obj);
    assert!(std::fs::symlink_metadata(dir.join("stats.json"))
        .unwrap()
        .file_type()
        .is_symlink());
    assert_eq!(temporaries(&dir), Vec::<String>::new());
}

/// A symlinked output replaces the file it points to, and stays a link.
#[cfg(unix)]
#[test]
fn a_symlinked_output_replaces_its_target() {
    let dir = common::temp_dir("symlinked-output");
    std::fs::create_dir(dir.join("renders")).unwrap();
    std::fs::write(dir.join("renders/real.png"), "old").unwrap();
    std::os::unix::fs::symlink("renders/real.png", dir.join("link.png")).unwrap();
    let o = specula(
        &[
            "render", "-q", "--accel", "bvh", "--size", "8x8", "--spp", "1", "-o", "link.png",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::symlink_metadata(dir.join("link.png"))
        .unwrap()
        .file_type()
        .is_symlink());
    let bytes = std::fs::read(dir.join("renders/real.png")).unwrap();
    assert!(bytes.starts_with(b"\x89PNG"), "not replaced by a PNG");
    assert_eq!(temporaries(&dir.join("renders")), Vec::<String>::new());
}

/// `--stats` to a FIFO is written through it, not replaced by a regular file.
#[cfg(unix)]
#[test]
fn stats_to_a_fifo_are_written_through_it() {
    use std::os::unix::fs::FileTypeExt;
    let dir = common::temp_dir("stats-fifo");
    let fifo = dir.join("stats.json");
    let made = Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("run mkfifo");
    assert!(made.success());
    let (tx, rx) = std::sync::mpsc::channel();
    {
        let fifo = fifo.clone();
        // Blocks until specula opens the FIFO; never joined (a broken writer would leave it
        // blocked), only waited for with a timeout.
        std::thread::spawn(move || tx.send(std::fs::read_to_string(fifo)));
    }
    let o = specula(
        &[
            "render",
            "-q",
            "--accel",
            "bvh",
            "--size",
            "8x8",
            "--spp",
            "1",
            "-o",
            "out.png",
            "--stats",
            "stats.json",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());
    let text = rx
        .recv_timeout(std::time::Duration::from_secs(10))
        .expect("nothing was written to the FIFO")
        .unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).expect("JSON from the FIFO");
    assert_eq!(json["width"], 8);
    assert_eq!(temporaries(&dir), Vec::<String>::new());
}

/// `--stats /dev/stdout` writes the JSON to the process's standard output.
#[cfg(unix)]
#[test]
fn stats_to_stdout() {
    let dir = common::temp_dir("stats-stdout");
    let o = specula(
        &[
            "render",
            "-q",
            "--accel",
            "bvh",
            "--size",
            "8x8",
            "--spp",
            "1",
            "-o",
            "out.png",
            "--stats",
            "/dev/stdout",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let json: serde_json::Value =
        serde_json::from_slice(&o.stdout).expect("the stats JSON on stdout");
    assert_eq!(json["height"], 8);
    assert!(dir.join("out.png").exists());
}

/// A socket is neither replaced nor written to.
#[cfg(unix)]
#[test]
fn stats_to_a_socket_are_refused() {
    let dir = common::temp_dir("stats-socket");
    let _listener = std::os::unix::net::UnixListener::bind(dir.join("s.json")).unwrap();
    let o = specula(
        &[
            "render", "-q", "--accel", "bvh", "--size", "8x8", "--spp", "1", "-o", "out.png",
            "--stats", "s.json",
        ],
        &dir,
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_eq!(
        stderr(&o).trim(),
        "specula: error: s.json: is a socket, not a file"
    );
    assert!(!dir.join("out.png").exists());
}

/// `specula bench --table` may not replace a mesh it measures, nor the mesh's MTL file.
#[test]
fn bench_table_may_not_replace_its_mesh() {
    let dir = common::temp_dir("bench-table");
    let obj = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    std::fs::write(dir.join("m.obj"), obj).unwrap();
    std::fs::write(dir.join("m.mtl"), "newmtl a\nKd 1 1 1\n").unwrap();
    for table in ["m.obj", "m.mtl"] {
        let o = specula(
            &[
                "bench",
                "--mesh",
                "m.obj",
                "--reps",
                "1",
                "--size",
                "4",
                "--threads",
                "1",
                "--rays",
                "camera",
                "--chart",
                "c.png",
                "--table",
                table,
            ],
            &dir,
        );
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        assert_eq!(
            stderr(&o).trim(),
            format!("specula: error: {table}: the output file is one of the input files")
        );
        assert!(!dir.join("c.png").exists());
    }
    assert_eq!(std::fs::read_to_string(dir.join("m.obj")).unwrap(), obj);
}

/// Runs `render scene.toml` in `dir` (bvh, 8×8, 1 spp, not quiet) and returns its stderr lines
/// other than the summary, after checking that it succeeded and wrote the image.
fn warnings_of_render(dir: &Path) -> Vec<String> {
    let o = specula(
        &[
            "render",
            "scene.toml",
            "--accel",
            "bvh",
            "--spp",
            "1",
            "--size",
            "8x8",
            "-o",
            "out.png",
        ],
        dir,
    );
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(dir.join("out.png").exists(), "{err}");
    err.lines()
        .filter(|l| !l.starts_with("specula: out.png "))
        .map(str::to_string)
        .collect()
}

/// Inputs that are suspicious but renderable give one `specula: warning:` line each, naming the
/// file (and line), and the render goes on; `-q` silences them.
#[test]
fn suspicious_inputs_are_warned_about_by_file() {
    let dir = common::temp_dir("warnings");
    std::fs::write(dir.join("m.obj"), format!("{TRI_OBJ}l 1 2 3\np 1\np 2\n")).unwrap();
    exr::prelude::write_rgb_file(dir.join("sky.exr"), 8, 4, |x, y| {
        if (x, y) == (1, 1) {
            (-1.0f32, 0.5f32, 0.5f32)
        } else {
            (0.5, 0.5, 0.5)
        }
    })
    .unwrap();
    std::fs::write(
        dir.join("media.mpml"),
        "<MPML>\n<Material name=\"glass\"><RefractiveIndex color=\"mono\">1.5 0</RefractiveIndex></Material>\n<Interface name=\"glass_to_wine\" inside=\"wine\" outside=\"glass\"/>\n</MPML>\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("scene.toml"),
        "[background]\nenvironment = \"sky.exr\"\n[media]\nfile = \"media.mpml\"\n[[mesh]]\npath = \"m.obj\"\nmaterial = \"glass_to_wine\"\n",
    )
    .unwrap();
    let lines = warnings_of_render(&dir);
    let want = [
        "specula: warning: m.obj:5: 1 line (`l`) element and 2 point (`p`) elements ignored: they have no surface (only faces are rendered)",
        "specula: warning: media.mpml:3: interface 'glass_to_wine': inside medium \"wine\" is not defined; using air",
        "specula: warning: sky.exr: 1 of 32 texels have negative components (down to -1), clamped to 0: that changes the map's total by 2.1 %",
    ];
    for w in want {
        assert_eq!(
            lines.iter().filter(|l| *l == w).count(),
            1,
            "expected once: {w}\nin: {lines:#?}"
        );
    }
    assert_eq!(lines.len(), want.len(), "{lines:#?}");
    let o = specula(
        &[
            "render",
            "scene.toml",
            "-q",
            "--accel",
            "bvh",
            "--spp",
            "1",
            "--size",
            "8x8",
            "-o",
            "q.png",
        ],
        &dir,
    );
    assert!(o.status.success() && o.stderr.is_empty(), "{}", stderr(&o));
}

/// Every kind of input file that is a FIFO (named pipe) is refused at once, naming it: opening
/// one for reading would block until a writer appears, for ever if none does.
#[cfg(unix)]
#[test]
fn fifo_inputs_are_refused_without_blocking() {
    let mkfifo = |path: &Path| {
        let made = Command::new("mkfifo").arg(path).status().unwrap();
        assert!(made.success(), "mkfifo {}", path.display());
    };
    for (kind, scene, fifo, extra, expect) in [
        (
            "environment",
            "[background]\nenvironment = \"sky.exr\"\n",
            "sky.exr",
            None,
            "sky.exr: not a regular file, not an environment map",
        ),
        (
            "scene",
            "",
            "scene.toml",
            None,
            "scene.toml: not a regular file, not a scene file",
        ),
        (
            "mesh",
            "[[mesh]]\npath = \"m.obj\"\n",
            "m.obj",
            None,
            "m.obj: not a regular file, not a mesh file",
        ),
        (
            "off",
            "[[mesh]]\npath = \"m.off\"\n",
            "m.off",
            None,
            "m.off: not a regular file, not a mesh file",
        ),
        (
            "mtl",
            "[[mesh]]\npath = \"m.obj\"\n",
            "m.mtl",
            Some(("m.obj", format!("mtllib m.mtl\n{TRI_OBJ}"))),
            "m.mtl: not a regular file, not an MTL file",
        ),
        (
            "mpml",
            "[media]\nfile = \"media.mpml\"\n",
            "media.mpml",
            None,
            "media.mpml: not a regular file, not an MPML file",
        ),
    ] {
        let dir = common::temp_dir(&format!("fifo-{kind}"));
        if !scene.is_empty() {
            std::fs::write(dir.join("scene.toml"), scene).unwrap();
        }
        if let Some((name, text)) = extra {
            std::fs::write(dir.join(name), text).unwrap();
        }
        mkfifo(&dir.join(fifo));
        let child = Running(Some(
            Command::new(env!("CARGO_BIN_EXE_specula"))
                .args([
                    "render",
                    "scene.toml",
                    "-q",
                    "--accel",
                    "bvh",
                    "--size",
                    "8x8",
                    "--spp",
                    "1",
                    "-o",
                    "out.png",
                ])
                .current_dir(&dir)
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap(),
        ));
        let o = wait_bounded(child, 20);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{kind}: {err}");
        assert_eq!(err.lines().count(), 1, "{kind}: {err}");
        assert!(err.contains(expect), "{kind}: expected '{expect}' in {err}");
        assert!(!dir.join("out.png").exists(), "{kind}");
    }
}
