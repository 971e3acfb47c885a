//! A hand's motion from its glove's IMU: displacement over any stretch of the
//! recording, with a bound on how far the IMU's remaining errors could move it and
//! the still anchors it rests on.
//!
//! - [`anchors`]: where the hand is known still (grasps, releases, rests, and
//!   holds the first estimate confirms);
//! - [`sensor_bias`]: the accelerometer's own bias, which turns with the glove,
//!   told apart from the world-fixed gravity leak by anchors at different
//!   orientations and removed;
//! - [`smoother`]: position, velocity and the remaining (world-fixed) bias
//!   smoothed between those anchors (zero-velocity updates; the bias learned at
//!   the anchors);
//! - [`mat3`]: the little matrix algebra the smoother needs.
//!
//! Two passes: the first rests on grasps, releases and rests only; where it
//! confirms the hand still, those anchors grow and steady holds become anchors
//! too, and the second pass rests on all of them.
//!
//! The estimate assumes white acceleration noise — measured from the data, inside
//! the anchors, at the time scale that matters for drift ([`white_noise`]) — and a
//! bias (sensor bias plus the gravity a tilted orientation estimate leaks) that
//! walks by [`BIAS_WALK_MPS2_PER_SQRT_S`]. The drift bound of a displacement is
//! [`DRIFT_SIGMAS`] standard deviations of each component's error under those
//! assumptions; it grows with the time between anchors (as T^1.5 from white noise,
//! T^2.5 from the walk).

pub mod anchors;
pub mod mat3;
pub mod sensor_bias;
pub mod smoother;

use serde::Serialize;

use manyhands_shared::math::Vec3;
use manyhands_shared::teaching::GloveSample;

pub use anchors::{Anchor, AnchorKind};
use smoother::{Model, Smoothed};

/// A displacement shorter than this is "no motion", metres. Small robots replicate
/// "the hand movement to the left, the right, up, and down" (§4.1.1); centimetres
/// of hand tremor are not a direction.
pub const MOTION_THRESHOLD_M: f64 = 0.04;

/// How fast the bias is assumed to wander, m/s² per √s: twice what a MEMS
/// accelerometer's bias walk (≈ 0.00015, 0.1 mg a minute) and the gravity leaked by
/// a fusion filter's tilt error wandering ≈ 0.0008°/√s give together (≈ 0.0002,
/// what `teacher synth`'s gloves do), so that the bounds err wide.
pub const BIAS_WALK_MPS2_PER_SQRT_S: f64 = 0.000_4;
/// The drift bound, in standard deviations of each component's error.
pub const DRIFT_SIGMAS: f64 = 3.0;
/// A step between two samples of more than this many median steps is a gap (samples
/// lost): the smoother knows nothing of the hand's acceleration across it.
pub const GAP_STEPS: f64 = 5.0;
/// How fast a still hand may still drift (tremor), m/s: the zero-velocity
/// measurement's standard deviation.
const STILL_SPEED_MPS: f64 = 0.005;
/// Velocity and bias before anything is known: the first sample, when it is not
/// still, m/s and m/s².
const UNKNOWN_SPEED_MPS: f64 = 0.3;
const UNKNOWN_BIAS_MPS2: f64 = 0.3;
/// White acceleration noise assumed when the anchors are too short to measure it,
/// m/s², and the least ever assumed.
const WHITE_DEFAULT_MPS2: f64 = 0.03;
const WHITE_FLOOR_MPS2: f64 = 0.003;
/// Samples per block when measuring white noise (≈ 0.28 s at 35 ms).
const WHITE_BLOCK: usize = 8;

/// A hand's displacement over a stretch of the recording.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Displacement {
    /// World frame, metres.
    pub displacement_m: Vec3,
    /// How far the IMU's remaining errors could move each component, metres.
    pub drift_bound_m: f64,
    /// The still anchors the estimate rests on: the last one starting at or
    /// before the stretch, those inside it and the first one ending at or after it.
    pub anchors: Vec<Anchor>,
}

/// One hand's motion, estimated once for the whole recording.
#[derive(Debug, Clone)]
pub struct HandMotion {
    anchors: Vec<Anchor>,
    smoothed: Smoothed,
    white_mps2: f64,
}

