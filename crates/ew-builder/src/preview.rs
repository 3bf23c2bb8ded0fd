//! The preview figure: three orthographic views of the labelled cloud coloured by RULA
//! (as in the thesis's Fig. 3a and A.2) above the same three views of the EW mesh.
//!
//! Each panel is rasterised here (the cloud shows the lowest score along each line of
//! sight, so the RULA-1 region shows through; the mesh is z-buffered and shaded by its
//! normal), then drawn as run-length rectangles, which keeps the SVG small.

use figures::plotters::coord::Shift;
use figures::plotters::prelude::*;
use figures::{Figure, FigureError, draw_error};
use nalgebra::{Point3, Vector3};

use crate::Build;
use crate::sweep::LabelledCloud;

/// Size of the preview, pixels.
pub const SIZE_PX: (u32, u32) = (1500, 1000);
/// Raster cells per panel side.
const CELLS: usize = 160;

/// One orthographic view: which axes span the panel and which one points at the viewer.
#[derive(Debug, Clone, Copy)]
struct View {
    name: &'static str,
    horizontal: usize,
    vertical: usize,
    toward_viewer: usize,
    axis_labels: (&'static str, &'static str),
}

const VIEWS: [View; 3] = [
    View {
        name: "front (from +y)",
        horizontal: 0,
        vertical: 2,
        toward_viewer: 1,
        axis_labels: ("x [m]", "z [m]"),
    },
    View {
        name: "side (from +x)",
        horizontal: 1,
        vertical: 2,
        toward_viewer: 0,
        axis_labels: ("y [m]", "z [m]"),
    },
    View {
        name: "top (from +z)",
        horizontal: 0,
        vertical: 1,
        toward_viewer: 2,
        axis_labels: ("x [m]", "y [m]"),
    },
];

/// A raster of one panel: colour per cell, `None` for background.
type Raster = Vec<Option<RGBColor>>;

/// The preview of one build.
#[derive(Debug)]
pub struct Preview {
    title: String,
    ranges: [(f64, f64); 3],
    cloud: [Raster; 3],
    mesh: [Raster; 3],
}

/// A square window per view around the cloud, so that every panel keeps its aspect.
fn ranges(points: &[Point3<f64>]) -> [(f64, f64); 3] {
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for p in points {
        lo = lo.inf(&p.coords);
        hi = hi.sup(&p.coords);
    }
    if !lo.x.is_finite() {
        return [(-0.6, 0.6); 3];
    }
    let half = 0.5 * (hi - lo).max() * 1.05 + 1e-3;
    [0, 1, 2].map(|a| {
        let c = 0.5 * (lo[a] + hi[a]);
        (c - half, c + half)
    })
}

fn cell_of(value: f64, range: (f64, f64)) -> Option<usize> {
    let t = (value - range.0) / (range.1 - range.0);
    (0.0..1.0)
        .contains(&t)
        .then_some((t * CELLS as f64) as usize)
}

