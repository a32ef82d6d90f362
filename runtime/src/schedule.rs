//! The time-triggered wait for a sample due at a known instant.
//!
//! Waking a sleeping process costs tens of microseconds here and has millisecond tails;
//! a spinning reader sees a sample within a microsecond but burns a core. A periodic
//! loop knows when its input is due, so it can have both: sleep (absolute time) until
//! `lead` before the sample is due, spin for at most `spin_window`, and only if the
//! sample is later than that, block on the publisher's wake-up event until it comes or
//! the loop gives up on it. The spin is bounded, so its CPU cost is bounded too:
//! `spin_window / period` of a core at worst, and it is measured every cycle.

/// Lead and spin window of a [`TimeTriggered::wait`], ns of wall time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TimeTriggered {
    /// Wake this long before the sample is due.
    pub lead_ns: u64,
    /// Longest spin, counted from the scheduled wake-up (due - lead).
    pub spin_window_ns: u64,
    /// What the spin does between two polls.
    pub relax: Relax,
}

/// Between two polls of a spin: give the CPU away, or keep it.
///
/// `sched_yield` lets a producer that shares the CPU run, but it also hands the CPU to a
/// SCHED_IDLE thread (the recorder, the shore link) that is runnable there, and the
/// spinning thread, still runnable, does not preempt it back until the next tick:
/// milliseconds. Measured here at 1 kHz with a SCHED_IDLE busy loop on the plant's CPU:
/// 693 deadline misses in 10 s yielding, 9 spinning (docs/latency.md). So a loop yields
/// only where its producer may be on its CPU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Relax {
    /// `sched_yield` ([`WaitHooks::relax`]): the producer may share this CPU.
    Yield,
    /// A spin-loop hint only: the producer runs on other CPUs.
    Spin,
}

impl Relax {
    /// `Spin` when both sides are pinned to CPU sets that do not overlap; `Yield` when
    /// either is unpinned (the kernel may put them together) or the sets meet.
    pub fn for_placement(own: Option<&[usize]>, producer: Option<&[usize]>) -> Self {
        match (own, producer) {
            (Some(a), Some(b)) if !a.iter().any(|c| b.contains(c)) => Relax::Spin,
            _ => Relax::Yield,
        }
    }
}

/// What the loop needs from its clock and its input.
pub trait WaitHooks {
    /// CLOCK_MONOTONIC, ns.
    fn now_ns(&mut self) -> u64 {
        crate::clock::monotonic_ns()
    }
    /// Absolute-time sleep.
    fn sleep_until_ns(&mut self, deadline_ns: u64) {
        crate::clock::sleep_until_ns(deadline_ns);
    }
    /// Once awake, before the first poll: work the answer will need that can be done
    /// before the sample comes (a loan for it), done here rather than before the sleep
    /// so that its cache lines are still warm when the sample comes. Its time counts as
    /// the spin's.
    fn before_spin(&mut self) {}
    /// Takes what arrived; true once the due sample is in hand.
    fn poll(&mut self) -> bool;
    /// Blocks on the input's wake-up event until it fires or `deadline_ns`.
    fn block_until_ns(&mut self, deadline_ns: u64);
    /// Between two polls of the spin: hands the CPU to any other runnable thread on it
    /// (`sched_yield`, about a microsecond when there is none), so that a spinning
    /// reader never keeps its own producer off a shared core.
    fn relax(&mut self) {
        std::thread::yield_now();
    }
}

/// How one wait went; times on CLOCK_MONOTONIC, ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WaitOutcome {
    /// Scheduled wake-up, due - lead.
    pub wake_scheduled_ns: u64,
    /// When the sleep returned (or the wait began, if it was already past the wake-up).
    pub woke_ns: u64,
    /// Whether it slept: only then is woke - wake_scheduled a sleep's lateness.
    pub slept: bool,
    /// When the due sample was seen, or the wait gave up.
    pub done_ns: u64,
    /// Time spent spinning (CPU burnt on waiting).
    pub spin_ns: u64,
    /// The sample came after the spin window: the loop blocked for it.
    pub blocked: bool,
    /// The due sample arrived before `give_up_ns`.
    pub arrived: bool,
}

