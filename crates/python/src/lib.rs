#![doc = include_str!("../README.md")]
//!
//! ## API
//!
//! `ergo_teleop._native`: the Rust half of the `ergo_teleop` Python package.
//!
//! A thin layer over rula-core, mvnx, ew-builder and ew-query, with no logic of its own:
//! requests and results cross as JSON (the `rula` CLI's JSON Lines schema, rula-core's serde
//! types), arrays as little-endian bytes that the pure-Python layer
//! (`python/ergo_teleop/__init__.py`) turns into numpy arrays and pandas DataFrames, and the
//! per-frame REBA rows as the `mvnx score` CSV ([`mvnx::frames_csv`]). Every error is an
//! `ergo_teleop.ErgoError` (a `ValueError`) carrying the library's message. Long calls run
//! detached from the interpreter (the GIL released); batches use all cores (rayon).
#![allow(
    clippy::needless_pass_by_value,
    reason = "pyo3 hands #[pyfunction] arguments over as owned values (PathBuf, Vec, Py)"
)]

use std::fmt::Display;
use std::io::BufRead;
use std::path::PathBuf;
use std::sync::{Mutex, MutexGuard};

use ew_builder::{BuildSettings, BuildStage, OperatorProfile};
use ew_query::nalgebra::Point3;
use ew_query::{ErgonomicWorkspace, EwFile, Query};
use mvnx::optimal::{AnteroposteriorAxis, Handedness, OptimalRule, OptimalSettings};
use mvnx::pass::{NoRows, PassSettings, RecordingPass};
use mvnx::rula_core::reba::profile::TaskInputs;
use mvnx::{
    Channel, ChannelSet, Frame, FrameScore, MvnxError, Reader, ReaderSettings, ScoringSettings,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use rayon::prelude::*;
use rula_core::request::{Outcome, Request};

pyo3::create_exception!(
    ergo_teleop,
    ErgoError,
    PyValueError,
    "An error of the ergo-teleop libraries: bad input (the message names the field, value and allowed range) or a file that cannot be read (the message names the file and place)."
);

fn err(e: impl Display) -> PyErr {
    ErgoError::new_err(e.to_string())
}

fn lock<T>(m: &Mutex<T>) -> PyResult<MutexGuard<'_, T>> {
    m.lock()
        .map_err(|_| err("internal error: a previous call panicked while holding this object"))
}

fn f64_bytes(values: impl IntoIterator<Item = f64>) -> Vec<u8> {
    values.into_iter().flat_map(f64::to_le_bytes).collect()
}

/// The result of one request as the `rula` CLI writes it: score, level, method, breakdown.
fn outcome_json(outcome: &Outcome) -> Result<String, serde_json::Error> {
    let mut result = serde_json::to_value(outcome)?;
    if let Some(object) = result.as_object_mut() {
        object.insert("score".to_owned(), outcome.score().into());
        object.insert("level".to_owned(), outcome.level().into());
    }
    serde_json::to_string(&result)
}

/// Scores one request as the `rula` CLI scores a line: an `id` is ignored, and the errors read
/// as the CLI's (`invalid request: ...`, `invalid posture: ...`).
fn score_one(request: &str) -> Result<String, String> {
    let mut value: serde_json::Value =
        serde_json::from_str(request).map_err(|e| format!("invalid request: {e}"))?;
    if let Some(object) = value.as_object_mut() {
        object.remove("id");
    }
    let request: Request =
        serde_json::from_value(value).map_err(|e| format!("invalid request: {e}"))?;
    let outcome = request
        .score()
        .map_err(|e| format!("invalid posture: {e}"))?;
    outcome_json(&outcome).map_err(|e| e.to_string())
}

/// Scores one request of the `rula` CLI's JSON Lines schema; returns the result as JSON.
#[pyfunction]
fn score_request(request: &str) -> PyResult<String> {
    score_one(request).map_err(err)
}

/// Scores many requests on all cores with the GIL released; the first error names its index.
#[pyfunction]
fn score_requests(py: Python<'_>, requests: Vec<String>) -> PyResult<Vec<String>> {
    py.detach(|| {
        requests
            .par_iter()
            .enumerate()
            .map(|(i, r)| score_one(r).map_err(|e| format!("posture {i}: {e}")))
            .collect::<Result<Vec<_>, _>>()
    })
    .map_err(err)
}

