//! `vessel`: the user's front door. Each subcommand is a module of `commands`.

#[cfg(test)]
mod bad_command_lines;
mod commands;

use clap::{Parser, Subcommand};
use commands::{capability, faults, iox2_config, launch, record, report, sim, sweep, tune};

#[derive(Parser)]
#[command(
    name = "vessel",
    version,
    about = "Trajectory tracking for an under-actuated surface vessel (CyberShip II, MNL-TLC)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run reference, controller and vessel in one process (no IPC), deterministically,
    /// and write trace.csv, metrics.json and plots.
    Sim(sim::SimArgs),
    /// Start the process set (reference, controller, plant, and a recorder) on a mission,
    /// supervise it, and print the tracking metrics of the recording.
    Launch(launch::LaunchArgs),
    /// Judge a recorded run (MCAP) as `vessel sim` judges its own: metrics.json and plots.
    Report(report::ReportArgs),
    /// Record a running set (started by systemd, say) to MCAP until SIGINT or SIGTERM.
    Record(record::RecordArgs),
    /// Kill campaign: run a mission in realtime and kill (SIGKILL) or hang (SIGSTOP) its
    /// processes at seeded random moments; report what every fault did.
    Faults(faults::FaultsArgs),
    /// Robustness campaign: seeded draws of model mismatch (mass, I_z, damping set, x_g,
    /// actuator bandwidth) and sea states, simulated in parallel, reduced to a table,
    /// histograms and the worst draw as a mission to rerun.
    Sweep(sweep::SweepArgs),
    /// Tune the controller's bandwidths (Nelder-Mead) on training scenarios, write an
    /// overlay, and judge it against the default on held-out scenarios.
    Tune(tune::TuneArgs),
    /// Capability of the mission's path: from each direction, the strongest current, wind,
    /// waves and scaled sea state (`moderate`, or --sea-state) in which every turn of it
    /// stays within the rudder and shaft (docs/controller.md C31); a table,
    /// capability.csv and a polar plot. Each push is tried alone, on calm water; the
    /// mission's own weather, if it has any, is measured against the limits and marked.
    Capability(capability::CapabilityArgs),
    /// Print (or write) the iceoryx2 configuration with which iceoryx2's own `iox2` CLI
    /// sees a namespace's set.
    Iox2Config(iox2_config::Iox2ConfigArgs),
}

fn main() {
    runtime::process::init_logging();
    let result = match Cli::parse().command {
        Command::Sim(args) => sim::run(args),
        Command::Launch(args) => launch::run(args),
        Command::Report(args) => report::run(args),
        Command::Record(args) => record::run(args),
        Command::Faults(args) => faults::run(args),
        Command::Sweep(args) => sweep::run(args),
        Command::Tune(args) => tune::run(args),
        Command::Capability(args) => capability::run(args),
        Command::Iox2Config(args) => iox2_config::run(args),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

#[cfg(test)]
mod help_tests {
    use clap::CommandFactory;
    use vessel_model::environment::{FULL_SCALE_LIMITS, MODEL_SCALE};

    /// The limits `vessel sim --help` quotes at the model are those the environment
    /// refuses beyond, Froude-scaled (docs/model.md M12).
    #[test]
    fn sim_help_quotes_the_environment_s_limits() {
        let mut cli = super::Cli::command();
        let help = cli
            .find_subcommand_mut("sim")
            .expect("sim")
            .render_long_help()
            .to_string();
        let scales = [MODEL_SCALE.sqrt(), MODEL_SCALE.sqrt(), MODEL_SCALE];
        for ((name, limit, unit, _), scale) in FULL_SCALE_LIMITS.into_iter().zip(scales) {
            let at_model = limit / scale;
            // Four significant digits, as the help prints them.
            let decimals = (3 - at_model.log10().floor() as i32).max(0) as usize;
            let model = format!("at most {at_model:.decimals$} {unit}");
            let full = format!("({limit} {unit} at full scale)");
            assert!(help.contains(&model), "{name}: {model} not in {help}");
            assert!(help.contains(&full), "{name}: {full} not in {help}");
        }
    }
}
