//! Reading input files (scenes, meshes, MTL and MPML libraries, environment maps): only regular
//! files, and text that is not UTF-8 reported at its line.

use crate::error::{Error, Result};
use std::path::Path;

/// Refuses a path that is not a regular file (after following symlinks), before it is opened:
/// opening a FIFO blocks until a writer appears (for ever, if none does), and a device such as
/// `/dev/zero` would be read until memory runs out. `kind` names what the file should be
/// ("a mesh file", "an environment map").
pub(crate) fn check_regular_file(path: &Path, kind: &str) -> Result<()> {
    let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
    if meta.is_file() {
        return Ok(());
    }
    let what = if meta.is_dir() {
        "a folder"
    } else {
        "not a regular file"
    };
    Err(Error::parse(path, None, format!("{what}, not {kind}")))
}

/// The whole content of a regular file ([`check_regular_file`]).
pub(crate) fn read_bytes(path: &Path, kind: &str) -> Result<Vec<u8>> {
    check_regular_file(path, kind)?;
    std::fs::read(path).map_err(|e| Error::io(path, e))
}

/// `bytes` as UTF-8 text, or an error naming the file and the line of the first invalid byte.
pub(crate) fn utf8(path: &Path, bytes: Vec<u8>) -> Result<String> {
    String::from_utf8(bytes).map_err(|e| {
        let bytes = e.as_bytes();
        let at = e.utf8_error().valid_up_to();
        let line = 1 + bytes[..at].iter().filter(|&&b| b == b'\n').count();
        Error::parse(
            path,
            Some(line),
            format!("not UTF-8 text (the byte 0x{:02X})", bytes[at]),
        )
    })
}

/// The content of a regular text file: [`read_bytes`], then [`utf8`].
pub(crate) fn read_text(path: &Path, kind: &str) -> Result<String> {
    utf8(path, read_bytes(path, kind)?)
}

/// 1-based line numbers of byte offsets in a text, each found by a binary search in the
/// offsets of its line breaks (counting the breaks before an offset anew for every element of
/// a large file would take time quadratic in its size).
pub(crate) struct LineIndex {
    breaks: Vec<usize>,
}

impl LineIndex {
    pub(crate) fn new(text: &str) -> LineIndex {
        LineIndex {
            breaks: text
                .bytes()
                .enumerate()
                .filter(|&(_, b)| b == b'\n')
                .map(|(i, _)| i)
                .collect(),
        }
    }

    /// The line of byte `offset`: one more than the number of line breaks before it.
    pub(crate) fn line(&self, offset: usize) -> usize {
        1 + self.breaks.partition_point(|&b| b < offset)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_index_counts_the_breaks_before_an_offset() {
        let text = "a\nbc\n\nd";
        let index = LineIndex::new(text);
        let slow = |o: usize| 1 + text[..o].matches('\n').count();
        for o in 0..=text.len() {
            assert_eq!(index.line(o), slow(o), "offset {o}");
        }
        assert_eq!(index.line(100), 4);
    }

    #[test]
    fn invalid_utf8_names_its_line() {
        let e = utf8(Path::new("t.txt"), b"ok\nok\nbad \xe9\n".to_vec())
            .unwrap_err()
            .to_string();
        assert_eq!(e, "t.txt:3: not UTF-8 text (the byte 0xE9)");
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_is_refused_without_blocking() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("pipe.exr");
        let made = std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap();
        assert!(made.success());
        let e = read_bytes(&fifo, "an environment map")
            .unwrap_err()
            .to_string();
        assert!(
            e.ends_with("pipe.exr: not a regular file, not an environment map"),
            "{e}"
        );
    }
}
