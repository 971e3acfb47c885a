//! Signal processing on one hand's glove stream: smoothed force, force rate, a
//! drift-bounded velocity estimate, and displacement over an interval.
//!
//! The glove's sample times are not assumed regular: every derivative and integral
//! uses the actual time steps.

use manyhands_shared::math::Vec3;
use manyhands_shared::teaching::GloveSample;

/// Half-width, in samples, of the centred moving average applied to force
/// (5 samples ≈ 175 ms at the paper's 35 ms: long enough to tame the ±30 % sensor
/// error, short enough to keep contact onsets sharp).
pub const FORCE_SMOOTH_HALF: usize = 2;

/// Half-width, in samples, of the window over which acceleration energy is judged
/// when looking for the moments the hand is still (±14 samples ≈ ±0.5 s).
const STILL_HALF: usize = 14;
/// The hand is still where the windowed acceleration RMS is below this multiple of
/// the recording's noise floor.
const STILL_FACTOR: f64 = 1.3;
/// Fewest consecutive still samples that anchor the velocity at zero.
const STILL_MIN_SAMPLES: usize = 3;

/// Total force of each sample, newtons.
pub fn total_force(samples: &[GloveSample]) -> Vec<f64> {
    samples.iter().map(GloveSample::force_n).collect()
}

/// Centred moving average with half-width `half` samples (shrinking at the ends).
pub fn moving_average(v: &[f64], half: usize) -> Vec<f64> {
    let n = v.len();
    let mut prefix = Vec::with_capacity(n + 1);
    prefix.push(0.0);
    for x in v {
        prefix.push(prefix.last().copied().unwrap_or(0.0) + x);
    }
    (0..n)
        .map(|i| {
            let lo = i.saturating_sub(half);
            let hi = (i + half + 1).min(n);
            (prefix[hi] - prefix[lo]) / (hi - lo) as f64
        })
        .collect()
}

/// Smoothed total force, newtons.
pub fn smoothed_force(samples: &[GloveSample]) -> Vec<f64> {
    moving_average(&total_force(samples), FORCE_SMOOTH_HALF)
}

/// Rate of change of `v` (per second), by central differences over ±`half` samples.
pub fn rate(samples: &[GloveSample], v: &[f64], half: usize) -> Vec<f64> {
    let n = v.len();
    (0..n)
        .map(|i| {
            let lo = i.saturating_sub(half);
            let hi = (i + half).min(n.saturating_sub(1));
            let dt_s = (samples[hi].t_ms - samples[lo].t_ms) / 1000.0;
            if dt_s > 0.0 {
                (v[hi] - v[lo]) / dt_s
            } else {
                0.0
            }
        })
        .collect()
}

/// Samples at which the hand is still: its windowed acceleration RMS is within
/// [`STILL_FACTOR`] of the recording's noise floor (its 10th percentile), in runs of
/// at least [`STILL_MIN_SAMPLES`].
pub fn still_mask(samples: &[GloveSample]) -> Vec<bool> {
    let energy: Vec<f64> = samples
        .iter()
        .map(|s| s.accel_world_mps2.dot(s.accel_world_mps2))
        .collect();
    let rms: Vec<f64> = moving_average(&energy, STILL_HALF)
        .iter()
        .map(|e| e.sqrt())
        .collect();
    if rms.is_empty() {
        return Vec::new();
    }
    let mut sorted = rms.clone();
    sorted.sort_by(f64::total_cmp);
    let floor = sorted[sorted.len() / 10].max(0.003);
    let mut mask: Vec<bool> = rms.iter().map(|r| *r < STILL_FACTOR * floor).collect();
    let mut i = 0;
    while i < mask.len() {
        if !mask[i] {
            i += 1;
            continue;
        }
        let j = (i..mask.len()).find(|&k| !mask[k]).unwrap_or(mask.len());
        if j - i < STILL_MIN_SAMPLES {
            mask[i..j].iter_mut().for_each(|m| *m = false);
        }
        i = j;
    }
    mask
}

