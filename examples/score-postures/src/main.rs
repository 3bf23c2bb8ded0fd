//! Score postures with rula-core: `cargo run -p score-postures [-- FILE.jsonl]`.
//!
//! Each line of the JSON Lines file (default: `examples/postures.jsonl`) is one posture with an
//! `id` and a `method`: `rula` (full RULA, McAtamney & Corlett 1993), `arm` (the teleoperation
//! thesis's arm-only RULA from elbow and wrist positions), `reba` (Hignett & McAtamney 2000) or
//! `reba_measured` (measured joint angles through a REBA profile). The rest of the line is
//! rula-core's `Request`; scoring it gives an `Outcome` with every sub-score. A line that does
//! not parse or score is reported with its number and the rest are still scored.
#![allow(clippy::print_stdout, reason = "an example prints its report")]
#![allow(clippy::print_stderr, reason = "an example reports bad lines")]

use std::path::{Path, PathBuf};

use rula_core::request::{Outcome, Request};

/// One scored line.
#[derive(Debug, Clone)]
struct Scored {
    id: String,
    method: &'static str,
    outcome: Outcome,
}

/// What a file gave: the scored lines and, for each bad line, its number and why.
#[derive(Debug, Default)]
struct Report {
    scored: Vec<Scored>,
    bad_lines: Vec<(usize, String)>,
}

fn method_of(outcome: &Outcome) -> &'static str {
    match outcome {
        Outcome::Rula(_) => "RULA",
        Outcome::Arm(_) => "arm-only RULA",
        Outcome::Reba(_) => "REBA",
    }
}

/// Scores one line: `{"id": ..., "method": ..., ...}`.
fn score_line(line: &str) -> Result<Scored, String> {
    let mut value: serde_json::Value = serde_json::from_str(line).map_err(|e| e.to_string())?;
    let id = value
        .as_object_mut()
        .and_then(|o| o.remove("id"))
        .and_then(|id| id.as_str().map(str::to_owned))
        .unwrap_or_default();
    let request: Request = serde_json::from_value(value).map_err(|e| e.to_string())?;
    let outcome = request.score().map_err(|e| e.to_string())?;
    Ok(Scored {
        id,
        method: method_of(&outcome),
        outcome,
    })
}

/// Scores every non-empty line of `text`.
fn score_text(text: &str) -> Report {
    let mut report = Report::default();
    for (index, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        match score_line(line) {
            Ok(s) => report.scored.push(s),
            Err(why) => report.bad_lines.push((index + 1, why)),
        }
    }
    report
}

fn default_input() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../postures.jsonl")
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args_os()
        .nth(1)
        .map_or_else(default_input, PathBuf::from);
    let text = std::fs::read_to_string(&path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let report = score_text(&text);
    println!("{:<14} {:<14} {:>5}  level", "id", "method", "score");
    for s in &report.scored {
        println!(
            "{:<14} {:<14} {:>5}  {}",
            s.id,
            s.method,
            s.outcome.score(),
            s.outcome.level()
        );
    }
    for (line, why) in &report.bad_lines {
        eprintln!("{}:{line}: {why}", path.display());
    }
    println!(
        "{} postures scored, {} lines rejected",
        report.scored.len(),
        report.bad_lines.len()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn score_of(report: &Report, id: &str) -> u8 {
        report
            .scored
            .iter()
            .find(|s| s.id == id)
            .unwrap_or_else(|| panic!("{id} not scored: {report:?}"))
            .outcome
            .score()
    }

    /// The committed file's postures against scores worked by hand from the published
    /// worksheets and tables (not from rula-core).
    #[test]
    fn the_postures_score_as_the_worksheets_give_by_hand() {
        let text = std::fs::read_to_string(default_input()).unwrap();
        let report = score_text(&text);
        assert!(report.bad_lines.is_empty(), "{:?}", report.bad_lines);
        assert_eq!(report.scored.len(), 7);
        // Thesis: the upper arm hanging, the forearm level and forward is the ideal, RULA 1.
        assert_eq!(score_of(&report, "arm-good"), 1);
        // RULA worksheet: upper arm 30° → 2, lower arm 90° → 1, wrist 10° → 2, twist mid → 1:
        // Table A 3, +1 static → C 4. Neck 15° → 2, trunk 10° (supported sitting 1, else 2),
        // legs 1: Table B 2, +1 static → D 3. Table C (4, 3) = 3.
        assert_eq!(score_of(&report, "rula-desk"), 3);
        // Upper arm 120° → 4, raised +1 → 5; lower arm 40° → 2; wrist 25° extension → 3,
        // deviated +1 → 4; twist at end of range → 2: Table A 7, +1 static, +2 static 2–10 kg
        // → C 10 (row 8+). Neck in extension → 4, trunk 0° → 1, legs 1: Table B 5.
        // Table C (8+, 5) = 7.
        assert_eq!(score_of(&report, "rula-overhead"), 7);
        // REBA: neck 10° → 1, trunk 0° → 1, legs bilateral 1: Table A 1, load 0 → A 1. Upper
        // arms 0° → 1, elbows 80° → 1, wrists 0° → 1: Table B 1 → B 1. Table C (1, 1) = 1.
        assert_eq!(score_of(&report, "reba-neutral"), 1);
        // REBA: neck 25° → 2; trunk 45° → 3, twisted +1 → 4; legs 1, knees 50° +1 → 2:
        // Table A 6, load 12 kg +2 → A 8. Right arm (the worse): upper arm 70° → 3, abducted
        // +1 → 4; elbow 110° → 2; wrist 20° → 2: Table B 6, coupling fair +1 → B 7.
        // Table C (8, 7) = 10, +1 repeated small-range actions → 11.
        assert_eq!(score_of(&report, "reba-lifting"), 11);
    }

    #[test]
    fn a_bad_line_is_reported_with_its_number_and_the_others_are_scored() {
        let good = r#"{"id":"a","method":"arm","posture":{"elbow_in_shoulder_m":[0,0,-0.3],"wrist_in_shoulder_m":[0,0.29,-0.3]}}"#;
        let out_of_range = r#"{"id":"b","method":"rula","posture":{"upper_arm":{"flexion_deg":400.0},"lower_arm":{"flexion_deg":90.0},"wrist":{"flexion_deg":0.0},"neck":{"flexion_deg":0.0},"trunk":{"flexion_deg":0.0},"legs":"supported"}}"#;
        let text = format!("{good}\nnot json\n{out_of_range}\n{good}\n");
        let report = score_text(&text);
        assert_eq!(report.scored.len(), 2);
        let lines: Vec<usize> = report.bad_lines.iter().map(|b| b.0).collect();
        assert_eq!(lines, [2, 3]);
        assert!(
            report.bad_lines[1].1.contains("upper_arm.flexion_deg"),
            "{:?}",
            report.bad_lines
        );
    }
}
