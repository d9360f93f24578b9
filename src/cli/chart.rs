//! Charts (PNG, through `plotters`) for the bench and experiment commands.
//!
//! Text is drawn with the DejaVu Sans font embedded in the binary (`models/fonts/`, Bitstream
//! Vera licence), so charts need no system font library.

use specula::error::{Error, Result};
use std::path::Path;
use std::sync::Once;

/// DejaVu Sans (Bitstream Vera licence; see `models/fonts/LICENSE`).
const DEJAVU_SANS: &[u8] = include_bytes!("../../models/fonts/DejaVuSans.ttf");

/// The font family name charts use.
pub const FONT: &str = "sans-serif";

/// Text sizes of the charts, pixels: titles, subtitles, panel captions, tick and value labels,
/// axis descriptions. All even on purpose: plotters 0.3.7 puts each glyph at
/// `(size / 2 + top) as i32`, which rounds toward zero, so at an odd size glyphs reaching above
/// the middle of the line move down half a pixel and the others up half a pixel — the decimal
/// point of "48.9" sat a pixel above the digits' baseline and read as "48·9".
pub const TITLE: u32 = 18;
pub const SUBTITLE: u32 = 14;
pub const CAPTION: u32 = 16;
pub const LABEL: u32 = 12;
pub const AXIS: u32 = 12;

/// Registers the embedded font with plotters (once per process).
pub fn init_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded font is a valid TTF (checked by a test), so this cannot fail.
        let _ =
            plotters::style::register_font(FONT, plotters::style::FontStyle::Normal, DEJAVU_SANS);
    });
}

/// Draws a chart into a `width × height` RGB image with `draw` and writes it to `path` as a
/// PNG, through a temporary file renamed into place.
pub fn write_png_chart<F>(path: &Path, width: u32, height: u32, draw: F) -> Result<()>
where
    F: FnOnce(
        &plotters::drawing::DrawingArea<
            plotters::prelude::BitMapBackend<'_>,
            plotters::coord::Shift,
        >,
    ) -> std::result::Result<(), String>,
{
    init_fonts();
    let mut buf = vec![0u8; width as usize * height as usize * 3];
    {
        let backend = plotters::prelude::BitMapBackend::with_buffer(&mut buf, (width, height));
        let root = plotters::prelude::IntoDrawingArea::into_drawing_area(backend);
        root.fill(&plotters::style::WHITE)
            .map_err(|e| Error::invalid(format!("{}: {e}", path.display())))?;
        draw(&root).map_err(|e| {
            Error::invalid(format!("{}: cannot draw the chart: {e}", path.display()))
        })?;
        root.present()
            .map_err(|e| Error::invalid(format!("{}: {e}", path.display())))?;
    }
    let pixels: Vec<glam::Vec3> = buf
        .chunks_exact(3)
        .map(|c| {
            // Back to linear so that the film writer's sRGB encoding reproduces the bytes.
            let lin = |b: u8| specula::film::srgb_decode(b as f32 / 255.0);
            glam::Vec3::new(lin(c[0]), lin(c[1]), lin(c[2]))
        })
        .collect();
    specula::film::write_image(
        path,
        width,
        height,
        &pixels,
        specula::film::PngOptions::default(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use plotters::prelude::*;

    #[test]
    fn a_chart_with_text_is_written() {
        let dir = std::env::temp_dir().join(format!("specula-chart-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("c.png");
        write_png_chart(&path, 320, 200, |root| {
            let mut chart = ChartBuilder::on(root)
                .caption("test", (FONT, 20))
                .margin(5)
                .x_label_area_size(20)
                .y_label_area_size(30)
                .build_cartesian_2d(0f32..1f32, 0f32..1f32)
                .map_err(|e| e.to_string())?;
            chart.configure_mesh().draw().map_err(|e| e.to_string())?;
            chart
                .draw_series(LineSeries::new([(0.0, 0.0), (1.0, 1.0)], &RED))
                .map_err(|e| e.to_string())?;
            Ok(())
        })
        .unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (320, 200));
        // Some dark (text/axis) pixels and some red (line) pixels exist.
        assert!(img
            .pixels()
            .any(|p| p.0[0] < 80 && p.0[1] < 80 && p.0[2] < 80));
        assert!(img.pixels().any(|p| p.0[0] > 200 && p.0[1] < 60));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// The lowest inked row of `text` drawn alone at `(4, 4)`.
    fn bottom_row(text: &str, size: u32) -> usize {
        init_fonts();
        let (w, h) = (64usize, 48usize);
        let mut buf = vec![255u8; w * h * 3];
        {
            let root =
                BitMapBackend::with_buffer(&mut buf, (w as u32, h as u32)).into_drawing_area();
            root.draw(&Text::new(text, (4, 4), (FONT, size).into_font()))
                .unwrap();
            root.present().unwrap();
        }
        (0..h)
            .rev()
            .find(|&y| (0..w).any(|x| buf[(y * w + x) * 3] < 200))
            .expect("some ink")
    }

    /// At every text size the charts use, a full stop sits on the digits' baseline (see
    /// [`LABEL`]); at 11 px it did not.
    #[test]
    fn full_stops_sit_on_the_baseline() {
        for size in [TITLE, SUBTITLE, CAPTION, LABEL, AXIS] {
            assert_eq!(bottom_row(".", size), bottom_row("4", size), "{size} px");
        }
        assert_ne!(
            bottom_row(".", 11),
            bottom_row("4", 11),
            "the odd-size offset"
        );
    }
}