impl Preview {
    /// Rasterises the cloud (output frame) and the build's EW mesh.
    #[must_use]
    pub fn new(cloud: &LabelledCloud, build: &Build) -> Self {
        let points: Vec<Point3<f64>> = cloud
            .points_m
            .iter()
            .map(|p| build.profile.output_from_arm(p))
            .collect();
        let ranges = ranges(&points);
        let cloud_rasters = VIEWS.map(|view| {
            let mut best = vec![u8::MAX; CELLS * CELLS];
            for (p, &score) in points.iter().zip(&cloud.scores) {
                if let (Some(u), Some(v)) = (
                    cell_of(p[view.horizontal], ranges[view.horizontal]),
                    cell_of(p[view.vertical], ranges[view.vertical]),
                ) {
                    let cell = &mut best[v * CELLS + u];
                    *cell = (*cell).min(score);
                }
            }
            best.into_iter()
                .map(|s| (s != u8::MAX).then(|| figures::palette::rula(s)))
                .collect()
        });
        let vertices = &build.ew_file.vertices;
        let triangles = &build.ew_file.triangles;
        let mesh_rasters = VIEWS.map(|view| {
            let mut depth = vec![f64::NEG_INFINITY; CELLS * CELLS];
            let mut colour: Raster = vec![None; CELLS * CELLS];
            let to_cell = |p: &Point3<f64>, a: usize| {
                (p[a] - ranges[a].0) / (ranges[a].1 - ranges[a].0) * CELLS as f64
            };
            for t in triangles {
                let [a, b, c] = t.map(|i| vertices[i as usize]);
                let Some(normal) = (b - a).cross(&(c - a)).try_normalize(0.0) else {
                    continue;
                };
                // Lambert shading with the light at the viewer, slightly from above-left.
                let facing = normal[view.toward_viewer].abs();
                let shade = (0.25 + 0.75 * facing).min(1.0);
                let rgb = RGBColor(
                    (46.0 * shade) as u8 + 20,
                    (160.0 * shade) as u8 + 20,
                    (67.0 * shade) as u8 + 20,
                );
                let q = [a, b, c].map(|p| {
                    (
                        to_cell(&p, view.horizontal),
                        to_cell(&p, view.vertical),
                        p[view.toward_viewer],
                    )
                });
                let (u0, u1) = (
                    q.iter().map(|p| p.0).fold(f64::INFINITY, f64::min),
                    q.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max),
                );
                let (v0, v1) = (
                    q.iter().map(|p| p.1).fold(f64::INFINITY, f64::min),
                    q.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max),
                );
                let det =
                    (q[1].0 - q[0].0) * (q[2].1 - q[0].1) - (q[2].0 - q[0].0) * (q[1].1 - q[0].1);
                let (ui0, ui1) = (
                    u0.floor().max(0.0) as usize,
                    (u1.ceil() as usize).min(CELLS),
                );
                let (vi0, vi1) = (
                    v0.floor().max(0.0) as usize,
                    (v1.ceil() as usize).min(CELLS),
                );
                for v in vi0..vi1 {
                    for u in ui0..ui1 {
                        let (x, y) = (u as f64 + 0.5, v as f64 + 0.5);
                        let (w1, w2) = if det.abs() < 1e-12 {
                            (0.0, 0.0)
                        } else {
                            (
                                ((x - q[0].0) * (q[2].1 - q[0].1)
                                    - (q[2].0 - q[0].0) * (y - q[0].1))
                                    / det,
                                ((q[1].0 - q[0].0) * (y - q[0].1)
                                    - (x - q[0].0) * (q[1].1 - q[0].1))
                                    / det,
                            )
                        };
                        let w0 = 1.0 - w1 - w2;
                        let thin = det.abs() < 1e-12
                            && (x - q[0].0).abs() < 0.5
                            && (y - q[0].1).abs() < 0.5;
                        if (w0 >= 0.0 && w1 >= 0.0 && w2 >= 0.0) || thin {
                            let z = w0 * q[0].2 + w1 * q[1].2 + w2 * q[2].2;
                            let cell = v * CELLS + u;
                            if z > depth[cell] {
                                depth[cell] = z;
                                colour[cell] = Some(rgb);
                            }
                        }
                    }
                }
            }
            colour
        });
        Self {
            title: format!(
                "Ergonomic Workspace of {} ({} arm): sweep coloured by arm-only RULA (lowest along the view), and the EW mesh",
                build.profile.name,
                match build.profile.arm {
                    crate::Arm::Right => "right",
                    crate::Arm::Left => "left",
                }
            ),
            ranges,
            cloud: cloud_rasters,
            mesh: mesh_rasters,
        }
    }

    fn panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        view: View,
        raster: &Raster,
        caption: &str,
    ) -> Result<(), FigureError> {
        let (h0, h1) = self.ranges[view.horizontal];
        let (v0, v1) = self.ranges[view.vertical];
        let mut chart = ChartBuilder::on(area)
            .caption(format!("{caption}: {}", view.name), ("sans-serif", 16))
            .margin(8)
            .x_label_area_size(32)
            .y_label_area_size(48)
            .build_cartesian_2d(h0..h1, v0..v1)
            .map_err(draw_error)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(view.axis_labels.0)
            .y_desc(view.axis_labels.1)
            .x_labels(5)
            .y_labels(5)
            .draw()
            .map_err(draw_error)?;
        let (dh, dv) = ((h1 - h0) / CELLS as f64, (v1 - v0) / CELLS as f64);
        let mut rects = Vec::new();
        for v in 0..CELLS {
            let mut u = 0;
            while u < CELLS {
                let Some(c) = raster[v * CELLS + u] else {
                    u += 1;
                    continue;
                };
                let start = u;
                while u < CELLS && raster[v * CELLS + u] == Some(c) {
                    u += 1;
                }
                rects.push(Rectangle::new(
                    [
                        (h0 + start as f64 * dh, v0 + v as f64 * dv),
                        (h0 + u as f64 * dh, v0 + (v + 1) as f64 * dv),
                    ],
                    c.filled(),
                ));
            }
        }
        chart.draw_series(rects).map_err(draw_error)?;
        Ok(())
    }
}

impl Figure for Preview {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), FigureError> {
        root.fill(&WHITE).map_err(draw_error)?;
        let root = root
            .titled(&self.title, ("sans-serif", 18))
            .map_err(draw_error)?;
        let (body, legend) = root.split_vertically(root.dim_in_pixel().1 - 40);
        let panels = body.split_evenly((2, 3));
        for (i, view) in VIEWS.iter().enumerate() {
            self.panel(&panels[i], *view, &self.cloud[i], "sweep")?;
            self.panel(&panels[3 + i], *view, &self.mesh[i], "EW mesh")?;
        }
        let mut x = 20;
        for (label, colour) in [
            ("RULA 1", figures::palette::rula(1)),
            ("2", figures::palette::rula(2)),
            ("3-4", figures::palette::rula(3)),
            ("5-6", figures::palette::rula(5)),
            ("7+", figures::palette::rula(7)),
        ] {
            legend
                .draw(&Rectangle::new([(x, 10), (x + 18, 28)], colour.filled()))
                .map_err(draw_error)?;
            legend
                .draw(&Text::new(label, (x + 24, 12), ("sans-serif", 15)))
                .map_err(draw_error)?;
            x += 110;
        }
        legend
            .draw(&Text::new(
                "shoulder frame: x right, y forward, z up (metres)",
                (x + 20, 12),
                ("sans-serif", 15),
            ))
            .map_err(draw_error)?;
        Ok(())
    }
}
