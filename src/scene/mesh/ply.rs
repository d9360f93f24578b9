//! PLY meshes (Stanford's Polygon File Format), read through `ply-rs-bw`: ASCII and binary
//! (little and big endian).
//!
//! - `vertex`: `x`, `y`, `z` (required); `nx`, `ny`, `nz` (normals, used when all three are
//!   there); texture coordinates under the first pair of names present of `u`/`v`, `s`/`t`,
//!   `texture_u`/`texture_v`, `texture_s`/`texture_t`, kept as stored (Mitsuba 3's
//!   `flip_tex_coords` default for PLY). Any scalar type, integer or float.
//! - `face`: a list `vertex_indices` (or `vertex_index`) of an integer type; polygons are
//!   fan-triangulated.
//! - Other elements and properties are skipped.
//!
//! Every malformed file is a one-line error naming the file (and, for text data, the line):
//! counts are checked against the file's size before anything is read, so a header that
//! declares billions of elements allocates nothing.

use super::LoadedMesh;
use crate::error::{Error, Result};
use glam::{Vec2, Vec3};
use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{
    BeginList, ElementDef, Encoding, Header, Property, PropertyAccess, PropertyAccessResult,
    PropertyType, ScalarType,
};
use std::path::Path;

/// The names a vertex's texture coordinates go by, in order of preference.
const UV_NAMES: [[&str; 2]; 4] = [
    ["u", "v"],
    ["s", "t"],
    ["texture_u", "texture_v"],
    ["texture_s", "texture_t"],
];

/// The names of a face's vertex index list, in order of preference.
const INDEX_NAMES: [&str; 2] = ["vertex_indices", "vertex_index"];

/// Loads a PLY mesh (see the module docs).
pub fn load_ply(path: &Path) -> Result<LoadedMesh> {
    let bytes = crate::input::read_bytes(path, "a mesh file")?;
    let mut reader = Reader::new(bytes.as_slice());
    let header = Parser::<Skip>::new()
        .read_header(&mut reader)
        .map_err(|e| {
            // The parser's message for a line its grammar refuses prints the grammar.
            let what = match (e.kind(), e.line()) {
                (std::io::ErrorKind::InvalidInput, Some(1)) => {
                    format!(
                        "the file does not start with 'ply' (found '{}')",
                        quoted(&bytes, 1)
                    )
                }
                (std::io::ErrorKind::InvalidInput, Some(l)) => {
                    format!("cannot read '{}'", quoted(&bytes, l))
                }
                _ => one_line(&e),
            };
            Error::parse(path, e.line(), format!("invalid PLY header: {what}"))
        })?;
    let header_text = &bytes[..bytes.len() - reader.get_ref().len()];
    let layout = Layout::of(path, &header, header_text, reader.get_ref().len())?;
    let text = header.encoding == Encoding::Ascii;

    let (mut vertices, mut faces) = (Vec::new(), Vec::new());
    let (mut vertex_line, mut face_line) = (0, 0);
    for element in header.elements.values() {
        let first_line = reader.line().max(1);
        let err = |e: ply_rs_bw::parser::ParseError| {
            let line = e.line().filter(|_| text);
            let what = if e.kind() == std::io::ErrorKind::UnexpectedEof {
                format!(
                    "the file ends before the {} '{}' elements the header declares",
                    element.count, element.name
                )
            } else {
                let k = line.map_or(0, |l| l.saturating_sub(first_line));
                let bad = line.and_then(|l| bad_word(&bytes, l));
                let message = one_line(&e);
                match bad {
                    Some(word) => format!("{} {k}: {word}", element.name),
                    None if text && message.contains(", but found ") => {
                        format!(
                            "{} {k}: fewer values than the header declares",
                            element.name
                        )
                    }
                    None => format!("invalid '{}' data: {message}", element.name),
                }
            };
            Error::parse(path, line, what)
        };
        match element.name.as_str() {
            "vertex" => {
                vertex_line = first_line;
                vertices = Parser::<PlyVertex>::new()
                    .read_payload_for_element(&mut reader, element, &header)
                    .map_err(err)?;
            }
            "face" => {
                face_line = first_line;
                faces = Parser::<PlyFace>::new()
                    .read_payload_for_element(&mut reader, element, &header)
                    .map_err(err)?;
            }
            _ => {
                Parser::<Skip>::new()
                    .read_payload_for_element(&mut reader, element, &header)
                    .map_err(err)?;
            }
        }
    }
    // Text data has one element a line; binary data has no lines to name.
    let line = |first: usize, k: usize| text.then_some(first + k);

    let mut mesh = LoadedMesh::default();
    mesh.positions.reserve(vertices.len());
    for (k, v) in vertices.iter().enumerate() {
        let p = Vec3::from(v.p);
        let n = Vec3::from(v.n);
        let uv = layout.uv.map_or(Vec2::ZERO, |i| Vec2::from(v.uv[i]));
        // An f64 beyond the range of f32 arrives here as ±∞.
        let bad = if !p.is_finite() {
            Some("position")
        } else if layout.normals && !n.is_finite() {
            Some("normal")
        } else if !uv.is_finite() {
            Some("texture coordinate")
        } else {
            None
        };
        if let Some(what) = bad {
            return Err(Error::parse(
                path,
                line(vertex_line, k),
                format!("vertex {k}: the {what} is not finite (NaN, infinite or beyond f32)"),
            ));
        }
        mesh.positions.push(p);
        if layout.normals {
            mesh.normals.push(n);
        }
        if layout.uv.is_some() {
            mesh.uvs.push(uv);
        }
    }
    let nv = mesh.positions.len();
    for (k, f) in faces.iter().enumerate() {
        let at = line(face_line, k);
        let n = f.len();
        if n < 3 {
            return Err(Error::parse(
                path,
                at,
                format!("face {k}: a face needs at least 3 vertices, found {n}"),
            ));
        }
        if let Some(i) = f.indices().find(|i| !(0..nv as i64).contains(i)) {
            return Err(Error::parse(
                path,
                at,
                format!("face {k}: vertex index {i} is out of range 0..{nv}"),
            ));
        }
        // In range, so each fits a u32.
        let mut idx = f.indices().map(|i| i as u32);
        let (Some(first), Some(mut prev)) = (idx.next(), idx.next()) else {
            continue;
        };
        for i in idx {
            mesh.indices.push([first, prev, i]);
            mesh.triangle_materials.push(None);
            prev = i;
        }
    }
    if mesh.indices.is_empty() {
        return Err(Error::parse(
            path,
            None,
            "the file has no faces (`element face` with a vertex_indices list), only points",
        ));
    }
    Ok(mesh)
}

