//! Reading the glove log CSV of docs/formats.md §1.
//!
//! Both hands in one file, rows interleaved, a header row, `#` comment lines, extra
//! columns ignored. Every value is checked at the edge: times strictly increasing per
//! hand, forces finite and ≥ 0, quaternions within 1e-3 of unit length (then
//! normalised), accelerations finite.

use std::io::Read;

use manyhands_shared::Hand;
use manyhands_shared::math::{Quat, Vec3};
use manyhands_shared::teaching::{FORCE_SENSORS, GloveSample};

use super::error::DemoError;

/// Columns every glove log must have, in the spec's order.
pub const REQUIRED_COLUMNS: [&str; 19] = [
    "t_ms", "hand", "f1", "f2", "f3", "f4", "f5", "f6", "f7", "qw", "qx", "qy", "qz", "ax", "ay",
    "az", "gx", "gy", "gz",
];

/// The CSV reader's buffer: the readers stream from the open file, record by record.
pub(super) const CSV_BUFFER_BYTES: usize = 1 << 16;

/// How far a quaternion's norm may be from 1 before the row is refused.
pub const QUAT_NORM_TOLERANCE: f64 = 1e-3;

/// Both hands' samples as read, each stream in time order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GloveLog {
    /// Left glove samples.
    pub left: Vec<GloveSample>,
    /// Right glove samples.
    pub right: Vec<GloveSample>,
}

/// Reads a glove log from `reader`, record by record (one reused record buffer, no
/// copy of the text kept); `origin` names the file in errors.
pub fn read_glove_csv<R: Read>(reader: R, origin: &str) -> Result<GloveLog, DemoError> {
    let mut rdr = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .has_headers(true)
        // Reads straight from the file: a larger buffer, fewer system calls.
        .buffer_capacity(CSV_BUFFER_BYTES)
        .from_reader(reader);
    let headers = rdr.headers().map_err(|e| csv_error(origin, &e))?.clone();
    if headers.is_empty() || (headers.len() == 1 && headers[0].is_empty()) {
        return Err(DemoError::Empty {
            path: origin.into(),
            what: "no header row".into(),
        });
    }
    // After the header the reader stands at the start of the next line.
    let header_line = rdr.position().line().saturating_sub(1).max(1);
    let idx = column_indices(&headers, origin, header_line)?;

    let mut log = GloveLog::default();
    let mut last: [Option<(f64, u64)>; 2] = [None, None];
    let mut record = csv::StringRecord::new();
    loop {
        match rdr.read_record(&mut record) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => return Err(csv_error(origin, &e)),
        }
        let line = record.position().map(|p| p.line()).unwrap_or(0);
        let sample = parse_sample(&record, &idx, origin, line)?;
        let (t_ms, hand) = (sample.t_ms, sample.hand);
        let slot = &mut last[hand.index()];
        if let Some((prev_t, prev_line)) = *slot
            && t_ms <= prev_t
        {
            return Err(DemoError::NotIncreasing {
                path: origin.into(),
                line,
                stream: hand.to_string(),
                t_ms,
                prev_t_ms: prev_t,
                prev_line,
            });
        }
        *slot = Some((t_ms, line));
        match hand {
            Hand::Left => log.left.push(sample),
            Hand::Right => log.right.push(sample),
        }
    }
    if log.left.is_empty() && log.right.is_empty() {
        return Err(DemoError::Empty {
            path: origin.into(),
            what: "no samples (only a header)".into(),
        });
    }
    for (hand, samples) in [(Hand::Left, &log.left), (Hand::Right, &log.right)] {
        check_rate(hand, samples.iter().map(|s| s.t_ms), origin)?;
    }
    Ok(log)
}

/// The shortest plausible time between two samples of one glove, ms (2 kHz).
pub const MIN_SAMPLE_INTERVAL_MS: f64 = 0.5;
/// The longest plausible typical time between two samples, ms (2 Hz; a gap of one
/// hand may be longer, its median may not).
pub const MAX_SAMPLE_INTERVAL_MS: f64 = 500.0;
/// Samples a hand needs before its rate is judged.
const RATE_SAMPLES: usize = 8;

