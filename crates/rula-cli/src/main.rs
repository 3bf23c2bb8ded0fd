//! `rula`: score postures (full RULA, the arm-only RULA, REBA) from JSON Lines.
//!
//! One request per line (schema in this crate's README, examples in
//! `examples/postures.jsonl`); one result per line out, as JSON Lines or CSV, written as each
//! line is scored (memory stays bounded by one line whatever the input's size).
//! A bad line is reported on stderr with its line number and field, the other lines
//! are still scored and written, and the exit status is 1 if any line failed.

#![allow(clippy::print_stderr, reason = "a CLI reports bad lines on stderr")]

use std::io::{BufRead, BufReader, BufWriter, Read, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, ValueEnum};
use output_set::{OutputFile, OutputSet};
use rula_core::request::{Outcome, Request};

/// Score postures with RULA, the arm-only RULA or REBA.
#[derive(Debug, Parser)]
#[command(version, about, long_about = None)]
struct Args {
    /// Input JSON Lines file (`-` or absent: standard input).
    input: Option<PathBuf>,
    /// Output file (absent: standard output). Written to a temporary name and put in place
    /// when the run ends (a device or FIFO is written into; a symlink's target is replaced).
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Jsonl)]
    format: Format,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Format {
    /// One JSON object per line with the full breakdown.
    Jsonl,
    /// One CSV row per line; columns that do not apply to a method are empty.
    Csv,
}

/// The CSV columns, in order.
const CSV_COLUMNS: &[&str] = &[
    "line",
    "id",
    "method",
    "score",
    "level",
    "upper_arm",
    "lower_arm",
    "wrist",
    "wrist_twist",
    "table_a",
    "score_c",
    "neck",
    "trunk",
    "legs",
    "table_b",
    "score_d",
    "load",
    "score_a",
    "left_score_b",
    "right_score_b",
    "worse_side",
    "table_c",
    "activity",
];

fn main() -> ExitCode {
    if let Err(e) = output_set::remove_temporaries_on_signal() {
        eprintln!("rula: {e}");
        return ExitCode::from(2);
    }
    match run(&Args::parse()) {
        Ok(Summary { requests: 0, .. }) => {
            // The exit status says whether anything was done: here, nothing was.
            eprintln!("rula: no requests in the input (nothing scored)");
            ExitCode::FAILURE
        }
        Ok(Summary { failed: 0, .. }) => ExitCode::SUCCESS,
        Ok(Summary { failed, requests }) => {
            eprintln!("rula: {failed} of {requests} line(s) failed");
            ExitCode::FAILURE
        }
        // `rula ... | head`: the reader has gone; end quietly, as a shell reports it.
        Err(e) if e.chain().any(output_set::is_broken_pipe) => {
            ExitCode::from(output_set::BROKEN_PIPE_EXIT_STATUS)
        }
        Err(e) => {
            eprintln!("rula: {e:#}");
            ExitCode::from(2)
        }
    }
}

/// What a run did.
#[derive(Debug, Clone, Copy)]
struct Summary {
    /// Lines holding a request (not blank, not a `//` comment).
    requests: usize,
    /// Requests that could not be scored.
    failed: usize,
}

/// Where the results go: standard output, or one file of an output set.
enum Sink {
    Stdout(BufWriter<std::io::StdoutLock<'static>>),
    File { set: OutputSet, file: OutputFile },
}

impl Sink {
    fn open(output: Option<&PathBuf>) -> Result<Self> {
        Ok(match output {
            Some(path) => {
                let mut set = OutputSet::new();
                let file = set.create(path)?;
                Self::File { set, file }
            }
            None => Self::Stdout(BufWriter::with_capacity(1 << 16, std::io::stdout().lock())),
        })
    }

    fn writer(&mut self) -> &mut dyn Write {
        match self {
            Self::Stdout(out) => out,
            Self::File { file, .. } => file,
        }
    }

    /// The error of a write, naming where it went.
    fn error(&self, cause: std::io::Error) -> output_set::OutputError {
        match self {
            Self::Stdout(_) => output_set::OutputError::Stdout { cause },
            Self::File { file, .. } => file.error(cause),
        }
    }

    /// Writes one record.
    fn write(&mut self, record: &[u8]) -> Result<(), output_set::OutputError> {
        self.writer()
            .write_all(record)
            .map_err(|cause| self.error(cause))
    }

