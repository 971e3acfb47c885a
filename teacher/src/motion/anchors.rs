//! Where a hand is known to be still: the anchors of the motion estimate.
//!
//! An IMU cannot tell a hand at rest from one gliding at constant speed — a careful
//! 3 cm/s reach accelerates by less than the sensor's noise — so stillness is never
//! read from quiet acceleration alone. A hand is taken as still only where the task
//! says it is:
//!
//! - **grasp**: ±[`EVENT_HALF_MS`] around the moment the smoothed force rises through
//!   [`GRIP_N`] (a hand closing on an object that rests);
//! - **release**: ±[`EVENT_HALF_MS`] around the moment it falls through
//!   [`RELEASE_N`] after a grip (the object set down, the hand opening);
//! - **rest**: at least [`REST_MIN_MS`] without contact (force below [`FREE_N`]),
//!   less [`REST_EDGE_MS`] at each end (a hand leaves a rest before it touches
//!   anything).
//!
//! Each must also *look* still: the glove turns by less than [`TURN_MAX_DEG`] across
//! it and its acceleration varies by less than [`ACCEL_RMS_MAX_MPS2`] (RMS about
//! its mean — the mean itself is the sensor's bias and the gravity leak, which is
//! what an anchor measures). A candidate that fails is not used.
//!
//! A first estimate resting on those anchors then *confirms* more stillness
//! (`confirmed`, per sample: it knows the hand's velocity there to better than
//! [`CONFIRM_SPEED_MPS`], finds it slower than that, and every component within
//! [`CONFIRM_SIGMAS`] of its uncertainty of zero). Anchors grow into confirmed
//! samples next to them where the estimate is also slower than
//! [`GROW_SPEED_MPS`] (a hand that finishes its squeeze before it lifts is still
//! until it lifts; the onset of a brisk movement, whose acceleration a
//! zero-velocity update would take for bias, is not), and a **hold** — confirmed
//! samples in contact with a steady force (spread under [`HOLD_FORCE_SPREAD_N`] +
//! [`HOLD_FORCE_SPREAD_SHARE`] of it over ±0.5 s), at least [`HOLD_MIN_MS`] once
//! [`HOLD_EDGE_MS`] is cut off each end (where a slow movement may be starting or
//! ending under the thresholds) — becomes an anchor too. A slow
//! lift holds its force as steadily as a hold does; what tells them apart is that
//! the lift's acceleration, integrated from its grasp on, is not near zero.

use serde::Serialize;

use manyhands_shared::math::Vec3;
use manyhands_shared::teaching::GloveSample;

/// A grip: the force at which a hand holds (rather than touches) an object, N.
pub const GRIP_N: f64 = 10.0;
/// A grip ends when the force falls below this, N (hysteresis against the ±30 %
/// sensor error around [`GRIP_N`]).
pub const RELEASE_N: f64 = 5.0;
/// Without contact: force below this, N.
pub const FREE_N: f64 = 1.0;
/// Half-width of a grasp or release anchor, ms.
pub const EVENT_HALF_MS: f64 = 250.0;
/// Shortest rest that anchors, ms ...
pub const REST_MIN_MS: f64 = 500.0;
/// ... once this much is cut off each of its ends, ms.
pub const REST_EDGE_MS: f64 = 150.0;
/// Largest turn of the glove across an anchor, degrees.
pub const TURN_MAX_DEG: f64 = 8.0;
/// Largest RMS of the acceleration about its mean inside an anchor, m/s² (three
/// axes together; a still glove's noise and tremor are ≈ 0.04–0.06).
pub const ACCEL_RMS_MAX_MPS2: f64 = 0.2;
/// The first estimate confirms stillness where it finds the hand slower than this
/// and knows its velocity to better than this (one standard deviation), m/s ...
pub const CONFIRM_SPEED_MPS: f64 = 0.01;
/// ... and every velocity component is within this many standard deviations of 0.
pub const CONFIRM_SIGMAS: f64 = 3.0;
/// Anchors grow only into confirmed samples slower than this, m/s.
pub const GROW_SPEED_MPS: f64 = 0.003;
/// Shortest confirmed hold that anchors, ms ...
pub const HOLD_MIN_MS: f64 = 1000.0;
/// ... once this much is cut off each of its ends, ms.
pub const HOLD_EDGE_MS: f64 = 400.0;
/// A hold's force spreads by at most this much over ±0.5 s, N ...
pub const HOLD_FORCE_SPREAD_N: f64 = 3.0;
/// ... plus this share of its mean (the sensors err by a share of the force).
pub const HOLD_FORCE_SPREAD_SHARE: f64 = 0.2;
/// Half-width, in samples, of the windows over which stillness is checked for
/// turning and acceleration (±7 samples ≈ ±0.25 s at 35 ms).
const LOOK_HALF: usize = 7;
/// Half-width, in samples, of the windows over which a hold's force is checked
/// (±14 samples ≈ ±0.5 s at 35 ms).
const HOLD_FORCE_HALF: usize = 14;