/// Refuses a hand whose median sample interval no glove has (docs/formats.md §1).
fn check_rate(hand: Hand, t_ms: impl Iterator<Item = f64>, origin: &str) -> Result<(), DemoError> {
    let t: Vec<f64> = t_ms.collect();
    if t.len() < RATE_SAMPLES {
        return Ok(());
    }
    let mut dt: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    dt.sort_by(f64::total_cmp);
    let median = dt[dt.len() / 2];
    if (MIN_SAMPLE_INTERVAL_MS..=MAX_SAMPLE_INTERVAL_MS).contains(&median) {
        return Ok(());
    }
    let hint = if median < MIN_SAMPLE_INTERVAL_MS {
        format!(
            "Are the times in seconds? t_ms is milliseconds: {} would be {} ms.",
            t[1],
            t[1] * 1000.0
        )
    } else {
        format!(
            "Are the times in microseconds? t_ms is milliseconds: {} would be {} ms.",
            t[1],
            t[1] / 1000.0
        )
    };
    Err(DemoError::ImplausibleRate {
        path: origin.into(),
        hand: hand.to_string(),
        median_ms: median,
        rate_hz: 1000.0 / median,
        samples: t.len(),
        min_ms: MIN_SAMPLE_INTERVAL_MS,
        max_ms: MAX_SAMPLE_INTERVAL_MS,
        hint,
    })
}

/// Where each of [`REQUIRED_COLUMNS`] is in the header, or which are missing.
fn column_indices(
    headers: &csv::StringRecord,
    origin: &str,
    header_line: u64,
) -> Result<[usize; REQUIRED_COLUMNS.len()], DemoError> {
    let mut idx = [0usize; REQUIRED_COLUMNS.len()];
    let mut missing = Vec::new();
    for (k, name) in REQUIRED_COLUMNS.iter().enumerate() {
        match headers.iter().position(|h| h == *name) {
            Some(i) => idx[k] = i,
            None => missing.push(*name),
        }
    }
    if !missing.is_empty() {
        return Err(DemoError::MissingColumns {
            path: origin.into(),
            line: header_line,
            missing: missing.join(", "),
            found: headers.iter().collect::<Vec<_>>().join(", "),
        });
    }
    Ok(idx)
}

/// One row as a sample, every value checked (`idx`: the required columns'
/// positions; `line`: the row's, for errors).
fn parse_sample(
    record: &csv::StringRecord,
    idx: &[usize; REQUIRED_COLUMNS.len()],
    origin: &str,
    line: u64,
) -> Result<GloveSample, DemoError> {
    let field = |k: usize| record.get(idx[k]).unwrap_or("");
    let number = |k: usize| -> Result<f64, DemoError> {
        let text = field(k);
        let bad = |reason: &str| DemoError::Field {
            path: origin.into(),
            line,
            column: REQUIRED_COLUMNS[k].into(),
            value: text.into(),
            reason: reason.into(),
        };
        let v: f64 = text.parse().map_err(|_| bad("not a number"))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(bad("not a finite number"))
        }
    };

    let t_ms = number(0)?;
    if t_ms < 0.0 {
        return Err(field_error(
            origin,
            line,
            "t_ms",
            field(0),
            "time before the start of the demonstration",
        ));
    }
    let hand: Hand = field(1).parse().map_err(|_| {
        field_error(
            origin,
            line,
            "hand",
            field(1),
            "unknown hand (expected \"left\" or \"right\")",
        )
    })?;
    let mut forces_n = [0.0; FORCE_SENSORS];
    for (s, f) in forces_n.iter_mut().enumerate() {
        let v = number(2 + s)?;
        if v < 0.0 {
            return Err(field_error(
                origin,
                line,
                REQUIRED_COLUMNS[2 + s],
                field(2 + s),
                "negative force",
            ));
        }
        *f = v;
    }
    let q = Quat::new(number(9)?, number(10)?, number(11)?, number(12)?);
    let norm = q.norm();
    if (norm - 1.0).abs() > QUAT_NORM_TOLERANCE {
        return Err(DemoError::Field {
            path: origin.into(),
            line,
            column: "qw,qx,qy,qz".into(),
            value: format!("{},{},{},{}", field(9), field(10), field(11), field(12)),
            reason: format!(
                "quaternion norm {norm:.6} is further than {QUAT_NORM_TOLERANCE} from 1"
            ),
        });
    }
    let accel_glove_mps2 = Vec3::new(number(13)?, number(14)?, number(15)?);
    let accel_world_mps2 = Vec3::new(number(16)?, number(17)?, number(18)?);
    Ok(GloveSample {
        t_ms,
        hand,
        forces_n,
        orientation: q.normalized(),
        accel_glove_mps2,
        accel_world_mps2,
    })
}

