use super::*;

/// A fresh folder of its own for one test.
fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("specula-output-{name}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    fs::canonicalize(d).unwrap()
}

fn leftovers(d: &Path) -> Vec<String> {
    fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect()
}

#[test]
fn a_new_file_is_its_folder_canonical_and_its_name() {
    let d = dir("new");
    fs::create_dir(d.join("sub")).unwrap();
    let t = target(&d.join("sub/../sub/a.json")).unwrap();
    assert_eq!(t, Target::Replace(d.join("sub/a.json")));
    let e = target(&d.join("missing/a.json")).unwrap_err().to_string();
    assert!(e.contains("does not exist"), "{e}");
    let e = target(&d).unwrap_err().to_string();
    assert!(e.contains("is a folder, not a file"), "{e}");
}

#[cfg(unix)]
#[test]
fn a_symlink_is_followed_and_stays_a_link() {
    let d = dir("link");
    fs::write(d.join("real.json"), "old").unwrap();
    std::os::unix::fs::symlink("real.json", d.join("link.json")).unwrap();
    assert_eq!(
        target(&d.join("link.json")).unwrap(),
        Target::Replace(d.join("real.json"))
    );
    write_bytes(&d.join("link.json"), b"new").unwrap();
    assert!(fs::symlink_metadata(d.join("link.json"))
        .unwrap()
        .file_type()
        .is_symlink());
    assert_eq!(fs::read(d.join("real.json")).unwrap(), b"new");
    // A link to nothing yet: the file is made where it points.
    std::os::unix::fs::symlink("later.json", d.join("dangling.json")).unwrap();
    write_bytes(&d.join("dangling.json"), b"x").unwrap();
    assert_eq!(fs::read(d.join("later.json")).unwrap(), b"x");
    assert!(fs::symlink_metadata(d.join("dangling.json"))
        .unwrap()
        .file_type()
        .is_symlink());
    // A loop of links is refused, not followed for ever.
    std::os::unix::fs::symlink("b", d.join("a")).unwrap();
    std::os::unix::fs::symlink("a", d.join("b")).unwrap();
    let e = target(&d.join("a")).unwrap_err().to_string();
    assert!(e.contains("too many levels of symbolic links"), "{e}");
    assert!(leftovers(&d).is_empty());
}

#[cfg(unix)]
#[test]
fn a_device_is_written_through_not_replaced() {
    use std::os::unix::fs::FileTypeExt;
    let null = Path::new("/dev/null");
    assert_eq!(target(null).unwrap(), Target::Through(null.to_path_buf()));
    write_bytes(null, b"{}").unwrap();
    assert!(fs::metadata(null).unwrap().file_type().is_char_device());
    for open in ["/dev/stdout", "/dev/stderr", "/dev/fd/1", "/proc/self/fd/2"] {
        assert_eq!(
            target(Path::new(open)).unwrap(),
            Target::Through(open.into())
        );
    }
    // Not a file the process holds: resolved as usual.
    assert!(!holds_open_file(Path::new("/dev/fd/x")));
    assert!(!holds_open_file(Path::new("dev/stdout")));
}

#[test]
fn an_output_may_not_be_an_input_or_another_output() {
    let d = dir("same");
    let input = d.join("scene.toml");
    fs::write(&input, "x").unwrap();
    let inputs = vec![input.clone()];
    let e = check_outputs(&[&input], &inputs).unwrap_err().to_string();
    assert!(e.contains("one of the input files"), "{e}");
    // The same file by another spelling.
    let other = d.join(".").join("scene.toml");
    let e = check_outputs(&[&other], &inputs).unwrap_err().to_string();
    assert!(e.contains("one of the input files"), "{e}");
    // A hard link: another path, the same inode.
    fs::hard_link(&input, d.join("hard.json")).unwrap();
    let e = check_outputs(&[&d.join("hard.json")], &inputs)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("hard.json: the output file is one of the input files"),
        "{e}"
    );
    // Two outputs that do not exist yet, the same file.
    let (a, b) = (d.join("v.exr"), d.join("./v.exr"));
    let e = check_outputs(&[&a, &b], &inputs).unwrap_err().to_string();
    assert!(e.contains("the same file as the output"), "{e}");
    check_outputs(&[&a, &d.join("w.exr")], &inputs).unwrap();
    assert_eq!(fs::read(&input).unwrap(), b"x");
    assert!(leftovers(&d).is_empty());
}

#[cfg(unix)]
#[test]
fn a_symlink_to_an_input_is_the_input() {
    let d = dir("link-input");
    let input = d.join("m.obj");
    fs::write(&input, "v 0 0 0").unwrap();
    std::os::unix::fs::symlink("m.obj", d.join("stats.json")).unwrap();
    let e = check_outputs(&[&d.join("stats.json")], &[input])
        .unwrap_err()
        .to_string();
    assert!(e.contains("one of the input files"), "{e}");
}

#[test]
fn a_failed_write_leaves_the_old_file_and_no_temporary() {
    let d = dir("failed");
    let path = d.join("out.json");
    fs::write(&path, "old").unwrap();
    let r = write_output(&path, |w| {
        w.write_all(b"half").unwrap();
        Err(Error::invalid("encoder failed"))
    });
    assert!(r.is_err());
    assert_eq!(fs::read(&path).unwrap(), b"old");
    assert!(leftovers(&d).is_empty());
}

#[test]
fn abandoning_removes_the_temporaries_in_flight_and_holds_the_lock() {
    let d = dir("abandon");
    let registry = Registry::new();
    let (tmp, _file) = registry.create(&d, "image.exr").unwrap();
    assert!(tmp.exists());
    assert!(tmp.to_string_lossy().ends_with(".tmp"));
    registry.abandon();
    assert!(!tmp.exists(), "{}", tmp.display());
    // No write can rename its file into place any more.
    assert!(registry.files.try_lock().is_err());
}

#[cfg(unix)]
#[test]
fn a_replaced_file_keeps_its_permissions() {
    use std::os::unix::fs::PermissionsExt;
    let d = dir("mode");
    let path = d.join("out.json");
    fs::write(&path, "old").unwrap();
    fs::set_permissions(&path, fs::Permissions::from_mode(0o640)).unwrap();
    write_bytes(&path, b"new").unwrap();
    assert_eq!(
        fs::metadata(&path).unwrap().permissions().mode() & 0o777,
        0o640
    );
}