/// What the header says about the vertices and faces, checked against the data's size.
struct Layout {
    /// Whether the vertices have normals.
    normals: bool,
    /// The index in [`UV_NAMES`] of the vertices' texture coordinates, if they have them.
    uv: Option<usize>,
}

impl Layout {
    /// Checks the header's elements (a vertex element with scalar `x`, `y`, `z`; a face element
    /// with an integer index list) and that the data, `data_len` bytes, can hold the elements
    /// it declares: with at least 1 byte an element, so a count past the file size is refused
    /// before the parser loops over it.
    fn of(path: &Path, header: &Header, header_text: &[u8], data_len: usize) -> Result<Layout> {
        let element_line = |name: &str| header_line(header_text, &["element", name]);
        let mut need = 0usize;
        for e in header.elements.values() {
            let least = element_size(e, header.encoding).max(1);
            need = need.saturating_add(e.count.saturating_mul(least));
            if need > data_len {
                return Err(Error::parse(
                    path,
                    element_line(&e.name),
                    format!(
                        "the header declares {} '{}' elements, which with those before them need at least {need} bytes: the file has {data_len} after its header",
                        e.count, e.name
                    ),
                ));
            }
        }
        let Some(vertex) = header.elements.get("vertex") else {
            return Err(Error::parse(
                path,
                None,
                "the header has no `element vertex`",
            ));
        };
        if vertex.count > u32::MAX as usize {
            return Err(Error::parse(
                path,
                element_line("vertex"),
                format!("{} vertices: more than 2^32", vertex.count),
            ));
        }
        let scalar = |name: &str| {
            vertex
                .properties
                .get(name)
                .is_some_and(|p| matches!(p.data_type, PropertyType::Scalar(_)))
        };
        if let Some(c) = ["x", "y", "z"].into_iter().find(|c| !scalar(c)) {
            return Err(Error::parse(
                path,
                element_line("vertex"),
                format!("the vertex element has no scalar property `{c}`"),
            ));
        }
        let normals = ["nx", "ny", "nz"].into_iter().all(scalar);
        let uv = UV_NAMES
            .iter()
            .position(|pair| pair.iter().all(|c| scalar(c)));
        if let Some(face) = header.elements.get("face") {
            let list = INDEX_NAMES
                .iter()
                .find_map(|name| face.properties.get(*name));
            let integer = |t: &ScalarType| !matches!(t, ScalarType::Float | ScalarType::Double);
            match list.map(|p| &p.data_type) {
                Some(PropertyType::List(count, item)) if integer(count) && integer(item) => {}
                Some(_) => {
                    return Err(Error::parse(
                        path,
                        element_line("face"),
                        "the face's vertex_indices must be a list of integers",
                    ))
                }
                None => {
                    return Err(Error::parse(
                        path,
                        element_line("face"),
                        "the face element has no vertex_indices (or vertex_index) list",
                    ))
                }
            }
        }
        Ok(Layout { normals, uv })
    }
}

