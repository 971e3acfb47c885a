//! `teacher synth`: the paper's four demonstrations, synthesised.
//!
//! Writes what a person with the paper's gloves would hand the teacher: a glove log
//! (docs/formats.md §1), video frame times (§2) and the states a careful person would
//! mark (§3). Seeded and deterministic: the same task, seed and noise give the same
//! bytes. The glove samples every 35 ms (±3 ms jitter, so readers cannot assume a
//! fixed rate); the video runs at 30 fps; force sensors err by up to `noise`
//! (a fraction, the glove's worst is 0.3) and the IMU errs as a real glove's does
//! ([`noise`]: white noise, a drifting bias, a tilt error that leaks gravity).

pub mod movements;
pub mod noise;
pub mod raster;
pub mod sampling;
pub mod script;
pub mod tasks;
pub mod video;

use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use manyhands_shared::teaching::frames::DEFAULT_FPS;
use manyhands_shared::teaching::{StateSpan, StatesFile, VideoFrame};
use manyhands_shared::{Hand, PaperTask};

use crate::demo::{GloveLog, write_glove_csv};
use noise::Noise;
use script::render;
use tasks::TaskScript;

/// The glove's sample period (§4.1.1: "every 35 ms").
pub const GLOVE_PERIOD_MS: f64 = 35.0;
/// Default sensor noise of `teacher synth`, as a fraction.
pub const DEFAULT_NOISE: f64 = 0.1;
/// The glove's worst measurement error (§4.1.1: "approximately 30 % at the most").
pub const MAX_NOISE: f64 = 0.3;

/// What to synthesise.
#[derive(Debug, Clone, Copy)]
pub struct SynthOptions {
    /// Which paper task.
    pub task: PaperTask,
    /// Seed of every random draw.
    pub seed: u64,
    /// Force-sensor error, fraction in `[0, 0.3]`.
    pub noise: f64,
}

/// A synthesised demonstration.
#[derive(Debug, Clone)]
pub struct Synthesized {
    /// Both gloves' samples.
    pub log: GloveLog,
    /// Video frame times.
    pub frames: Vec<VideoFrame>,
    /// Ground-truth states and answers.
    pub states: StatesFile,
}

/// `noise` was outside what the glove can err.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("--noise {0} is outside 0..=0.3 (the glove errs by up to 30 %)")]
pub struct BadNoise(pub f64);

/// Synthesises one of the paper's demonstrations.
pub fn synthesize(opts: SynthOptions) -> Result<Synthesized, BadNoise> {
    synthesize_with_imu(opts, noise::ImuProfile::Glove)
}

/// Synthesises one of the paper's demonstrations with a glove of the IMU `imu`.
pub fn synthesize_with_imu(
    opts: SynthOptions,
    imu: noise::ImuProfile,
) -> Result<Synthesized, BadNoise> {
    if !(opts.noise.is_finite() && (0.0..=MAX_NOISE).contains(&opts.noise)) {
        return Err(BadNoise(opts.noise));
    }
    let ts = tasks::script(opts.task);
    Ok(render_task(
        &ts,
        opts.seed ^ (opts.task as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
        imu.noise(opts.noise),
    ))
}

/// Renders any two-hand script (a paper task's or a test's) with the glove's errors,
/// every random draw from `seed`.
pub fn render_task(ts: &TaskScript, seed: u64, noise: Noise) -> Synthesized {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let right = render(
        &ts.right,
        Hand::Right,
        GLOVE_PERIOD_MS,
        0.0,
        3.0,
        noise,
        &mut rng,
    );
    let left = render(
        &ts.left,
        Hand::Left,
        GLOVE_PERIOD_MS,
        17.0,
        3.0,
        noise,
        &mut rng,
    );
    let duration_ms = ts.right.duration_s().max(ts.left.duration_s()) * 1000.0;
    let period = 1000.0 / DEFAULT_FPS;
    let frames = (0..)
        .map(|k: u64| VideoFrame {
            frame: k,
            t_ms: ((k as f64 * period) * 1000.0).round() / 1000.0,
        })
        .take_while(|f| f.t_ms <= duration_ms)
        .collect();

    let mut states = Vec::new();
    for (hand, script) in [(Hand::Right, &ts.right), (Hand::Left, &ts.left)] {
        for (name, start_s, end_s) in script.states() {
            states.push(StateSpan {
                hand,
                name: name.into(),
                start_ms: start_s * 1000.0,
                end_ms: end_s * 1000.0,
            });
        }
    }
    for &(is_left, name, start_s, end_s) in &ts.idle_marks {
        let hand = if is_left { Hand::Left } else { Hand::Right };
        states.push(StateSpan {
            hand,
            name: name.into(),
            start_ms: start_s * 1000.0,
            end_ms: end_s * 1000.0,
        });
    }
    states.sort_by(|a, b| {
        a.hand
            .cmp(&b.hand)
            .reverse()
            .then(a.start_ms.total_cmp(&b.start_ms))
    });
    Synthesized {
        log: GloveLog { left, right },
        frames,
        states: StatesFile {
            flipped: Some(ts.flipped),
            slipped: Some(ts.slipped),
            states,
        },
    }
}

/// The files `teacher synth` writes into its output directory.
#[derive(Debug, Clone)]
pub struct SynthFiles {
    /// The glove log.
    pub glove: PathBuf,
    /// The frame times.
    pub frames: PathBuf,
    /// The ground-truth states.
    pub states: PathBuf,
}

/// Names of the files in a demonstration directory.
pub fn files_in(dir: &Path) -> SynthFiles {
    SynthFiles {
        glove: dir.join("glove.csv"),
        frames: dir.join("frames.csv"),
        states: dir.join("states.toml"),
    }
}

/// Writes a synthesised demonstration into `dir` (created if needed), each file
/// atomically.
pub fn write_to_dir(
    s: &Synthesized,
    dir: &Path,
    opts: SynthOptions,
) -> std::io::Result<SynthFiles> {
    std::fs::create_dir_all(dir)?;
    let files = files_in(dir);
    manyhands_shared::fsutil::write_atomic(&files.glove, write_glove_csv(&s.log).as_bytes())?;
    let mut frames = String::from("frame,t_ms\n");
    for f in &s.frames {
        frames.push_str(&format!("{},{:.3}\n", f.frame, f.t_ms));
    }
    manyhands_shared::fsutil::write_atomic(&files.frames, frames.as_bytes())?;
    let header = format!(
        "# Ground-truth states of {} ({}), synthesised with seed {} and noise {}.\n",
        opts.task,
        opts.task.description(),
        opts.seed,
        opts.noise
    );
    manyhands_shared::fsutil::write_atomic(
        &files.states,
        format!("{header}{}", s.states.to_toml()).as_bytes(),
    )?;
    Ok(files)
}
