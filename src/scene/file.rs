//! The scene file: TOML, read with serde. The format is documented in `docs/scene-format.md`.
//!
//! Every table rejects unknown keys, so a misspelt key is an error naming the file and line
//! rather than a silently ignored setting.

use crate::error::{Error, Result};
use serde::Deserialize;
use std::path::Path;

/// A whole scene file.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    #[serde(default)]
    pub camera: CameraSpec,
    #[serde(default)]
    pub film: FilmSpec,
    #[serde(default)]
    pub render: RenderSpec,
    #[serde(default)]
    pub background: BackgroundSpec,
    #[serde(default)]
    pub media: MediaSpec,
    /// An optional directional light.
    pub sun: Option<SunSpec>,
    #[serde(default, rename = "material")]
    pub materials: Vec<MaterialSpec>,
    #[serde(default, rename = "mesh")]
    pub meshes: Vec<MeshSpec>,
    #[serde(default, rename = "sphere")]
    pub spheres: Vec<SphereSpec>,
    #[serde(default, rename = "quad")]
    pub quads: Vec<QuadSpec>,
}

/// `[camera]`: either `origin`/`target` given, or automatic framing (when `origin` is absent).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    #[serde(default, deserialize_with = "opt_vec3")]
    pub origin: Option<[f32; 3]>,
    #[serde(default, deserialize_with = "opt_vec3")]
    pub target: Option<[f32; 3]>,
    #[serde(default = "default_up", deserialize_with = "vec3")]
    pub up: [f32; 3],
    /// Vertical field of view in degrees.
    #[serde(default = "default_fov")]
    pub fov: f32,
}

impl Default for CameraSpec {
    fn default() -> Self {
        CameraSpec {
            origin: None,
            target: None,
            up: default_up(),
            fov: default_fov(),
        }
    }
}

fn default_up() -> [f32; 3] {
    [0.0, 1.0, 0.0]
}
fn default_fov() -> f32 {
    crate::camera::AUTO_FOV_DEG
}

/// `[film]`: image size and output.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FilmSpec {
    #[serde(default = "default_size")]
    pub width: u32,
    #[serde(default = "default_size")]
    pub height: u32,
    /// Output file (`.png` or `.exr`), relative to the current directory.
    pub output: Option<String>,
    /// PNG exposure in stops.
    #[serde(default)]
    pub exposure: f32,
}

impl Default for FilmSpec {
    fn default() -> Self {
        FilmSpec {
            width: default_size(),
            height: default_size(),
            output: None,
            exposure: 0.0,
        }
    }
}

fn default_size() -> u32 {
    512
}

/// `[render]`: integrator settings.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenderSpec {
    #[serde(default = "default_spp")]
    pub spp: u32,
    #[serde(default = "default_max_depth")]
    pub max_depth: u32,
    #[serde(default)]
    pub seed: u64,
    /// Bounces on which both reflection and transmission are followed.
    #[serde(default = "default_split")]
    pub split: u32,
    /// Russian roulette after the split bounces.
    #[serde(default = "default_true")]
    pub roulette: bool,
    /// Traversal backend; the build's default when absent.
    pub accel: Option<crate::accel::Backend>,
    /// `spectral` (default) or `rgb`.
    #[serde(default)]
    pub mode: crate::scene::Mode,
}

impl Default for RenderSpec {
    fn default() -> Self {
        RenderSpec {
            spp: default_spp(),
            max_depth: default_max_depth(),
            seed: 0,
            split: default_split(),
            roulette: true,
            accel: None,
            mode: crate::scene::Mode::default(),
        }
    }
}

fn default_spp() -> u32 {
    16
}
fn default_max_depth() -> u32 {
    200
}
fn default_split() -> u32 {
    2
}
fn default_true() -> bool {
    true
}

/// `[background]`: a constant colour, or (reserved for the environment-map work) a map.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BackgroundSpec {
    #[serde(default = "default_background", deserialize_with = "vec3")]
    pub color: [f32; 3],
    /// An environment map (`.exr` or `.hdr`), relative to the scene file.
    pub environment: Option<String>,
    /// `latlong` (default) or `angular`.
    pub mapping: Option<String>,
    /// Rotation about +Y in degrees.
    #[serde(default)]
    pub rotation: f32,
    /// Multiplier of the map's radiance.
    #[serde(default = "default_one")]
    pub intensity: f32,
}

impl Default for BackgroundSpec {
    fn default() -> Self {
        BackgroundSpec {
            color: default_background(),
            environment: None,
            mapping: None,
            rotation: 0.0,
            intensity: 1.0,
        }
    }
}

