//! Arc length against time: a C2 start from rest, then cruise.

/// s(t) for a cruise speed `speed` reached through a quintic-smoothstep ramp of
/// `ramp_duration` seconds: speed, acceleration and jerk are continuous at both ends of
/// the ramp. A ramp of 0 s is the paper's case: full speed from t = 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedProfile {
    pub speed: f64,
    pub ramp_duration: f64,
}

/// Arc length and its first two time derivatives at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArcState {
    pub s: f64,
    pub s_dot: f64,
    pub s_ddot: f64,
}

impl SpeedProfile {
    pub fn at(&self, t: f64) -> ArcState {
        let (v, tr) = (self.speed, self.ramp_duration);
        if t <= 0.0 {
            let s_dot = if tr > 0.0 { 0.0 } else { v };
            return ArcState {
                s: 0.0,
                s_dot,
                s_ddot: 0.0,
            };
        }
        if t >= tr {
            // The ramp covers half the distance cruise would: the smoothstep averages 1/2.
            return ArcState {
                s: v * (t - 0.5 * tr),
                s_dot: v,
                s_ddot: 0.0,
            };
        }
        let tau = t / tr;
        let tau3 = tau * tau * tau;
        ArcState {
            // v tr * integral of 10 q^3 - 15 q^4 + 6 q^5 from 0 to tau.
            s: v * tr * tau3 * tau * (2.5 + tau * (-3.0 + tau)),
            s_dot: v * tau3 * (10.0 + tau * (-15.0 + 6.0 * tau)),
            s_ddot: v / tr * 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau),
        }
    }

    pub fn is_ramping(&self, t: f64) -> bool {
        t < self.ramp_duration
    }

    /// The shortest ramp to `speed` along which every (speed, acceleration) the profile
    /// asks for is allowed by `feasible`: 1 ms resolution, at most 1000 s (and that if
    /// nothing shorter is feasible).
    pub fn shortest_ramp(speed: f64, feasible: impl Fn(f64, f64) -> bool) -> f64 {
        let ok = |ramp: f64| {
            let profile = Self {
                speed,
                ramp_duration: ramp,
            };
            (1..200).all(|i| {
                let arc = profile.at(ramp * i as f64 / 200.0);
                feasible(arc.s_dot, arc.s_ddot)
            })
        };
        let (mut short, mut long) = (0.0, 1000.0);
        if !ok(long) {
            return long;
        }
        while long - short > 1e-3 {
            let mid = 0.5 * (short + long);
            if ok(mid) {
                long = mid;
            } else {
                short = mid;
            }
        }
        long
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shortest_ramp_meets_an_acceleration_bound_exactly() {
        // The quintic's peak acceleration is 15/8 v / T: a bound of 0.01 m/s^2 on a
        // 0.13 m/s ramp needs T = 1.875 * 0.13 / 0.01 = 24.375 s.
        let ramp = SpeedProfile::shortest_ramp(0.13, |_, a| a <= 0.01);
        assert!((ramp - 24.375).abs() < 5e-3, "{ramp}");
        assert_eq!(SpeedProfile::shortest_ramp(0.13, |_, _| false), 1000.0);
    }
}
