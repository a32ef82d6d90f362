//! Running a generator a given number of times, and counting what was refused and why.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::fmt::Display;

use proptest::strategy::Strategy;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};

/// Cases per kind: `VESSEL_BAD_INPUTS` (the documented big run sets 100000), else 1e4.
pub fn cases() -> u32 {
    match std::env::var("VESSEL_BAD_INPUTS") {
        Ok(v) => v
            .parse()
            .unwrap_or_else(|_| panic!("VESSEL_BAD_INPUTS must be a count, got `{v}`")),
        Err(_) => 10_000,
    }
}

/// Reasons printed per kind, the most frequent first.
const SHOWN_REASONS: usize = 12;

/// What one kind of input did: how many were tried, accepted, and refused per reason.
#[derive(Debug, Default)]
pub struct Tally {
    pub tried: u64,
    pub accepted: u64,
    pub refused: BTreeMap<String, u64>,
}

impl Tally {
    pub fn accept(&mut self) {
        self.tried += 1;
        self.accepted += 1;
    }

    /// Counts a refusal under its reason, with the numbers taken out so that one field
    /// or one rule is one line.
    pub fn refuse(&mut self, why: impl Display) {
        self.tried += 1;
        let mut key = numbers_out(&why.to_string());
        if let Some(cut) = key.find(" (").or_else(|| key.find(" at line")) {
            key.truncate(cut);
        }
        *self.refused.entry(key).or_default() += 1;
    }

    pub fn refused_total(&self) -> u64 {
        self.refused.values().sum()
    }

    fn print(&self, kind: &str) {
        println!(
            "{kind}: {} tried, {} accepted, {} refused",
            self.tried,
            self.accepted,
            self.refused_total()
        );
        let mut reasons: Vec<_> = self.refused.iter().collect();
        reasons.sort_by(|a, b| b.1.cmp(a.1));
        for (why, n) in reasons.iter().take(SHOWN_REASONS) {
            println!("    {n:>8}  {why}");
        }
        if reasons.len() > SHOWN_REASONS {
            let rest: u64 = reasons[SHOWN_REASONS..].iter().map(|(_, n)| **n).sum();
            let more = reasons.len() - SHOWN_REASONS;
            println!("    {rest:>8}  under {more} other reasons");
        }
    }
}

/// Runs `check` on `cases()` generated values (one fixed seed, so a failure replays and
/// is shrunk to its smallest form), then prints and returns the tally. `check` returns
/// an error for a broken guarantee; a panic inside it fails the run the same way.
pub fn run<S: Strategy>(
    kind: &str,
    strategy: S,
    check: impl Fn(S::Value, &mut Tally) -> Result<(), TestCaseError>,
) -> Tally {
    let config = Config {
        cases: cases(),
        failure_persistence: None,
        ..Config::default()
    };
    let rng = TestRng::deterministic_rng(RngAlgorithm::ChaCha);
    let mut runner = TestRunner::new_with_rng(config, rng);
    let tally = RefCell::new(Tally::default());
    let outcome = runner.run(&strategy, |value| check(value, &mut tally.borrow_mut()));
    let tally = tally.into_inner();
    tally.print(kind);
    if let Err(e) = outcome {
        panic!("{kind}: {e}");
    }
    tally
}

/// `text` with every number (a run of digits, signs, points and exponents holding a
/// digit) replaced by `#`, cut to 90 characters.
fn numbers_out(text: &str) -> String {
    let numeric = |c: char| c.is_ascii_digit() || "+-.eE".contains(c);
    let (mut out, mut run) = (String::new(), String::new());
    for c in text.chars().chain(std::iter::once(' ')) {
        if numeric(c) {
            run.push(c);
            continue;
        }
        if run.chars().any(|c| c.is_ascii_digit()) {
            out.push('#');
        } else {
            out.push_str(&run);
        }
        run.clear();
        out.push(c);
    }
    out.trim_end().chars().take(90).collect()
}
