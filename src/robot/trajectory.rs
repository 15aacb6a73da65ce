//! Joint-space point-to-point moves: a time scaling and a synchronised joint trajectory.

/// The time scaling of a point-to-point move: path fraction `s(tau)` for `tau = t / T` in [0, 1].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Profile {
    /// Quintic smoothstep `10 tau^3 - 15 tau^4 + 6 tau^5`: zero velocity and acceleration at
    /// both ends; the peak speed is 1.875 times the mean.
    Smoothstep,
    /// Trapezoidal velocity: constant acceleration for `ramp_fraction` of the time (clamped to
    /// 0.01..0.5), constant speed, then constant deceleration; the peak speed is
    /// `1 / (1 - ramp_fraction)` times the mean. Nearly time-optimal for a speed limit.
    Trapezoid {
        /// The share of the duration spent accelerating (and again decelerating).
        ramp_fraction: f64,
    },
}

impl Default for Profile {
    /// `Trapezoid { ramp_fraction: 0.2 }`: peak speed 1.25 times the mean.
    fn default() -> Self {
        Profile::Trapezoid { ramp_fraction: 0.2 }
    }
}

impl Profile {
    fn ramp(&self) -> f64 {
        match *self {
            Profile::Trapezoid { ramp_fraction } => ramp_fraction.clamp(0.01, 0.5),
            Profile::Smoothstep => 0.0,
        }
    }

    /// The path fraction at `tau` (clamped to [0, 1]).
    pub fn position(&self, tau: f64) -> f64 {
        let t = tau.clamp(0.0, 1.0);
        match self {
            Profile::Smoothstep => t * t * t * (10.0 + t * (-15.0 + 6.0 * t)),
            Profile::Trapezoid { .. } => {
                let f = self.ramp();
                let v = 1.0 / (1.0 - f);
                if t < f {
                    0.5 * v / f * t * t
                } else if t <= 1.0 - f {
                    0.5 * v * f + v * (t - f)
                } else {
                    1.0 - 0.5 * v / f * (1.0 - t) * (1.0 - t)
                }
            }
        }
    }

    /// `ds/dtau` at `tau` (0 outside [0, 1]).
    pub fn velocity(&self, tau: f64) -> f64 {
        if !(0.0..=1.0).contains(&tau) {
            return 0.0;
        }
        let t = tau;
        match self {
            Profile::Smoothstep => 30.0 * t * t * (1.0 - t) * (1.0 - t),
            Profile::Trapezoid { .. } => {
                let f = self.ramp();
                let v = 1.0 / (1.0 - f);
                v * (t / f).min(1.0).min((1.0 - t) / f)
            }
        }
    }

    /// The largest `ds/dtau`: how much faster than the mean the peak speed is.
    pub fn peak_velocity(&self) -> f64 {
        match self {
            Profile::Smoothstep => 1.875,
            Profile::Trapezoid { .. } => 1.0 / (1.0 - self.ramp()),
        }
    }
}

/// A synchronised straight-line move in joint space: every joint starts and stops together.
///
/// ```
/// use graspbench::robot::{JointTrajectory, Profile};
/// let traj = JointTrajectory::new(&[0.0, 0.0], &[1.0, -0.5], &[2.0, 2.0], 0.5, Profile::Smoothstep);
/// // Joint 0 is the slowest: 1 rad at 1 rad/s peak, so 1.875 s with a smoothstep.
/// assert!((traj.duration_s() - 1.875).abs() < 1e-12);
/// assert_eq!(traj.position(traj.duration_s()), vec![1.0, -0.5]);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct JointTrajectory {
    start: Vec<f64>,
    goal: Vec<f64>,
    duration_s: f64,
    profile: Profile,
}

impl JointTrajectory {
    /// The shortest move from `start` to `goal` whose joint speeds stay within
    /// `speed_scale * max_velocity` (per joint; an infinite limit does not constrain).
    ///
    /// # Panics
    /// When the lengths differ, or `speed_scale` is not in (0, 1], or a limit is not positive.
    pub fn new(start: &[f64], goal: &[f64], max_velocity: &[f64], speed_scale: f64, profile: Profile) -> Self {
        assert_eq!(start.len(), goal.len(), "start and goal lengths");
        assert_eq!(start.len(), max_velocity.len(), "one velocity limit per joint");
        assert!(speed_scale > 0.0 && speed_scale <= 1.0, "speed_scale {speed_scale} must be in (0, 1]");
        assert!(max_velocity.iter().all(|v| *v > 0.0), "velocity limits must be positive");
        let duration_s = start
            .iter()
            .zip(goal)
            .zip(max_velocity)
            .map(|((a, b), v)| (b - a).abs() * profile.peak_velocity() / (v * speed_scale))
            .fold(0.0, f64::max);
        Self::with_duration(start, goal, duration_s, profile)
    }

