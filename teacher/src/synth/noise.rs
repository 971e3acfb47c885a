//! The glove's measurement errors, as `teacher synth` renders them.
//!
//! What a real data glove gets wrong, and how large it is here ([`Noise::glove`]):
//!
//! - **Force**: each of the seven sensors errs by up to ±`force_rel` of its reading
//!   (uniform; the paper's glove: up to 30 %), plus a floor of up to 0.02 N.
//! - **Orientation**: the IMU's fusion filter believes the glove is tilted by a small
//!   error — 0.5° to 1° at the start, about a random horizontal axis — which wanders
//!   as a random walk of 0.02°/√s. The reported quaternion also jitters from sample
//!   to sample (σ = 0.3° + 3°·`force_rel`), which the filter's gravity removal does
//!   not see (it works on its own smoothed estimate).
//! - **Acceleration** (world frame, gravity removed): removing gravity with a tilted
//!   estimate leaks g·sin θ into the horizontal axes (≈ 0.09–0.17 m/s² at 0.5–1°);
//!   the accelerometer adds a bias in its own frame (σ 0.02 m/s² per axis at the
//!   start, random walk 0.00015 m/s²/√s, ≈ 0.1 mg per minute) that turns with the
//!   glove; white noise of σ = 0.006 + 0.02·`force_rel` m/s² per sample and axis
//!   (0.008 at the default 10 %: a MEMS accelerometer's ≈ 150–250 µg/√Hz at 35 ms);
//!   and the hand's physiological tremor, a real shaking of a few micrometres at
//!   6–12 Hz that the accelerometer sees as ≈ 0.02 m/s² RMS per axis. Together a
//!   still glove's acceleration scatters by ≈ 0.025 m/s² per axis and sample.
//!
//! A constant bias and a constant leak are what integration turns into metres of
//! drift; the white noise and the walks are what a motion estimate cannot remove
//! exactly (tremor integrates to micrometres).

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use manyhands_shared::math::{Quat, Vec3};

/// Standard gravity, m/s².
const G_MPS2: f64 = 9.806_65;

/// How much a synthesised glove errs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Noise {
    /// Relative error of each force sensor, fraction (the glove: up to 0.3).
    pub force_rel: f64,
    /// White noise of each world acceleration axis, per sample, m/s².
    pub accel_white_mps2: f64,
    /// RMS acceleration of the hand's tremor per axis, m/s².
    pub tremor_mps2: f64,
    /// Per-sample jitter of the reported orientation, degrees (σ of the angle).
    pub orientation_jitter_deg: f64,
    /// Accelerometer bias at the start, σ per glove axis, m/s².
    pub bias_start_mps2: f64,
    /// Random walk of that bias, m/s² per √s.
    pub bias_walk_mps2_per_sqrt_s: f64,
    /// Range of the fusion filter's tilt error at the start, degrees.
    pub tilt_start_deg: [f64; 2],
    /// Random walk of the tilt error, degrees per √s (per horizontal axis).
    pub tilt_walk_deg_per_sqrt_s: f64,
}

impl Noise {
    /// A real glove whose force sensors err by up to `force_rel`.
    pub fn glove(force_rel: f64) -> Noise {
        Noise {
            force_rel,
            accel_white_mps2: 0.006 + 0.02 * force_rel,
            tremor_mps2: 0.02,
            orientation_jitter_deg: 0.3 + 3.0 * force_rel,
            bias_start_mps2: 0.02,
            bias_walk_mps2_per_sqrt_s: 0.000_15,
            tilt_start_deg: [0.5, 1.0],
            tilt_walk_deg_per_sqrt_s: 0.000_8,
        }
    }

    /// A perfect glove: every error zero.
    pub fn ideal() -> Noise {
        Noise {
            force_rel: 0.0,
            accel_white_mps2: 0.0,
            tremor_mps2: 0.0,
            orientation_jitter_deg: 0.0,
            bias_start_mps2: 0.0,
            bias_walk_mps2_per_sqrt_s: 0.0,
            tilt_start_deg: [0.0, 0.0],
            tilt_walk_deg_per_sqrt_s: 0.0,
        }
    }
}

