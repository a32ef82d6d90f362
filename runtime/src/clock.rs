//! The one mission clock of a process set: a CLOCK_MONOTONIC epoch plus a time scale.
//! Every process gets the same epoch from the launcher, so a restarted process rejoins
//! the same timeline instead of starting its own.

use std::time::Duration;

/// Nanoseconds on CLOCK_MONOTONIC.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we own; CLOCK_MONOTONIC always exists
    // on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Sleeps until CLOCK_MONOTONIC reads `deadline_ns`, with an absolute-time
/// `clock_nanosleep`, so lateness does not accumulate from period to period.
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: plain syscall on a timespec we own; a null remainder is allowed with
        // TIMER_ABSTIME.
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                std::ptr::null_mut(),
            )
        };
        if rc != libc::EINTR {
            return;
        }
    }
}

/// Mission time t (s) = (monotonic - epoch) * time_scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MissionClock {
    pub epoch_ns: u64,
    pub time_scale: f64,
}

impl MissionClock {
    /// A clock whose mission time 0 is now.
    pub fn starting_now(time_scale: f64) -> Self {
        Self {
            epoch_ns: monotonic_ns(),
            time_scale,
        }
    }

    /// Mission time now, s (negative before the epoch).
    pub fn now(&self) -> f64 {
        self.mission_time_at(monotonic_ns())
    }

    pub fn mission_time_at(&self, monotonic: u64) -> f64 {
        (monotonic as f64 - self.epoch_ns as f64) * 1e-9 * self.time_scale
    }

    /// The monotonic instant, ns, at which the mission clock reads `t`.
    pub fn monotonic_at(&self, t: f64) -> u64 {
        let offset = t / self.time_scale * 1e9;
        (self.epoch_ns as f64 + offset).max(0.0) as u64
    }

    /// Sleeps until mission time `t`.
    pub fn sleep_until(&self, t: f64) {
        sleep_until_ns(self.monotonic_at(t));
    }

    /// A mission-time span as wall time.
    pub fn wall(&self, mission_seconds: f64) -> Duration {
        Duration::from_secs_f64((mission_seconds / self.time_scale).max(0.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mission_time_scales_and_inverts() {
        let clock = MissionClock {
            epoch_ns: 5_000_000_000,
            time_scale: 10.0,
        };
        assert_eq!(clock.mission_time_at(5_000_000_000), 0.0);
        assert!((clock.mission_time_at(6_000_000_000) - 10.0).abs() < 1e-12);
        assert_eq!(clock.monotonic_at(10.0), 6_000_000_000);
        assert_eq!(clock.wall(10.0), Duration::from_secs(1));
    }

    #[test]
    fn absolute_sleep_does_not_return_early() {
        let deadline = monotonic_ns() + 2_000_000;
        sleep_until_ns(deadline);
        assert!(monotonic_ns() >= deadline);
    }
}