fn scoring_settings(profile: &str, task_json: &str) -> PyResult<ScoringSettings> {
    let task: TaskInputs =
        serde_json::from_str(task_json).map_err(|e| err(format!("task: {e}")))?;
    task.validate().map_err(|e| err(format!("task: {e}")))?;
    match profile {
        "standard" => Ok(ScoringSettings::standard(task)),
        "imu_thesis" => Ok(ScoringSettings::imu_thesis(task)),
        other => Err(err(format!(
            "profile = {other:?}: expected \"standard\" or \"imu_thesis\""
        ))),
    }
}

fn optimal_settings(
    handedness: &str,
    rule: &str,
    median_window: usize,
) -> PyResult<OptimalSettings> {
    let handedness = match handedness {
        "right" => Handedness::Right,
        "left" => Handedness::Left,
        other => {
            return Err(err(format!(
                "handedness = {other:?}: expected \"right\" or \"left\""
            )));
        }
    };
    let mut settings = OptimalSettings::new(handedness);
    settings.rule = match rule {
        "longest_run" => OptimalRule::LongestRunCentre {
            median_window_frames: median_window,
        },
        "first_minimum" => OptimalRule::FirstMinimum,
        other => {
            return Err(err(format!(
                "rule = {other:?}: expected \"longest_run\" or \"first_minimum\""
            )));
        }
    };
    settings.axis = AnteroposteriorAxis::PelvisHeading;
    settings.validate().map_err(err)?;
    Ok(settings)
}

fn channel_named(name: &str) -> PyResult<Channel> {
    Channel::from_element(name.as_bytes()).ok_or_else(|| {
        let known: Vec<&str> = Channel::ALL.iter().map(|c| c.element()).collect();
        err(format!(
            "channel = {name:?}: not an MVNX channel (known: {})",
            known.join(", ")
        ))
    })
}

/// The names of every MVNX channel (`orientation`, `position`, ..., `jointAngleErgo`, ...).
#[pyfunction]
fn channel_names() -> Vec<&'static str> {
    Channel::ALL.iter().map(|c| c.element()).collect()
}

/// `path: reason`, unless the reason names the file already.
fn in_recording(path: &std::path::Path, e: &MvnxError) -> PyErr {
    if matches!(e, MvnxError::Open { .. }) {
        err(e)
    } else {
        err(format!("{}: {e}", path.display()))
    }
}

type BoxedReader = Reader<Box<dyn BufRead + Send>>;

/// An open recording read frame by frame (plain or gzip), for its channels' values.
#[pyclass(module = "ergo_teleop._native")]
struct Recording {
    path: PathBuf,
    reader: Mutex<BoxedReader>,
    channels: Vec<Channel>,
    header_json: String,
}

#[pymethods]
impl Recording {
    /// Opens `path`, parsing only `channels` (all when `None`).
    #[new]
    #[pyo3(signature = (path, channels=None))]
    fn new(py: Python<'_>, path: PathBuf, channels: Option<Vec<String>>) -> PyResult<Self> {
        let channels = match channels {
            Some(names) => names
                .iter()
                .map(|n| channel_named(n))
                .collect::<PyResult<Vec<_>>>()?,
            None => Channel::ALL.to_vec(),
        };
        let set: ChannelSet = channels.iter().copied().collect();
        let reader = py
            .detach(|| {
                Reader::open_with(
                    &path,
                    ReaderSettings {
                        channels: set,
                        ..ReaderSettings::default()
                    },
                )
            })
            .map_err(|e| in_recording(&path, &e))?;
        let header_json = serde_json::to_string(reader.header()).map_err(err)?;
        Ok(Self {
            path,
            reader: Mutex::new(reader),
            channels,
            header_json,
        })
    }

    /// The header (subject, segments, joints, sensors, ...) as JSON.
    fn header_json(&self) -> &str {
        &self.header_json
    }