/// Velocity in the world frame, m/s, by integrating world acceleration between the
/// moments the hand is still (zero-velocity updates, as pedestrian dead reckoning
/// does): at a still sample the velocity is zero; between two still stretches the
/// integral is detrended to end at zero, which removes accelerometer bias and the
/// random walk of integrated noise.
pub fn velocity(samples: &[GloveSample]) -> Vec<Vec3> {
    let n = samples.len();
    let mut v = vec![Vec3::ZERO; n];
    if n < 2 {
        return v;
    }
    let mut still = still_mask(samples);
    if !still.iter().any(|s| *s) {
        // No pause anywhere: assume rest at the two ends.
        still[0] = true;
        still[n - 1] = true;
    }
    let mut i = 0;
    while i < n {
        if still[i] {
            i += 1;
            continue;
        }
        // A moving stretch [i, j): integrate from rest at i-1, detrend to rest at j.
        let j = (i..n).find(|&k| still[k]).unwrap_or(n);
        let start = i.saturating_sub(1);
        let end = j.min(n - 1);
        let mut acc = Vec3::ZERO;
        let mut raw = vec![Vec3::ZERO; end - start + 1];
        for k in start + 1..=end {
            let h = (samples[k].t_ms - samples[k - 1].t_ms) / 1000.0;
            let a = samples[k - 1]
                .accel_world_mps2
                .plus(samples[k].accel_world_mps2)
                .scale(0.5);
            acc = acc.plus(a.scale(h));
            raw[k - start] = acc;
        }
        let span = (samples[end].t_ms - samples[start].t_ms).max(1e-9);
        let closes = j < n;
        for k in start..=end {
            let drift = if closes {
                acc.scale((samples[k].t_ms - samples[start].t_ms) / span)
            } else {
                Vec3::ZERO
            };
            v[k] = raw[k - start].minus(drift);
        }
        if closes {
            v[end] = Vec3::ZERO;
        }
        i = j;
    }
    v
}

/// Displacement over the samples `range` of a stream whose velocity is `v`
/// (from [`velocity`]), metres, world frame.
pub fn displacement_in(samples: &[GloveSample], v: &[Vec3], range: std::ops::Range<usize>) -> Vec3 {
    let mut x = Vec3::ZERO;
    for k in range.start + 1..range.end.min(samples.len()) {
        let h = (samples[k].t_ms - samples[k - 1].t_ms) / 1000.0;
        x = x.plus(v[k - 1].plus(v[k]).scale(0.5 * h));
    }
    x
}

/// Displacement over `samples` (one interval), metres, world frame: world
/// acceleration integrated twice, the velocity detrended so that the hand is at rest
/// at both ends (a state starts and ends at a pause of the hand, which is where a
/// person marks it).
pub fn displacement(samples: &[GloveSample]) -> Vec3 {
    if samples.len() < 2 {
        return Vec3::ZERO;
    }
    let t0 = samples[0].t_ms;
    let mut v = Vec3::ZERO;
    let mut vs = Vec::with_capacity(samples.len());
    vs.push(Vec3::ZERO);
    for w in samples.windows(2) {
        let dt = (w[1].t_ms - w[0].t_ms) / 1000.0;
        let a = w[0].accel_world_mps2.plus(w[1].accel_world_mps2).scale(0.5);
        v = v.plus(a.scale(dt));
        vs.push(v);
    }
    let span = (samples[samples.len() - 1].t_ms - t0).max(1e-9);
    let v_end = v;
    let mut x = Vec3::ZERO;
    let detrended = |i: usize| vs[i].minus(v_end.scale((samples[i].t_ms - t0) / span));
    for i in 1..samples.len() {
        let dt = (samples[i].t_ms - samples[i - 1].t_ms) / 1000.0;
        x = x.plus(detrended(i - 1).plus(detrended(i)).scale(0.5 * dt));
    }
    x
}

/// Index range `[lo, hi)` of the samples with `start_ms <= t < end_ms`.
pub fn range(samples: &[GloveSample], start_ms: f64, end_ms: f64) -> std::ops::Range<usize> {
    let lo = samples.partition_point(|s| s.t_ms < start_ms);
    let hi = samples.partition_point(|s| s.t_ms < end_ms);
    lo..hi.max(lo)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moving_average_keeps_constants_and_shrinks_at_edges() {
        let v = [1.0, 1.0, 1.0, 4.0];
        let m = moving_average(&v, 1);
        assert_eq!(m[0], 1.0);
        assert_eq!(m[1], 1.0);
        assert_eq!(m[2], 2.0);
        assert_eq!(m[3], 2.5);
    }
}
