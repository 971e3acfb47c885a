//! How reliably the teacher sees a hand's motion (issue 19): a sweep of one- and
//! two-hand movements, vertical and horizontal, 5–40 cm at 2–30 cm/s on average,
//! synthesised with a real glove's errors (white noise, a drifting bias, a tilt
//! error leaking gravity, ±10 % force error) and read back through the glove CSV and
//! the states file into `teacher explain`'s answer; and still holds that must not
//! move. Prints the detection table; asserts detection ≥ 95 % from 3 cm/s up for
//! 10 cm and more, the direction right whenever a motion is reported, and still
//! holds reported as moving in at most 5 %.

use manyhands_shared::catalog::Catalog;
use manyhands_shared::math::Vec3;
use manyhands_teacher::allocate::{allocate, answer_json};
use manyhands_teacher::classify::{AnswerSource, Answers, classify};
use manyhands_teacher::demo::{assemble, read_glove_csv, write_glove_csv};
use manyhands_teacher::features::Signals;
use manyhands_teacher::states::{parse_states, validate_states};
use manyhands_teacher::synth::movements::{hold_still, move_object};
use manyhands_teacher::synth::noise::{ImuProfile, Noise};
use manyhands_teacher::synth::tasks::TaskScript;
use manyhands_teacher::synth::{DEFAULT_NOISE, render_task};

const SEEDS: u64 = 10;
const DISTANCES_M: [f64; 4] = [0.05, 0.10, 0.20, 0.40];
const SPEEDS_MPS: [f64; 6] = [0.02, 0.03, 0.05, 0.10, 0.20, 0.30];
/// Each direction with the word `teacher explain` must give for it.
const VERTICAL: [(Vec3, &str); 2] = [(Vec3::Z, "+z"), (Vec3::new(0.0, 0.0, -1.0), "-z")];
const HORIZONTAL: [(Vec3, &str); 2] = [(Vec3::X, "+x"), (Vec3::new(0.0, -1.0, 0.0), "-y")];

/// `teacher explain --json`'s answer for a script, through the glove CSV and the
/// states TOML, as a user's files would go.
fn explain(ts: &TaskScript, seed: u64) -> serde_json::Value {
    explain_with(ts, seed, Noise::glove(DEFAULT_NOISE))
}

/// [`explain`] with a glove that errs as `noise` says.
fn explain_with(ts: &TaskScript, seed: u64, noise: Noise) -> serde_json::Value {
    let s = render_task(ts, seed, noise);
    let csv = write_glove_csv(&s.log);
    let log = read_glove_csv(csv.as_bytes(), "sweep").expect("the written CSV reads back");
    let states = parse_states(&s.states.to_toml(), "sweep").expect("states read back");
    let data = assemble(log, Some(s.frames.clone()));
    validate_states(&states, &data, "sweep").expect("valid states");
    let signals = Signals::new(&data);
    let answers = Answers {
        flipped: false,
        flipped_from: AnswerSource::Flag,
        slipped: false,
        slipped_from: AnswerSource::Flag,
    };
    let c = classify(&signals, &states, answers);
    let catalog = Catalog::paper_default();
    let a = allocate(&c, &states, &signals, &catalog);
    answer_json(&a, &catalog)
}

/// The motion word of every hand used.
fn motions(answer: &serde_json::Value) -> Vec<String> {
    answer["per_hand"]
        .as_array()
        .expect("per_hand")
        .iter()
        .map(|h| h["motion"].as_str().expect("motion").to_string())
        .collect()
}

#[derive(Default, Clone, Copy)]
struct Cell {
    cases: usize,
    detected: usize,
    wrong: usize,
}

impl Cell {
    fn rate(&self) -> f64 {
        self.detected as f64 / self.cases.max(1) as f64
    }
}