/// Why a hand is known still somewhere.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum AnchorKind {
    /// Closing on an object.
    Grasp,
    /// Letting an object go.
    Release,
    /// No contact, not turning, not accelerating.
    Rest,
    /// Holding steadily, and found still by the estimate from the other anchors.
    Hold,
}

impl std::fmt::Display for AnchorKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            AnchorKind::Grasp => "grasp",
            AnchorKind::Release => "release",
            AnchorKind::Rest => "rest",
            AnchorKind::Hold => "hold",
        })
    }
}

/// A stretch where the hand is still.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Anchor {
    /// Why (more than one reason when anchors met and merged).
    pub kinds: Vec<AnchorKind>,
    /// First sample's time, ms.
    pub start_ms: f64,
    /// Last sample's time, ms.
    pub end_ms: f64,
    /// First sample.
    #[serde(skip)]
    pub first: usize,
    /// Last sample (inclusive).
    #[serde(skip)]
    pub last: usize,
}

impl Anchor {
    /// The anchor's samples less a few at each end, where a movement may begin or
    /// end: what its mean acceleration (the bias) is measured over.
    pub fn interior(&self) -> std::ops::RangeInclusive<usize> {
        let trim = ((self.last - self.first) / 6).min(LOOK_HALF);
        self.first + trim..=self.last - trim
    }

    fn new(kind: AnchorKind, samples: &[GloveSample], first: usize, last: usize) -> Anchor {
        Anchor {
            kinds: vec![kind],
            start_ms: samples[first].t_ms,
            end_ms: samples[last].t_ms,
            first,
            last,
        }
    }

    /// Its reasons for a person: `grasp`, `rest+grasp`.
    pub fn label(&self) -> String {
        self.kinds
            .iter()
            .map(|k| k.to_string())
            .collect::<Vec<_>>()
            .join("+")
    }
}

/// Whether the glove looks still over a stretch of samples, answered in constant
/// time from running sums of the acceleration and its square.
pub struct Looks<'a> {
    samples: &'a [GloveSample],
    sum: Vec<Vec3>,
    sum_sq: Vec<f64>,
}

