//! The on-disk EW file (`docs/ew-file-format.md`): reader, writer, checksum, validation.

use std::io::Write as _;
use std::path::Path;

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use crate::{EwError, mesh};

/// The `format` field of every EW file.
pub const FORMAT_NAME: &str = "ergonomic-workspace";
/// The format version this crate reads and writes.
pub const FORMAT_VERSION: u64 = 1;
/// The largest file [`EwFile::read`] accepts (256 MiB; the default EW is well under 2 MiB).
pub const MAX_FILE_BYTES: u64 = 256 * 1024 * 1024;

/// How the EW was made; `profile` is opaque to this crate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EwMetadata {
    /// The tool and version that built the mesh, e.g. `"ew-builder 0.1.0"`.
    pub builder: String,
    /// Free text: who or what made the file.
    pub created_by: String,
    /// The reconstruction's grid resolution in metres (finite, `> 0`).
    pub resolution_m: f64,
    /// The operator profile that produced the mesh (ew-builder's `OperatorProfile`), any JSON.
    #[serde(default)]
    pub profile: serde_json::Value,
    /// How well the mesh matches the exact RULA-1 set, when it was measured.
    #[serde(default)]
    pub fidelity: Option<Fidelity>,
}

/// Agreement of the mesh with the exact membership reference.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fidelity {
    /// Fraction of reference points inside the mesh, in `[0, 1]`.
    pub recall: f64,
    /// Fraction of mesh-inside points that are in the reference set, in `[0, 1]`.
    pub precision: f64,
    /// Hausdorff distance between the mesh and the reference set's boundary, metres, `>= 0`.
    pub hausdorff_m: f64,
}

/// The on-disk EW: one closed, manifold, outward-oriented triangle mesh in the operator's
/// shoulder frame (metres) plus metadata.
///
/// [`EwFile::write`] and [`EwFile::to_vec`] compute the checksum; [`EwFile::read`] and
/// [`EwFile::from_slice`] verify it and validate the mesh, so an `EwFile` obtained from them is
/// always valid. One built by hand can be checked with [`EwFile::validate`].
#[derive(Clone, Debug, PartialEq)]
pub struct EwFile {
    /// How the EW was made.
    pub metadata: EwMetadata,
    /// Vertices in the shoulder frame, metres.
    pub vertices: Vec<Point3<f64>>,
    /// Zero-based vertex indices, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

/// The JSON document, field for field.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    format: String,
    version: u64,
    frame: String,
    units: String,
    metadata: EwMetadata,
    vertices: Vec<[f64; 3]>,
    triangles: Vec<[u32; 3]>,
    checksum: String,
}

/// The FNV-1a 64-bit hash of the format document: every coordinate as little-endian f64 bytes,
/// then every index as little-endian u32 bytes.
#[must_use]
pub fn checksum(vertices: &[Point3<f64>], triangles: &[[u32; 3]]) -> u64 {
    const OFFSET_BASIS: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    let mut hash = OFFSET_BASIS;
    let mut feed = |bytes: &[u8]| {
        for &byte in bytes {
            hash ^= u64::from(byte);
            hash = hash.wrapping_mul(PRIME);
        }
    };
    for p in vertices {
        for c in p.iter() {
            feed(&c.to_le_bytes());
        }
    }
    for t in triangles {
        for i in t {
            feed(&i.to_le_bytes());
        }
    }
    hash
}

/// The checksum in the file's notation, `fnv1a64:` and 16 lower-case hex digits.
#[must_use]
pub fn checksum_string(vertices: &[Point3<f64>], triangles: &[[u32; 3]]) -> String {
    format!("fnv1a64:{:016x}", checksum(vertices, triangles))
}

fn check_header(field: &'static str, found: &str, expected: &'static str) -> Result<(), EwError> {
    if found == expected {
        Ok(())
    } else {
        Err(EwError::Header {
            field,
            found: found.chars().take(64).collect(),
            expected,
        })
    }
}

