//! A Kalman filter and Rauch–Tung–Striebel smoother of one hand's position,
//! velocity and accelerometer bias, from the world acceleration and the still
//! anchors (zero-velocity measurements).
//!
//! Per world axis the state is `[p, v, b]`: the measured acceleration `a` is the true
//! one plus the bias `b` plus white noise, so `ṗ = v`, `v̇ = a − b`, and the bias is a
//! random walk. Only velocity is ever measured (zero, at a still anchor); inside an
//! anchor the acceleration *is* the bias, so the bias is learned there, and between
//! two anchors the smoother interpolates it (for a random walk: linearly in time)
//! while making the velocity come back to zero at the next anchor. A constant bias
//! and a constant gravity leak are removed exactly; a drifting one only as well as
//! its walk allows, which the covariance says.
//!
//! A gap in the recording (a step of more than [`Model::gap_s`]: samples lost) is
//! crossed without a measured acceleration: the velocity is carried and its
//! variance grows by what a hand can do meanwhile ([`GAP_ACCEL_PSD`]), instead of
//! integrating the two samples around the gap as if they held throughout.
//!
//! The three axes share the model and the measurement times, so they share one
//! covariance; only the means are kept per axis. Positions start at zero (only
//! differences of position are ever asked for).

use super::mat3::Mat3;

/// The noise the smoother assumes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Model {
    /// White acceleration noise as a spectral density, (m/s²)²·s.
    pub accel_psd: f64,
    /// Random walk of the bias as a spectral density, (m/s²)²/s.
    pub bias_walk_psd: f64,
    /// Variance of a zero-velocity measurement, (m/s)²: how still "still" is.
    pub zupt_var: f64,
    /// Variance of the velocity at the first sample, (m/s)², when it is not still.
    pub v0_var: f64,
    /// Variance of the bias before anything is known, (m/s²)².
    pub b0_var: f64,
    /// A step longer than this is a gap in the recording (samples lost), seconds:
    /// what the hand did in it is unknown.
    pub gap_s: f64,
}

/// How much a hand may accelerate while nothing is recorded (a gap), as a spectral
/// density, (m/s²)²·s: after a gap of `h` seconds the velocity is known to no
/// better than √h m/s (1 m/s after a second, 0.45 m/s after 0.2 s — a hand's
/// manipulating motions reach about that) until the next anchor tells. Only the
/// velocity's and position's variances grow: the bias's coupling to them across
/// the gap is kept as for a measured step, which errs on the side of trusting the
/// bias estimate a little too much right after a gap.
pub const GAP_ACCEL_PSD: f64 = 1.0;

/// The smoothed estimate of one hand.
#[derive(Debug, Clone, Default)]
pub struct Smoothed {
    /// Sample times, ms.
    t_ms: Vec<f64>,
    /// Smoothed state per sample: per axis `[position m, velocity m/s, bias m/s²]`.
    state: Vec<[[f64; 3]; 3]>,
    /// Smoothed covariance per sample (shared by the axes).
    cov: Vec<Sym>,
    /// Smoother gain from each sample to the next (the last is unused).
    gain: Vec<Mat3>,
}

/// A symmetric 3×3 matrix as its upper triangle `[00, 01, 02, 11, 12, 22]`: the
/// smoother's covariances, written out by hand because the filter spends its time
/// here (a 60-minute recording is 100 000 samples a hand).
type Sym = [f64; 6];

fn full(p: &Sym) -> Mat3 {
    Mat3([[p[0], p[1], p[2]], [p[1], p[3], p[4]], [p[2], p[4], p[5]]])
}

/// `P·fᵢᵀ` for the rows `fᵢ` of the transition over `h` seconds,
/// `F = [[1, h, −h²/2], [0, 1, −h], [0, 0, 1]]`: the columns of `P·Fᵀ`.
fn times_ft(p: &Sym, h: f64) -> [[f64; 3]; 3] {
    let c = 0.5 * h * h;
    let u2 = [p[2], p[4], p[5]];
    let u1 = [p[1] - h * p[2], p[3] - h * p[4], p[4] - h * p[5]];
    let u0 = [
        p[0] + h * p[1] - c * p[2],
        p[1] + h * p[3] - c * p[4],
        p[2] + h * p[4] - c * p[5],
    ];
    [u0, u1, u2]
}