    /// Reads up to `max_frames` frames: `(count, time_ms, index, normal, {channel: (values,
    /// lengths)})`, numbers as little-endian bytes (f64; index i64, -1 for none; normal u8;
    /// lengths u64 per frame). An empty count means the end.
    #[allow(
        clippy::type_complexity,
        reason = "the tuple is the Python-facing record"
    )]
    fn read_chunk<'py>(
        &self,
        py: Python<'py>,
        max_frames: usize,
    ) -> PyResult<(
        usize,
        Bound<'py, PyBytes>,
        Bound<'py, PyBytes>,
        Bound<'py, PyBytes>,
        Vec<(String, Bound<'py, PyBytes>, Bound<'py, PyBytes>)>,
    )> {
        let mut guard = lock(&self.reader)?;
        let reader: &mut BoxedReader = &mut guard;
        let channels = &self.channels;
        let chunk = py.detach(|| {
            let mut frame = Frame::default();
            let mut times = Vec::new();
            let mut indices = Vec::new();
            let mut normal = Vec::new();
            let mut values: Vec<(Vec<f64>, Vec<u64>)> =
                vec![(Vec::new(), Vec::new()); channels.len()];
            while times.len() < max_frames {
                if !reader.read_frame(&mut frame)? {
                    break;
                }
                times.push(frame.time_ms);
                indices.push(frame.index.unwrap_or(-1));
                normal.push(u8::from(frame.is_normal()));
                for (channel, (v, lens)) in channels.iter().zip(values.iter_mut()) {
                    let data = frame.channel(*channel).unwrap_or(&[]);
                    v.extend_from_slice(data);
                    lens.push(data.len() as u64);
                }
            }
            Ok::<_, MvnxError>((times, indices, normal, values))
        });
        let (times, indices, normal, values) = chunk.map_err(|e| in_recording(&self.path, &e))?;
        let index_bytes: Vec<u8> = indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        let per_channel = channels
            .iter()
            .zip(values)
            .map(|(c, (v, lens))| {
                let len_bytes: Vec<u8> = lens.iter().flat_map(|l| l.to_le_bytes()).collect();
                (
                    c.element().to_owned(),
                    PyBytes::new(py, &f64_bytes(v)),
                    PyBytes::new(py, &len_bytes),
                )
            })
            .collect();
        Ok((
            times.len(),
            PyBytes::new(py, &f64_bytes(times)),
            PyBytes::new(py, &index_bytes),
            PyBytes::new(py, &normal),
            per_channel,
        ))
    }
}

/// A scoring pass: the reader and mvnx's recording pass over it.
struct Pass {
    reader: BoxedReader,
    pass: RecordingPass,
}

impl Pass {
    /// Scores up to `max_frames` normal frames, writing their CSV rows when `rows` is set;
    /// returns the number scored (0 at the end).
    fn advance(
        &mut self,
        max_frames: usize,
        rows: &mut Option<Vec<u8>>,
    ) -> Result<usize, MvnxError> {
        self.pass.advance(
            &mut self.reader,
            max_frames,
            &mut |s: &FrameScore| match rows.as_mut() {
                Some(out) => mvnx::frames_csv::write_csv_row(out, s),
                None => Ok(()),
            },
        )
    }
}

/// REBA over a recording's normal frames, chunk by chunk, as `mvnx score` computes it (no
/// window, no idle filter): per-frame CSV rows, then the summary and the optimal frame.
#[pyclass(module = "ergo_teleop._native")]
struct ScorePass {
    path: PathBuf,
    pass: Mutex<Option<Pass>>,
}

#[pymethods]
impl ScorePass {
    #[new]
    #[pyo3(signature = (path, profile="standard", task_json="{}", handedness="right", rule="longest_run", median_window=5))]
    fn new(
        py: Python<'_>,
        path: PathBuf,
        profile: &str,
        task_json: &str,
        handedness: &str,
        rule: &str,
        median_window: usize,
    ) -> PyResult<Self> {
        let scoring = scoring_settings(profile, task_json)?;
        let optimal = optimal_settings(handedness, rule, median_window)?;
        let settings = PassSettings::new(scoring, optimal);
        let reader = py
            .detach(|| Reader::open_with(&path, settings.reader_settings()))
            .map_err(|e| in_recording(&path, &e))?;
        let pass =
            RecordingPass::new(reader.header(), &settings).map_err(|e| in_recording(&path, &e))?;
        Ok(Self {
            path,
            pass: Mutex::new(Some(Pass { reader, pass })),
        })
    }

