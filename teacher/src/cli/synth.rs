//! `teacher synth`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};

use manyhands_shared::PaperTask;

use crate::synth::noise::ImuProfile;
use crate::synth::{DEFAULT_NOISE, SynthOptions, synthesize_with_imu, write_to_dir};

/// Arguments of `teacher synth`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// task1 (flip briefcase), task2 (flip scale, slips), task3 (lift scale), task4 (open chair).
    #[arg(long)]
    task: PaperTask,
    /// Seed of every random draw.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Force-sensor error as a fraction, up to the glove's 0.3.
    #[arg(long, default_value_t = DEFAULT_NOISE)]
    noise: f64,
    /// The glove's IMU: `glove` (the synth's own), `mpu6050` (a cheap MEMS part) or
    /// `bno055` (a better one); their figures are in the README.
    #[arg(long, value_enum, default_value_t = ImuProfile::Glove)]
    imu: ImuProfile,
    /// Directory for glove.csv, frames.csv and states.toml.
    #[arg(long)]
    out: PathBuf,
    /// Also write video.mp4: the hands drawn, each frame numbered and frame-coded (needs ffmpeg).
    #[arg(long)]
    video: bool,
}

/// Runs `teacher synth`.
pub fn run(a: Args) -> Result<ExitCode> {
    let opts = SynthOptions {
        task: a.task,
        seed: a.seed,
        noise: a.noise,
    };
    let s = synthesize_with_imu(opts, a.imu)?;
    let files = write_to_dir(&s, &a.out, opts)
        .with_context(|| format!("cannot write into {}", a.out.display()))?;
    println!(
        "{}: {} — {} right + {} left glove samples, {} frames, {} states",
        a.task,
        a.task.description(),
        s.log.right.len(),
        s.log.left.len(),
        s.frames.len(),
        s.states.states.len()
    );
    for p in [files.glove, files.frames, files.states] {
        println!("  wrote {}", p.display());
    }
    if a.video {
        let path = crate::synth::video::video_path(&a.out);
        crate::synth::video::write_video(&s, a.task, &path)
            .with_context(|| format!("cannot write {}", path.display()))?;
        println!(
            "  wrote {} ({} frames at 30 fps)",
            path.display(),
            s.frames.len()
        );
    }
    Ok(ExitCode::SUCCESS)
}
