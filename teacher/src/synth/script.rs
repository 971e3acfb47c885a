//! A hand's demonstration as a script of phases, rendered into glove samples.
//!
//! Each phase moves the hand by a minimum-jerk displacement, ramps the hand's total
//! force to a target, turns the glove to a target orientation, and names the
//! ground-truth state it belongs to (or none). Rendering evaluates the analytic
//! acceleration of the minimum-jerk path, so position, velocity and acceleration
//! agree, then adds the glove's errors ([`super::noise`]).

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::noise::{ImuError, Noise};

use manyhands_shared::Hand;
use manyhands_shared::math::{Quat, Vec3};
use manyhands_shared::teaching::{FORCE_SENSORS, GloveSample};

/// How the seven sensors share a hand's force (fingertips carry most of it).
const SENSOR_SHARE: [f64; FORCE_SENSORS] = [0.20, 0.18, 0.16, 0.14, 0.12, 0.11, 0.09];

/// One stretch of a hand's demonstration.
#[derive(Debug, Clone)]
pub struct Phase {
    /// Start, seconds.
    pub start_s: f64,
    /// End, seconds.
    pub end_s: f64,
    /// The ground-truth state this phase belongs to, if any.
    pub state: Option<&'static str>,
    /// Total force at the end of the ramp, newtons.
    pub force_n: f64,
    /// Duration of the force ramp from the previous phase's force, seconds
    /// (`None`: the whole phase).
    pub force_ramp_s: Option<f64>,
    /// Amplitude of a slow wobble added to the force while in the phase, newtons.
    pub wobble_n: f64,
    /// Displacement of the hand over the phase (minimum-jerk), metres, world frame.
    pub move_m: Vec3,
    /// Orientation at the end of the phase.
    pub orientation: Quat,
    /// Duration of the turn to `orientation`, seconds (`None`: the whole phase).
    pub turn_s: Option<f64>,
}

/// A hand's script: contiguous phases from time 0.
#[derive(Debug, Clone)]
pub struct HandScript {
    /// Orientation before the first phase.
    pub initial_orientation: Quat,
    /// The phases, contiguous and in order.
    pub phases: Vec<Phase>,
}

impl HandScript {
    /// A script that starts at rest with the glove at `orientation`.
    pub fn new(orientation: Quat) -> HandScript {
        HandScript {
            initial_orientation: orientation,
            phases: Vec::new(),
        }
    }

    fn end_s(&self) -> f64 {
        self.phases.last().map(|p| p.end_s).unwrap_or(0.0)
    }

    fn last_orientation(&self) -> Quat {
        self.phases
            .last()
            .map(|p| p.orientation)
            .unwrap_or(self.initial_orientation)
    }

    fn last_force(&self) -> f64 {
        self.phases.last().map(|p| p.force_n).unwrap_or(0.0)
    }