impl TimeTriggered {
    /// Waits for the sample due at `due_ns`, giving up at `give_up_ns`.
    pub fn wait(&self, due_ns: u64, give_up_ns: u64, hooks: &mut impl WaitHooks) -> WaitOutcome {
        let wake_scheduled_ns = due_ns.saturating_sub(self.lead_ns);
        let slept = hooks.now_ns() < wake_scheduled_ns;
        if slept {
            hooks.sleep_until_ns(wake_scheduled_ns);
        }
        let woke_ns = hooks.now_ns();
        hooks.before_spin();
        let spin_end = (wake_scheduled_ns + self.spin_window_ns).min(give_up_ns);
        let mut now = woke_ns;
        let mut arrived = hooks.poll();
        while !arrived && now < spin_end {
            match self.relax {
                Relax::Yield => hooks.relax(),
                Relax::Spin => std::hint::spin_loop(),
            }
            arrived = hooks.poll();
            now = hooks.now_ns();
        }
        let spin_ns = now.saturating_sub(woke_ns);
        let mut blocked = false;
        while !arrived && now < give_up_ns {
            blocked = true;
            hooks.block_until_ns(give_up_ns);
            arrived = hooks.poll();
            now = hooks.now_ns();
        }
        WaitOutcome {
            wake_scheduled_ns,
            woke_ns,
            slept,
            done_ns: now,
            spin_ns,
            blocked,
            arrived,
        }
    }
}

/// A lead that follows the machine: a quantile of the last 64 sleeps' lateness plus a
/// margin, at most `max_ns`. Waking that much early makes the loop awake at the due
/// instant in about that quantile of cycles, while the spin it costs stays near
/// (quantile - typical lateness): a fixed lead is either too short on a noisy machine or
/// burns a core on a quiet one.
#[derive(Debug, Clone)]
pub struct AdaptiveLead {
    recent: [u64; 64],
    next: usize,
    len: usize,
    quantile: f64,
    margin_ns: u64,
    max_ns: u64,
}

impl AdaptiveLead {
    /// Until a sleep has been seen, the lead is `max_ns`.
    pub fn new(quantile: f64, margin_ns: u64, max_ns: u64) -> Self {
        Self {
            recent: [0; 64],
            next: 0,
            len: 0,
            quantile: quantile.clamp(0.0, 1.0),
            margin_ns,
            max_ns,
        }
    }

    /// The project's choice: the 75th percentile plus 5 us.
    pub fn standard(max_ns: u64) -> Self {
        Self::new(0.75, 5_000, max_ns)
    }

    pub fn lead_ns(&self) -> u64 {
        if self.len == 0 {
            return self.max_ns;
        }
        let mut window = self.recent;
        let window = &mut window[..self.len];
        let rank = ((self.len - 1) as f64 * self.quantile).round() as usize;
        let (_, q, _) = window.select_nth_unstable(rank);
        (*q + self.margin_ns).min(self.max_ns)
    }

    /// One sleep's lateness (woke minus scheduled wake-up), ns.
    pub fn observe(&mut self, lateness_ns: u64) {
        self.recent[self.next] = lateness_ns;
        self.next = (self.next + 1) % self.recent.len();
        self.len = (self.len + 1).min(self.recent.len());
    }

