//! `cargo xtask bench --record`: criterion's summaries appended to the benchmark history.
//!
//! Runs `cargo bench` (with `-p CRATE` and criterion's own arguments after `--` passed on),
//! then reads every `new/estimates.json` (and its `benchmark.json`) that criterion wrote under
//! `target/criterion` during the run, and appends one row per benchmark to
//! [`HISTORY`] with the commit and the machine. The columns are [`HEADER`], documented in
//! `docs/bench-history/README.md`; they only ever grow at the end, and a file whose header
//! differs is refused rather than mixed.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::SystemTime;

/// The history file, relative to the workspace root.
pub(crate) const HISTORY: &str = "docs/bench-history/criterion.csv";

/// The CSV's columns, in order.
pub(crate) const HEADER: [&str; 19] = [
    "recorded_utc",
    "commit",
    "dirty",
    "cpu_model",
    "cores",
    "load_1m_start",
    "load_1m_end",
    "command",
    "note",
    "bench_id",
    "median",
    "median_ci_low",
    "median_ci_high",
    "mean",
    "mean_ci_low",
    "mean_ci_high",
    "confidence_level",
    "unit",
    "throughput_per_iteration",
];

/// What one run of `cargo xtask bench` was asked for.
#[derive(Debug, Default, PartialEq)]
struct Request {
    record: bool,
    packages: Vec<String>,
    note: String,
    criterion_args: Vec<String>,
}

/// Parses the arguments after `bench`.
fn parse_request(args: &[String]) -> Result<Request, String> {
    let mut request = Request::default();
    let mut args = args.iter();
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--record" => request.record = true,
            "-p" | "--package" => request.packages.push(
                args.next()
                    .ok_or_else(|| format!("`{arg}` needs a crate name"))?
                    .clone(),
            ),
            "--note" => {
                request.note = args
                    .next()
                    .ok_or("`--note` needs a text (for example \"machine shared\")")?
                    .clone();
            }
            "--" => {
                request.criterion_args = args.cloned().collect();
                break;
            }
            other => {
                return Err(format!(
                    "unknown argument `{other}` (usage: cargo xtask bench [--record] [-p CRATE]... [--note TEXT] [-- CRITERION ARGS])"
                ));
            }
        }
    }
    Ok(request)
}

/// The commit and the machine a row was measured on.
#[derive(Debug, Clone, PartialEq)]
struct Context {
    recorded_utc: String,
    commit: String,
    dirty: bool,
    cpu_model: String,
    cores: usize,
    load_1m_start: String,
    load_1m_end: String,
    command: String,
    note: String,
}

/// One benchmark's summary, as criterion estimated it (nanoseconds per iteration).
#[derive(Debug, Clone, PartialEq)]
struct Summary {
    bench_id: String,
    median: Estimate,
    mean: Estimate,
    /// Criterion's `Throughput` per iteration, as `1024 elements` or `4096 bytes` (empty: none).
    throughput: String,
}

/// A point estimate with its confidence interval.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Estimate {
    point: f64,
    low: f64,
    high: f64,
    level: f64,
}

/// `cargo xtask bench ...`.
pub(crate) fn run(args: &[String]) -> Result<(), String> {
    let request = parse_request(args)?;
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut cargo_args = vec!["bench".to_owned()];
    for package in &request.packages {
        cargo_args.extend(["-p".to_owned(), package.clone()]);
    }
    if !request.criterion_args.is_empty() {
        cargo_args.push("--".to_owned());
        cargo_args.extend(request.criterion_args.iter().cloned());
    }
    let (commit, dirty) = git_state(&root)?;
    let load_1m_start = load_1m();
    let started = SystemTime::now();
    crate::run(
        "cargo",
        &cargo_args.iter().map(String::as_str).collect::<Vec<_>>(),
        &[],
    )?;
    if !request.record {
        return Ok(());
    }
    let criterion_dir = std::env::var_os("CARGO_TARGET_DIR")
        .map_or_else(|| root.join("target"), PathBuf::from)
        .join("criterion");
    let summaries = read_criterion(&criterion_dir, Some(started))?;
    if summaries.is_empty() {
        return Err(format!(
            "no criterion estimates written under {} by this run: nothing recorded",
            criterion_dir.display()
        ));
    }
    let (cpu_model, cores) = cpu();
    let context = Context {
        recorded_utc: utc_timestamp(SystemTime::now()),
        commit,
        dirty,
        cpu_model,
        cores,
        load_1m_start,
        load_1m_end: load_1m(),
        command: format!("cargo {}", cargo_args.join(" ")),
        note: request.note,
    };
    let path = root.join(HISTORY);
    let old = match std::fs::read_to_string(&path) {
        Ok(text) => Some(text),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
        Err(e) => return Err(format!("cannot read {}: {e}", path.display())),
    };
    let text = append_rows(old.as_deref(), &context, &summaries)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let mut set = output_set::OutputSet::new();
    set.write(&path, text.as_bytes())
        .map_err(|e| e.to_string())?;
    set.commit().map_err(|e| e.to_string())?;
    #[allow(clippy::print_stderr, reason = "xtask is a command-line tool")]
    {
        eprintln!(
            "xtask: {} benchmark summaries appended to {HISTORY}",
            summaries.len()
        );
    }
    Ok(())
}

