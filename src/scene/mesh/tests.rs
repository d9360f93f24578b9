use super::*;

/// Writes `text` to `name` in the test's temporary folder (removed when it is dropped).
fn tmp(folder: &tempfile::TempDir, name: &str, text: &str) -> std::path::PathBuf {
    let p = folder.path().join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn off_quad_is_fan_triangulated() {
    let folder = tempfile::tempdir().unwrap();
    let p = tmp(
        &folder,
        "q.off",
        "OFF\n# a quad\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n",
    );
    let m = load_off(&p).unwrap();
    assert_eq!(m.indices, vec![[0, 1, 2], [0, 2, 3]]);
    let n = smooth_normals(&m.positions, &m.indices);
    assert!(n.iter().all(|v| (*v - Vec3::Z).length() < 1e-6));
}

#[test]
fn off_errors_name_the_line() {
    let folder = tempfile::tempdir().unwrap();
    let p = tmp(
        &folder,
        "bad.off",
        "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
    );
    let e = load_off(&p).unwrap_err().to_string();
    assert!(
        e.ends_with("bad.off:6: vertex index 7 is out of range 0..3"),
        "{e}"
    );
    let p = tmp(
        &folder,
        "nan.off",
        "OFF\n3 1 0\n0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n",
    );
    assert!(load_off(&p).unwrap_err().to_string().contains("nan.off:4:"));
}

#[test]
fn obj_with_mtl_keeps_fields() {
    let folder = tempfile::tempdir().unwrap();
    tmp(
        &folder,
        "m.mtl",
        "newmtl gold\nillum 11\nKd 0.1 0.2 0.3\nNi 1.5\nd 1\nKe 0 0 0\n",
    );
    let p = tmp(
        &folder,
        "m.obj",
        "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nusemtl gold\nf 1 2 3 4\n",
    );
    let m = load_obj(&p).unwrap();
    assert_eq!(m.indices.len(), 2);
    assert_eq!(m.materials[0].name, "gold");
    assert_eq!(m.materials[0].illum, Some(11));
    assert_eq!(m.materials[0].kd, Some([0.1, 0.2, 0.3]));
    assert_eq!(m.materials[0].ni, Some(1.5));
    assert_eq!(m.triangle_materials, vec![Some(0), Some(0)]);
}

#[test]
fn obj_bad_face_names_line() {
    let folder = tempfile::tempdir().unwrap();
    let p = tmp(&folder, "f.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
    let e = load_obj(&p).unwrap_err().to_string();
    assert!(e.contains("f.obj:4:"), "{e}");
}

#[test]
fn obj_faces_tobj_would_accept_are_errors() {
    let folder = tempfile::tempdir().unwrap();
    for (name, text, expect) in [
        (
            "two.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n",
            "two.obj:4: invalid OBJ: a face needs at least 3 vertices, found 2",
        ),
        (
            "vt.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/5 2/5 3/5\n",
            "vt.obj:4: invalid OBJ: face vertex '1/5'",
        ),
        (
            "vn.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1//1 2//1 3//1\n",
            "vn.obj:4: invalid OBJ: face vertex '1//1'",
        ),
        (
            "min.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -9223372036854775808\n",
            "min.obj:4:",
        ),
    ] {
        let e = load_obj(&tmp(&folder, name, text)).unwrap_err().to_string();
        assert!(e.contains(expect), "{e}");
    }
}

#[test]
fn non_finite_vertex_is_reported_at_its_line() {
    let folder = tempfile::tempdir().unwrap();
    // Vertex 1 is unused, so tobj's single-index numbering differs from the file's.
    let p = tmp(
        &folder,
        "nanline.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv nan 0 0\nf 2 3 4\n",
    );
    let e = load_obj(&p).unwrap_err().to_string();
    assert!(e.ends_with("nanline.obj:4: vertex 4 is not finite"), "{e}");
    let p = tmp(
        &folder,
        "infn.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1e39\nf 1//1 2//1 3//1\n",
    );
    let e = load_obj(&p).unwrap_err().to_string();
    assert!(e.ends_with("infn.obj:4: normal 1 is not finite"), "{e}");
}

#[test]
fn mtl_colour_with_two_numbers_is_an_error_not_a_panic() {
    let folder = tempfile::tempdir().unwrap();
    tmp(&folder, "two.mtl", "newmtl a\nKd 1 1\n");
    let p = tmp(
        &folder,
        "two_mtl.obj",
        "mtllib two.mtl\nusemtl a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    );
    let e = load_obj(&p).unwrap_err().to_string();
    assert!(
        e.ends_with("two.mtl:2: invalid MTL: `Kd` needs 3 numbers, found '1 1'"),
        "{e}"
    );
}

#[test]
fn off_face_with_huge_vertex_count_does_not_allocate_it() {
    let folder = tempfile::tempdir().unwrap();
    let p = tmp(
        &folder,
        "hugeface.off",
        "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n1000000000000 0 1 2\n",
    );
    let e = load_off(&p).unwrap_err().to_string();
    assert!(
        e.ends_with("hugeface.off:6: face needs 1000000000000 vertex indices"),
        "{e}"
    );
}

#[cfg(unix)]
#[test]
fn a_device_is_not_read() {
    let folder = tempfile::tempdir().unwrap();
    let link = folder.path().join("zero.obj");
    std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
    let e = load_mesh(&link).unwrap_err().to_string();
    assert!(
        e.ends_with("zero.obj: not a regular file, not a mesh file"),
        "{e}"
    );
    let dir = link.with_file_name("folder.obj");
    std::fs::create_dir_all(&dir).unwrap();
    let e = load_mesh(&dir).unwrap_err().to_string();
    assert!(e.ends_with("folder.obj: a folder, not a mesh file"), "{e}");
}

/// Each corner's angle from the two edges leaving it, each normalised on its own.
fn smooth_normals_per_corner(positions: &[Vec3], indices: &[[u32; 3]]) -> Vec<Vec3> {
    let mut acc = vec![Vec3::ZERO; positions.len()];
    for t in indices {
        let p = t.map(|i| positions[i as usize]);
        let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
        if n == Vec3::ZERO {
            continue;
        }
        for k in 0..3 {
            let a = (p[(k + 1) % 3] - p[k]).normalize_or_zero();
            let b = (p[(k + 2) % 3] - p[k]).normalize_or_zero();
            acc[t[k] as usize] += a.dot(b).clamp(-1.0, 1.0).acos() * n;
        }
    }
    acc.into_iter().map(|n| n.normalize_or_zero()).collect()
}

#[test]
fn smooth_normals_are_the_corner_angle_weighted_sum() {
    // A bumpy grid with a degenerate triangle and a sliver, and an unused vertex.
    let (nx, ny) = (9u32, 7u32);
    let mut positions: Vec<Vec3> = (0..ny)
        .flat_map(|y| {
            (0..nx).map(move |x| {
                let (fx, fy) = (x as f32 * 0.37, y as f32 * 0.53);
                Vec3::new(fx, fy, (fx * 1.7).sin() * (fy * 0.9).cos())
            })
        })
        .collect();
    let mut indices = Vec::new();
    for y in 0..ny - 1 {
        for x in 0..nx - 1 {
            let i = y * nx + x;
            indices.push([i, i + 1, i + nx + 1]);
            indices.push([i, i + nx + 1, i + nx]);
        }
    }
    indices.push([0, 0, 1]);
    positions.push(positions[3] + Vec3::new(1e-6, 0.0, 0.0));
    indices.push([3, 4, positions.len() as u32 - 1]);
    positions.push(Vec3::splat(5.0));
    let fast = smooth_normals(&positions, &indices);
    let reference = smooth_normals_per_corner(&positions, &indices);
    let bits = |v: &[Vec3]| {
        v.iter()
            .flat_map(|n| n.to_array().map(f32::to_bits))
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&fast), bits(&reference));
    // An interior vertex of the bumps: its normal is a unit vector facing +z.
    let n = fast[(2 * nx + 3) as usize];
    assert!((n.length() - 1.0).abs() < 1e-6 && n.z > 0.5, "{n}");
    assert_eq!(*fast.last().unwrap(), Vec3::ZERO);
}

#[test]
fn negative_scale_flips_winding() {
    let mut m = LoadedMesh {
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
        indices: vec![[0, 1, 2]],
        ..Default::default()
    };
    transform_mesh(
        &mut m,
        Transform {
            scale: Vec3::new(-1.0, 1.0, 1.0),
            ..Default::default()
        }
        .matrix(),
    );
    let p = m.indices[0].map(|i| m.positions[i as usize]);
    assert!((p[1] - p[0]).cross(p[2] - p[0]).z > 0.0);
}

/// Polylines (`l`, which `tobj` would turn into faces) and points (`p`) have no surface: left
/// out with a warning naming the first one, or an error when the file has nothing else.
#[test]
fn obj_lines_and_points_are_left_out() {
    let folder = tempfile::tempdir().unwrap();
    let p = tmp(
        &folder,
        "mixed.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nl 1 2 4\nl 2 4\np 3\n",
    );
    let m = load_mesh(&p).unwrap();
    assert_eq!(m.indices, vec![[0, 1, 2]], "only the face");
    assert_eq!(m.warnings.len(), 1, "{:?}", m.warnings);
    assert!(
        m.warnings[0].ends_with(
            "mixed.obj:6: 2 line (`l`) elements and 1 point (`p`) element ignored: they have no surface (only faces are rendered)"
        ),
        "{}",
        m.warnings[0]
    );
    let p = tmp(
        &folder,
        "lines.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2 3\nl 1 3\n",
    );
    let e = load_mesh(&p).unwrap_err().to_string();
    assert!(
        e.ends_with("lines.obj:4: the file has no faces (`f`), only 2 line (`l`) elements, which have no surface to render"),
        "{e}"
    );
    // Lines after the faces keep the line numbers of later errors.
    let p = tmp(
        &folder,
        "late.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2\nf 1 2 3\nf 1 2 9\n",
    );
    let e = load_mesh(&p).unwrap_err().to_string();
    assert!(e.contains("late.obj:6: invalid OBJ"), "{e}");
    let plain = tmp(&folder, "plain.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    assert!(load_mesh(&plain).unwrap().warnings.is_empty());
}

/// A `usemtl` of a material that no library read before it defines, followed by faces, is
/// recorded with its line, the libraries searched and its triangles; one that no face follows,
/// or that a library defines, is not.
#[test]
fn obj_usemtl_of_an_undefined_material_is_recorded() {
    let folder = tempfile::tempdir().unwrap();
    tmp(&folder, "a.mtl", "newmtl red\nKd 1 0 0\n");
    tmp(&folder, "b.mtl", "newmtl blue\nKd 0 0 1\n");
    let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n";
    let load = |name: &str, text: &str| load_obj(&tmp(&folder, name, text)).unwrap();
    let m = load(
        "ok.obj",
        &format!("mtllib a.mtl\nmtllib b.mtl\n{tri}usemtl red\nf 1 2 3\nusemtl blue\nf 1 2 3\nusemtl gold\n"),
    );
    assert!(
        m.undefined_materials.is_empty(),
        "defined, or followed by no face"
    );
    assert!(m.triangle_undefined.is_empty());
    let m = load(
        "gold.obj",
        &format!("mtllib a.mtl\n{tri}f 1 2 3\nusemtl gold\nf 1 3 2 4\nusemtl red\nf 1 2 3\nusemtl shiny\nf 2 3 4\nusemtl gold\nf 1 2 3\nmtllib b.mtl\n"),
    );
    let names: Vec<_> = m
        .undefined_materials
        .iter()
        .map(|u| (u.name.as_str(), u.line))
        .collect();
    assert_eq!(names, [("gold", 7), ("shiny", 11)]);
    assert_eq!(m.undefined_materials[0].libraries, ["a.mtl", "b.mtl"]);
    assert_eq!(m.undefined_materials[0].defined_later_in, None);
    // Per triangle (the quad is two): none before any `usemtl`, then gold, gold, red, shiny, gold.
    assert_eq!(
        m.triangle_undefined,
        [None, Some(0), Some(0), None, Some(1), Some(0)]
    );
    assert_eq!(
        m.triangle_materials,
        [None, None, None, Some(0), None, None]
    );
    // `tobj` reads a library where its `mtllib` is: a `usemtl` before it finds nothing.
    let m = load(
        "early.obj",
        &format!("{tri}usemtl blue\nf 1 2 3\nmtllib b.mtl\n"),
    );
    assert_eq!(m.triangle_materials, [None]);
    let u = &m.undefined_materials[0];
    assert_eq!((u.name.as_str(), u.line), ("blue", 5));
    assert_eq!(u.defined_later_in.as_deref(), Some("b.mtl"));
    let m = load("none.obj", &format!("{tri}usemtl red\nf 1 2 3\n"));
    assert!(m.undefined_materials[0].libraries.is_empty());
}

/// Numbers too large for an integer are out of range, not "missing" or "not a number"; a
/// binary OFF is named as such; text that is not UTF-8 is reported at its line.
#[test]
fn overflowing_numbers_and_binary_files_name_the_real_cause() {
    let folder = tempfile::tempdir().unwrap();
    let tri = "0 0 0\n1 0 0\n0 1 0\n";
    let off_error = |name: &str, text: &str| {
        let p = tmp(&folder, name, text);
        load_off(&p).unwrap_err().to_string()
    };
    for (text, want) in [
        (
            format!("OFF\n3 1 0\n{tri}3 0 1 99999999999999999999\n"),
            "a.off:6: vertex index 99999999999999999999 is out of range 0..3",
        ),
        (
            format!("OFF\n3 1 0\n{tri}3 0 1 -99999999999999999999\n"),
            "a.off:6: vertex index -99999999999999999999 is out of range 0..3",
        ),
        (
            format!("OFF\n3 1 0\n{tri}3 0 1 x\n"),
            "a.off:6: vertex index 'x' is not a whole number",
        ),
        (
            format!("OFF\n3 1 0\n{tri}3 0 1 1.5\n"),
            "a.off:6: vertex index '1.5' is not a whole number",
        ),
        (
            format!("OFF\n3 1 0\n{tri}3 0 1\n"),
            "a.off:6: face needs 3 vertex indices",
        ),
        (
            format!("OFF\n3 1 0\n{tri}99999999999999999999999 0 1 2\n"),
            "a.off:6: face needs 99999999999999999999999 vertex indices",
        ),
        (
            format!("OFF\n3 1 0\n{tri}-3 0 1 2\n"),
            "a.off:6: a face needs at least 3 vertices, found -3",
        ),
        (
            format!("OFF\n3 1 0\n{tri}three 0 1 2\n"),
            "a.off:6: face must start with its vertex count, found 'three'",
        ),
        (
            format!("OFF\n99999999999999999999999 1 0\n{tri}"),
            "a.off:2: counts 99999999999999999999999 vertices / 1 faces exceed the file size",
        ),
        (
            format!("OFF\n-3 1 0\n{tri}"),
            "a.off:2: the vertex and face counts must not be negative, found -3 and 1",
        ),
        (
            format!("OFF\n3 x 0\n{tri}"),
            "a.off:2: expected 'vertices faces edges' counts, found '3 x 0'",
        ),
    ] {
        let e = off_error("a.off", &text);
        assert!(e.ends_with(want), "{text:?}: {e}");
    }
    let p = folder.path().join("bin.off");
    std::fs::write(&p, b"# binary\nOFF BINARY\n\x00\x00\x00\x03\xff\xfe").unwrap();
    let e = load_off(&p).unwrap_err().to_string();
    assert!(
        e.ends_with("bin.off:2: 'OFF BINARY': binary OFF files are not supported (only text OFF)"),
        "{e}"
    );
    // A binary body that happens to be UTF-8.
    std::fs::write(&p, b"COFF BINARY\n\x00\x00\x00\x03").unwrap();
    let e = load_off(&p).unwrap_err().to_string();
    assert!(e.contains("'COFF BINARY': binary OFF"), "{e}");
    std::fs::write(&p, b"OFF\n3 1 0\n0 0 0\n1 0 \xe9\n").unwrap();
    let e = load_off(&p).unwrap_err().to_string();
    assert!(
        e.ends_with("bin.off:4: not UTF-8 text (the byte 0xE9)"),
        "{e}"
    );
    let p = tmp(
        &folder,
        "big.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3/99999999999999999999\n",
    );
    let e = load_obj(&p).unwrap_err().to_string();
    assert!(
        e.contains("big.obj:4: invalid OBJ: face vertex '3/99999999999999999999': texture coordinate index 99999999999999999999 is out of range"),
        "{e}"
    );
    assert!(is_whole("-12") && is_whole("+7") && is_whole("123456789012345678901234567890"));
    assert!(!is_whole("") && !is_whole("-") && !is_whole("1e3") && !is_whole("0x10"));
}

/// The texture statements of an MTL library other than `map_Kd` are ignored with one warning
/// naming the first.
#[test]
fn mtl_texture_maps_are_warned_about() {
    let folder = tempfile::tempdir().unwrap();
    tmp(
        &folder,
        "t.mtl",
        "newmtl wood\nKd 0.5 0.3 0.1\nmap_Kd wood.png\nbump wood_n.png\nnewmtl plain\nKd 1 1 1\nmap_d a.png\n",
    );
    let p = tmp(
        &folder,
        "t.obj",
        "mtllib t.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl wood\nf 1 2 3\n",
    );
    let m = load_obj(&p).unwrap();
    assert_eq!(m.warnings.len(), 1, "{:?}", m.warnings);
    assert!(
        m.warnings[0].ends_with("t.mtl:4: `bump` and 1 more texture statement ignored: specula reads only `map_Kd` of an MTL file (the other maps' constant values apply)"),
        "{}",
        m.warnings[0]
    );
    assert_eq!(m.materials[0].map_kd.as_deref(), Some("wood.png"));
    tmp(
        &folder,
        "t.mtl",
        "newmtl wood\nKd 0.5 0.3 0.1\nmap_Kd wood.png\n",
    );
    assert!(load_obj(&p).unwrap().warnings.is_empty());
}

/// A mesh of the tests' data (`tests/data/meshes/`).
fn fixture(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/meshes")
        .join(name)
}

#[test]
fn obj_texture_coordinates_are_flipped_and_keep_seams() {
    let m = load_obj(&fixture("seam.obj")).unwrap();
    // Positions 1 and 3 have two texture coordinates each: 6 vertices for 4 positions.
    assert_eq!(m.positions.len(), 6);
    assert_eq!(m.uvs.len(), 6);
    assert!(m.warnings.is_empty(), "{:?}", m.warnings);
    let corner = |t: usize, k: usize| {
        let i = m.indices[t][k] as usize;
        (m.positions[i], m.uvs[i])
    };
    // `vt` counts v up from the image's bottom: stored as 1 − v.
    assert_eq!(corner(0, 0), (Vec3::ZERO, Vec2::new(0.0, 1.0)));
    assert_eq!(
        corner(0, 2),
        (Vec3::new(1.0, 1.0, 0.0), Vec2::new(1.0, 0.0))
    );
    assert_eq!(corner(1, 0), (Vec3::ZERO, Vec2::new(0.5, 0.5)));
    assert_eq!(
        corner(1, 1),
        (Vec3::new(1.0, 1.0, 0.0), Vec2::new(0.25, 0.25))
    );
}

#[test]
fn obj_faces_with_and_without_texture_coordinates_drop_them_with_a_warning() {
    let folder = tempfile::tempdir().unwrap();
    let p = tmp(
        &folder,
        "mixed.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\nf 2 4 3\n",
    );
    let m = load_obj(&p).unwrap();
    assert!(m.uvs.is_empty());
    assert_eq!(m.warnings.len(), 1, "{:?}", m.warnings);
    assert!(
        m.warnings[0].contains("mixed.obj:9: texture coordinates ignored"),
        "{:?}",
        m.warnings
    );
    // Without any `vt` there is nothing to warn about.
    let p = tmp(&folder, "none.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    let m = load_obj(&p).unwrap();
    assert!(m.uvs.is_empty() && m.warnings.is_empty());
    let p = tmp(
        &folder,
        "nan.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 nan\nf 1/1 2/1 3/1\n",
    );
    let e = load_obj(&p).unwrap_err().to_string();
    assert!(
        e.ends_with("nan.obj:4: texture coordinate 1 is not finite"),
        "{e}"
    );
}

#[test]
fn ply_ascii_and_binary_of_both_endians_load_the_same_mesh() {
    let ascii = load_mesh(&fixture("octahedron-ascii.ply")).unwrap();
    assert_eq!(ascii.positions.len(), 6);
    assert_eq!(ascii.indices.len(), 8);
    assert_eq!(ascii.uvs.len(), 6);
    assert!(ascii.normals.is_empty());
    for name in ["octahedron-le.ply", "octahedron-be.ply"] {
        let m = load_mesh(&fixture(name)).unwrap();
        assert_eq!(m.positions, ascii.positions, "{name}");
        assert_eq!(m.uvs, ascii.uvs, "{name}");
        assert_eq!(m.indices, ascii.indices, "{name}");
        assert_eq!(m.triangle_materials, vec![None; 8], "{name}");
    }
    // The OBJ of the same octahedron: the same triangles and, `vt` flipped, the same uvs.
    let obj = load_mesh(&fixture("octahedron.obj")).unwrap();
    let corners = |m: &LoadedMesh| -> Vec<(Vec3, Vec2)> {
        m.indices
            .iter()
            .flatten()
            .map(|&i| (m.positions[i as usize], m.uvs[i as usize]))
            .collect()
    };
    assert_eq!(corners(&obj), corners(&ascii));
}

/// An ASCII PLY of one quad with the vertex properties `props` (after `x y z`) and `values` a
/// vertex (after its position).
fn ply_quad(props: &str, values: [&str; 4]) -> String {
    let mut s = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n".to_string();
    for p in props.split_whitespace() {
        s += &format!("property float {p}\n");
    }
    s += "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
    for (p, v) in ["0 0 0", "1 0 0", "1 1 0", "0 1 0"].iter().zip(values) {
        s += &format!("{p} {v}\n");
    }
    s + "4 0 1 2 3\n"
}

#[test]
fn ply_texture_coordinates_go_by_any_common_name() {
    let folder = tempfile::tempdir().unwrap();
    let uvs = ["0 0", "1 0", "1 1", "0 1"];
    for names in ["u v", "s t", "texture_u texture_v", "texture_s texture_t"] {
        let p = tmp(&folder, "q.ply", &ply_quad(names, uvs));
        let m = load_ply(&p).unwrap();
        assert_eq!(m.indices, vec![[0, 1, 2], [0, 2, 3]], "{names}");
        assert_eq!(m.uvs[2], Vec2::ONE, "{names}");
        assert_eq!(m.uvs[1], Vec2::X, "{names}");
    }
    // Two pairs: the first of the list wins, whatever the header's order.
    let p = tmp(
        &folder,
        "two.ply",
        &ply_quad("s t u v", ["9 9 0 0", "9 9 1 0", "9 9 1 1", "9 9 0 1"]),
    );
    assert_eq!(load_ply(&p).unwrap().uvs[2], Vec2::ONE);
    // Half a pair is no pair; normals need all three components.
    let p = tmp(
        &folder,
        "half.ply",
        &ply_quad("u nx ny", ["0 0 0", "1 0 0", "1 0 0", "0 0 0"]),
    );
    let m = load_ply(&p).unwrap();
    assert!(m.uvs.is_empty() && m.normals.is_empty());
    let p = tmp(
        &folder,
        "n.ply",
        &ply_quad("nx ny nz", ["0 0 1", "0 0 1", "0 0 1", "0 0 1"]),
    );
    assert_eq!(load_ply(&p).unwrap().normals, vec![Vec3::Z; 4]);
}

#[test]
fn ply_integer_properties_are_read() {
    let folder = tempfile::tempdir().unwrap();
    let text = "ply\nformat ascii 1.0\nelement vertex 3\nproperty char x\nproperty short y\nproperty uint z\nproperty uchar u\nproperty int v\nelement face 1\nproperty list int ushort vertex_index\nend_header\n-1 0 0 0 0\n1 0 0 1 0\n0 2 7 0 1\n3 0 1 2\n";
    let m = load_ply(&tmp(&folder, "i.ply", text)).unwrap();
    assert_eq!(m.positions[0], Vec3::new(-1.0, 0.0, 0.0));
    assert_eq!(m.positions[2], Vec3::new(0.0, 2.0, 7.0));
    assert_eq!(m.uvs[1], Vec2::X);
    assert_eq!(m.indices, vec![[0, 1, 2]]);
}

#[test]
fn malformed_ply_files_are_one_line_errors() {
    let folder = tempfile::tempdir().unwrap();
    let head = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
    let cases = [
        ("0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", "x.ply:13: face 0: vertex index 3 is out of range 0..3"),
        ("0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n", "x.ply:13: face 0: vertex index -1 is out of range 0..3"),
        ("0 0 0\n1 0 0\n0 1 0\n2 0 1\n", "x.ply:13: face 0: a face needs at least 3 vertices, found 2"),
        ("0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n", "x.ply:11: vertex 1: 'nan' is not a finite number"),
        ("0 0 0\n1 0 0\n0 1e39 0\n3 0 1 2\n", "x.ply:12: vertex 2: the position is not finite"),
        ("0 0 0\n1 0 0\n", "x.ply:3: the header declares 3 'vertex' elements, which with those before them need at least 18 bytes: the file has 12 after its header"),
        ("0.5 0.5 0.5\n0.5 0.5 0.5\n0.5 0.5 0.5\n", "x.ply:13: the file ends before the 1 'face' elements the header declares"),
        ("0 0 0\n1 x 0\n0 1 0\n3 0 1 2\n", "x.ply:11: vertex 1: 'x' is not a number"),
        ("0 0 0\n1 0\n0 1 0\n3 0 1 2\n", "x.ply:11: vertex 1: fewer values than the header declares"),
        ("0 0 0\n1 0 0\n0 1 0\n3 0 1\n", "x.ply:13: face 0: fewer values than the header declares"),
    ];
    for (body, expect) in cases {
        let p = tmp(&folder, "x.ply", &format!("{head}{body}"));
        let e = load_ply(&p).unwrap_err().to_string();
        assert!(e.contains(expect), "{body:?}: {e}");
        assert!(!e.contains('\n'), "{e}");
    }
    let headers = [
        ("OFF\n3 1 0\n", "x.ply:1: invalid PLY header: the file does not start with 'ply' (found 'OFF')"),
        ("ply\nformat ascii 1.0\nelement vertex 3\nproperty flaot x\nend_header\n", "x.ply:4: invalid PLY header: cannot read 'property flaot x'"),
        ("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n", "invalid PLY header"),
        ("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n0 0\n", "x.ply:3: the vertex element has no scalar property `z`"),
        ("ply\nformat ascii 1.0\nelement vertex 4000000000\nproperty float x\nend_header\n0\n", "x.ply:3: the header declares 4000000000 'vertex' elements"),
        ("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n", "x.ply: the file has no faces"),
        ("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar float vertex_indices\nend_header\n0 0 0\n3 0 0 0\n", "x.ply:7: the face's vertex_indices must be a list of integers"),
        ("ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n3 0 0 0\n", "x.ply: the header has no `element vertex`"),
    ];
    for (text, expect) in headers {
        let p = tmp(&folder, "x.ply", text);
        let e = load_ply(&p).unwrap_err().to_string();
        assert!(e.contains(expect), "{text:?}: {e}");
        assert!(!e.contains('\n'), "{e}");
    }
    let dir = folder.path().join("d.ply");
    std::fs::create_dir(&dir).unwrap();
    let e = load_mesh(&dir).unwrap_err().to_string();
    assert!(e.ends_with("d.ply: a folder, not a mesh file"), "{e}");
}

#[test]
fn a_binary_ply_cut_or_corrupted_anywhere_is_an_error_not_a_panic() {
    let bytes = std::fs::read(fixture("octahedron-le.ply")).unwrap();
    let folder = tempfile::tempdir().unwrap();
    let p = folder.path().join("c.ply");
    for len in 0..bytes.len() {
        std::fs::write(&p, &bytes[..len]).unwrap();
        assert!(load_ply(&p).is_err(), "cut at {len}");
    }
    // Every byte set to 0xFF in turn: errors or meshes, never a panic.
    for i in 0..bytes.len() {
        let mut b = bytes.clone();
        b[i] = 0xFF;
        std::fs::write(&p, &b).unwrap();
        if let Err(e) = load_ply(&p) {
            assert!(!e.to_string().contains('\n'), "{e}");
        }
    }
}