    /// Flushes standard output, or finishes the file and puts it in place.
    fn finish(self) -> Result<(), output_set::OutputError> {
        match self {
            Self::Stdout(mut out) => out
                .flush()
                .map_err(|cause| output_set::OutputError::Stdout { cause }),
            Self::File { set, file } => {
                file.finish()?;
                set.commit().map(drop)
            }
        }
    }
}

/// Scores every line, writing each result as it is scored.
///
/// A line that fails is reported and counted; the others are still written and the output
/// is committed. An input that cannot be read, or an output that cannot be written, is an
/// error: an output file is then left as it was.
fn run(args: &Args) -> Result<Summary> {
    let reader: Box<dyn Read> = match &args.input {
        Some(path) if path.as_os_str() != "-" => Box::new(
            std::fs::File::open(path)
                .with_context(|| format!("cannot open input {}", path.display()))?,
        ),
        _ => Box::new(std::io::stdin()),
    };
    let source = args
        .input
        .as_ref()
        .map_or_else(|| "<stdin>".to_owned(), |p| p.display().to_string());
    let mut sink = Sink::open(args.output.as_ref())?;
    let mut record = Vec::with_capacity(1024);
    if matches!(args.format, Format::Csv) {
        writeln!(record, "{}", CSV_COLUMNS.join(","))?;
        sink.write(&record)?;
    }
    let mut summary = Summary {
        requests: 0,
        failed: 0,
    };
    for (index, line) in BufReader::new(reader).lines().enumerate() {
        let number = index + 1;
        let line = line.with_context(|| format!("cannot read {source} line {number}"))?;
        if line.trim().is_empty() || line.trim_start().starts_with("//") {
            continue;
        }
        summary.requests += 1;
        match score_line(&line) {
            Ok((id, outcome)) => {
                record.clear();
                write_result(&mut record, args.format, number, id.as_ref(), &outcome)?;
                sink.write(&record)?;
            }
            Err(message) => {
                summary.failed += 1;
                eprintln!("{source}:{number}: {message}");
            }
        }
    }
    sink.finish()?;
    Ok(summary)
}

/// Parses and scores one line; the error names the field.
fn score_line(line: &str) -> Result<(Option<serde_json::Value>, Outcome), String> {
    let mut value: serde_json::Value =
        serde_json::from_str(line).map_err(|e| format!("invalid JSON: {e}"))?;
    let id = value.as_object_mut().and_then(|o| o.remove("id"));
    let request: Request =
        serde_json::from_value(value).map_err(|e| format!("invalid request: {e}"))?;
    let outcome = request
        .score()
        .map_err(|e| format!("invalid posture: {e}"))?;
    Ok((id, outcome))
}

fn write_result(
    out: &mut Vec<u8>,
    format: Format,
    line: usize,
    id: Option<&serde_json::Value>,
    outcome: &Outcome,
) -> Result<()> {
    match format {
        Format::Jsonl => {
            let record = serde_json::json!({
                "line": line,
                "id": id,
                "score": outcome.score(),
                "level": outcome.level(),
                "result": outcome,
            });
            serde_json::to_writer(&mut *out, &record)?;
            out.push(b'\n');
        }
        Format::Csv => {
            let row = csv_row(line, id, outcome);
            writeln!(out, "{}", row.join(","))?;
        }
    }
    Ok(())
}

/// The CSV cells of one result, in [`CSV_COLUMNS`] order.
fn csv_row(line: usize, id: Option<&serde_json::Value>, outcome: &Outcome) -> Vec<String> {
    let mut cells = vec![String::new(); CSV_COLUMNS.len()];
    let mut set = |column: &str, value: String| {
        if let Some(i) = CSV_COLUMNS.iter().position(|c| *c == column) {
            cells[i] = value;
        }
    };
    set("line", line.to_string());
    let id = match id {
        Some(serde_json::Value::String(s)) => s.clone(),
        Some(other) => other.to_string(),
        None => String::new(),
    };
    // Quote ids so commas in them cannot shift columns.
    set("id", format!("\"{}\"", id.replace('"', "\"\"")));
    set("score", outcome.score().to_string());
    set("level", outcome.level().to_owned());
    match outcome {
        Outcome::Rula(s) => {
            set("method", "rula".into());
            for (column, value) in [
                ("upper_arm", s.upper_arm.total),
                ("lower_arm", s.lower_arm.total),
                ("wrist", s.wrist.total),
                ("wrist_twist", s.wrist_twist),
                ("table_a", s.table_a),
                ("score_c", s.score_c),
                ("neck", s.neck.total),
                ("trunk", s.trunk.total),
                ("legs", s.legs),
                ("table_b", s.table_b),
                ("score_d", s.score_d),
            ] {
                set(column, value.to_string());
            }
        }
        Outcome::Arm(s) => {
            set("method", "arm".into());
            for (column, value) in [
                ("upper_arm", s.upper_arm.total),
                ("lower_arm", s.lower_arm.total),
                ("wrist", s.wrist),
                ("wrist_twist", s.wrist_twist),
                ("table_a", s.score),
            ] {
                set(column, value.to_string());
            }
        }
        Outcome::Reba(s) => {
            set("method", "reba".into());
            for (column, value) in [
                ("neck", s.neck.total),
                ("trunk", s.trunk.total),
                ("legs", s.legs.total),
                ("table_a", s.table_a),
                ("load", s.load),
                ("score_a", s.score_a),
                ("left_score_b", s.left.score_b),
                ("right_score_b", s.right.score_b),
                ("table_c", s.table_c),
                ("activity", s.activity),
            ] {
                set(column, value.to_string());
            }
            let side = match s.worse_side {
                rula_core::reba::WorseSide::Left => "left",
                rula_core::reba::WorseSide::Right => "right",
                rula_core::reba::WorseSide::Equal => "equal",
            };
            set("worse_side", side.into());
        }
    }
    cells
}
