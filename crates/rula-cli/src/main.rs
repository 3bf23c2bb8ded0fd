//! `rula`: score postures (full RULA, the arm-only RULA, REBA) from JSON Lines.
//!
//! One request per line (schema in this crate's README, examples in
//! `examples/postures.jsonl`); one result per line out, as JSON Lines or CSV.
//! A bad line is reported on stderr with its line number and field, the other lines
//! are still scored, and the exit status is 1 if any line failed.

#![allow(clippy::print_stderr, reason = "a CLI reports bad lines on stderr")]

use std::io::{BufRead, BufReader, Read, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, ValueEnum};
use rula_core::request::{Outcome, Request};

/// Score postures with RULA, the arm-only RULA or REBA.
#[derive(Debug, Parser)]
#[command(version, about, long_about = None)]
struct Args {
    /// Input JSON Lines file (`-` or absent: standard input).
    input: Option<PathBuf>,
    /// Output file (absent: standard output). Written atomically.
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
    match run(&Args::parse()) {
        Ok(0) => ExitCode::SUCCESS,
        Ok(failed) => {
            eprintln!("rula: {failed} line(s) failed");
            ExitCode::FAILURE
        }
        Err(e) => {
            eprintln!("rula: {e:#}");
            ExitCode::from(2)
        }
    }
}

/// Scores every line; returns how many failed.
fn run(args: &Args) -> Result<usize> {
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
    let mut out = Vec::new();
    if matches!(args.format, Format::Csv) {
        writeln!(out, "{}", CSV_COLUMNS.join(","))?;
    }
    let mut failed = 0;
    for (index, line) in BufReader::new(reader).lines().enumerate() {
        let number = index + 1;
        let line = line.with_context(|| format!("cannot read {source} line {number}"))?;
        if line.trim().is_empty() || line.trim_start().starts_with("//") {
            continue;
        }
        match score_line(&line) {
            Ok((id, outcome)) => {
                write_result(&mut out, args.format, number, id.as_ref(), &outcome)?;
            }
            Err(message) => {
                failed += 1;
                eprintln!("{source}:{number}: {message}");
            }
        }
    }
    match &args.output {
        Some(path) => {
            let mut outputs = output_set::OutputSet::new();
            outputs.write(path, &out)?;
            outputs.commit()?;
        }
        None => std::io::stdout().lock().write_all(&out)?,
    }
    Ok(failed)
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
