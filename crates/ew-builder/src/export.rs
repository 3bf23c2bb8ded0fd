//! Files: the EW file (ew-query's format), the mesh as PLY, OBJ and STL, the labelled
//! cloud as PLY with the RULA score per vertex, and the preview figure.
//!
//! Mesh formats are written in their most widely read forms: binary little-endian PLY
//! (`float x y z`, `list uchar int vertex_indices`), ASCII OBJ (1-based `f` lines) and
//! binary STL (per-triangle normal). MeshLab, Open3D and trimesh read all three.
//! The files of a build are written as one set (`output_set`): all of them or none.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::Point3;

use crate::sweep::LabelledCloud;
use crate::{Build, EwBuilderError, OperatorProfile};

fn push_f32(bytes: &mut Vec<u8>, v: f64) {
    bytes.extend_from_slice(&(v as f32).to_le_bytes());
}

/// A mesh as binary little-endian PLY.
#[must_use]
pub fn mesh_to_ply(vertices: &[Point3<f64>], triangles: &[[u32; 3]]) -> Vec<u8> {
    let header = format!(
        "ply\nformat binary_little_endian 1.0\ncomment Ergonomic Workspace, shoulder frame, metres (ew-builder)\n\
         element vertex {}\nproperty float x\nproperty float y\nproperty float z\n\
         element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        vertices.len(),
        triangles.len()
    );
    let mut bytes = Vec::with_capacity(header.len() + vertices.len() * 12 + triangles.len() * 13);
    bytes.extend_from_slice(header.as_bytes());
    for v in vertices {
        for c in v.coords.iter() {
            push_f32(&mut bytes, *c);
        }
    }
    for t in triangles {
        bytes.push(3);
        for &i in t {
            bytes.extend_from_slice(&(i as i32).to_le_bytes());
        }
    }
    bytes
}

/// A mesh as ASCII OBJ (shortest round-trip decimal coordinates).
#[must_use]
pub fn mesh_to_obj(vertices: &[Point3<f64>], triangles: &[[u32; 3]]) -> Vec<u8> {
    let mut text = String::with_capacity(vertices.len() * 40 + triangles.len() * 24);
    text.push_str("# Ergonomic Workspace, shoulder frame, metres (ew-builder)\n");
    for v in vertices {
        let _ = writeln!(text, "v {} {} {}", v.x, v.y, v.z);
    }
    for t in triangles {
        let _ = writeln!(text, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    text.into_bytes()
}

/// A mesh as binary STL (80-byte header, triangle count, normal and corners per triangle).
#[must_use]
pub fn mesh_to_stl(vertices: &[Point3<f64>], triangles: &[[u32; 3]]) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(84 + triangles.len() * 50);
    let mut header = [b' '; 80];
    let label = b"Ergonomic Workspace, shoulder frame, metres (ew-builder)";
    header[..label.len()].copy_from_slice(label);
    bytes.extend_from_slice(&header);
    bytes.extend_from_slice(&(triangles.len() as u32).to_le_bytes());
    for t in triangles {
        let [a, b, c] = t.map(|i| vertices[i as usize]);
        let normal = (b - a)
            .cross(&(c - a))
            .try_normalize(0.0)
            .unwrap_or_default();
        for v in [normal, a.coords, b.coords, c.coords] {
            for c in v.iter() {
                push_f32(&mut bytes, *c);
            }
        }
        bytes.extend_from_slice(&0u16.to_le_bytes());
    }
    bytes
}

/// The labelled cloud as binary PLY: `float x y z`, `uchar rula` (the arm-only RULA score)
/// and `uchar red green blue` (the project's RULA palette), points mapped to the output
/// frame with [`OperatorProfile::output_from_arm`].
#[must_use]
pub fn cloud_to_ply(cloud: &LabelledCloud, profile: &OperatorProfile) -> Vec<u8> {
    let header = format!(
        "ply\nformat binary_little_endian 1.0\ncomment wrist positions of the arm sweep with their arm-only RULA score (ew-builder)\n\
         element vertex {}\nproperty float x\nproperty float y\nproperty float z\nproperty uchar rula\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n",
        cloud.points_m.len()
    );
    let mut bytes = Vec::with_capacity(header.len() + cloud.points_m.len() * 16);
    bytes.extend_from_slice(header.as_bytes());
    for (p, &score) in cloud.points_m.iter().zip(&cloud.scores) {
        let q = profile.output_from_arm(p);
        for c in q.coords.iter() {
            push_f32(&mut bytes, *c);
        }
        let colour = figures::palette::rula(score);
        bytes.extend_from_slice(&[score, colour.0, colour.1, colour.2]);
    }
    bytes
}

/// Writes every output of a build into `dir` (which must exist) as one set: `ew.json` (the EW
/// file), `ew.ply`, `ew.obj`, `ew.stl`, `report.json`, and when given, `cloud.ply` (the labelled
/// cloud) and `preview.svg`/`preview.png`. Returns the paths written.
///
/// The files appear together when all of them are complete; on any error none is replaced
/// and no temporary file is left (`output_set`).
///
/// # Errors
/// The first write or drawing error.
pub fn write_outputs(
    build: &Build,
    labelled: Option<&LabelledCloud>,
    dir: &Path,
) -> Result<Vec<PathBuf>, EwBuilderError> {
    let vertices = &build.ew_file.vertices;
    let triangles = &build.ew_file.triangles;
    let mut outputs = output_set::OutputSet::new();
    outputs.write(dir.join("ew.ply"), &mesh_to_ply(vertices, triangles))?;
    outputs.write(dir.join("ew.obj"), &mesh_to_obj(vertices, triangles))?;
    outputs.write(dir.join("ew.stl"), &mesh_to_stl(vertices, triangles))?;
    let report = serde_json::to_vec_pretty(&build.summary_json()).unwrap_or_default();
    outputs.write(dir.join("report.json"), &report)?;
    if let Some(cloud) = labelled {
        outputs.write(dir.join("cloud.ply"), &cloud_to_ply(cloud, &build.profile))?;
        let figure = crate::preview::Preview::new(cloud, build);
        figures::add_svg_and_png(
            &mut outputs,
            &figure,
            &dir.join("preview"),
            crate::preview::SIZE_PX,
        )?;
    }
    build
        .ew_file
        .write_into(&mut outputs, &dir.join("ew.json"))?;
    Ok(outputs.commit()?)
}