    /// The CSV header row (`mvnx score`'s columns).
    #[staticmethod]
    fn csv_header() -> &'static str {
        mvnx::frames_csv::CSV_HEADER
    }

    /// Scores up to `max_frames` frames: `(count, csv_rows)` (rows without the header);
    /// with `rows=False` only the summary and optimal search are fed.
    #[pyo3(signature = (max_frames, rows=true))]
    fn next_chunk<'py>(
        &self,
        py: Python<'py>,
        max_frames: usize,
        rows: bool,
    ) -> PyResult<(usize, Bound<'py, PyBytes>)> {
        let mut guard = lock(&self.pass)?;
        let pass = guard
            .as_mut()
            .ok_or_else(|| err("this scoring pass is finished"))?;
        let mut out = rows.then(Vec::new);
        let n = py
            .detach(|| pass.advance(max_frames, &mut out))
            .map_err(|e| in_recording(&self.path, &e))?;
        Ok((n, PyBytes::new(py, out.as_deref().unwrap_or(&[]))))
    }

    /// Ends the pass: JSON of the counts, `summary` and `optimal` (null when no frame scored).
    fn finish(&self) -> PyResult<String> {
        let pass = lock(&self.pass)?
            .take()
            .ok_or_else(|| err("this scoring pass is finished"))?;
        let report = pass
            .pass
            .finish(&mut NoRows)
            .map_err(|e| in_recording(&self.path, &e))?;
        let report = serde_json::json!({
            "file": self.path,
            "frames_read": report.frames_read,
            "special_frames": report.special_frames,
            "frames_scored": report.frames_scored,
            "frames_with_errors": report.frames_with_errors,
            "first_errors": report.first_errors,
            "summary": report.summary,
            "optimal": report.optimal,
        });
        serde_json::to_string(&report).map_err(err)
    }
}

/// An Ergonomic Workspace: its file (mesh, metadata, fidelity) and its query structure.
#[pyclass(module = "ergo_teleop._native")]
struct Ew {
    file: EwFile,
    workspace: ErgonomicWorkspace,
    build_summary: Option<String>,
}

impl Ew {
    fn from_file(file: EwFile, build_summary: Option<String>) -> PyResult<Self> {
        let workspace = ErgonomicWorkspace::from_file(&file).map_err(err)?;
        Ok(Self {
            file,
            workspace,
            build_summary,
        })
    }
}

fn stage_name(stage: BuildStage) -> &'static str {
    match stage {
        BuildStage::Sweep => "sweep",
        BuildStage::Reconstruct => "reconstruct",
        BuildStage::Simplify => "simplify",
        BuildStage::Fidelity => "fidelity",
        _ => "assemble",
    }
}

#[pymethods]
impl Ew {
    /// Builds the EW of an operator profile given as TOML or JSON text (ew-builder's
    /// schema). `progress(stage)` is called as each stage starts; `fidelity_targets=False`
    /// skips the fidelity check (coarse profiles for tests and previews).
    #[staticmethod]
    #[pyo3(signature = (profile, format="toml", progress=None, fidelity_targets=true))]
    fn build(
        py: Python<'_>,
        profile: &str,
        format: &str,
        progress: Option<Py<PyAny>>,
        fidelity_targets: bool,
    ) -> PyResult<Self> {
        let profile = match format {
            "toml" => OperatorProfile::from_toml_str(profile),
            "json" => OperatorProfile::from_json_str(profile),
            other => {
                return Err(err(format!(
                    "format = {other:?}: expected \"toml\" or \"json\""
                )));
            }
        }
        .map_err(err)?;
        let mut settings = BuildSettings::default();
        if !fidelity_targets {
            settings.targets = None;
        }
        let mut callback_error: Option<PyErr> = None;
        let built = py.detach(|| {
            ew_builder::build_with_progress(&profile, &settings, &mut |stage| {
                if let Some(cb) = &progress
                    && callback_error.is_none()
                    && let Err(e) = Python::attach(|py| cb.call1(py, (stage_name(stage),)))
                {
                    callback_error = Some(e);
                }
            })
        });
        if let Some(e) = callback_error {
            return Err(e);
        }
        let built = built.map_err(err)?;
        let summary = built.summary_json().to_string();
        Self::from_file(built.ew_file, Some(summary))
    }