fn field_error(path: &str, line: u64, column: &str, value: &str, reason: &str) -> DemoError {
    DemoError::Field {
        path: path.into(),
        line,
        column: column.into(),
        value: value.into(),
        reason: reason.into(),
    }
}

pub(super) fn csv_error(path: &str, e: &csv::Error) -> DemoError {
    let line = e.position().map(|p| p.line()).unwrap_or(0);
    match e.kind() {
        csv::ErrorKind::Io(io) => DemoError::Io {
            path: path.into(),
            reason: io.to_string(),
        },
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => DemoError::Row {
            path: path.into(),
            line,
            reason: format!("has {len} fields, the header has {expected_len}"),
        },
        csv::ErrorKind::Utf8 { .. } => DemoError::Row {
            path: path.into(),
            line,
            reason: "is not valid UTF-8".into(),
        },
        _ => DemoError::Row {
            path: path.into(),
            line,
            reason: e.to_string(),
        },
    }
}

/// Writes samples of both hands as a glove log CSV, rows in time order.
pub fn write_glove_csv(log: &GloveLog) -> String {
    let mut rows: Vec<&GloveSample> = log.left.iter().chain(log.right.iter()).collect();
    rows.sort_by(|a, b| a.t_ms.total_cmp(&b.t_ms).then(a.hand.cmp(&b.hand)));
    let mut out = Vec::with_capacity(rows.len() * 160);
    write_glove_header(&mut out).expect("writing to memory cannot fail");
    for s in rows {
        write_glove_row(&mut out, s).expect("writing to memory cannot fail");
    }
    String::from_utf8(out).expect("the rows are ASCII")
}

/// Writes the comment line and header row of a glove log CSV.
pub fn write_glove_header<W: std::io::Write>(w: &mut W) -> std::io::Result<()> {
    writeln!(w, "# manyhands glove log (docs/formats.md §1)")?;
    writeln!(w, "{}", REQUIRED_COLUMNS.join(","))
}

