//! The latency targets, each judged from ratios within one run.

use latency_bench::report::{LoopFigures, Row, Target};

use crate::bench::ratio;
use crate::mechanisms::Mechanism;

/// The latency targets (README, Latency), each judged from figures of this run.
pub(crate) fn judge(rows: &[Row], loops: &[LoopFigures]) -> Vec<Target> {
    let mut payloads: Vec<&str> = Vec::new();
    for r in rows.iter().filter(|r| r.measures == "one-way") {
        if !payloads.contains(&r.payload.as_str()) {
            payloads.push(&r.payload);
        }
    }
    let mut targets = Vec::new();
    for p in &payloads {
        let poll = find_row(rows, Mechanism::IoxPoll.label(), p);
        if let Some(x) = poll.and_then(|r| r.ratio_to_floor_p50) {
            targets.push(Target {
                what: format!("iceoryx2 busy-poll p50 within 4x of the floor ({p})"),
                measured: format!("{x:.2}x"),
                met: x <= 4.0,
            });
        }
    }
    for l in loops {
        targets.extend(loop_targets(rows, l, &payloads));
    }
    targets.extend(lost_at_1khz(rows));
    targets
}

/// The one-way row of a mechanism and payload that has figures.
fn find_row<'a>(rows: &'a [Row], mechanism: &str, payload: &str) -> Option<&'a Row> {
    rows.iter()
        .find(|r| r.mechanism == mechanism && r.payload == payload && r.latency.count > 0)
}

/// Sensor to actuator against UDS; at 1 kHz the lateness against the baseline and the
/// spin share.
fn loop_targets(rows: &[Row], l: &LoopFigures, payloads: &[&str]) -> Vec<Target> {
    let us = |ns: u64| ns as f64 / 1e3;
    let mut targets = Vec::new();
    let name = format!("closed loop {} Hz", l.rate_hz);
    let s2a = rows.iter().find(|r| r.mechanism == name);
    for p in payloads {
        if let (Some(s2a), Some(uds)) = (s2a, find_row(rows, Mechanism::Uds.label(), p)) {
            let (a, b) = (s2a.latency.p50_ns, uds.latency.p50_ns);
            targets.push(Target {
                what: format!(
                    "sensor to actuator p50 at {} Hz below the UDS one-way p50 ({p})",
                    l.rate_hz
                ),
                measured: format!("{:.1} us vs {:.1} us ({:.2}x)", us(a), us(b), ratio(a, b)),
                met: a < b,
            });
        }
    }
    if (l.rate_hz - 1000.0).abs() >= 1e-9 {
        return targets;
    }
    targets.extend(s2a.and_then(|s2a| against_parts(rows, l, s2a)));
    for p in payloads {
        if let (Some(s2a), Some(uds)) = (s2a, find_row(rows, Mechanism::Uds.label(), p)) {
            let (a, b) = (s2a.latency.p99_ns, uds.latency.p50_ns);
            targets.push(Target {
                what: format!(
                    "sensor to actuator p99 at 1 kHz at or below the UDS one-way p50 ({p})"
                ),
                measured: format!("{:.1} us vs {:.1} us ({:.2}x)", us(a), us(b), ratio(a, b)),
                met: a <= b,
            });
        }
    }
    if let Some(b) = l.baseline_lateness {
        let a = l.wakeup_lateness.p99_ns;
        targets.push(Target {
            what: "controller wake-up lateness p99 at 1 kHz no worse than the clock_nanosleep baseline p99".into(),
            measured: format!("{:.1} us vs {:.1} us ({:.2}x)", us(a), us(b.p99_ns), ratio(a, b.p99_ns)),
            met: a <= b.p99_ns,
        });
    }
    targets.push(Target {
        what: "controller spins at most 5 % of a core at 1 kHz".into(),
        measured: format!("{:.2} %", 100.0 * l.controller_spin_share),
        met: l.controller_spin_share <= 0.05,
    });
    targets
}

/// The state's and the command's hop rows of `mechanism`.
fn hops<'a>(rows: &'a [Row], mechanism: &str) -> Option<(&'a Row, &'a Row)> {
    Some((
        find_row(rows, mechanism, "VesselState")?,
        find_row(rows, mechanism, "ActuatorCommand")?,
    ))
}

/// State hop + controller compute + command hop, p50 each, ns.
fn parts_ns((state, command): (&Row, &Row), l: &LoopFigures) -> u64 {
    state.latency.p50_ns + l.compute_time.p50_ns + command.latency.p50_ns
}