fn default_background() -> [f32; 3] {
    [0.8, 0.9, 1.0]
}
fn default_one() -> f32 {
    1.0
}

/// `[media]`: the MPML library and the length of one scene unit.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MediaSpec {
    /// An MPML file, relative to the scene file; specula's own `models/media.mpml` when absent.
    pub file: Option<String>,
    /// The length of one scene unit in metres (default 0.01: 1 unit = 1 cm, as the course
    /// framework assumed).
    #[serde(default = "default_unit")]
    pub unit_m: f64,
}

impl Default for MediaSpec {
    fn default() -> Self {
        MediaSpec {
            file: None,
            unit_m: default_unit(),
        }
    }
}

fn default_unit() -> f64 {
    0.01
}

/// `[sun]`: a directional light (a distant sun), lighting diffuse surfaces with shadows.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SunSpec {
    /// Direction towards the light (need not be normalised).
    #[serde(deserialize_with = "vec3")]
    pub direction: [f32; 3],
    /// Irradiance on a surface facing the light, RGB.
    #[serde(deserialize_with = "vec3")]
    pub irradiance: [f32; 3],
}

/// `[[material]]`: a material defined in the scene file, with MTL-like fields.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    pub name: String,
    #[serde(default = "default_illum")]
    pub illum: u8,
    /// Colours are checked as an MTL file's are: finite and non-negative.
    #[serde(default, deserialize_with = "colour")]
    pub kd: Option<[f32; 3]>,
    #[serde(default, deserialize_with = "colour")]
    pub ks: Option<[f32; 3]>,
    #[serde(default, deserialize_with = "colour")]
    pub ke: Option<[f32; 3]>,
    #[serde(default, deserialize_with = "index_of_refraction")]
    pub ni: Option<f32>,
    #[serde(default, deserialize_with = "dissolve")]
    pub d: Option<f32>,
    /// Use this MPML entry (material or interface) for the optical constants.
    pub medium: Option<String>,
}

fn default_illum() -> u8 {
    2
}

/// A material colour (`kd`, `ks`, `ke`): finite and non-negative, as in an MTL file. (The
/// error carries the value's line; the TOML reader turns `1e39` into an infinity.)
fn colour<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<[f32; 3]>, D::Error> {
    let c = vec3(d)?;
    if c.iter().any(|x| !(x.is_finite() && *x >= 0.0)) {
        return Err(serde::de::Error::custom(format!(
            "colours must be finite and non-negative, found [{}, {}, {}]",
            c[0], c[1], c[2]
        )));
    }
    Ok(Some(c))
}

/// A material's `ni`: a positive index of refraction, as in an MTL file.
fn index_of_refraction<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<f32>, D::Error> {
    let ni = f32::deserialize(d)?;
    if !(ni.is_finite() && ni > 0.0) {
        return Err(serde::de::Error::custom(format!(
            "ni must be a positive index of refraction, found {ni}"
        )));
    }
    Ok(Some(ni))
}

/// A material's `d` (dissolve): in [0, 1], as in an MTL file.
fn dissolve<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<f32>, D::Error> {
    let v = f32::deserialize(d)?;
    if !(0.0..=1.0).contains(&v) {
        return Err(serde::de::Error::custom(format!(
            "d (dissolve) must be in [0, 1], found {v}"
        )));
    }
    Ok(Some(v))
}

/// A scale given as one number or per axis.
#[derive(Debug, Clone, Copy)]
pub enum Scale {
    Uniform(f32),
    PerAxis([f32; 3]),
}

/// By hand rather than `untagged`, whose error ("did not match any variant") would not say
/// that an array has the wrong length.
impl<'de> Deserialize<'de> for Scale {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Scale, D::Error> {
        struct NumberOrThree;
        impl<'de> serde::de::Visitor<'de> for NumberOrThree {
            type Value = Scale;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number or an array of length 3")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> std::result::Result<Scale, E> {
                Ok(Scale::Uniform(v as f32))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> std::result::Result<Scale, E> {
                Ok(Scale::Uniform(v as f32))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> std::result::Result<Scale, E> {
                Ok(Scale::Uniform(v as f32))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                seq: A,
            ) -> std::result::Result<Scale, A::Error> {
                three(seq).map(Scale::PerAxis)
            }
        }
        d.deserialize_any(NumberOrThree)
    }
}

impl Default for Scale {
    fn default() -> Self {
        Scale::Uniform(1.0)
    }
}

/// `[[mesh]]`: a mesh file with a transform and an optional material override.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSpec {
    /// `.obj` or `.off`, relative to the scene file.
    pub path: String,
    /// Material for every triangle, by name (scene, MTL or MPML).
    pub material: Option<String>,
    #[serde(default, deserialize_with = "vec3")]
    pub translate: [f32; 3],
    /// Rotation about X, then Y, then Z, in degrees.
    #[serde(default, deserialize_with = "vec3")]
    pub rotate: [f32; 3],
    #[serde(default)]
    pub scale: Scale,
    /// Fit the mesh into a box of this size (largest extent), centred at the origin, before the
    /// transform: handy for assets of unknown scale.
    pub fit: Option<f32>,
    #[serde(default)]
    pub normals: crate::scene::mesh::NormalMode,
}