/// Writes one sample as a glove log CSV row (the caller keeps rows in time order).
pub fn write_glove_row<W: std::io::Write>(w: &mut W, s: &GloveSample) -> std::io::Result<()> {
    let f = &s.forces_n;
    let q = s.orientation;
    let (a, g) = (s.accel_glove_mps2, s.accel_world_mps2);
    writeln!(
        w,
        "{:.1},{},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.6},{:.6},{:.6},{:.6},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4}",
        s.t_ms,
        s.hand,
        f[0],
        f[1],
        f[2],
        f[3],
        f[4],
        f[5],
        f[6],
        q.w,
        q.x,
        q.y,
        q.z,
        a.x,
        a.y,
        a.z,
        g.x,
        g.y,
        g.z
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "t_ms,hand,f1,f2,f3,f4,f5,f6,f7,qw,qx,qy,qz,ax,ay,az,gx,gy,gz";

    fn row(t: &str, hand: &str, f1: &str, qw: &str) -> String {
        format!("{t},{hand},{f1},0,0,0,0,0,0,{qw},0,0,0,0,0,0,0,0,0")
    }

    fn read(text: &str) -> Result<GloveLog, DemoError> {
        read_glove_csv(text.as_bytes(), "demo.csv")
    }

    #[test]
    fn interleaved_hands_extra_columns_and_comments_are_read() {
        let text = format!(
            "# a comment\n{HEADER},extra\n{},x\n# another\n{},y\n{},z\n",
            row("0", "right", "1.5", "1"),
            row("10", "left", "0", "1"),
            row("35", "right", "2", "1")
        );
        let log = read(&text).expect("valid");
        assert_eq!(log.right.len(), 2);
        assert_eq!(log.left.len(), 1);
        assert_eq!(log.right[1].force_n(), 2.0);
    }

    #[test]
    fn missing_column_is_named() {
        let text = "t_ms,hand,f1\n0,right,1\n";
        let e = read(text).unwrap_err().to_string();
        assert!(
            e.contains("demo.csv") && e.contains("f2") && e.contains("qw"),
            "{e}"
        );
    }

    #[test]
    fn renamed_column_is_named() {
        let text = format!(
            "{}\n{}\n",
            HEADER.replace("f4", "force4"),
            row("0", "right", "1", "1")
        );
        let e = read(&text).unwrap_err().to_string();
        assert!(
            e.contains("missing column(s) f4") && e.contains("force4"),
            "{e}"
        );
    }

    #[test]
    fn non_monotonic_time_is_refused_with_both_lines() {
        let text = format!(
            "{HEADER}\n{}\n{}\n",
            row("35", "right", "1", "1"),
            row("35", "right", "1", "1")
        );
        let e = read(&text).unwrap_err();
        assert!(
            matches!(
                e,
                DemoError::NotIncreasing {
                    line: 3,
                    prev_line: 2,
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn nan_force_is_refused() {
        let text = format!("{HEADER}\n{}\n", row("0", "left", "NaN", "1"));
        let e = read(&text).unwrap_err().to_string();
        assert!(
            e.contains("line 2") && e.contains("f1") && e.contains("finite"),
            "{e}"
        );
    }

    #[test]
    fn negative_force_is_refused() {
        let text = format!("{HEADER}\n{}\n", row("0", "left", "-0.5", "1"));
        let e = read(&text).unwrap_err().to_string();
        assert!(e.contains("negative force") && e.contains("f1"), "{e}");
    }

    #[test]
    fn quaternion_far_from_unit_is_refused_near_one_is_normalised() {
        let bad = format!("{HEADER}\n{}\n", row("0", "left", "0", "1.01"));
        let e = read(&bad).unwrap_err().to_string();
        assert!(e.contains("quaternion norm"), "{e}");
        let ok = format!("{HEADER}\n{}\n", row("0", "left", "0", "1.0005"));
        let log = read(&ok).expect("within tolerance");
        assert!((log.left[0].orientation.norm() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn unknown_hand_is_refused() {
        let text = format!("{HEADER}\n{}\n", row("0", "middle", "0", "1"));
        let e = read(&text).unwrap_err().to_string();
        assert!(e.contains("column hand") && e.contains("middle"), "{e}");
    }

    #[test]
    fn empty_file_and_header_only_are_refused() {
        assert!(matches!(read(""), Err(DemoError::Empty { .. })));
        assert!(matches!(
            read(&format!("{HEADER}\n")),
            Err(DemoError::Empty { .. })
        ));
    }

    #[test]
    fn short_row_is_refused_with_its_line() {
        let text = format!("{HEADER}\n0,right,1,2\n");
        let e = read(&text).unwrap_err();
        assert!(matches!(e, DemoError::Row { line: 2, .. }), "{e}");
    }

    #[test]
    fn written_log_reads_back() {
        let text = format!(
            "{HEADER}\n{}\n{}\n",
            row("0", "right", "1.5", "1"),
            row("17.5", "left", "3", "1")
        );
        let log = read(&text).expect("valid");
        let again = read(&write_glove_csv(&log)).expect("round trip");
        assert_eq!(again, log);
    }
}