/// `F·P·Fᵀ + Q` over `h` seconds.
fn predict(p: &Sym, h: f64, m: &Model) -> Sym {
    let c = 0.5 * h * h;
    let [u0, u1, u2] = times_ft(p, h);
    let (h2, h3) = (h * h, h * h * h);
    let (h4, h5) = (h3 * h, h3 * h2);
    // Across a gap the acceleration in between was not measured at all.
    let a = m.accel_psd + if h > m.gap_s { GAP_ACCEL_PSD } else { 0.0 };
    let b = m.bias_walk_psd;
    [
        u0[0] + h * u0[1] - c * u0[2] + a * h3 / 3.0 + b * h5 / 20.0,
        u1[0] + h * u1[1] - c * u1[2] + a * h2 / 2.0 + b * h4 / 8.0,
        u2[0] + h * u2[1] - c * u2[2] - b * h3 / 6.0,
        u1[1] - h * u1[2] + a * h + b * h3 / 3.0,
        u2[1] - h * u2[2] - b * h2 / 2.0,
        u2[2] + b * h,
    ]
}

/// Conditions `(x, p)` on a zero velocity measured with variance `r`.
fn zero_velocity(x: &mut [[f64; 3]; 3], p: &mut Sym, r: f64) {
    let s = p[3] + r;
    let col = [p[1], p[3], p[4]];
    for axis in x.iter_mut() {
        let innovation = -axis[1] / s;
        for (xi, ci) in axis.iter_mut().zip(col) {
            *xi += ci * innovation;
        }
    }
    *p = [
        p[0] - col[0] * col[0] / s,
        p[1] - col[0] * col[1] / s,
        p[2] - col[0] * col[2] / s,
        p[3] - col[1] * col[1] / s,
        p[4] - col[1] * col[2] / s,
        p[5] - col[2] * col[2] / s,
    ];
}

/// The inverse of a symmetric matrix, or `None` when it is singular.
fn inverse(p: &Sym) -> Option<Sym> {
    let [a, b, c, d, e, f] = *p;
    let (ca, cb, cc) = (d * f - e * e, c * e - b * f, b * e - c * d);
    let det = a * ca + b * cb + c * cc;
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let k = 1.0 / det;
    Some([
        ca * k,
        cb * k,
        cc * k,
        (a * f - c * c) * k,
        (b * c - a * e) * k,
        (a * d - b * b) * k,
    ])
}

/// The smoother's gain `Pf·Fᵀ·Pp⁻¹`.
fn gain(pf: &Sym, pp_inv: &Sym, h: f64) -> Mat3 {
    let u = times_ft(pf, h);
    let inv = full(pp_inv);
    let mut g = [[0.0; 3]; 3];
    for (i, row) in g.iter_mut().enumerate() {
        // (Pf·Fᵀ)ᵢⱼ = uⱼ[i].
        let r = [u[0][i], u[1][i], u[2][i]];
        *row = inv.left_apply(r);
    }
    Mat3(g)
}

/// `pf + G·d·Gᵀ` for a symmetric `d`.
fn add_sandwich(pf: &Sym, g: &Mat3, d: &Sym) -> Sym {
    let t = g.mul(&full(d));
    let row =
        |i: usize, j: usize| t.0[i][0] * g.0[j][0] + t.0[i][1] * g.0[j][1] + t.0[i][2] * g.0[j][2];
    [
        pf[0] + row(0, 0),
        pf[1] + row(0, 1),
        pf[2] + row(0, 2),
        pf[3] + row(1, 1),
        pf[4] + row(1, 2),
        pf[5] + row(2, 2),
    ]
}