/// `[[sphere]]`: an exact sphere.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SphereSpec {
    #[serde(deserialize_with = "vec3")]
    pub center: [f32; 3],
    pub radius: f32,
    pub material: String,
}

/// `[[quad]]`: the parallelogram `corner + s·edge1 + t·edge2`, s, t in [0, 1]; its normal is
/// `edge1 × edge2`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuadSpec {
    #[serde(deserialize_with = "vec3")]
    pub corner: [f32; 3],
    #[serde(deserialize_with = "vec3")]
    pub edge1: [f32; 3],
    #[serde(deserialize_with = "vec3")]
    pub edge2: [f32; 3],
    pub material: String,
}

/// A vector of exactly three numbers. serde's own `[f32; 3]` stops after three elements, and
/// the TOML reader does not check that the array ends there, so `[1, 2, 3, 4]` would pass
/// with its fourth number dropped. The error is raised while the array is read, so the TOML
/// reader gives it the array's line.
fn vec3<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<[f32; 3], D::Error> {
    struct Three;
    impl<'de> serde::de::Visitor<'de> for Three {
        type Value = [f32; 3];
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("an array of length 3")
        }
        fn visit_seq<A: serde::de::SeqAccess<'de>>(
            self,
            seq: A,
        ) -> std::result::Result<[f32; 3], A::Error> {
            three(seq)
        }
    }
    d.deserialize_seq(Three)
}

/// The elements of an array that must have three numbers, all of them read (and counted).
fn three<'de, A: serde::de::SeqAccess<'de>>(mut seq: A) -> std::result::Result<[f32; 3], A::Error> {
    let mut v = [0.0; 3];
    let mut n = 0;
    while let Some(x) = seq.next_element::<f32>()? {
        if let Some(slot) = v.get_mut(n) {
            *slot = x;
        }
        n += 1;
    }
    if n != 3 {
        return Err(serde::de::Error::invalid_length(n, &"an array of length 3"));
    }
    Ok(v)
}

/// [`vec3`] for an optional key (with `#[serde(default)]`: absent is `None`).
fn opt_vec3<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> std::result::Result<Option<[f32; 3]>, D::Error> {
    vec3(d).map(Some)
}

impl SceneFile {
    /// Parses scene text; `path` names the file in errors.
    pub fn parse(text: &str, path: &Path) -> Result<SceneFile> {
        toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
            let msg = e.message().trim().replace('\n', " ");
            Error::parse(path, line, format!("invalid scene: {msg}"))
        })
    }

    /// Reads and parses a scene file.
    pub fn load(path: &Path) -> Result<SceneFile> {
        let text = crate::input::read_text(path, "a scene file")?;
        Self::parse(&text, path)
    }
}