fn check_range(
    field: &'static str,
    value: f64,
    ok: bool,
    allowed: &'static str,
) -> Result<(), EwError> {
    if ok {
        Ok(())
    } else {
        Err(EwError::Metadata {
            field,
            value,
            allowed,
        })
    }
}

impl EwMetadata {
    /// Checks the numeric fields' ranges.
    ///
    /// # Errors
    ///
    /// [`EwError::Metadata`] naming the first field out of range.
    pub fn validate(&self) -> Result<(), EwError> {
        let r = self.resolution_m;
        check_range(
            "resolution_m",
            r,
            r.is_finite() && r > 0.0,
            "finite and > 0",
        )?;
        if let Some(f) = &self.fidelity {
            check_range(
                "fidelity.recall",
                f.recall,
                (0.0..=1.0).contains(&f.recall),
                "[0, 1]",
            )?;
            check_range(
                "fidelity.precision",
                f.precision,
                (0.0..=1.0).contains(&f.precision),
                "[0, 1]",
            )?;
            check_range(
                "fidelity.hausdorff_m",
                f.hausdorff_m,
                f.hausdorff_m.is_finite() && f.hausdorff_m >= 0.0,
                "finite and >= 0",
            )?;
        }
        Ok(())
    }
}

impl EwFile {
    /// Reads and validates an EW file.
    ///
    /// # Errors
    ///
    /// [`EwError::InFile`] wrapping the cause: the file cannot be read or is too large, the JSON
    /// is malformed, a header field or the version is wrong, the checksum does not match, a
    /// metadata value is out of range, or the mesh fails validation ([`EwFile::validate`]).
    pub fn read(path: &Path) -> Result<EwFile, EwError> {
        let in_file = |cause: EwError| EwError::InFile {
            path: path.to_owned(),
            cause: Box::new(cause),
        };
        let size_bytes = std::fs::metadata(path)
            .map_err(|e| in_file(e.into()))?
            .len();
        if size_bytes > MAX_FILE_BYTES {
            return Err(in_file(EwError::FileTooLarge {
                size_bytes,
                limit_bytes: MAX_FILE_BYTES,
            }));
        }
        let bytes = std::fs::read(path).map_err(|e| in_file(e.into()))?;
        EwFile::from_slice(&bytes).map_err(in_file)
    }

    /// Parses and validates an EW file held in memory.
    ///
    /// # Errors
    ///
    /// As [`EwFile::read`], without the file wrapper.
    pub fn from_slice(bytes: &[u8]) -> Result<EwFile, EwError> {
        if bytes.len() as u64 > MAX_FILE_BYTES {
            return Err(EwError::FileTooLarge {
                size_bytes: bytes.len() as u64,
                limit_bytes: MAX_FILE_BYTES,
            });
        }
        let raw: RawFile = serde_json::from_slice(bytes)?;
        check_header("format", &raw.format, FORMAT_NAME)?;
        if raw.version != FORMAT_VERSION {
            return Err(EwError::UnsupportedVersion {
                found: raw.version,
                supported: FORMAT_VERSION,
            });
        }
        check_header("frame", &raw.frame, "shoulder")?;
        check_header("units", &raw.units, "m")?;
        let vertices: Vec<Point3<f64>> = raw
            .vertices
            .iter()
            .map(|&[x, y, z]| Point3::new(x, y, z))
            .collect();
        let computed = checksum_string(&vertices, &raw.triangles);
        if raw.checksum != computed {
            return Err(EwError::Checksum {
                in_file: raw.checksum.chars().take(64).collect(),
                computed,
            });
        }
        let file = EwFile {
            metadata: raw.metadata,
            vertices,
            triangles: raw.triangles,
        };
        file.validate()?;
        Ok(file)
    }