/// The commit checked out and whether tracked files differ from it (the history file itself
/// not counted, so that recording twice does not mark the second run dirty).
fn git_state(root: &Path) -> Result<(String, bool), String> {
    let git = |args: &[&str]| -> Result<String, String> {
        let output = Command::new("git")
            .arg("-C")
            .arg(root)
            .args(args)
            .output()
            .map_err(|e| format!("cannot run git: {e}"))?;
        if !output.status.success() {
            return Err(format!(
                "`git {}` failed: {}",
                args.join(" "),
                String::from_utf8_lossy(&output.stderr).trim()
            ));
        }
        Ok(String::from_utf8_lossy(&output.stdout).trim().to_owned())
    };
    let commit = git(&["rev-parse", "HEAD"])?;
    let status = git(&[
        "status",
        "--porcelain",
        "--untracked-files=no",
        "--",
        ".",
        ":(exclude)docs/bench-history",
    ])?;
    Ok((commit, !status.is_empty()))
}

/// The one-minute load average (`/proc/loadavg`), empty where it cannot be read.
fn load_1m() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|t| t.split_whitespace().next().map(str::to_owned))
        .unwrap_or_default()
}

/// The CPU's model name and the number of logical cores (`/proc/cpuinfo`).
fn cpu() -> (String, usize) {
    let text = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    cpu_from_cpuinfo(&text)
}

fn cpu_from_cpuinfo(text: &str) -> (String, usize) {
    let field = |line: &str, name: &str| {
        line.split_once(':')
            .filter(|(key, _)| key.trim() == name)
            .map(|(_, value)| value.trim().to_owned())
    };
    let model = text
        .lines()
        .find_map(|l| field(l, "model name"))
        .unwrap_or_default();
    let cores = text
        .lines()
        .filter(|l| field(l, "processor").is_some())
        .count();
    (model, cores)
}

/// Every benchmark under `criterion_dir` (a `new/estimates.json`), sorted by id; with `since`,
/// only those whose estimates were written at or after it.
fn read_criterion(criterion_dir: &Path, since: Option<SystemTime>) -> Result<Vec<Summary>, String> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
        for entry in std::fs::read_dir(dir)? {
            let path = entry?.path();
            if path.is_dir() {
                if path.file_name().is_some_and(|n| n == "new") {
                    if path.join("estimates.json").is_file() {
                        out.push(path);
                    }
                } else {
                    walk(&path, out)?;
                }
            }
        }
        Ok(())
    }
    let mut dirs = Vec::new();
    if criterion_dir.is_dir() {
        walk(criterion_dir, &mut dirs)
            .map_err(|e| format!("cannot list {}: {e}", criterion_dir.display()))?;
    }
    let mut summaries = Vec::new();
    for dir in dirs {
        let estimates_path = dir.join("estimates.json");
        if let Some(since) = since {
            let modified = std::fs::metadata(&estimates_path)
                .and_then(|m| m.modified())
                .map_err(|e| format!("cannot stat {}: {e}", estimates_path.display()))?;
            if modified < since {
                continue;
            }
        }
        let read = |path: &Path| {
            std::fs::read_to_string(path)
                .map_err(|e| format!("cannot read {}: {e}", path.display()))
        };
        let estimates = read(&estimates_path)?;
        let benchmark_path = dir.join("benchmark.json");
        let benchmark = if benchmark_path.is_file() {
            Some(read(&benchmark_path)?)
        } else {
            None
        };
        let fallback_id = dir
            .parent()
            .and_then(|p| p.strip_prefix(criterion_dir).ok())
            .map(|p| p.to_string_lossy().replace('\\', "/"))
            .unwrap_or_default();
        summaries.push(
            summary_from_json(&estimates, benchmark.as_deref(), &fallback_id)
                .map_err(|e| format!("{}: {e}", estimates_path.display()))?,
        );
    }
    summaries.sort_by(|a, b| a.bench_id.cmp(&b.bench_id));
    Ok(summaries)
}