/// White noise measured inside the anchors, m/s² per sample: from the scatter of
/// the means of `WHITE_BLOCK`-sample blocks about their anchor's mean (an Allan
/// variance at ≈ 0.3 s), scaled back to one sample. What drifts a double integral
/// is the noise that survives averaging; a hand's tremor (6–12 Hz) averages out
/// within a block and is not counted. Falls back to the scatter of single samples
/// (larger, so the bounds err wide) when the anchors hold too few blocks.
pub fn white_noise(samples: &[GloveSample], anchors: &[Anchor]) -> f64 {
    let mut blocks = (0.0, 0usize);
    let mut singles = (0.0, 0usize);
    for a in anchors {
        let r = a.interior();
        let s = &samples[(*r.start()).min(samples.len())..(*r.end() + 1).min(samples.len())];
        if s.len() < 3 {
            continue;
        }
        let mean_of = |x: &[GloveSample]| {
            x.iter()
                .fold(Vec3::ZERO, |m, x| m.plus(x.accel_world_mps2))
                .scale(1.0 / x.len() as f64)
        };
        let mean = mean_of(s);
        for x in s {
            let d = x.accel_world_mps2.minus(mean);
            singles.0 += d.dot(d);
        }
        singles.1 += 3 * (s.len() - 1);
        let chunks: Vec<&[GloveSample]> = s.chunks_exact(WHITE_BLOCK).collect();
        if chunks.len() >= 2 {
            let means: Vec<Vec3> = chunks.iter().map(|c| mean_of(c)).collect();
            let m = means
                .iter()
                .fold(Vec3::ZERO, |a, b| a.plus(*b))
                .scale(1.0 / means.len() as f64);
            for b in &means {
                let d = b.minus(m);
                blocks.0 += d.dot(d) * WHITE_BLOCK as f64;
            }
            blocks.1 += 3 * (means.len() - 1);
        }
    }
    let sigma = if blocks.1 >= 6 {
        (blocks.0 / blocks.1 as f64).sqrt()
    } else if singles.1 >= 30 {
        (singles.0 / singles.1 as f64).sqrt()
    } else {
        WHITE_DEFAULT_MPS2
    };
    sigma.max(WHITE_FLOOR_MPS2)
}

/// The median time between samples, seconds.
fn median_step_s(samples: &[GloveSample]) -> f64 {
    let mut steps: Vec<f64> = samples
        .windows(2)
        .map(|w| (w[1].t_ms - w[0].t_ms) / 1000.0)
        .collect();
    if steps.is_empty() {
        return 0.035;
    }
    let mid = steps.len() / 2;
    steps.select_nth_unstable_by(mid, f64::total_cmp);
    steps[mid]
}

impl HandMotion {
    /// Estimates the motion of one hand's stream; `force_n` is its smoothed force.
    pub fn estimate(samples: &[GloveSample], force_n: &[f64]) -> HandMotion {
        let looks = anchors::Looks::new(samples);
        let still_around = looks.around_each();
        let t_ms: Vec<f64> = samples.iter().map(|s| s.t_ms).collect();
        let step_s = median_step_s(samples);
        // Smooths on `anchors`, measuring the white noise in them.
        let smooth = |anchors: &[Anchor]| {
            let white_mps2 = white_noise(samples, anchors);
            let model = Model {
                accel_psd: white_mps2.powi(2) * step_s,
                gap_s: GAP_STEPS * step_s,
                bias_walk_psd: BIAS_WALK_MPS2_PER_SQRT_S.powi(2),
                zupt_var: STILL_SPEED_MPS.powi(2),
                v0_var: UNKNOWN_SPEED_MPS.powi(2),
                b0_var: UNKNOWN_BIAS_MPS2.powi(2),
            };
            let glove = sensor_bias::per_sample(samples, anchors, white_mps2);
            let s = Smoothed::run(
                &t_ms,
                &sensor_bias::corrected(samples, &glove),
                &anchors::mask(anchors, samples.len()),
                &model,
            );
            (s, white_mps2)
        };
        let anchors = anchors::find(&looks, &still_around, force_n);
        let (first, _) = smooth(&anchors);
        let confirmed: Vec<anchors::Confirmed> = (0..first.len())
            .map(|k| anchors::Confirmed::of(first.velocity_mps(k), first.velocity_sigma_mps(k)))
            .collect();
        let anchors = anchors::extend(anchors, samples, &still_around, force_n, &confirmed);
        let (smoothed, white_mps2) = smooth(&anchors);
        HandMotion {
            smoothed,
            anchors,
            white_mps2,
        }
    }

    /// The still anchors found, in time order.
    pub fn anchors(&self) -> &[Anchor] {
        &self.anchors
    }

    /// The white acceleration noise measured in the anchors, m/s².
    pub fn white_noise_mps2(&self) -> f64 {
        self.white_mps2
    }

    /// Velocity per sample, m/s, world frame.
    pub fn velocity(&self) -> Vec<Vec3> {
        (0..self.smoothed.len())
            .map(|k| Vec3::from_array(self.smoothed.velocity_mps(k)))
            .collect()
    }

    /// Standard deviation of each velocity component per sample, m/s.
    pub fn velocity_sigma(&self) -> Vec<f64> {
        (0..self.smoothed.len())
            .map(|k| self.smoothed.velocity_sigma_mps(k))
            .collect()
    }