fn sweep_cell(hands: usize, dirs: &[(Vec3, &str)], d_m: f64, v_mps: f64) -> (Cell, Vec<String>) {
    let mut cell = Cell::default();
    let mut wrong = Vec::new();
    for (k, (dir, word)) in dirs.iter().enumerate() {
        let ts = move_object(dir.scale(d_m), v_mps, hands == 2);
        for seed in 0..SEEDS {
            let seed = seed + 1000 * k as u64;
            let answer = explain(&ts, seed);
            let got = motions(&answer);
            assert_eq!(got.len(), hands, "hands used: {answer}");
            for m in got {
                cell.cases += 1;
                if m == "none" {
                    continue;
                }
                cell.detected += 1;
                if m != *word {
                    cell.wrong += 1;
                    wrong.push(format!(
                        "{hands} hand(s) {word} {:.0} cm at {:.0} cm/s seed {seed}: reported {m}",
                        d_m * 100.0,
                        v_mps * 100.0
                    ));
                }
            }
        }
    }
    (cell, wrong)
}

#[test]
fn movements_are_detected_with_the_right_direction() {
    let mut table = String::from(
        "\nmotion detected (of hands moved), by average speed and displacement:\n\
         hands axis        speed  |    5 cm |   10 cm |   20 cm |   40 cm\n",
    );
    let mut short = Vec::new();
    let mut wrong_all = Vec::new();
    for hands in [1, 2] {
        for (axis, dirs) in [("vertical", &VERTICAL), ("horizontal", &HORIZONTAL)] {
            for v in SPEEDS_MPS {
                table.push_str(&format!("{hands}     {axis:<10} {:>3.0} cm/s", v * 100.0));
                for d in DISTANCES_M {
                    let (cell, wrong) = sweep_cell(hands, dirs, d, v);
                    table.push_str(&format!(" | {:>3}/{:<3}", cell.detected, cell.cases));
                    if v >= 0.03 - 1e-9 && d >= 0.10 - 1e-9 && cell.rate() < 0.95 {
                        short.push(format!(
                            "{hands} hand(s) {axis} {:.0} cm at {:.0} cm/s: {}/{}",
                            d * 100.0,
                            v * 100.0,
                            cell.detected,
                            cell.cases
                        ));
                    }
                    wrong_all.extend(wrong);
                }
                table.push('\n');
            }
        }
    }
    println!("{table}");
    println!("wrong directions: {}", wrong_all.len());
    for w in &wrong_all {
        println!("  {w}");
    }
    assert!(
        short.is_empty(),
        "detected in < 95 %:\n{}\n{table}",
        short.join("\n")
    );
    assert!(
        wrong_all.is_empty(),
        "wrong direction:\n{}",
        wrong_all.join("\n")
    );
}

#[test]
fn still_holds_do_not_move() {
    let mut table = String::from("\nstill holds reported as moving (of hands held):\n");
    let mut moving = 0;
    let mut cases = 0;
    let mut which = Vec::new();
    for hands in [1, 2] {
        for duration_s in [3.0, 5.0, 7.0, 10.0] {
            let ts = hold_still(duration_s, hands == 2);
            let mut cell = Cell::default();
            for seed in 0..2 * SEEDS {
                let answer = explain(&ts, 7000 + seed);
                for (h, m) in answer["per_hand"]
                    .as_array()
                    .expect("per_hand")
                    .iter()
                    .zip(motions(&answer))
                {
                    cell.cases += 1;
                    let lifts = answer["rules"].as_array().expect("rules").iter().any(|r| {
                        r["rule"] == 5
                            && r["detail"]
                                .as_str()
                                .is_some_and(|d| !d.contains("no motion beyond"))
                    });
                    if m != "none" || lifts {
                        cell.detected += 1;
                        which.push(format!(
                            "{hands} hand(s) hold {duration_s} s seed {}: {} reported {m}",
                            7000 + seed,
                            h["hand"]
                        ));
                    }
                }
            }
            table.push_str(&format!(
                "{hands} hand(s), hold {duration_s:>4.1} s: {}/{}\n",
                cell.detected, cell.cases
            ));
            moving += cell.detected;
            cases += cell.cases;
        }
    }
    println!("{table}total {moving}/{cases}");
    for w in &which {
        println!("  {w}");
    }
    assert!(
        moving as f64 <= 0.05 * cases as f64,
        "{moving}/{cases} still holds reported as moving\n{table}\n{}",
        which.join("\n")
    );
}