/// One benchmark's summary from criterion's `estimates.json` and `benchmark.json` (whose
/// `full_id` names it; without it, `fallback_id`).
fn summary_from_json(
    estimates: &str,
    benchmark: Option<&str>,
    fallback_id: &str,
) -> Result<Summary, String> {
    let estimates: serde_json::Value =
        serde_json::from_str(estimates).map_err(|e| format!("invalid JSON: {e}"))?;
    let estimate = |name: &str| -> Result<Estimate, String> {
        let e = &estimates[name];
        let number = |value: &serde_json::Value, field: &str| {
            value
                .as_f64()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("`{name}.{field}` is not a finite number"))
        };
        let interval = &e["confidence_interval"];
        Ok(Estimate {
            point: number(&e["point_estimate"], "point_estimate")?,
            low: number(&interval["lower_bound"], "confidence_interval.lower_bound")?,
            high: number(&interval["upper_bound"], "confidence_interval.upper_bound")?,
            level: number(
                &interval["confidence_level"],
                "confidence_interval.confidence_level",
            )?,
        })
    };
    let benchmark: serde_json::Value = match benchmark {
        Some(text) => {
            serde_json::from_str(text).map_err(|e| format!("benchmark.json: invalid JSON: {e}"))?
        }
        None => serde_json::Value::Null,
    };
    let bench_id = benchmark["full_id"]
        .as_str()
        .map_or_else(|| fallback_id.to_owned(), str::to_owned);
    let throughput = benchmark["throughput"]
        .as_object()
        .and_then(|o| o.iter().next())
        .map(|(kind, n)| {
            let unit = match kind.as_str() {
                "Elements" | "ElementsAndBytes" => "elements",
                "Bits" => "bits",
                _ => "bytes",
            };
            let n = n
                .as_u64()
                .or_else(|| n["elements"].as_u64())
                .map_or_else(|| n.to_string(), |n| n.to_string());
            format!("{n} {unit}")
        })
        .unwrap_or_default();
    Ok(Summary {
        bench_id,
        median: estimate("median")?,
        mean: estimate("mean")?,
        throughput,
    })
}

/// The rows of one run, as CSV fields in [`HEADER`]'s order.
fn rows(context: &Context, summaries: &[Summary]) -> Vec<Vec<String>> {
    let ns = |v: f64| format!("{v:.3}");
    summaries
        .iter()
        .map(|s| {
            vec![
                context.recorded_utc.clone(),
                context.commit.clone(),
                context.dirty.to_string(),
                context.cpu_model.clone(),
                context.cores.to_string(),
                context.load_1m_start.clone(),
                context.load_1m_end.clone(),
                context.command.clone(),
                context.note.clone(),
                s.bench_id.clone(),
                ns(s.median.point),
                ns(s.median.low),
                ns(s.median.high),
                ns(s.mean.point),
                ns(s.mean.low),
                ns(s.mean.high),
                s.median.level.to_string(),
                "ns".to_owned(),
                s.throughput.clone(),
            ]
        })
        .collect()
}

/// The history with this run's rows after the old ones; `old` is the file's text (`None`: no
/// file yet, so the header comes first). An old file must start with [`HEADER`].
fn append_rows(
    old: Option<&str>,
    context: &Context,
    summaries: &[Summary],
) -> Result<String, String> {
    let mut text = match old {
        None => csv_line(&HEADER.map(str::to_owned)),
        Some(old) => {
            let records = parse_csv(old)?;
            let header = records.first().map(Vec::as_slice).unwrap_or_default();
            if header != HEADER {
                return Err(format!(
                    "line 1: header {header:?} differs from the expected {HEADER:?}; not appending"
                ));
            }
            let mut old = old.to_owned();
            if !old.ends_with('\n') {
                old.push('\n');
            }
            old
        }
    };
    for row in rows(context, summaries) {
        text.push_str(&csv_line(&row));
    }
    Ok(text)
}