/// Sensor to actuator against the sum of its parts in this run: the state's busy-poll
/// hop, the controller's compute and the command's hop (p50 each), the hops those
/// measured beside the loop's runs where there are such (the ratio against the hops
/// of the start is printed beside). What is left over is the wait on both sides and
/// the bookkeeping around the step.
fn against_parts(rows: &[Row], l: &LoopFigures, s2a: &Row) -> Option<Target> {
    let start = hops(rows, Mechanism::IoxPoll.label());
    let beside = hops(rows, latency_bench::report::HOPS_BESIDE_LOOP);
    let (state, command) = beside.or(start)?;
    let a = s2a.latency.p50_ns;
    let also = match (beside, start) {
        (Some(_), Some(start)) => format!(
            ", the hops measured beside the loop; with the hops of the start {:.2}x",
            ratio(a, parts_ns(start, l))
        ),
        (Some(_), None) => ", the hops measured beside the loop".into(),
        _ => String::new(),
    };
    let parts = parts_ns((state, command), l);
    let us = |ns: u64| ns as f64 / 1e3;
    Some(Target {
        what: "sensor to actuator p50 at 1 kHz within 1.5x of its parts (state hop + controller compute + command hop, p50 each)".into(),
        measured: format!(
            "{:.2} us vs {:.2} + {:.2} + {:.2} = {:.2} us ({:.2}x{also})",
            us(a),
            us(state.latency.p50_ns),
            us(l.compute_time.p50_ns),
            us(command.latency.p50_ns),
            us(parts),
            ratio(a, parts)
        ),
        met: a as f64 <= 1.5 * parts as f64,
    })
}

fn lost_at_1khz(rows: &[Row]) -> Option<Target> {
    let at_1k: Vec<&Row> = rows
        .iter()
        .filter(|r| {
            (r.rate_hz - 1000.0).abs() < 1e-9
                && matches!(r.measures.as_str(), "one-way" | "sensor to actuator")
        })
        .collect();
    if at_1k.is_empty() {
        return None;
    }
    let lost: u64 = at_1k.iter().map(|r| r.lost).sum();
    let sent: u64 = at_1k.iter().map(|r| r.sent).sum();
    Some(Target {
        what: "zero samples lost in the latency runs at 1 kHz".into(),
        measured: format!("{lost} lost of {sent}"),
        met: lost == 0,
    })
}

/// What a user launches against the bare loop of the same run: at 1 kHz deadline misses
/// at most 1.5x and sensor to actuator p50 and p99 within 1.5x; at 100 Hz no deadline
/// miss, and wake-up lateness p99 and sensor to actuator p99 within 1.5x.
pub(crate) fn launched_targets(
    rows: &[Row],
    bare: &[LoopFigures],
    launched: &[LoopFigures],
) -> Vec<Target> {
    let mut targets = Vec::new();
    let s2a = |name: String| rows.iter().find(|r| r.mechanism == name).map(|r| r.latency);
    for l in launched {
        let Some(b) = bare.iter().find(|b| b.rate_hz == l.rate_hz) else {
            continue;
        };
        let rate = l.rate_hz;
        let (Some(ls), Some(bs)) = (
            s2a(format!("launched: closed loop {rate} Hz")),
            s2a(format!("closed loop {rate} Hz")),
        ) else {
            continue;
        };
        let within = |what: String, a: u64, b: u64| Target {
            measured: format!(
                "{:.1} us vs {:.1} us ({:.2}x)",
                a as f64 / 1e3,
                b as f64 / 1e3,
                ratio(a, b)
            ),
            met: a as f64 <= 1.5 * b as f64,
            what,
        };
        if let Some((samples, missing)) = l.recorded {
            targets.push(Target {
                what: format!("launched at {rate} Hz: nothing lost in the recording"),
                measured: format!("{samples} samples, {missing} missing by sequence"),
                met: samples > 0 && missing == 0,
            });
        }
        if (rate - 1000.0).abs() < 1e-9 {
            targets.push(Target {
                what: "launched at 1 kHz: deadline misses at most 1.5x the bare loop's".into(),
                measured: format!("{} vs {}", l.deadline_misses, b.deadline_misses),
                met: l.deadline_misses as f64 <= 1.5 * b.deadline_misses as f64,
            });
            let what = |q: &str| {
                format!("launched at 1 kHz: sensor to actuator {q} within 1.5x of the bare loop's")
            };
            targets.push(within(what("p50"), ls.p50_ns, bs.p50_ns));
            targets.push(within(what("p99"), ls.p99_ns, bs.p99_ns));
        }
        if (rate - 100.0).abs() < 1e-9 {
            targets.push(Target {
                what: "launched at 100 Hz: no deadline miss".into(),
                measured: format!("{}", l.deadline_misses),
                met: l.deadline_misses == 0,
            });
            let what =
                |q: &str| format!("launched at 100 Hz: {q} p99 within 1.5x of the bare loop's");
            targets.push(within(
                what("wake-up lateness"),
                l.wakeup_lateness.p99_ns,
                b.wakeup_lateness.p99_ns,
            ));
            targets.push(within(what("sensor to actuator"), ls.p99_ns, bs.p99_ns));
        }
    }
    targets
}