    /// Checks the metadata ranges and the mesh: at least 4 triangles, finite coordinates within
    /// ±[`crate::MAX_COORDINATE_M`], indices in range, no degenerate triangle, every edge shared
    /// by exactly two triangles that use it in opposite directions, every vertex used and its
    /// triangles forming one fan, and every connected component enclosing a positive volume.
    ///
    /// # Errors
    ///
    /// The first failure, naming the offending field, vertex, triangle or edge.
    pub fn validate(&self) -> Result<(), EwError> {
        self.metadata.validate()?;
        mesh::validate(&self.vertices, &self.triangles).map(|_| ())
    }

    /// The checksum string of this file's mesh (`fnv1a64:` and 16 hex digits).
    #[must_use]
    pub fn checksum(&self) -> String {
        checksum_string(&self.vertices, &self.triangles)
    }

    /// Validates and serialises the file: header, metadata, one vertex and one triangle per line,
    /// and the checksum. Numbers use shortest round-trip formatting.
    ///
    /// # Errors
    ///
    /// The validation failure ([`EwFile::validate`]): an invalid EW is never written.
    pub fn to_vec(&self) -> Result<Vec<u8>, EwError> {
        self.validate()?;
        let mut out = Vec::with_capacity(64 * (self.vertices.len() + self.triangles.len()) + 1024);
        let metadata = serde_json::to_string_pretty(&self.metadata)?;
        let metadata = metadata.replace('\n', "\n  ");
        writeln!(out, "{{")?;
        writeln!(out, "  \"format\": \"{FORMAT_NAME}\",")?;
        writeln!(out, "  \"version\": {FORMAT_VERSION},")?;
        writeln!(out, "  \"frame\": \"shoulder\",")?;
        writeln!(out, "  \"units\": \"m\",")?;
        writeln!(out, "  \"metadata\": {metadata},")?;
        writeln!(out, "  \"vertices\": [")?;
        for (i, p) in self.vertices.iter().enumerate() {
            out.extend_from_slice(b"    [");
            for (axis, c) in p.iter().enumerate() {
                if axis > 0 {
                    out.extend_from_slice(b", ");
                }
                serde_json::to_writer(&mut out, c)?;
            }
            out.extend_from_slice(if i + 1 < self.vertices.len() {
                b"],\n"
            } else {
                b"]\n"
            });
        }
        writeln!(out, "  ],")?;
        writeln!(out, "  \"triangles\": [")?;
        for (i, t) in self.triangles.iter().enumerate() {
            let separator = if i + 1 < self.triangles.len() {
                ","
            } else {
                ""
            };
            writeln!(out, "    [{}, {}, {}]{separator}", t[0], t[1], t[2])?;
        }
        writeln!(out, "  ],")?;
        writeln!(out, "  \"checksum\": \"{}\"", self.checksum())?;
        writeln!(out, "}}")?;
        Ok(out)
    }

    /// Validates the file and adds it to `outputs`, the run's output set, under `path`: it
    /// appears with the set's other files when the set is committed, or not at all.
    ///
    /// # Errors
    ///
    /// [`EwError::InFile`] wrapping the validation failure, or [`EwError::Output`] when `path`
    /// cannot take the file.
    pub fn write_into(
        &self,
        outputs: &mut output_set::OutputSet,
        path: &Path,
    ) -> Result<(), EwError> {
        let bytes = self.to_vec().map_err(|cause| EwError::InFile {
            path: path.to_owned(),
            cause: Box::new(cause),
        })?;
        outputs.write(path, &bytes)?;
        Ok(())
    }

    /// Validates and writes the file alone, as a set of one ([`EwFile::write_into`]): the bytes
    /// go to a temporary file in the same folder, which is synced and renamed over `path`, so a
    /// failed write never leaves a partial file that looks whole.
    ///
    /// # Errors
    ///
    /// As [`EwFile::write_into`].
    pub fn write(&self, path: &Path) -> Result<(), EwError> {
        let mut outputs = output_set::OutputSet::new();
        self.write_into(&mut outputs, path)?;
        outputs.commit()?;
        Ok(())
    }
}