/// One CSV record (RFC 4180: a field with a comma, quote or line break is quoted, its quotes
/// doubled), with its line end.
fn csv_line(fields: &[String]) -> String {
    let quoted: Vec<String> = fields
        .iter()
        .map(|f| {
            if f.contains([',', '"', '\n', '\r']) {
                format!("\"{}\"", f.replace('"', "\"\""))
            } else {
                f.clone()
            }
        })
        .collect();
    format!("{}\n", quoted.join(","))
}

/// The records of a CSV text (RFC 4180), each with as many fields as the header.
fn parse_csv(text: &str) -> Result<Vec<Vec<String>>, String> {
    let mut records = Vec::new();
    let mut record = Vec::new();
    let mut field = String::new();
    let mut in_quotes = false;
    let mut line = 1;
    let mut record_line = 1;
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        if in_quotes {
            match c {
                '"' if chars.peek() == Some(&'"') => {
                    field.push('"');
                    chars.next();
                }
                '"' => in_quotes = false,
                _ => {
                    if c == '\n' {
                        line += 1;
                    }
                    field.push(c);
                }
            }
            continue;
        }
        match c {
            '"' if field.is_empty() => in_quotes = true,
            ',' => record.push(std::mem::take(&mut field)),
            '\r' if chars.peek() == Some(&'\n') => {}
            '\n' => {
                record.push(std::mem::take(&mut field));
                records.push((record_line, std::mem::take(&mut record)));
                line += 1;
                record_line = line;
            }
            _ => field.push(c),
        }
    }
    if in_quotes {
        return Err(format!("line {record_line}: a quoted field is not closed"));
    }
    if !field.is_empty() || !record.is_empty() {
        record.push(field);
        records.push((record_line, record));
    }
    let width = records.first().map_or(0, |(_, r)| r.len());
    for (at, r) in &records {
        if r.len() != width {
            return Err(format!(
                "line {at}: {} fields where the header has {width}",
                r.len()
            ));
        }
    }
    Ok(records.into_iter().map(|(_, r)| r).collect())
}

