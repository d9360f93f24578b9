//! Scene building: MTL names matched to MPML media, warnings for unmatched names, interfaces.

mod common;

use specula::scene::{Scene, Surface};

fn build(dir: &std::path::Path, text: &str) -> specula::Result<Scene> {
    let path = dir.join("scene.toml");
    let file = specula::scene::file::SceneFile::parse(text, &path)?;
    Scene::build(&file, dir, &path)
}

#[test]
fn mtl_names_match_mpml_entries_exactly() {
    let dir = common::temp_dir("mtl-match");
    std::fs::write(
        dir.join("m.mtl"),
        "newmtl gold\nillum 11\nKd 0.5 0.5 0.5\nnewmtl Gold\nillum 4\nNi 1.33\nnewmtl glass_to_MerlotWine\nillum 4\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("m.obj"),
        "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 2 1 0\nusemtl gold\nf 1 2 3\nusemtl Gold\nf 2 4 3\nusemtl glass_to_MerlotWine\nf 2 5 4\n",
    )
    .unwrap();
    let scene = build(&dir, "[[mesh]]\npath = \"m.obj\"\n").unwrap();
    let by_name = |n: &str| scene.materials.iter().find(|m| m.name == n).unwrap();
    // "gold" matches the MPML metal: complex index inside, air outside.
    let gold = by_name("gold");
    assert_eq!(gold.surface, Surface::Metal);
    let inside = &scene.media[gold.inside as usize];
    assert_eq!(inside.name, "gold");
    assert!(inside.ior(550.0).im > 2.0);
    assert_eq!(scene.media[gold.outside as usize].name, "air");
    // "Gold" (case differs) does not match: its MTL Ni applies.
    let other = by_name("Gold");
    assert!((scene.media[other.inside as usize].ior(550.0).re - 1.33).abs() < 1e-6);
    // An interface: wine inside, glass outside.
    let wine = by_name("glass_to_MerlotWine");
    assert_eq!(scene.media[wine.inside as usize].name, "MerlotWine");
    assert_eq!(scene.media[wine.outside as usize].name, "glass");
    // With the built-in library (no file named) there is no unmatched warning.
    assert!(
        scene.warnings.iter().all(|w| !w.contains("no MPML entry")),
        "{:?}",
        scene.warnings
    );
}

#[test]
fn naming_an_mpml_file_warns_once_about_unmatched_materials() {
    let dir = common::temp_dir("mtl-unmatched");
    std::fs::copy(
        common::data("media/media-2013.mpml"),
        dir.join("media.mpml"),
    )
    .unwrap();
    std::fs::write(
        dir.join("m.mtl"),
        "newmtl plastic\nillum 2\nnewmtl gold\nillum 11\nnewmtl chrome\nillum 3\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("m.obj"),
        "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl plastic\nf 1 2 3\nusemtl gold\nf 1 3 2\nusemtl chrome\nf 2 1 3\nusemtl plastic\nf 3 2 1\n",
    )
    .unwrap();
    let scene = build(
        &dir,
        "[media]\nfile = \"media.mpml\"\n[[mesh]]\npath = \"m.obj\"\n",
    )
    .unwrap();
    let warnings: Vec<_> = scene
        .warnings
        .iter()
        .filter(|w| w.contains("no MPML entry"))
        .collect();
    assert_eq!(warnings.len(), 1, "{:?}", scene.warnings);
    assert!(
        warnings[0].contains("plastic, chrome") || warnings[0].contains("chrome, plastic"),
        "{}",
        warnings[0]
    );
    assert!(!warnings[0].contains("gold"));
    // gold from the 2013 file: its first sample (380 nm).
    let gold = scene.materials.iter().find(|m| m.name == "gold").unwrap();
    assert_eq!(scene.media[gold.inside as usize].name, "gold");
}

#[test]
fn a_metal_without_an_mpml_medium_is_an_error() {
    let dir = common::temp_dir("metal-unmatched");
    let err = build(
        &dir,
        "[[material]]\nname = \"unobtainium\"\nillum = 11\n[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"unobtainium\"\n",
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("is a metal (illum 11)"), "{err}");
}

#[test]
fn shapes_may_use_mpml_names_directly() {
    let dir = common::temp_dir("mpml-direct");
    let scene = build(
        &dir,
        "[[sphere]]\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"copper\"\n[[sphere]]\ncenter = [3, 0, 0]\nradius = 1\nmaterial = \"water\"\n",
    )
    .unwrap();
    let kinds: Vec<_> = scene
        .materials
        .iter()
        .map(|m| (m.name.as_str(), m.surface))
        .collect();
    assert!(kinds.contains(&("copper", Surface::Metal)), "{kinds:?}");
    // Water has a tiny measured k: an absorbing dielectric.
    assert!(
        kinds.contains(&("water", Surface::AbsorbingDielectric)),
        "{kinds:?}"
    );
}