/// Seeds per case of [`imu_profiles_from_datasheets`].
const PROFILE_SEEDS: u64 = 8;

/// The named IMUs of `teacher synth --imu` (their datasheets' figures): per
/// profile, movements of 10 and 20 cm at 3–10 cm/s seen with the right direction,
/// and still holds of 3–10 s said still for sure (`none`, certainty `sure`, not
/// `cannot_tell`), and no hold ever claimed as motion (a motion word the teacher
/// is sure of). The goal is 95 % of each: the BNO055 class reaches it for both,
/// the MPU-6050 class for the movements; its holds come out `cannot_tell` (never
/// claimed as motion) in more than half the seeds, so they have the floor they
/// reach today (printed; a change that does worse fails).
#[test]
fn imu_profiles_from_datasheets() {
    // (profile, movements seen, holds said still): the floors.
    let floors = [
        (ImuProfile::Bno055, 0.95, 0.95),
        (ImuProfile::Mpu6050, 0.95, 0.4),
    ];
    let mut table = String::from(
        "\nprofile   | movements seen, right direction | still holds said still (sure)\n",
    );
    let mut under = Vec::new();
    for (profile, moved_floor, still_floor) in floors {
        let noise = profile.noise(DEFAULT_NOISE);
        let (mut seen, mut moved, mut wrong) = (0, 0, Vec::new());
        for (dir, word) in VERTICAL.iter().chain(HORIZONTAL.iter()) {
            for d in [0.10, 0.20] {
                for v in [0.03, 0.05, 0.10] {
                    let ts = move_object(dir.scale(d), v, false);
                    for seed in 0..PROFILE_SEEDS {
                        let got = motions(&explain_with(&ts, 9000 + seed, noise));
                        moved += 1;
                        match got.first().map(String::as_str) {
                            Some(m) if m == *word => seen += 1,
                            Some("none") | None => {}
                            Some(m) => wrong.push(format!(
                                "{profile:?} {word} {d} m at {v} m/s seed {seed}: {m}"
                            )),
                        }
                    }
                }
            }
        }
        let (mut still, mut held, mut moving) = (0, 0, 0);
        for duration_s in [3.0, 5.0, 10.0] {
            let ts = hold_still(duration_s, false);
            for seed in 0..PROFILE_SEEDS {
                let a = explain_with(&ts, 9500 + seed, noise);
                let h = &a["per_hand"][0];
                held += 1;
                let m = h["motion"].as_str().unwrap_or("?");
                if m == "none" && h["motion_certainty"] == "sure" {
                    still += 1;
                }
                // Claimed as motion: a motion word the teacher is sure of.
                if m != "none" && h["motion_certainty"] == "sure" {
                    moving += 1;
                }
            }
        }
        let (moved_share, still_share) = (seen as f64 / moved as f64, still as f64 / held as f64);
        table.push_str(&format!(
            "{profile:?} | {seen}/{moved} ({:.0} %), {} wrong direction | {still}/{held} ({:.0} %), {moving} claimed as motion\n",
            moved_share * 100.0,
            wrong.len(),
            still_share * 100.0
        ));
        if moved_share < moved_floor || still_share < still_floor || !wrong.is_empty() || moving > 0
        {
            under.push(format!(
                "{profile:?}: {wrong:?}, {moving} holds claimed as motion"
            ));
        }
    }
    println!("{table}");
    assert!(under.is_empty(), "{}\n{table}", under.join("\n"));
}