    /// A move of a given duration (0 for a jump to `goal`).
    pub fn with_duration(start: &[f64], goal: &[f64], duration_s: f64, profile: Profile) -> Self {
        assert_eq!(start.len(), goal.len(), "start and goal lengths");
        assert!(duration_s >= 0.0, "duration {duration_s} s must be 0 or more");
        JointTrajectory { start: start.to_vec(), goal: goal.to_vec(), duration_s, profile }
    }

    /// The move's duration in seconds.
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// The start configuration.
    pub fn start(&self) -> &[f64] {
        &self.start
    }

    /// The goal configuration.
    pub fn goal(&self) -> &[f64] {
        &self.goal
    }

    fn tau(&self, t_s: f64) -> f64 {
        if self.duration_s > 0.0 { t_s / self.duration_s } else { 1.0 }
    }

    /// The configuration at time `t_s` (clamped to the move: `start` before, `goal` after).
    pub fn position(&self, t_s: f64) -> Vec<f64> {
        let mut out = vec![0.0; self.start.len()];
        self.position_into(t_s, &mut out);
        out
    }

    /// As [`JointTrajectory::position`], into `out`.
    pub fn position_into(&self, t_s: f64, out: &mut [f64]) {
        let s = self.profile.position(self.tau(t_s));
        for ((o, a), b) in out.iter_mut().zip(&self.start).zip(&self.goal) {
            *o = if s >= 1.0 { *b } else { a + (b - a) * s };
        }
    }

    /// The joint velocities at time `t_s` (zero outside the move).
    pub fn velocity(&self, t_s: f64) -> Vec<f64> {
        if self.duration_s <= 0.0 {
            return vec![0.0; self.start.len()];
        }
        let ds_dt = self.profile.velocity(self.tau(t_s)) / self.duration_s;
        self.start.iter().zip(&self.goal).map(|(a, b)| (b - a) * ds_dt).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profiles_start_and_end_at_rest_and_peak_as_documented() {
        for p in [Profile::Smoothstep, Profile::default(), Profile::Trapezoid { ramp_fraction: 0.5 }] {
            assert_eq!(p.position(0.0), 0.0);
            assert!((p.position(1.0) - 1.0).abs() < 1e-12);
            assert!((p.position(0.5) - 0.5).abs() < 1e-12, "{p:?} symmetric");
            let n = 10_000;
            let (mut peak, mut prev) = (0.0f64, 0.0);
            for i in 1..=n {
                let tau = i as f64 / n as f64;
                let s = p.position(tau);
                assert!(s >= prev - 1e-15, "{p:?} monotone");
                // The numeric derivative matches velocity().
                let numeric = (s - prev) * n as f64;
                assert!((numeric - p.velocity(tau - 0.5 / n as f64)).abs() < 1e-3, "{p:?} at {tau}");
                peak = peak.max(p.velocity(tau));
                prev = s;
            }
            assert!((peak - p.peak_velocity()).abs() < 1e-3, "{p:?}: {peak}");
            assert!(p.velocity(0.0).abs() < 1e-12 && p.velocity(1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn trajectory_respects_scaled_velocity_limits_and_is_synchronised() {
        let limits = [2.0, 1.0, 4.0];
        let traj = JointTrajectory::new(&[0.0, 1.0, -1.0], &[1.0, 0.0, 2.0], &limits, 0.5, Profile::default());
        let n = 1000;
        let mut reached = [0.0f64; 3];
        for i in 0..=n {
            let t = traj.duration_s() * i as f64 / n as f64;
            for (k, v) in traj.velocity(t).iter().enumerate() {
                assert!(v.abs() <= 0.5 * limits[k] + 1e-9, "joint {k} at {t}: {v}");
                reached[k] = reached[k].max(v.abs() / (0.5 * limits[k]));
            }
        }
        // The slowest joint (joint 1: 1 rad at 0.5 rad/s) reaches its scaled limit at the peak.
        assert!(reached.iter().cloned().fold(0.0, f64::max) > 0.999);
        assert_eq!(traj.position(-1.0), vec![0.0, 1.0, -1.0]);
        assert_eq!(traj.position(1e9), vec![1.0, 0.0, 2.0]);
        let still = JointTrajectory::new(&[0.3], &[0.3], &[1.0], 1.0, Profile::Smoothstep);
        assert_eq!(still.duration_s(), 0.0);
        assert_eq!(still.position(0.0), vec![0.3]);
    }
}
