//! Fault injection against the real process set: each process killed once (SIGKILL),
//! one hung (SIGSTOP beyond the hang timeout) and the recorder killed during a short
//! time-scaled mission.

mod common;

use runtime::shutdown::Shutdown;
use services::ProcessId;
use vessel::faults::{run_campaign, CampaignPlan};
use vessel::launch::{Fault, FaultKind, LaunchOptions};

/// The campaign of `n` faults given by the test (the plan's own draws unused).
fn given_faults(n: usize) -> CampaignPlan {
    CampaignPlan {
        faults: n,
        seed: 0,
        warmup: 30.0,
        spacing: 25.0,
        hang_fraction: 0.0,
        max_hang_wall_s: 0.0,
        hog_fraction: 0.0,
        max_hog_wall_s: 0.0,
        checkpoint_fraction: 0.0,
        foreign_fraction: 0.0,
        recorder_fraction: 0.0,
    }
}

#[test]
fn every_process_killed_once_and_one_hung_recovers_without_leaks() {
    let dir = common::TestDir::new("faults");
    let namespace = format!("it-faults-{}", std::process::id());
    let plan = given_faults(5);
    let at = |i: usize| plan.warmup + (i as f64 + 0.3) * plan.spacing;
    let faults = vec![
        Fault {
            at: at(0),
            process: ProcessId::Controller,
            kind: FaultKind::Kill,
        },
        Fault {
            at: at(1),
            process: ProcessId::Plant,
            kind: FaultKind::Kill,
        },
        Fault {
            at: at(2),
            process: ProcessId::Reference,
            kind: FaultKind::Kill,
        },
        // Longer than the 1 s hang timeout: the launcher must find it and restart it.
        Fault {
            at: at(3),
            process: ProcessId::Controller,
            kind: FaultKind::Stop { wall_s: 2.5 },
        },
        // The recording goes on in a new segment, joined at the end.
        Fault {
            at: at(4),
            process: ProcessId::Plant,
            kind: FaultKind::RecorderKill,
        },
    ];
    let options = LaunchOptions {
        namespace: Some(namespace.clone()),
        time_scale: Some(5.0),
        record: Some(dir.join("run.mcap")),
        ..LaunchOptions::default()
    };
    let report = run_campaign(&options, plan, Some(faults), &Shutdown::never()).unwrap();
    for r in &report.results {
        println!("{r:?}");
    }
    assert!(report.passed, "{:?}", report.problems);
    assert_eq!(report.results.len(), 5);
    // Controller loss: a failsafe, and no plant state stamped beyond the timeout plus
    // one period still acting on the lost controller's command. Judged on time stamps:
    // how late the failsafe sample comes in wall time depends on the machine's load.
    let controller_kill = &report.results[0];
    assert!(
        controller_kill.time_to_failsafe_s.is_some(),
        "failsafe on controller loss"
    );
    assert_eq!(controller_kill.stale_states, 0, "{controller_kill:?}");
    assert!(report.results[3].hang_detected, "the hang must be detected");
    // The recorder's gap is its own, counted, and not a loss between processes.
    let record = &report.outcome.record;
    assert_eq!(record.lives, 2, "{record:?}");
    assert!(record.unrecorded.values().sum::<u64>() > 0, "{record:?}");
    assert_eq!(report.results[4].samples_lost, 0);
    assert!(report.results[4].unrecorded > 0);
    assert!(
        !dir.join("run.part1.mcap").exists(),
        "the segments are joined"
    );
    common::check_recording(&dir.join("run.mcap"), &namespace, false);
    // Judged again from its JSON report and its recording: the same figures, verdict.
    let json = dir.join("report.json");
    std::fs::write(&json, serde_json::to_string(&report).unwrap()).unwrap();
    let again = vessel::faults::judge_again(&options, &json, None).unwrap();
    assert_eq!(
        serde_json::to_value(&again.results).unwrap(),
        serde_json::to_value(&report.results).unwrap()
    );
    assert_eq!(again.problems, report.problems);
    assert!(
        report.outcome.leftover_files.is_empty(),
        "{:?}",
        report.outcome.leftover_files
    );
    for p in &report.outcome.processes {
        assert!(
            p.restarts >= 1,
            "{} was faulted and must have restarted",
            p.name
        );
    }
}