    /// Reads and validates an EW file.
    #[staticmethod]
    fn read(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let file = py.detach(|| EwFile::read(&path)).map_err(err)?;
        Self::from_file(file, None)
    }

    /// Writes the EW file (atomically, as ew-query writes it).
    fn write(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| self.file.write(&path)).map_err(err)
    }

    /// The build's summary JSON (counts, mesh check, fidelity, timings); `None` when read.
    fn build_summary_json(&self) -> Option<&str> {
        self.build_summary.as_deref()
    }

    /// The file's metadata (builder, profile, fidelity, ...) as JSON.
    fn metadata_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.file.metadata).map_err(err)
    }

    /// Vertices, little-endian f64 x, y, z per vertex, metres, shoulder frame.
    fn vertices<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        let v = self
            .workspace
            .vertices()
            .iter()
            .flat_map(|p| [p.x, p.y, p.z]);
        PyBytes::new(py, &f64_bytes(v))
    }

    /// Triangles, little-endian u32 vertex indices, three per triangle, outward (CCW).
    fn triangles<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        let t: Vec<u8> = self
            .workspace
            .triangles()
            .iter()
            .flatten()
            .flat_map(|i| i.to_le_bytes())
            .collect();
        PyBytes::new(py, &t)
    }

    /// The enclosed volume, m³.
    fn volume_m3(&self) -> f64 {
        self.workspace.volume_m3()
    }

    /// Queries points (little-endian f64 x, y, z each, shoulder frame) on all cores:
    /// `(inside u8, closest f64 x3, distance f64, signed distance f64, outward normal f64 x3)`.
    #[allow(
        clippy::type_complexity,
        reason = "the tuple is the Python-facing record"
    )]
    fn query<'py>(
        &self,
        py: Python<'py>,
        points: &[u8],
    ) -> PyResult<(
        Bound<'py, PyBytes>,
        Bound<'py, PyBytes>,
        Bound<'py, PyBytes>,
        Bound<'py, PyBytes>,
        Bound<'py, PyBytes>,
    )> {
        if !points.len().is_multiple_of(24) {
            return Err(err(format!(
                "points: {} bytes is not a whole number of (x, y, z) f64 triples",
                points.len()
            )));
        }
        let workspace = &self.workspace;
        let answers: Vec<Query> = py
            .detach(|| {
                points
                    .par_chunks_exact(24)
                    .enumerate()
                    .map(|(i, c)| {
                        let mut xyz = [0.0; 3];
                        for (k, v) in xyz.iter_mut().enumerate() {
                            let mut b = [0u8; 8];
                            b.copy_from_slice(&c[8 * k..8 * k + 8]);
                            *v = f64::from_le_bytes(b);
                        }
                        workspace
                            .try_query(&Point3::new(xyz[0], xyz[1], xyz[2]))
                            .map_err(|e| format!("points[{i}]: {e}"))
                    })
                    .collect::<Result<Vec<_>, _>>()
            })
            .map_err(err)?;
        let inside: Vec<u8> = answers.iter().map(|q| u8::from(q.inside)).collect();
        let closest = f64_bytes(
            answers
                .iter()
                .flat_map(|q| [q.closest_point.x, q.closest_point.y, q.closest_point.z]),
        );
        let distance = f64_bytes(answers.iter().map(|q| q.distance_m));
        let signed = f64_bytes(answers.iter().map(|q| q.signed_distance_m));
        let normal = f64_bytes(
            answers
                .iter()
                .flat_map(|q| [q.outward_normal.x, q.outward_normal.y, q.outward_normal.z]),
        );
        Ok((
            PyBytes::new(py, &inside),
            PyBytes::new(py, &closest),
            PyBytes::new(py, &distance),
            PyBytes::new(py, &signed),
            PyBytes::new(py, &normal),
        ))
    }
}

/// The extension module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ErgoError", m.py().get_type::<ErgoError>())?;
    m.add_function(wrap_pyfunction!(score_request, m)?)?;
    m.add_function(wrap_pyfunction!(score_requests, m)?)?;
    m.add_function(wrap_pyfunction!(channel_names, m)?)?;
    m.add_class::<Recording>()?;
    m.add_class::<ScorePass>()?;
    m.add_class::<Ew>()?;
    Ok(())
}