/// The built-in default scene (needs no downloaded asset).
pub const DEFAULT_SCENE: &str = include_str!("../../models/default.toml");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_key_and_wrong_type_name_the_line() {
        let e = SceneFile::parse("[render]\nspp = 4\nspq = 3\n", Path::new("s.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("s.toml:3: invalid scene: unknown field `spq`"),
            "{e}"
        );
        let e = SceneFile::parse("[render]\n\nspp = \"many\"\n", Path::new("s.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("s.toml:3:"), "{e}");
    }

    /// Every vector key takes exactly three numbers, with the line of the array in the error.
    #[test]
    fn vectors_of_the_wrong_length_name_the_line() {
        for (table, key) in [
            ("[background]", "color"),
            ("[camera]", "origin"),
            ("[camera]", "target"),
            ("[camera]", "up"),
            ("[sun]\nirradiance = [1, 1, 1]", "direction"),
            ("[sun]\ndirection = [1, 1, 1]", "irradiance"),
            ("[[material]]\nname = \"m\"", "kd"),
            ("[[material]]\nname = \"m\"", "ks"),
            ("[[material]]\nname = \"m\"", "ke"),
            ("[[mesh]]\npath = \"m.obj\"", "translate"),
            ("[[mesh]]\npath = \"m.obj\"", "rotate"),
            ("[[mesh]]\npath = \"m.obj\"", "scale"),
            ("[[sphere]]\nradius = 1\nmaterial = \"m\"", "center"),
            (
                "[[quad]]\nedge1 = [1, 0, 0]\nedge2 = [0, 1, 0]\nmaterial = \"m\"",
                "corner",
            ),
            (
                "[[quad]]\ncorner = [1, 0, 0]\nedge2 = [0, 1, 0]\nmaterial = \"m\"",
                "edge1",
            ),
        ] {
            let line = table.lines().count() + 2;
            for (value, n) in [("[1, 2, 3, 4]", 4), ("[1, 2]", 2), ("[]", 0)] {
                let text = format!("{table}\n\n{key} = {value}\n");
                let e = SceneFile::parse(&text, Path::new("s.toml"))
                    .unwrap_err()
                    .to_string();
                assert!(
                    e.starts_with(&format!(
                        "s.toml:{line}: invalid scene: invalid length {n}, expected an array of length 3"
                    )),
                    "{key} = {value}: {e}"
                );
            }
            let ok = format!("{table}\n{key} = [1, 2, 3]\n");
            assert!(SceneFile::parse(&ok, Path::new("s.toml")).is_ok(), "{ok}");
        }
        let s = SceneFile::parse(
            "[[mesh]]\npath = \"a\"\nscale = 2\n[[mesh]]\npath = \"b\"\nscale = 0.5\n[[mesh]]\npath = \"c\"\nscale = [1, 2, 3]\n",
            Path::new("s.toml"),
        )
        .unwrap();
        let scales: Vec<_> = s.meshes.iter().map(|m| format!("{:?}", m.scale)).collect();
        assert_eq!(
            scales,
            ["Uniform(2.0)", "Uniform(0.5)", "PerAxis([1.0, 2.0, 3.0])"]
        );
        let e = SceneFile::parse(
            "[[mesh]]\npath = \"a\"\nscale = \"big\"\n",
            Path::new("s.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("expected a number or an array of length 3"),
            "{e}"
        );
    }

    #[test]
    fn material_values_are_checked_as_in_mtl_files_at_their_line() {
        for (line, want) in [
            (
                "ke = [inf, 0, 0]",
                "colours must be finite and non-negative, found [inf, 0, 0]",
            ),
            (
                "ke = [1e39, 0, 0]",
                "colours must be finite and non-negative, found [inf, 0, 0]",
            ),
            (
                "ke = [-1, 0, 0]",
                "colours must be finite and non-negative, found [-1, 0, 0]",
            ),
            (
                "kd = [nan, 0.5, 0.5]",
                "colours must be finite and non-negative, found [NaN",
            ),
            (
                "ks = [0, -0.5, 0]",
                "colours must be finite and non-negative",
            ),
            (
                "ni = 0",
                "ni must be a positive index of refraction, found 0",
            ),
            (
                "ni = nan",
                "ni must be a positive index of refraction, found NaN",
            ),
            ("d = 1.5", "d (dissolve) must be in [0, 1], found 1.5"),
        ] {
            let text = format!("[[material]]\nname = \"a\"\n{line}\n");
            let e = SceneFile::parse(&text, Path::new("s.toml"))
                .unwrap_err()
                .to_string();
            assert!(e.starts_with("s.toml:3: invalid scene: "), "{line}: {e}");
            assert!(e.contains(want), "{line}: {e}");
        }
        let ok =
            "[[material]]\nname = \"a\"\nke = [3, 0, 0]\nkd = [0.5, 0.5, 0.5]\nni = 1.5\nd = 1\n";
        let m = &SceneFile::parse(ok, Path::new("s.toml")).unwrap().materials[0];
        assert_eq!(
            (m.ke, m.ni, m.d),
            (Some([3.0, 0.0, 0.0]), Some(1.5), Some(1.0))
        );
        assert_eq!(m.ks, None);
    }

    #[test]
    fn default_scene_parses() {
        let s = SceneFile::parse(DEFAULT_SCENE, Path::new("default")).unwrap();
        assert!(!s.spheres.is_empty());
    }
}