impl<'a> Looks<'a> {
    /// The running sums of `samples`.
    pub fn new(samples: &'a [GloveSample]) -> Looks<'a> {
        let mut sum = Vec::with_capacity(samples.len() + 1);
        let mut sum_sq = Vec::with_capacity(samples.len() + 1);
        let (mut s, mut q) = (Vec3::ZERO, 0.0);
        sum.push(s);
        sum_sq.push(q);
        for x in samples {
            s = s.plus(x.accel_world_mps2);
            q += x.accel_world_mps2.dot(x.accel_world_mps2);
            sum.push(s);
            sum_sq.push(q);
        }
        Looks {
            samples,
            sum,
            sum_sq,
        }
    }

    /// The glove does not turn or accelerate noticeably over samples `[lo, hi]`.
    pub fn still(&self, lo: usize, hi: usize) -> bool {
        let s = self.samples;
        if hi <= lo || hi >= s.len() {
            return false;
        }
        if s[lo].orientation.angle_to(s[hi].orientation).to_degrees() > TURN_MAX_DEG {
            return false;
        }
        let n = (hi + 1 - lo) as f64;
        let mean = self.sum[hi + 1].minus(self.sum[lo]).scale(1.0 / n);
        let var = (self.sum_sq[hi + 1] - self.sum_sq[lo]) / n - mean.dot(mean);
        var.max(0.0).sqrt() <= ACCEL_RMS_MAX_MPS2
    }

    /// The glove looks still over ±`LOOK_HALF` samples around every sample.
    pub fn around_each(&self) -> Vec<bool> {
        let n = self.samples.len();
        (0..n)
            .map(|k| self.still(k.saturating_sub(LOOK_HALF), (k + LOOK_HALF).min(n - 1)))
            .collect()
    }
}

/// Samples within ±[`EVENT_HALF_MS`] of sample `at`.
fn around(samples: &[GloveSample], at: usize) -> (usize, usize) {
    let t = samples[at].t_ms;
    let lo = samples.partition_point(|s| s.t_ms < t - EVENT_HALF_MS);
    let hi = samples.partition_point(|s| s.t_ms <= t + EVENT_HALF_MS);
    (lo, hi.saturating_sub(1).max(lo))
}

/// Grasp and release anchors from the smoothed force `force_n`. A recording that
/// starts gripping has no grasp to anchor at its start.
fn grip_events(looks: &Looks<'_>, force_n: &[f64], out: &mut Vec<Anchor>) {
    let samples = looks.samples;
    let mut gripping = force_n.first().is_some_and(|f| *f >= GRIP_N);
    for (i, f) in force_n.iter().enumerate() {
        let kind = if !gripping && *f >= GRIP_N {
            gripping = true;
            AnchorKind::Grasp
        } else if gripping && *f < RELEASE_N {
            gripping = false;
            AnchorKind::Release
        } else {
            continue;
        };
        let (lo, hi) = around(samples, i);
        if looks.still(lo, hi) {
            out.push(Anchor::new(kind, samples, lo, hi));
        }
    }
}

/// Runs of at least `min_ms` where `ok` holds, as anchors of `kind`.
fn runs(samples: &[GloveSample], ok: &[bool], min_ms: f64, kind: AnchorKind) -> Vec<Anchor> {
    let n = ok.len().min(samples.len());
    let mut out = Vec::new();
    let mut i = 0;
    while i < n {
        if !ok[i] {
            i += 1;
            continue;
        }
        let j = (i..n).find(|&k| !ok[k]).unwrap_or(n);
        if samples[j - 1].t_ms - samples[i].t_ms >= min_ms {
            out.push(Anchor::new(kind, samples, i, j - 1));
        }
        i = j;
    }
    out
}

/// Runs of `ok` less `edge_ms` at each end, at least `min_ms` long once cut.
fn runs_within(
    samples: &[GloveSample],
    ok: &[bool],
    min_ms: f64,
    edge_ms: f64,
    kind: AnchorKind,
) -> Vec<Anchor> {
    runs(samples, ok, min_ms + 2.0 * edge_ms, kind)
        .into_iter()
        .map(|mut r| {
            let (t0, t1) = (r.start_ms + edge_ms, r.end_ms - edge_ms);
            r.first = samples.partition_point(|x| x.t_ms < t0);
            r.last = samples
                .partition_point(|x| x.t_ms <= t1)
                .saturating_sub(1)
                .max(r.first);
            r.start_ms = samples[r.first].t_ms;
            r.end_ms = samples[r.last].t_ms;
            r
        })
        .collect()
}

/// Every grasp, release and rest anchor of one hand's stream, merged where they
/// meet, in time order. `force_n` is its smoothed force per sample; `still_around`
/// is [`Looks::around_each`].
pub fn find(looks: &Looks<'_>, still_around: &[bool], force_n: &[f64]) -> Vec<Anchor> {
    let samples = looks.samples;
    let mut out = Vec::new();
    if samples.len() < 2 || force_n.len() != samples.len() || still_around.len() != samples.len() {
        return out;
    }
    grip_events(looks, force_n, &mut out);
    let calm: Vec<bool> = (0..samples.len())
        .map(|i| force_n[i] < FREE_N && still_around[i])
        .collect();
    // A hand leaves a rest before it touches anything and comes to one after it
    // lets go: the edges of a rest may already move.
    out.extend(runs_within(
        samples,
        &calm,
        REST_MIN_MS,
        REST_EDGE_MS,
        AnchorKind::Rest,
    ));
    merge(out)
}

/// What an estimate says of the hand at one sample, from its velocity `v_mps`
/// (per axis) and the standard deviation `sigma_mps` of each component.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Confirmed {
    /// Not confirmed still.
    No,
    /// Confirmed still: a hold can anchor here.
    Still,
    /// Confirmed still and slower than [`GROW_SPEED_MPS`]: an anchor can grow here.
    Creeping,
}

impl Confirmed {
    /// The verdict at one sample.
    pub fn of(v_mps: [f64; 3], sigma_mps: f64) -> Confirmed {
        let speed = Vec3::from_array(v_mps).norm();
        let still = sigma_mps <= CONFIRM_SPEED_MPS
            && speed <= CONFIRM_SPEED_MPS
            && v_mps.iter().all(|c| c.abs() <= CONFIRM_SIGMAS * sigma_mps);
        match (still, speed <= GROW_SPEED_MPS) {
            (false, _) => Confirmed::No,
            (true, false) => Confirmed::Still,
            (true, true) => Confirmed::Creeping,
        }
    }
}