/// The fewest bytes one element of `e` takes: in binary its scalars' sizes and its lists'
/// counts; in text 2 a value (a digit and a separator).
fn element_size(e: &ElementDef, encoding: Encoding) -> usize {
    e.properties
        .values()
        .map(|p| match (encoding, &p.data_type) {
            (Encoding::Ascii, _) => 2,
            (_, PropertyType::Scalar(t) | PropertyType::List(t, _)) => scalar_size(t),
        })
        .sum()
}

/// The size in bytes of a PLY scalar type.
fn scalar_size(t: &ScalarType) -> usize {
    match t {
        ScalarType::Char | ScalarType::UChar => 1,
        ScalarType::Short | ScalarType::UShort => 2,
        ScalarType::Int | ScalarType::UInt | ScalarType::Float => 4,
        ScalarType::Double => 8,
    }
}

/// The 1-based line of the header that starts with `words` (`element vertex`), if any.
fn header_line(header: &[u8], words: &[&str]) -> Option<usize> {
    header
        .split(|&b| b == b'\n')
        .position(|l| {
            let mut line = l.split(u8::is_ascii_whitespace).filter(|w| !w.is_empty());
            words.iter().all(|w| line.next() == Some(w.as_bytes()))
        })
        .map(|i| i + 1)
}

/// Line `line` (1-based) of a file, trimmed and cut to a length fit to quote.
fn quoted(bytes: &[u8], line: usize) -> String {
    let text = bytes
        .split(|&b| b == b'\n')
        .nth(line.saturating_sub(1))
        .unwrap_or(&[]);
    String::from_utf8_lossy(text)
        .trim()
        .chars()
        .take(60)
        .collect()
}

/// What is wrong with the first word of line `line` (1-based) of a text PLY file that is not
/// a number, if one is not: the parser's own message quotes its grammar.
fn bad_word(bytes: &[u8], line: usize) -> Option<String> {
    let text = bytes.split(|&b| b == b'\n').nth(line.checked_sub(1)?)?;
    let text = String::from_utf8_lossy(text);
    let number = |w: &str| {
        let digits = w.trim_start_matches(['-', '+']);
        digits.starts_with(|c: char| c.is_ascii_digit() || c == '.') && w.parse::<f64>().is_ok()
    };
    let word = text.split_whitespace().find(|w| !number(w))?;
    let finite = word.parse::<f64>().is_ok();
    let word: String = word.chars().take(40).collect();
    Some(if finite {
        format!("'{word}' is not a finite number")
    } else {
        format!("'{word}' is not a number")
    })
}

/// A parser's message on one line, without its own line prefix and cut to a readable length
/// (it quotes the offending line, which may be long).
fn one_line(e: &ply_rs_bw::parser::ParseError) -> String {
    let text = e.to_string();
    let text = match e.line() {
        Some(l) => text
            .strip_prefix(&format!("Line {l}: "))
            .unwrap_or(&text)
            .to_string(),
        None => text,
    };
    let words: Vec<&str> = text.split_whitespace().collect();
    let mut out = words.join(" ");
    const MAX: usize = 200;
    if out.len() > MAX {
        let cut = (0..=MAX)
            .rev()
            .find(|&i| out.is_char_boundary(i))
            .unwrap_or(0);
        out.truncate(cut);
        out.push('…');
    }
    out
}