    /// Records a wait's sleep, if it slept.
    pub fn observe_wait(&mut self, out: &WaitOutcome) {
        if out.slept {
            self.observe(out.woke_ns.saturating_sub(out.wake_scheduled_ns));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A simulated clock: every call to now advances 100 ns; the sample lands at
    /// `arrives_ns`; a sleep lands `wake_late_ns` late; a block wakes on the arrival.
    struct Fake {
        t: u64,
        arrives_ns: u64,
        wake_late_ns: u64,
        polls: u32,
        blocks: u32,
        relaxed: u32,
    }

    impl WaitHooks for Fake {
        fn now_ns(&mut self) -> u64 {
            self.t += 100;
            self.t
        }
        fn sleep_until_ns(&mut self, deadline_ns: u64) {
            self.t = self.t.max(deadline_ns + self.wake_late_ns);
        }
        fn poll(&mut self) -> bool {
            self.polls += 1;
            self.t >= self.arrives_ns
        }
        fn block_until_ns(&mut self, deadline_ns: u64) {
            self.blocks += 1;
            // Woken by the event 20 us after the arrival, or at the deadline.
            self.t = (self.arrives_ns + 20_000).min(deadline_ns).max(self.t);
        }
        fn relax(&mut self) {
            self.relaxed += 1;
        }
    }

    fn fake(arrives_ns: u64, wake_late_ns: u64) -> Fake {
        Fake {
            t: 0,
            arrives_ns,
            wake_late_ns,
            polls: 0,
            blocks: 0,
            relaxed: 0,
        }
    }

    const SCHEDULE: TimeTriggered = TimeTriggered {
        lead_ns: 20_000,
        spin_window_ns: 50_000,
        relax: Relax::Yield,
    };

    #[test]
    fn a_punctual_sample_is_caught_spinning_without_blocking() {
        let mut hooks = fake(1_000_000 + 3_000, 5_000);
        let out = SCHEDULE.wait(1_000_000, 1_500_000, &mut hooks);
        assert_eq!(out.wake_scheduled_ns, 980_000);
        assert!(out.arrived && !out.blocked);
        assert_eq!(hooks.blocks, 0);
        // Spun from the late wake-up (985 us) to the arrival (1003 us).
        assert!((18_000..=18_300).contains(&out.spin_ns), "{out:?}");
        assert!(out.done_ns >= hooks.arrives_ns && out.done_ns < hooks.arrives_ns + 300);
    }

    #[test]
    fn a_late_sample_bounds_the_spin_then_blocks() {
        let mut hooks = fake(1_200_000, 0);
        let out = SCHEDULE.wait(1_000_000, 1_500_000, &mut hooks);
        assert!(out.arrived && out.blocked);
        assert!(out.spin_ns <= SCHEDULE.spin_window_ns + 200, "{out:?}");
        assert_eq!(out.done_ns, 1_220_000 + 100);
    }

    #[test]
    fn a_missing_sample_gives_up_at_the_deadline() {
        let mut hooks = fake(u64::MAX / 2, 0);
        let out = SCHEDULE.wait(1_000_000, 1_500_000, &mut hooks);
        assert!(!out.arrived && out.blocked);
        assert!(out.done_ns >= 1_500_000 && out.done_ns < 1_500_300);
    }

    #[test]
    fn waking_after_the_window_polls_once_and_does_not_spin() {
        // Woken 80 us late, past the 50 us window: one poll finds the sample.
        let mut hooks = fake(1_010_000, 80_000);
        let out = SCHEDULE.wait(1_000_000, 1_500_000, &mut hooks);
        assert!(out.arrived && !out.blocked);
        assert_eq!(out.spin_ns, 0);
        assert_eq!(hooks.polls, 1);
    }

    #[test]
    fn the_adaptive_lead_follows_the_lateness_quantile_within_its_cap() {
        let mut lead = AdaptiveLead::new(0.75, 5_000, 200_000);
        assert_eq!(lead.lead_ns(), 200_000, "no sleep seen yet: the cap");
        for i in 0..100u64 {
            // Lateness 40..=59 us cycling; the 75th percentile of the window is ~55 us.
            lead.observe(40_000 + (i % 20) * 1_000);
        }
        let l = lead.lead_ns();
        assert!((58_000..=61_000).contains(&l), "{l}");
        for _ in 0..64 {
            lead.observe(1_000_000);
        }
        assert_eq!(lead.lead_ns(), 200_000, "capped");
        let mut hooks = fake(0, 0);
        let out = TimeTriggered {
            lead_ns: 0,
            spin_window_ns: 0,
            relax: Relax::Spin,
        }
        .wait(0, 1, &mut hooks);
        assert!(!out.slept);
        let before = lead.lead_ns();
        lead.observe_wait(&out);
        assert_eq!(
            lead.lead_ns(),
            before,
            "a wait that did not sleep says nothing"
        );
    }

    #[test]
    fn a_spin_yields_only_when_told_to() {
        let mut hooks = fake(1_000_000 + 3_000, 5_000);
        SCHEDULE.wait(1_000_000, 1_500_000, &mut hooks);
        assert!(hooks.relaxed > 10, "{}", hooks.relaxed);
        let mut hooks = fake(1_000_000 + 3_000, 5_000);
        let spin = TimeTriggered {
            relax: Relax::Spin,
            ..SCHEDULE
        };
        let out = spin.wait(1_000_000, 1_500_000, &mut hooks);
        assert!(out.arrived && hooks.polls > 10);
        assert_eq!(hooks.relaxed, 0);
    }

    #[test]
    fn only_disjoint_pinned_sets_spin_without_yielding() {
        let f = Relax::for_placement;
        assert_eq!(f(Some(&[1]), Some(&[0])), Relax::Spin);
        assert_eq!(f(Some(&[2, 3]), Some(&[0, 1])), Relax::Spin);
        assert_eq!(f(Some(&[0, 1]), Some(&[1])), Relax::Yield);
        assert_eq!(f(Some(&[1]), None), Relax::Yield);
        assert_eq!(f(None, Some(&[0])), Relax::Yield);
        assert_eq!(f(None, None), Relax::Yield);
    }

    #[test]
    fn already_past_the_wake_up_does_not_sleep() {
        let mut hooks = fake(0, 1_000_000);
        hooks.t = 2_000_000;
        let out = SCHEDULE.wait(1_000_000, 3_000_000, &mut hooks);
        assert!(out.arrived);
        assert!(
            out.woke_ns < 2_001_000,
            "slept although already past: {out:?}"
        );
    }
}