/// Grows every anchor into the samples on either side the first estimate
/// `confirmed` [`Confirmed::Creeping`] where the glove also looks still
/// (`still_around`, [`Looks::around_each`]), then adds the confirmed holds; merged,
/// in time order.
pub fn extend(
    anchors: Vec<Anchor>,
    samples: &[GloveSample],
    still_around: &[bool],
    force_n: &[f64],
    confirmed: &[Confirmed],
) -> Vec<Anchor> {
    let n = samples.len();
    if [confirmed.len(), force_n.len(), still_around.len()] != [n; 3] {
        return anchors;
    }
    let ok = |k: usize| confirmed[k] != Confirmed::No && still_around[k];
    let grows = |k: usize| confirmed[k] == Confirmed::Creeping && still_around[k];
    let mut out = anchors;
    for a in out.iter_mut() {
        while a.first > 0 && grows(a.first - 1) {
            a.first -= 1;
        }
        while a.last + 1 < n && grows(a.last + 1) {
            a.last += 1;
        }
        a.start_ms = samples[a.first].t_ms;
        a.end_ms = samples[a.last].t_ms;
    }
    let steady: Vec<bool> = (0..n)
        .map(|i| {
            if !ok(i) {
                return false;
            }
            let lo = i.saturating_sub(HOLD_FORCE_HALF);
            let w = &force_n[lo..=(i + HOLD_FORCE_HALF).min(n - 1)];
            let (min, max) = w
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(a, b), f| (a.min(*f), b.max(*f)));
            let mean = w.iter().sum::<f64>() / w.len() as f64;
            min >= FREE_N && max - min <= HOLD_FORCE_SPREAD_N + HOLD_FORCE_SPREAD_SHARE * mean
        })
        .collect();
    // The first estimate's stillness frays at the edges of a hold: a slow movement
    // starts and ends under its thresholds. Only the middle anchors.
    out.extend(runs_within(
        samples,
        &steady,
        HOLD_MIN_MS,
        HOLD_EDGE_MS,
        AnchorKind::Hold,
    ));
    merge(out)
}

/// Anchors sorted, those that overlap or touch merged into one with both reasons.
pub fn merge(mut anchors: Vec<Anchor>) -> Vec<Anchor> {
    anchors.sort_by_key(|a| (a.first, a.last));
    let mut out: Vec<Anchor> = Vec::with_capacity(anchors.len());
    for a in anchors {
        match out.last_mut() {
            Some(b) if a.first <= b.last + 1 => {
                if a.last > b.last {
                    b.last = a.last;
                    b.end_ms = a.end_ms;
                }
                for k in a.kinds {
                    if !b.kinds.contains(&k) {
                        b.kinds.push(k);
                    }
                }
            }
            _ => out.push(a),
        }
    }
    out
}

/// The still mask of `anchors` over `n` samples.
pub fn mask(anchors: &[Anchor], n: usize) -> Vec<bool> {
    let mut m = vec![false; n];
    for a in anchors {
        m[a.first.min(n)..(a.last + 1).min(n)]
            .iter_mut()
            .for_each(|x| *x = true);
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_slow_hand_is_not_confirmed_still_where_the_estimate_is_sure_it_moves() {
        // 3 mm/s with σ 0.5 mm/s: moving. 3 mm/s with σ 2 mm/s: can be still.
        assert_eq!(Confirmed::of([0.003, 0.0, 0.0], 0.0005), Confirmed::No);
        assert_eq!(Confirmed::of([0.003, 0.0, 0.0], 0.002), Confirmed::Creeping);
        assert_eq!(Confirmed::of([0.006, 0.0, 0.0], 0.003), Confirmed::Still);
        // Never faster than 1 cm/s, never with a velocity known worse than that.
        assert_eq!(Confirmed::of([0.011, 0.0, 0.0], 0.005), Confirmed::No);
        assert_eq!(Confirmed::of([0.0, 0.0, 0.0], 0.02), Confirmed::No);
    }

    #[test]
    fn touching_anchors_merge_with_both_reasons() {
        let a = |kind, first, last| Anchor {
            kinds: vec![kind],
            start_ms: first as f64,
            end_ms: last as f64,
            first,
            last,
        };
        let m = merge(vec![
            a(AnchorKind::Grasp, 10, 20),
            a(AnchorKind::Rest, 0, 10),
            a(AnchorKind::Release, 40, 50),
        ]);
        assert_eq!(m.len(), 2);
        assert_eq!(m[0].label(), "rest+grasp");
        assert_eq!((m[0].first, m[0].last, m[0].end_ms), (0, 20, 20.0));
        assert_eq!(m[1].label(), "release");
    }
}
