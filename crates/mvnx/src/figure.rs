//! The REBA trace figure: score over time, coloured by risk band (the thesis's Figure of Appendix I).

use figures::plotters::coord::Shift;
use figures::plotters::prelude::*;
use figures::{Figure, FigureError, draw_error, palette};

/// A REBA trace to draw: one `(time_s, score)` per frame, in time order.
///
/// Long traces are drawn as at most [`RebaTrace::MAX_COLUMNS`] columns, each
/// spanning the lowest to the highest score of its frames and coloured by
/// the highest, so no peak is lost.
#[derive(Debug, Clone, Default)]
pub struct RebaTrace {
    /// Title above the plot.
    pub title: String,
    /// Frames as (seconds, REBA 1..=15).
    pub points: Vec<(f32, u8)>,
}

impl RebaTrace {
    /// Columns drawn at most.
    pub const MAX_COLUMNS: usize = 2000;

    /// Min–max columns of the trace: (start s, end s, min, max).
    fn columns(&self) -> Vec<(f32, f32, u8, u8)> {
        let n = self.points.len();
        let per = n.div_ceil(Self::MAX_COLUMNS).max(1);
        self.points
            .chunks(per)
            .map(|chunk| {
                let min = chunk.iter().map(|p| p.1).min().unwrap_or(0);
                let max = chunk.iter().map(|p| p.1).max().unwrap_or(0);
                (chunk[0].0, chunk[chunk.len() - 1].0, min, max)
            })
            .collect()
    }
}

impl Figure for RebaTrace {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), FigureError> {
        root.fill(&WHITE).map_err(draw_error)?;
        let t0 = self.points.first().map_or(0.0, |p| p.0);
        let t1 = self.points.last().map_or(1.0, |p| p.0).max(t0 + 1e-3);
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(44)
            .build_cartesian_2d(t0..t1, 0f32..15.5f32)
            .map_err(draw_error)?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc("REBA score")
            .y_labels(16)
            .y_label_formatter(&|v| format!("{v:.0}"))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(draw_error)?;
        // Light background bands: 1, 2–3, 4–7, 8–10, 11–15.
        for (lo, hi, score) in [
            (0.5f32, 1.5f32, 1u8),
            (1.5, 3.5, 2),
            (3.5, 7.5, 4),
            (7.5, 10.5, 8),
            (10.5, 15.5, 11),
        ] {
            let colour = palette::reba(score).mix(0.12);
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(t0, lo), (t1, hi)],
                    colour.filled(),
                )))
                .map_err(draw_error)?;
        }
        let columns = self.columns();
        #[allow(clippy::cast_precision_loss, reason = "at most MAX_COLUMNS columns")]
        let width = (t1 - t0) / columns.len().max(1) as f32;
        chart
            .draw_series(columns.iter().map(|&(a, b, min, max)| {
                Rectangle::new(
                    [
                        (a, f32::from(min) - 0.25),
                        (b.max(a + width), f32::from(max) + 0.25),
                    ],
                    palette::reba(max).filled(),
                )
            }))
            .map_err(draw_error)?;
        for (label, score) in [
            ("negligible (1)", 1u8),
            ("low (2-3)", 2),
            ("medium (4-7)", 4),
            ("high (8-10)", 8),
            ("very high (11-15)", 11),
        ] {
            let colour = palette::reba(score);
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(t0, -1.0), (t0, -1.0)],
                    colour.filled(),
                )))
                .map_err(draw_error)?
                .label(label)
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 10, y + 5)], colour.filled())
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(draw_error)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_traces_keep_their_peaks_in_few_columns() {
        let mut trace = RebaTrace::default();
        for i in 0..10_000u32 {
            #[allow(clippy::cast_precision_loss, reason = "small test values")]
            let t = i as f32 / 60.0;
            trace.points.push((t, if i == 7_777 { 12 } else { 3 }));
        }
        let columns = trace.columns();
        assert!(columns.len() <= RebaTrace::MAX_COLUMNS);
        assert_eq!(columns.iter().map(|c| c.3).max(), Some(12));
        let svg = figures::render_svg(&trace, (640, 360)).unwrap();
        assert!(svg.contains("REBA score"));
    }
}
