#![doc = include_str!("../README.md")]

use std::path::{Path, PathBuf};
use std::sync::Once;

pub use plotters;
use plotters::coord::Shift;
use plotters::prelude::*;

/// The embedded font (DejaVu Sans, see `fonts/DejaVu-LICENSE.txt`).
const FONT_TTF: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

/// Errors from drawing or writing a figure.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FigureError {
    /// The plotting backend refused a drawing operation.
    #[error("cannot draw figure: {0}")]
    Draw(String),
    /// The PNG encoder failed.
    #[error("cannot encode PNG {path}: {message}")]
    Encode {
        /// The PNG file being written.
        path: PathBuf,
        /// What the encoder said.
        message: String,
    },
    /// Writing an output file failed.
    #[error(transparent)]
    Output(#[from] output_set::OutputError),
}

/// Converts a plotters drawing error into a [`FigureError`].
#[allow(
    clippy::needless_pass_by_value,
    reason = "used as `map_err(draw_error)`, which passes by value"
)]
pub fn draw_error<E: std::error::Error + Send + Sync>(
    error: DrawingAreaErrorKind<E>,
) -> FigureError {
    FigureError::Draw(error.to_string())
}

/// A figure that can be drawn on any plotters backend.
pub trait Figure {
    /// Draws the whole figure on `root`.
    ///
    /// # Errors
    /// Returns [`FigureError::Draw`] when the backend fails.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), FigureError>;
}

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is compiled in and known to parse; a failure would only make text invisible.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT_TTF);
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, FONT_TTF);
    });
}

/// Renders `figure` to an SVG string.
///
/// # Errors
/// Returns [`FigureError::Draw`] when drawing fails.
pub fn render_svg(figure: &impl Figure, size_px: (u32, u32)) -> Result<String, FigureError> {
    register_font();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size_px).into_drawing_area();
        figure.draw(&root)?;
        root.present().map_err(draw_error)?;
    }
    Ok(svg)
}

/// Renders `figure` to PNG bytes (8-bit RGB).
///
/// # Errors
/// Returns [`FigureError::Draw`] or [`FigureError::Encode`].
pub fn render_png(figure: &impl Figure, size_px: (u32, u32)) -> Result<Vec<u8>, FigureError> {
    register_font();
    let (width, height) = size_px;
    let mut rgb = vec![0u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size_px).into_drawing_area();
        figure.draw(&root)?;
        root.present().map_err(draw_error)?;
    }
    let mut bytes = Vec::new();
    let encode_error = |e: png::EncodingError| FigureError::Encode {
        path: PathBuf::from("<memory>"),
        message: e.to_string(),
    };
    {
        let mut encoder = png::Encoder::new(&mut bytes, width, height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(encode_error)?;
        writer.write_image_data(&rgb).map_err(encode_error)?;
    }
    Ok(bytes)
}

/// Renders `figure` to `<path_stem>.svg` and `<path_stem>.png` and adds both to `outputs`.
///
/// Returns the two paths.
///
/// # Errors
/// Returns a [`FigureError`] when drawing, encoding or staging fails; nothing is added then.
pub fn add_svg_and_png(
    outputs: &mut output_set::OutputSet,
    figure: &impl Figure,
    path_stem: &Path,
    size_px: (u32, u32),
) -> Result<(PathBuf, PathBuf), FigureError> {
    let svg_path = path_stem.with_extension("svg");
    let png_path = path_stem.with_extension("png");
    let svg = render_svg(figure, size_px)?;
    let png = render_png(figure, size_px).map_err(|e| match e {
        FigureError::Encode { message, .. } => FigureError::Encode {
            path: png_path.clone(),
            message,
        },
        other => other,
    })?;
    outputs.write(&svg_path, svg.as_bytes())?;
    outputs.write(&png_path, &png)?;
    Ok((svg_path, png_path))
}

/// The thesis's colours for the REBA risk bands (1, 2–3, 4–7, 8–10, 11+) and for RULA scores.
pub mod palette {
    use plotters::style::RGBColor;

    /// Negligible risk (REBA 1), RULA 1.
    pub const GOOD: RGBColor = RGBColor(46, 160, 67);
    /// Low risk (REBA 2–3), RULA 2.
    pub const LOW: RGBColor = RGBColor(160, 200, 60);
    /// Medium risk (REBA 4–7), RULA 3–4.
    pub const MEDIUM: RGBColor = RGBColor(240, 190, 40);
    /// High risk (REBA 8–10), RULA 5–6.
    pub const HIGH: RGBColor = RGBColor(240, 120, 30);
    /// Very high risk (REBA 11–15), RULA 7+.
    pub const VERY_HIGH: RGBColor = RGBColor(210, 40, 40);

    /// Colour of a REBA score's risk band.
    #[must_use]
    pub fn reba(score: u8) -> RGBColor {
        match score {
            0..=1 => GOOD,
            2..=3 => LOW,
            4..=7 => MEDIUM,
            8..=10 => HIGH,
            _ => VERY_HIGH,
        }
    }

    /// Colour of a RULA score (grand score 1..7 or arm-only 1..9).
    #[must_use]
    pub fn rula(score: u8) -> RGBColor {
        match score {
            0..=1 => GOOD,
            2 => LOW,
            3..=4 => MEDIUM,
            5..=6 => HIGH,
            _ => VERY_HIGH,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reba_palette_follows_the_risk_bands() {
        assert_eq!(palette::reba(1), palette::GOOD);
        assert_eq!(palette::reba(3), palette::LOW);
        assert_eq!(palette::reba(4), palette::MEDIUM);
        assert_eq!(palette::reba(8), palette::HIGH);
        assert_eq!(palette::reba(11), palette::VERY_HIGH);
    }
}