impl Smoothed {
    /// Smooths `accel_mps2` (per sample, world frame) taken at `t_ms`, with the hand
    /// still wherever `still` is true.
    pub fn run(t_ms: &[f64], accel_mps2: &[[f64; 3]], still: &[bool], m: &Model) -> Smoothed {
        let n = t_ms.len().min(accel_mps2.len()).min(still.len());
        if n == 0 {
            return Smoothed::default();
        }
        // Forward: the filtered state per sample. The predictions are recomputed on
        // the way back rather than stored: arithmetic is cheaper than memory here.
        let step_s = |k: usize| ((t_ms[k + 1] - t_ms[k]) / 1000.0).max(1e-6);
        let propagate = |x: &[[f64; 3]; 3], k: usize| {
            let h = step_s(k);
            let c = 0.5 * h * h;
            std::array::from_fn(|axis| {
                // Across a gap no acceleration is known: the velocity is carried
                // (and its variance grows, `predict`).
                let u = if h > m.gap_s {
                    x[axis][2]
                } else {
                    0.5 * (accel_mps2[k][axis] + accel_mps2[k + 1][axis])
                };
                let [pos, vel, bias] = x[axis];
                [pos + h * vel + c * (u - bias), vel + h * (u - bias), bias]
            })
        };
        let mut xf: Vec<[[f64; 3]; 3]> = Vec::with_capacity(n);
        let mut pf: Vec<Sym> = Vec::with_capacity(n);
        let mut x = [[0.0; 3]; 3];
        let mut p: Sym = [0.0, 0.0, 0.0, m.v0_var, 0.0, m.b0_var];
        if still[0] {
            zero_velocity(&mut x, &mut p, m.zupt_var);
        }
        xf.push(x);
        pf.push(p);
        for (k, &still_k) in still.iter().enumerate().take(n).skip(1) {
            x = propagate(&x, k - 1);
            p = predict(&p, step_s(k - 1), m);
            if still_k {
                zero_velocity(&mut x, &mut p, m.zupt_var);
            }
            xf.push(x);
            pf.push(p);
        }
        // Backward (Rauch–Tung–Striebel), in place: xf and pf become smoothed.
        let mut gains = vec![Mat3::ZERO; n];
        for k in (0..n - 1).rev() {
            let h = step_s(k);
            let pp = predict(&pf[k], h, m);
            let Some(inv) = inverse(&pp) else {
                continue;
            };
            let g = gain(&pf[k], &inv, h);
            let pred = propagate(&xf[k], k);
            let next = xf[k + 1];
            for axis in 0..3 {
                let d = [
                    next[axis][0] - pred[axis][0],
                    next[axis][1] - pred[axis][1],
                    next[axis][2] - pred[axis][2],
                ];
                let c = g.apply(d);
                for (xi, ci) in xf[k][axis].iter_mut().zip(c) {
                    *xi += ci;
                }
            }
            let ps = pf[k + 1];
            let d: Sym = std::array::from_fn(|i| ps[i] - pp[i]);
            pf[k] = add_sandwich(&pf[k], &g, &d);
            gains[k] = g;
        }
        Smoothed {
            t_ms: t_ms[..n].to_vec(),
            state: xf,
            cov: pf,
            gain: gains,
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.state.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.state.is_empty()
    }

    fn component(&self, k: usize, i: usize) -> [f64; 3] {
        let x = &self.state[k];
        [x[0][i], x[1][i], x[2][i]]
    }

    /// Smoothed velocity at sample `k`, m/s, per axis.
    pub fn velocity_mps(&self, k: usize) -> [f64; 3] {
        self.component(k, 1)
    }

    /// Standard deviation of each velocity component's error at sample `k`, m/s.
    pub fn velocity_sigma_mps(&self, k: usize) -> f64 {
        self.cov
            .get(k)
            .map(|c| c[3].max(0.0).sqrt())
            .unwrap_or(f64::INFINITY)
    }

    /// Smoothed bias at sample `k`, m/s², per axis.
    pub fn bias_mps2(&self, k: usize) -> [f64; 3] {
        self.component(k, 2)
    }

    /// Sample times, ms.
    pub fn t_ms(&self) -> &[f64] {
        &self.t_ms
    }

    /// Displacement from sample `i` to sample `j` (`i ≤ j`), m per axis, and the
    /// standard deviation of each component's error, m.
    pub fn displacement(&self, i: usize, j: usize) -> ([f64; 3], f64) {
        let n = self.len();
        if n == 0 {
            return ([0.0; 3], 0.0);
        }
        let (i, j) = (i.min(n - 1), j.min(n - 1));
        let (i, j) = (i.min(j), i.max(j));
        let (a, b) = (self.component(i, 0), self.component(j, 0));
        let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        // Cov(p_i, p_j) = [G_i ⋯ G_{j−1} P_j]_pp: carry the position row along.
        let mut row = [1.0, 0.0, 0.0];
        for g in &self.gain[i..j] {
            row = g.left_apply(row);
        }
        let cross = full(&self.cov[j]).left_apply(row)[0];
        let var = self.cov[i][0] + self.cov[j][0] - 2.0 * cross;
        (d, var.max(0.0).sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> Model {
        Model {
            accel_psd: 0.01f64.powi(2) * 0.035,
            gap_s: f64::INFINITY,
            bias_walk_psd: 0.0004f64.powi(2),
            zupt_var: 0.005f64.powi(2),
            v0_var: 0.3f64.powi(2),
            b0_var: 0.3f64.powi(2),
        }
    }

    /// A still hand whose glove loses a second of samples, the last reading before
    /// the gap a jolt: integrated as if it held through the gap, it is a motion of
    /// a quarter metre per second; as a gap, nothing is claimed.
    #[test]
    fn a_gap_is_crossed_without_integrating_its_edges() {
        let mut t = Vec::new();
        let mut a = Vec::new();
        for k in 0..40 {
            t.push(k as f64 * 35.0 + if k >= 20 { 1000.0 } else { 0.0 });
            a.push(if k == 19 { [0.5, 0.0, 0.0] } else { [0.0; 3] });
        }
        let still: Vec<bool> = (0..40).map(|k| k < 5).collect();
        let after = |m: &Model| Smoothed::run(&t, &a, &still, m).velocity_mps(25)[0].abs();
        let blind = after(&model());
        let gapped = after(&Model {
            gap_s: 0.175,
            ..model()
        });
        assert!(blind > 0.2, "integrated through the gap: {blind} m/s");
        assert!(gapped < 0.05, "crossed as a gap: {gapped} m/s");
    }

    /// A 1 s rest, a 30 cm minimum-jerk move along x in `move_s`, a 1 s rest, with a
    /// constant bias and a gravity leak that integration alone would turn into metres.
    fn run(move_s: f64, bias: [f64; 3]) -> (Smoothed, usize, usize) {
        let dt = 0.035;
        let total = 2.0 + move_s;
        let n = (total / dt) as usize;
        let mut t = Vec::new();
        let mut a = Vec::new();
        let mut still = Vec::new();
        for k in 0..n {
            let ts = k as f64 * dt;
            let tau = ((ts - 1.0) / move_s).clamp(0.0, 1.0);
            let dds = 60.0 * tau - 180.0 * tau * tau + 120.0 * tau.powi(3);
            let ax = if (0.0..1.0).contains(&((ts - 1.0) / move_s)) {
                0.3 * dds / (move_s * move_s)
            } else {
                0.0
            };
            t.push(ts * 1000.0);
            a.push([ax + bias[0], bias[1], bias[2]]);
            still.push(ts < 0.95 || ts > 1.05 + move_s);
        }
        let first = t.iter().position(|x| *x >= 1000.0).expect("sample");
        let last = t
            .iter()
            .position(|x| *x >= (1.0 + move_s) * 1000.0)
            .expect("sample");
        (Smoothed::run(&t, &a, &still, &model()), first, last)
    }

    #[test]
    fn a_constant_bias_and_leak_are_removed_between_anchors() {
        for move_s in [1.0, 6.0, 15.0] {
            let (s, i, j) = run(move_s, [0.17, -0.09, 0.02]);
            let (d, sigma) = s.displacement(i, j);
            assert!((d[0] - 0.3).abs() < 0.01, "{move_s} s: {d:?}");
            assert!(d[1].abs() < 0.01 && d[2].abs() < 0.01, "{move_s} s: {d:?}");
            assert!(sigma > 0.0 && sigma < 0.05, "{move_s} s: σ {sigma}");
            // The bias is learned at the anchors.
            assert!((s.bias_mps2(2)[0] - 0.17).abs() < 0.01);
        }
    }

    #[test]
    fn uncertainty_grows_with_the_gap_between_anchors() {
        let (short, i, j) = run(2.0, [0.0; 3]);
        let (long, k, l) = run(12.0, [0.0; 3]);
        assert!(short.displacement(i, j).1 < long.displacement(k, l).1);
        // Inside one anchor nothing moves and nothing is uncertain.
        let (d, sigma) = short.displacement(2, 20);
        assert!(d[0].abs() < 1e-3 && sigma < 2e-3, "{d:?} {sigma}");
    }
}