    /// Appends a phase lasting until `end_s` (the builder starts at the previous end).
    pub fn then(&mut self, end_s: f64, state: Option<&'static str>) -> PhaseBuilder<'_> {
        let start_s = self.end_s();
        let phase = Phase {
            start_s,
            end_s,
            state,
            force_n: self.last_force(),
            force_ramp_s: None,
            wobble_n: 0.0,
            move_m: Vec3::ZERO,
            orientation: self.last_orientation(),
            turn_s: None,
        };
        PhaseBuilder {
            script: self,
            phase: Some(phase),
        }
    }

    /// Rest without force until `end_s`, not part of any state.
    pub fn rest_until(&mut self, end_s: f64) -> &mut HandScript {
        self.then(end_s, None).force(0.0, Some(0.3));
        self
    }

    /// The ground-truth states: consecutive phases with the same name merge.
    pub fn states(&self) -> Vec<(&'static str, f64, f64)> {
        let mut out: Vec<(&'static str, f64, f64)> = Vec::new();
        for p in &self.phases {
            let Some(name) = p.state else { continue };
            match out.last_mut() {
                Some(last) if last.0 == name && (last.2 - p.start_s).abs() < 1e-9 => {
                    last.2 = p.end_s
                }
                _ => out.push((name, p.start_s, p.end_s)),
            }
        }
        out
    }

    /// Duration of the script, seconds.
    pub fn duration_s(&self) -> f64 {
        self.end_s()
    }

    /// The same demonstration done `factor` times as slowly (0.75: briskly, 1.5:
    /// slowly): every time and duration scaled, the distances and forces kept.
    pub fn stretched(&self, factor: f64) -> HandScript {
        HandScript {
            initial_orientation: self.initial_orientation,
            phases: self
                .phases
                .iter()
                .map(|p| Phase {
                    start_s: p.start_s * factor,
                    end_s: p.end_s * factor,
                    force_ramp_s: p.force_ramp_s.map(|t| t * factor),
                    turn_s: p.turn_s.map(|t| t * factor),
                    ..p.clone()
                })
                .collect(),
        }
    }
}

/// Sets one phase's parameters; the phase is appended when the builder is dropped.
pub struct PhaseBuilder<'a> {
    script: &'a mut HandScript,
    phase: Option<Phase>,
}

impl PhaseBuilder<'_> {
    fn p(&mut self) -> &mut Phase {
        self.phase.as_mut().expect("phase is taken only on drop")
    }
    /// Ramp the total force to `force_n` over `ramp_s` (None: the whole phase).
    pub fn force(&mut self, force_n: f64, ramp_s: Option<f64>) -> &mut Self {
        self.p().force_n = force_n;
        self.p().force_ramp_s = ramp_s;
        self
    }
    /// Add a slow wobble of `amplitude_n` to the force.
    pub fn wobble(&mut self, amplitude_n: f64) -> &mut Self {
        self.p().wobble_n = amplitude_n;
        self
    }
    /// Move the hand by `(dx, dy, dz)` metres over the phase.
    pub fn moving(&mut self, dx: f64, dy: f64, dz: f64) -> &mut Self {
        self.p().move_m = Vec3::new(dx, dy, dz);
        self
    }
    /// Turn the glove to `q` over `turn_s` (None: the whole phase).
    pub fn turn(&mut self, q: Quat, turn_s: Option<f64>) -> &mut Self {
        self.p().orientation = q;
        self.p().turn_s = turn_s;
        self
    }
}

impl Drop for PhaseBuilder<'_> {
    fn drop(&mut self) {
        if let Some(p) = self.phase.take() {
            self.script.phases.push(p);
        }
    }
}

/// Minimum-jerk blend 0 → 1 over τ ∈ [0, 1], and its second derivative.
fn min_jerk(tau: f64) -> (f64, f64) {
    let t = tau.clamp(0.0, 1.0);
    let s = t * t * t * (10.0 - 15.0 * t + 6.0 * t * t);
    let dds = 60.0 * t - 180.0 * t * t + 120.0 * t * t * t;
    (s, dds)
}

/// Spherical interpolation between unit quaternions.
fn slerp(a: Quat, b: Quat, s: f64) -> Quat {
    let mut d = a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z;
    let b = if d < 0.0 {
        d = -d;
        Quat::new(-b.w, -b.x, -b.y, -b.z)
    } else {
        b
    };
    if d > 0.9995 {
        return Quat::new(
            a.w + s * (b.w - a.w),
            a.x + s * (b.x - a.x),
            a.y + s * (b.y - a.y),
            a.z + s * (b.z - a.z),
        )
        .normalized();
    }
    let theta = d.acos();
    let (wa, wb) = (
        ((1.0 - s) * theta).sin() / theta.sin(),
        (s * theta).sin() / theta.sin(),
    );
    Quat::new(
        wa * a.w + wb * b.w,
        wa * a.x + wb * b.x,
        wa * a.y + wb * b.y,
        wa * a.z + wb * b.z,
    )
}