/// One vertex as read: every property of a known name is kept, in `f32` (the lists of
/// [`UV_NAMES`] each in a slot of `uv`, so that the header's choice picks one afterwards).
#[derive(Debug, Clone, Copy, Default)]
struct PlyVertex {
    p: [f32; 3],
    n: [f32; 3],
    uv: [[f32; 2]; UV_NAMES.len()],
}

impl PlyVertex {
    fn set(&mut self, name: &str, value: f32) -> PropertyAccessResult {
        let slot = match name {
            "x" => &mut self.p[0],
            "y" => &mut self.p[1],
            "z" => &mut self.p[2],
            "nx" => &mut self.n[0],
            "ny" => &mut self.n[1],
            "nz" => &mut self.n[2],
            _ => {
                let found = UV_NAMES.iter().enumerate().find_map(|(i, pair)| {
                    pair.iter().position(|c| *c == name).map(|axis| (i, axis))
                });
                match found {
                    Some((i, axis)) => &mut self.uv[i][axis],
                    None => return PropertyAccessResult::Ignored,
                }
            }
        };
        *slot = value;
        PropertyAccessResult::Set
    }
}

impl PropertyAccess for PlyVertex {
    fn new() -> Self {
        Self::default()
    }
    fn set_float(&mut self, name: &str, value: f32) -> PropertyAccessResult {
        self.set(name, value)
    }
    fn set_double(&mut self, name: &str, value: f64) -> PropertyAccessResult {
        self.set(name, value as f32)
    }
    /// The integer types (and lists, which no property of a vertex that is used can be).
    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        match property.to_f32_lossy() {
            Some(value) => self.set(name, value),
            None => PropertyAccessResult::Ignored,
        }
    }
}

/// One face as read: its vertex indices, in `int` for the signed types and the small unsigned
/// ones, in `uint` for `uint` (one of the two is empty). The parser fills `int` and `uint`
/// lists in place, without a temporary vector.
#[derive(Debug, Clone, Default)]
struct PlyFace {
    int: Vec<i32>,
    uint: Vec<u32>,
}

impl PlyFace {
    fn set<T: Copy + Into<i32>>(&mut self, name: &str, list: &[T]) -> PropertyAccessResult {
        if !INDEX_NAMES.contains(&name) {
            return PropertyAccessResult::Ignored;
        }
        self.int.clear();
        self.int.extend(list.iter().map(|&i| i.into()));
        PropertyAccessResult::Set
    }

    fn len(&self) -> usize {
        self.int.len() + self.uint.len()
    }

    /// The indices, signed so that a negative one can be reported.
    fn indices(&self) -> impl Iterator<Item = i64> + '_ {
        let int = self.int.iter().map(|&i| i64::from(i));
        int.chain(self.uint.iter().map(|&i| i64::from(i)))
    }
}

impl PropertyAccess for PlyFace {
    fn new() -> Self {
        Self::default()
    }
    fn begin_list_int(&mut self, name: &str, _len: usize) -> BeginList<'_, i32> {
        if INDEX_NAMES.contains(&name) {
            BeginList::Fill(&mut self.int)
        } else {
            BeginList::UseSetter
        }
    }
    fn begin_list_uint(&mut self, name: &str, _len: usize) -> BeginList<'_, u32> {
        if INDEX_NAMES.contains(&name) {
            BeginList::Fill(&mut self.uint)
        } else {
            BeginList::UseSetter
        }
    }
    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        match property {
            Property::ListChar(l) => self.set(name, &l),
            Property::ListUChar(l) => self.set(name, &l),
            Property::ListShort(l) => self.set(name, &l),
            Property::ListUShort(l) => self.set(name, &l),
            Property::ListInt(l) => self.set(name, &l),
            Property::ListUInt(l) if INDEX_NAMES.contains(&name) => {
                self.uint = l;
                PropertyAccessResult::Set
            }
            _ => PropertyAccessResult::Ignored,
        }
    }
}

/// An element that keeps nothing (the header's other elements).
#[derive(Debug, Clone, Copy, Default)]
struct Skip;

impl PropertyAccess for Skip {
    fn new() -> Self {
        Skip
    }
}