/// A named IMU for a synthesised glove (`teacher synth --imu`), its errors from
/// the typical figures of its datasheet.
///
/// | profile | accelerometer noise density | per sample at 35 ms | bias after start-up, walk | tilt error |
/// |---|---|---|---|---|
/// | `glove` (default) | ≈ 150–250 µg/√Hz, averaged to the glove's rate | 0.006 + 0.02·noise m/s² | 0.02 m/s², 0.00015 m/s²/√s | 0.5–1° |
/// | `mpu6050` (InvenSense MPU-6050: 400 µg/√Hz; gyro 0.005 °/s/√Hz) | 400 µg/√Hz through its 44 Hz low-pass, sampled without averaging | 0.026 m/s² | 0.03 m/s², 0.0004 m/s²/√s | 1–2° |
/// | `bno055` (Bosch BNO055: 150 µg/√Hz; gyro 0.014 °/s/√Hz) | 150 µg/√Hz through its 62.5 Hz bandwidth | 0.012 m/s² | 0.02 m/s², 0.00015 m/s²/√s | 0.5–1° |
///
/// The per-sample figure is the density times the square root of the bandwidth
/// the part samples (400 µg·√44 Hz ≈ 2.7 mg); the bias is what remains after the
/// glove's start-up zeroing, walking with the part's warming on a hand; the tilt
/// is the fusion filter's (a cheap part's on-chip fusion errs more).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum ImuProfile {
    /// The synthesised glove's own figures ([`Noise::glove`]).
    #[default]
    Glove,
    /// A cheap MEMS part of the MPU-6050 class.
    Mpu6050,
    /// A better part with on-chip fusion, of the BNO055 class.
    Bno055,
}

impl ImuProfile {
    /// The errors of a glove with this IMU whose force sensors err by up to
    /// `force_rel`.
    pub fn noise(self, force_rel: f64) -> Noise {
        let glove = Noise::glove(force_rel);
        match self {
            ImuProfile::Glove => glove,
            ImuProfile::Mpu6050 => Noise {
                accel_white_mps2: 0.026,
                bias_start_mps2: 0.03,
                bias_walk_mps2_per_sqrt_s: 0.000_4,
                tilt_start_deg: [1.0, 2.0],
                tilt_walk_deg_per_sqrt_s: 0.002,
                ..glove
            },
            ImuProfile::Bno055 => Noise {
                accel_white_mps2: 0.012,
                ..glove
            },
        }
    }
}

/// A standard normal draw (Box–Muller: two uniforms, one normal).
pub fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.r#gen::<f64>().max(1e-12);
    let u2: f64 = rng.r#gen::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

fn gaussian3(rng: &mut ChaCha8Rng, sigma: f64) -> Vec3 {
    Vec3::new(gaussian(rng), gaussian(rng), gaussian(rng)).scale(sigma)
}

/// What one glove's IMU reports for one sample.
#[derive(Debug, Clone, Copy)]
pub struct ImuReading {
    /// Orientation, glove frame in world frame.
    pub orientation: Quat,
    /// Linear acceleration in the world frame, gravity removed, m/s².
    pub accel_world_mps2: Vec3,
    /// The same in the glove frame, m/s².
    pub accel_glove_mps2: Vec3,
}

/// The slowly changing errors of one glove's IMU, advanced sample by sample.
#[derive(Debug, Clone)]
pub struct ImuError {
    noise: Noise,
    /// Accelerometer bias, glove frame, m/s².
    bias_glove_mps2: Vec3,
    /// The fusion filter's tilt error as a rotation vector (horizontal), radians.
    tilt_rad: Vec3,
    /// Tremor: per axis, two oscillations `(amplitude m/s², rad/s, phase rad)`.
    tremor: [[(f64, f64, f64); 2]; 3],
}

/// Tremor frequencies, Hz (physiological tremor).
const TREMOR_HZ: [f64; 2] = [6.0, 12.0];

impl ImuError {
    /// Draws the errors a glove starts a demonstration with.
    pub fn start(noise: Noise, rng: &mut ChaCha8Rng) -> ImuError {
        let bias_glove_mps2 = gaussian3(rng, noise.bias_start_mps2);
        let [lo, hi] = noise.tilt_start_deg;
        let tilt_deg = lo + (hi - lo) * rng.r#gen::<f64>();
        let heading = std::f64::consts::TAU * rng.r#gen::<f64>();
        let tilt_rad = Vec3::new(heading.cos(), heading.sin(), 0.0).scale(tilt_deg.to_radians());
        let mut tremor = [[(0.0, 0.0, 0.0); 2]; 3];
        for axis in tremor.iter_mut() {
            for c in axis.iter_mut() {
                let hz = TREMOR_HZ[0] + (TREMOR_HZ[1] - TREMOR_HZ[0]) * rng.r#gen::<f64>();
                let phase = std::f64::consts::TAU * rng.r#gen::<f64>();
                // Two oscillations of amplitude A have an RMS of A together.
                *c = (noise.tremor_mps2, std::f64::consts::TAU * hz, phase);
            }
        }
        ImuError {
            noise,
            bias_glove_mps2,
            tilt_rad,
            tremor,
        }
    }