    /// Displacement over the samples `range` (from its first sample to its last).
    pub fn over(&self, range: std::ops::Range<usize>) -> Displacement {
        let t = self.smoothed.t_ms();
        if range.is_empty() || range.start >= t.len() {
            return Displacement {
                displacement_m: Vec3::ZERO,
                drift_bound_m: 0.0,
                anchors: Vec::new(),
            };
        }
        let (i, j) = (range.start, (range.end - 1).min(t.len() - 1));
        let (d, sigma) = self.smoothed.displacement(i, j);
        Displacement {
            displacement_m: Vec3::from_array(d),
            drift_bound_m: DRIFT_SIGMAS * sigma,
            anchors: self.anchors_around(t[i], t[j]),
        }
    }

    /// The anchors a stretch `[t0, t1]` rests on (the anchors are sorted and do
    /// not overlap).
    fn anchors_around(&self, t0: f64, t1: f64) -> Vec<Anchor> {
        let a = &self.anchors;
        let from = a.partition_point(|x| x.start_ms <= t0);
        let mut out: Vec<Anchor> = from
            .checked_sub(1)
            .map(|i| a[i].clone())
            .into_iter()
            .collect();
        if out.last().is_some_and(|x| x.end_ms >= t1) {
            return out;
        }
        for x in &a[from..] {
            out.push(x.clone());
            if x.end_ms >= t1 {
                break;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signal::{range, smoothed_force};
    use crate::synth::movements::{hold_still, move_object};
    use crate::synth::noise::Noise;
    use crate::synth::{DEFAULT_NOISE, render_task};

    fn right_hand(
        ts: &crate::synth::tasks::TaskScript,
        seed: u64,
    ) -> (Vec<GloveSample>, Vec<(String, f64, f64)>) {
        let s = render_task(ts, seed, Noise::glove(DEFAULT_NOISE));
        let states = s
            .states
            .states
            .iter()
            .filter(|x| x.hand == manyhands_shared::Hand::Right)
            .map(|x| (x.name.clone(), x.start_ms, x.end_ms))
            .collect();
        (s.log.right, states)
    }

    fn state(
        m: &HandMotion,
        samples: &[GloveSample],
        states: &[(String, f64, f64)],
        name: &str,
    ) -> Displacement {
        let (_, a, b) = states.iter().find(|s| s.0 == name).expect("state");
        m.over(range(samples, *a, *b))
    }

    #[test]
    fn a_slow_lift_is_measured_between_its_grasp_and_its_release() {
        // 20 cm at 3 cm/s: the acceleration never leaves the sensor's noise.
        let (samples, states) = right_hand(&move_object(Vec3::new(0.0, 0.0, 0.2), 0.03, false), 3);
        let m = HandMotion::estimate(&samples, &smoothed_force(&samples));
        let d = state(&m, &samples, &states, "move");
        assert!((d.displacement_m.z - 0.2).abs() < 0.03, "{d:?}");
        assert!(
            d.displacement_m.x.abs() < 0.02 && d.displacement_m.y.abs() < 0.02,
            "{d:?}"
        );
        assert!(d.drift_bound_m > 0.0 && d.drift_bound_m < 0.05, "{d:?}");
        let kinds: Vec<AnchorKind> = d.anchors.iter().flat_map(|a| a.kinds.clone()).collect();
        assert!(
            kinds.contains(&AnchorKind::Grasp) && kinds.contains(&AnchorKind::Release),
            "{kinds:?}"
        );
    }

    #[test]
    fn a_long_still_hold_is_anchored_and_does_not_move() {
        let (samples, states) = right_hand(&hold_still(10.0, false), 5);
        let m = HandMotion::estimate(&samples, &smoothed_force(&samples));
        let d = state(&m, &samples, &states, "hold");
        assert!(d.displacement_m.norm() < 0.01, "{d:?}");
        assert!(d.drift_bound_m < 0.02, "{d:?}");
        assert!(
            m.anchors()
                .iter()
                .any(|a| a.kinds.contains(&AnchorKind::Hold)),
            "{:?}",
            m.anchors()
        );
        // The white noise is measured, tremor left out: near the sensor's 0.008.
        assert!(
            (0.005..0.02).contains(&m.white_noise_mps2()),
            "{}",
            m.white_noise_mps2()
        );
    }

    #[test]
    fn without_a_still_moment_the_bound_is_wide() {
        // A hand gripping from the first sample to the last, never still.
        let (mut samples, _) = right_hand(&hold_still(6.0, false), 1);
        for s in &mut samples {
            s.forces_n = [4.0; 7];
        }
        let force = smoothed_force(&samples);
        let m = HandMotion::estimate(&samples, &force);
        assert!(m.anchors().is_empty(), "{:?}", m.anchors());
        let d = m.over(0..samples.len());
        // Wider than the 4 cm a motion word needs: the data cannot tell.
        assert!(d.drift_bound_m > MOTION_THRESHOLD_M, "{d:?}");
    }
}