/// `YYYY-MM-DDTHH:MM:SSZ` for a time after 1970 (the civil-from-days algorithm of Howard
/// Hinnant's "chrono-Compatible Low-Level Date Algorithms").
fn utc_timestamp(time: SystemTime) -> String {
    let secs = time
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let z = days.cast_signed() + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1_460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        rem / 3_600,
        rem % 3_600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    fn fixture() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/criterion")
    }

    fn context() -> Context {
        Context {
            recorded_utc: "2026-12-21T18:30:00Z".to_owned(),
            commit: "0123456789abcdef0123456789abcdef01234567".to_owned(),
            dirty: false,
            cpu_model: "AMD EPYC 9B45, test \"quoted\"".to_owned(),
            cores: 2,
            load_1m_start: "6.80".to_owned(),
            load_1m_end: "7.10".to_owned(),
            command: "cargo bench -p rula-core -- --warm-up-time 1".to_owned(),
            note: "machine shared".to_owned(),
        }
    }

    /// The fixture holds two benchmarks criterion 0.8 wrote (copied from a real run of
    /// rula-core's `scoring` bench under `target/criterion`), and a `base/` folder (another
    /// benchmark's estimates, without its `benchmark.json`) that must not be read.
    #[test]
    fn criterion_estimates_land_in_their_columns() {
        let summaries = read_criterion(&fixture(), None).unwrap();
        let ids: Vec<&str> = summaries.iter().map(|s| s.bench_id.as_str()).collect();
        assert_eq!(ids, ["score/reba", "score/rula"]);
        let rows = rows(&context(), &summaries);
        let column = |name: &str| HEADER.iter().position(|h| *h == name).unwrap();
        // The values of the fixture's score/reba/new/estimates.json, read off the file.
        let reba = &rows[0];
        assert_eq!(reba[column("bench_id")], "score/reba");
        assert_eq!(reba[column("median")], "183113.879");
        assert_eq!(reba[column("median_ci_low")], "161869.280");
        assert_eq!(reba[column("median_ci_high")], "204067.071");
        assert_eq!(reba[column("mean")], "192722.898");
        assert_eq!(reba[column("mean_ci_low")], "164650.319");
        assert_eq!(reba[column("mean_ci_high")], "226300.547");
        assert_eq!(reba[column("throughput_per_iteration")], "1024 elements");
        assert_eq!(reba[column("confidence_level")], "0.95");
        assert_eq!(reba[column("unit")], "ns");
        assert_eq!(reba[column("commit")], context().commit);
        assert_eq!(reba[column("cores")], "2");
        assert_eq!(reba[column("load_1m_end")], "7.10");
        assert!(rows.iter().all(|r| r.len() == HEADER.len()));
    }

    #[test]
    fn appending_keeps_the_old_rows_and_one_header() {
        let summaries = read_criterion(&fixture(), None).unwrap();
        let first = append_rows(None, &context(), &summaries).unwrap();
        let mut later = context();
        later.commit = "fedcba9876543210fedcba9876543210fedcba98".to_owned();
        later.dirty = true;
        let second = append_rows(Some(&first), &later, &summaries[..1]).unwrap();
        assert!(second.starts_with(&first));
        let records = parse_csv(&second).unwrap();
        assert_eq!(records.len(), 1 + 2 + 1);
        assert_eq!(records[0], HEADER);
        assert_eq!(records[1][1], context().commit);
        assert_eq!(records[3][1], later.commit);
        assert_eq!(records[3][2], "true");
        // The CPU model's comma and quotes survive the round trip.
        assert_eq!(records[3][3], context().cpu_model);
        // A file without its last line end still gets whole lines.
        let trimmed = first.trim_end();
        let third = append_rows(Some(trimmed), &later, &summaries[..1]).unwrap();
        assert_eq!(parse_csv(&third).unwrap().len(), 4);
    }

    #[test]
    fn another_header_is_refused() {
        let old = "recorded_utc,commit,median\n2026-12-01T00:00:00Z,abc,1.0\n";
        let error = append_rows(Some(old), &context(), &[]).unwrap_err();
        assert!(error.starts_with("line 1: header"), "{error}");
        let ragged = format!("{}a,b\n", csv_line(&HEADER.map(str::to_owned)));
        let error = append_rows(Some(&ragged), &context(), &[]).unwrap_err();
        assert_eq!(error, "line 2: 2 fields where the header has 19");
    }

    #[test]
    fn only_estimates_written_since_the_run_started_are_read() {
        let future = SystemTime::now() + Duration::from_secs(3_600);
        assert!(read_criterion(&fixture(), Some(future)).unwrap().is_empty());
    }

    #[test]
    fn bad_estimates_name_the_field() {
        let error = summary_from_json(r#"{"median": {}, "mean": {}}"#, None, "x").unwrap_err();
        assert_eq!(error, "`median.point_estimate` is not a finite number");
    }

    #[test]
    fn arguments_pass_through_after_the_separator() {
        let args: Vec<String> = ["--record", "-p", "rula-core", "--", "--warm-up-time", "1"]
            .map(str::to_owned)
            .to_vec();
        let request = parse_request(&args).unwrap();
        assert!(request.record);
        assert_eq!(request.packages, ["rula-core"]);
        assert_eq!(request.criterion_args, ["--warm-up-time", "1"]);
        assert!(parse_request(&["--frobnicate".to_owned()]).is_err());
    }

    #[test]
    fn cpuinfo_gives_the_model_and_the_core_count() {
        let text = "processor\t: 0\nmodel name\t: AMD EPYC 9B45\n\nprocessor\t: 1\nmodel name\t: AMD EPYC 9B45\n";
        assert_eq!(cpu_from_cpuinfo(text), ("AMD EPYC 9B45".to_owned(), 2));
    }

    /// Reference values from GNU date (`date -u -d @SECONDS +%FT%TZ`).
    #[test]
    fn timestamps_are_utc_calendar_dates() {
        let at = |s: u64| utc_timestamp(SystemTime::UNIX_EPOCH + Duration::from_secs(s));
        assert_eq!(at(0), "1970-01-01T00:00:00Z");
        assert_eq!(at(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(at(1_798_223_400), "2026-12-25T18:30:00Z");
        assert_eq!(at(4_107_542_399), "2100-02-28T23:59:59Z");
    }
}