    /// Lets the walks run for `dt_s` seconds.
    pub fn advance(&mut self, dt_s: f64, rng: &mut ChaCha8Rng) {
        let root = dt_s.max(0.0).sqrt();
        self.bias_glove_mps2 = self
            .bias_glove_mps2
            .plus(gaussian3(rng, self.noise.bias_walk_mps2_per_sqrt_s * root));
        let walk = self.noise.tilt_walk_deg_per_sqrt_s.to_radians() * root;
        self.tilt_rad =
            self.tilt_rad
                .plus(Vec3::new(walk * gaussian(rng), walk * gaussian(rng), 0.0));
    }

    /// The tremor's acceleration at `t_s`, world frame, m/s².
    fn tremor_mps2(&self, t_s: f64) -> Vec3 {
        let axis = |a: &[(f64, f64, f64); 2]| {
            a.iter()
                .map(|(amp, w, phase)| amp * (w * t_s + phase).sin())
                .sum::<f64>()
        };
        Vec3::new(
            axis(&self.tremor[0]),
            axis(&self.tremor[1]),
            axis(&self.tremor[2]),
        )
    }

    /// What the IMU reports at `t_s` when the glove is at `q_true` and the hand
    /// accelerates by `accel_true_world_mps2` (world frame, gravity excluded,
    /// tremor not included).
    pub fn read(
        &self,
        t_s: f64,
        q_true: Quat,
        accel_true_world_mps2: Vec3,
        rng: &mut ChaCha8Rng,
    ) -> ImuReading {
        let accel_true_world_mps2 = accel_true_world_mps2.plus(self.tremor_mps2(t_s));
        let angle = self.tilt_rad.norm();
        let q_err = Quat::from_axis_angle(self.tilt_rad, angle);
        // The filter's own estimate; it removes gravity with it.
        let q_est = q_err.compose(q_true).normalized();
        let up = Vec3::new(0.0, 0.0, G_MPS2);
        let leak = q_err.rotate(up).minus(up);
        let white = gaussian3(rng, self.noise.accel_white_mps2);
        let accel_world = q_err
            .rotate(accel_true_world_mps2)
            .plus(leak)
            .plus(q_est.rotate(self.bias_glove_mps2))
            .plus(white);
        let axis = gaussian3(rng, 1.0);
        let jitter = Quat::from_axis_angle(
            axis,
            self.noise.orientation_jitter_deg.to_radians() * gaussian(rng),
        );
        let orientation = jitter.compose(q_est).normalized();
        ImuReading {
            orientation,
            accel_world_mps2: accel_world,
            accel_glove_mps2: orientation.conjugate().rotate(accel_world),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn a_tilt_error_leaks_gravity_into_the_horizontal_axes() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut noise = Noise::ideal();
        noise.tilt_start_deg = [1.0, 1.0];
        let imu = ImuError::start(noise, &mut rng);
        let r = imu.read(0.0, Quat::IDENTITY, Vec3::ZERO, &mut rng);
        let horizontal = (r.accel_world_mps2.x.powi(2) + r.accel_world_mps2.y.powi(2)).sqrt();
        // g·sin(1°) ≈ 0.171 m/s², almost nothing vertical.
        assert!((horizontal - 0.171).abs() < 0.002, "{horizontal}");
        assert!(r.accel_world_mps2.z.abs() < 0.002);
    }

    #[test]
    fn an_ideal_glove_reports_the_truth() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut imu = ImuError::start(Noise::ideal(), &mut rng);
        imu.advance(10.0, &mut rng);
        let q = Quat::from_axis_angle(Vec3::X, 0.7);
        let a = Vec3::new(0.3, -0.2, 1.0);
        let r = imu.read(1.0, q, a, &mut rng);
        assert!(r.accel_world_mps2.minus(a).norm() < 1e-12);
        assert!(r.orientation.angle_to(q) < 1e-9);
        assert!(q.rotate(r.accel_glove_mps2).minus(a).norm() < 1e-9);
    }

    #[test]
    fn the_bias_walks_with_the_square_root_of_time() {
        let mut noise = Noise::ideal();
        noise.bias_walk_mps2_per_sqrt_s = 0.01;
        let mut sum_sq = 0.0;
        let runs = 400;
        for seed in 0..runs {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut imu = ImuError::start(noise, &mut rng);
            for _ in 0..100 {
                imu.advance(0.04, &mut rng);
            }
            sum_sq += imu.bias_glove_mps2.x.powi(2);
        }
        // After 4 s: σ = 0.01·√4 = 0.02 m/s².
        let sigma = (sum_sq / runs as f64).sqrt();
        assert!((sigma - 0.02).abs() < 0.003, "{sigma}");
    }
}