/// A CPU hog on the controller's CPU, then its checkpoint spoiled twice (garbage, then a
/// valid file of another mission) before a kill, then a publisher of another layout on
/// the plant's state: the set recovers from each, the restarted controller refuses both
/// files with a warning and never warm starts from them, and the layout is refused.
#[test]
fn a_cpu_hog_and_spoiled_checkpoints_are_survived_and_the_files_refused() {
    let dir = common::TestDir::new("faults-kinds");
    let plan = given_faults(4);
    let at = |i: usize| plan.warmup + (i as f64 + 0.3) * plan.spacing;
    let kinds = [
        (ProcessId::Controller, FaultKind::Hog { wall_s: 3.0 }),
        (
            ProcessId::Controller,
            FaultKind::Checkpoint { foreign: false },
        ),
        (
            ProcessId::Controller,
            FaultKind::Checkpoint { foreign: true },
        ),
        (ProcessId::Plant, FaultKind::ForeignLayout),
    ];
    let faults = kinds
        .iter()
        .enumerate()
        .map(|(i, &(process, kind))| Fault {
            at: at(i),
            process,
            kind,
        })
        .collect();
    let logs = dir.join("logs");
    let options = LaunchOptions {
        namespace: Some(format!("it-kinds-{}", std::process::id())),
        time_scale: Some(5.0),
        record: Some(dir.join("run.mcap")),
        child_logs: Some(logs.clone()),
        ..LaunchOptions::default()
    };
    let report = run_campaign(&options, plan, Some(faults), &Shutdown::never()).unwrap();
    for r in &report.results {
        println!("{r:?}");
    }
    assert!(report.passed, "{:?}", report.problems);
    assert_eq!(report.kinds.len(), 4, "{:?}", report.kinds);
    let refusal = report.results[3].refusal.as_deref().unwrap_or_default();
    assert!(
        refusal.contains("vessel_state") && refusal.contains("vessel.ForeignLayout.v0"),
        "the refusal names the service and the layout: {refusal}"
    );
    let log = std::fs::read_to_string(logs.join("controller-proc.log")).unwrap();
    println!("{log}");
    assert!(
        log.contains("is unreadable"),
        "the garbage checkpoint must be refused"
    );
    assert!(
        log.contains("belongs to another mission"),
        "the foreign one too"
    );
    assert!(
        !log.contains("integrators from the checkpoint"),
        "a spoiled checkpoint was applied"
    );
    assert!(report.outcome.leftover_files.is_empty());
}

/// The machine holds the plant (SIGSTOP for 0.15 s of wall time, 0.75 s of mission time)
/// just as the controller is killed, as a loaded CI machine once did (2026-12-18). The
/// plant skips the ticks it missed; if the restarted controller was up before the plant
/// resumed, no state fell in the silence and none could be failsafe. That is no stale
/// state and no problem, and the judge must say so instead of counting every later
/// state as stale; states made in the silence must still be failsafe.
#[test]
fn a_controller_killed_while_the_machine_holds_the_plant_is_judged_fairly() {
    let dir = common::TestDir::new("faults-held");
    let plan = given_faults(2);
    let at = plan.warmup + 0.3 * plan.spacing;
    let faults = vec![
        Fault {
            at,
            process: ProcessId::Plant,
            kind: FaultKind::Stop { wall_s: 0.15 },
        },
        Fault {
            at: at + 0.01,
            process: ProcessId::Controller,
            kind: FaultKind::Kill,
        },
    ];
    let options = LaunchOptions {
        namespace: Some(format!("it-held-{}", std::process::id())),
        time_scale: Some(5.0),
        record: Some(dir.join("run.mcap")),
        child_logs: Some(dir.join("logs")),
        ..LaunchOptions::default()
    };
    let report = run_campaign(&options, plan, Some(faults), &Shutdown::never()).unwrap();
    for r in &report.results {
        println!("{r:?}");
    }
    assert!(report.passed, "{:?}", report.problems);
    let kill = &report.results[1];
    assert_eq!(kill.process, ProcessId::Controller);
    assert_eq!(kill.stale_states, 0, "{kill:?}");
    assert!(
        kill.failsafe_due_states == 0 || kill.time_to_failsafe_s.is_some(),
        "{kill:?}"
    );
    assert!(report.outcome.leftover_files.is_empty());
}