/// Renders the script at the glove's sample times: one sample every `period_ms`
/// from `offset_ms`, each time jittered by up to ±`jitter_ms`.
pub fn render(
    script: &HandScript,
    hand: Hand,
    period_ms: f64,
    offset_ms: f64,
    jitter_ms: f64,
    noise: Noise,
    rng: &mut ChaCha8Rng,
) -> Vec<GloveSample> {
    let end_ms = script.duration_s() * 1000.0;
    let mut out = Vec::with_capacity((end_ms / period_ms) as usize + 1);
    let mut k = 0u64;
    let wobble_phase: f64 = rng.r#gen::<f64>() * std::f64::consts::TAU;
    let mut imu = ImuError::start(noise, rng);
    let mut last_t_ms: Option<f64> = None;
    loop {
        let nominal = offset_ms + k as f64 * period_ms;
        if nominal > end_ms {
            break;
        }
        let jitter = if k == 0 {
            0.0
        } else {
            (rng.r#gen::<f64>() * 2.0 - 1.0) * jitter_ms
        };
        let t_ms = ((nominal + jitter) * 10.0).round() / 10.0;
        k += 1;
        let t_s = t_ms / 1000.0;
        let Some(i) = script
            .phases
            .iter()
            .position(|p| t_s < p.end_s)
            .or(script.phases.len().checked_sub(1))
        else {
            break;
        };
        let p = &script.phases[i];
        let dur = (p.end_s - p.start_s).max(1e-6);
        let prev_force = if i == 0 {
            0.0
        } else {
            script.phases[i - 1].force_n
        };
        let prev_q = if i == 0 {
            script.initial_orientation
        } else {
            script.phases[i - 1].orientation
        };

        let ramp = p.force_ramp_s.unwrap_or(dur).max(1e-6);
        let (sf, _) = min_jerk((t_s - p.start_s) / ramp);
        let base_force = prev_force + (p.force_n - prev_force) * sf;
        let wobble = p.wobble_n * (std::f64::consts::TAU * t_s / 1.7 + wobble_phase).sin();
        let force_n = (base_force + wobble).max(0.0);

        let (_, dds) = min_jerk((t_s - p.start_s) / dur);
        let accel_true = p.move_m.scale(dds / (dur * dur));
        let turn = p.turn_s.unwrap_or(dur).max(1e-6);
        let (sq, _) = min_jerk((t_s - p.start_s) / turn);
        let q_true = slerp(prev_q, p.orientation, sq);

        let mut forces_n = [0.0; FORCE_SENSORS];
        for (f, share) in forces_n.iter_mut().zip(SENSOR_SHARE) {
            let rel = 1.0 + noise.force_rel * (rng.r#gen::<f64>() * 2.0 - 1.0);
            let floor = 0.02 * rng.r#gen::<f64>();
            *f = (force_n * share * rel + floor).max(0.0);
        }
        if let Some(last) = last_t_ms {
            imu.advance((t_ms - last) / 1000.0, rng);
        }
        last_t_ms = Some(t_ms);
        let reading = imu.read(t_s, q_true, accel_true, rng);
        out.push(GloveSample {
            t_ms,
            hand,
            forces_n,
            orientation: reading.orientation,
            accel_glove_mps2: reading.accel_glove_mps2,
            accel_world_mps2: reading.accel_world_mps2,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn minimum_jerk_displacement_integrates_to_the_target() {
        let mut s = HandScript::new(Quat::IDENTITY);
        s.then(2.0, Some("move")).moving(0.3, 0.0, 0.0);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let samples = render(&s, Hand::Right, 1.0, 0.0, 0.0, Noise::ideal(), &mut rng);
        let (mut v, mut x) = (0.0, 0.0);
        for w in samples.windows(2) {
            let dt = (w[1].t_ms - w[0].t_ms) / 1000.0;
            let a = 0.5 * (w[0].accel_world_mps2.x + w[1].accel_world_mps2.x);
            let v_next = v + a * dt;
            x += 0.5 * (v + v_next) * dt;
            v = v_next;
        }
        assert!((x - 0.3).abs() < 0.01, "displacement {x}");
        assert!(v.abs() < 0.01, "ends at rest, v = {v}");
    }

    #[test]
    fn consecutive_phases_of_one_state_merge() {
        let mut s = HandScript::new(Quat::IDENTITY);
        s.rest_until(1.0);
        s.then(2.0, Some("pull")).force(10.0, None);
        s.then(3.0, Some("pull"));
        s.then(4.0, Some("hold"));
        assert_eq!(s.states(), vec![("pull", 1.0, 3.0), ("hold", 3.0, 4.0)]);
    }
}
