//! `vessel capability`: how much sea the mission's path can take from each direction
//! (docs/controller.md C31): a table, `capability.csv` and a polar plot.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{bail, Context, Result};
use clap::Args;
use rayon::prelude::*;
use runtime::capability::{strongest, Limit, Push};
use runtime::feasibility::{check_path, Surroundings};
use runtime::mission::{parse_enum, Scenario};
use runtime::MissionConfig;
use tracing::{info, warn};
use vessel::plots::{self, PolarPanel};
use vessel_model::environment::{EnvironmentConfig, SeaState};

use super::{progress_bar, worker_pool, PathArgs};

/// What is pushed, in the table's order, with its column name and unit: the three
/// parts alone, then the named sea state `sea` scaled as a whole.
fn pushes(sea: SeaState) -> [(Push, &'static str, &'static str); 4] {
    [
        (Push::Current, "current_towards", "m/s"),
        (Push::Wind, "wind_from", "m/s"),
        (Push::Waves, "waves_from_hs", "m"),
        (Push::Sea(sea), "sea_factor", "x"),
    ]
}

/// The named sea states whose values are drawn as rings.
const NAMED: [SeaState; 2] = [SeaState::Moderate, SeaState::Rough];

#[derive(Args)]
pub struct CapabilityArgs {
    // The mission whose path and vessel to judge; its own weather is set against the limits.
    #[command(flatten)]
    target: PathArgs,
    /// Directions tried, evenly spaced from north.
    #[arg(long, default_value_t = 24, value_parser = clap::value_parser!(u32).range(1..=360))]
    directions: u32,
    /// The named sea state scaled as a whole in the last column: moderate or rough.
    #[arg(long, value_parser = parse_enum::<SeaState>, value_name = "NAME", default_value = "moderate")]
    sea_state: SeaState,
    /// Worker threads; default: every core.
    #[arg(long)]
    jobs: Option<usize>,
    /// Output folder (default: out/capability-<scenario>).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Skip the PNG plot.
    #[arg(long)]
    no_plots: bool,
}

/// The limits from one direction, in [`pushes`]' order.
struct Row {
    direction_deg: f64,
    limits: [Limit; 4],
}

impl CapabilityArgs {
    fn mission(&self) -> Result<MissionConfig> {
        if self
            .target
            .duration
            .is_some_and(|d| !(d.is_finite() && d > 0.0))
        {
            bail!("--duration must be a positive number of seconds");
        }
        if self.sea_state == SeaState::Calm {
            bail!("--sea-state calm has nothing to scale: name moderate or rough");
        }
        Ok(self.target.base()?.edited(|m| self.target.edit(m))?)
    }
}

pub fn run(args: CapabilityArgs) -> Result<()> {
    let mission = args.mission()?;
    let trajectory = trajectory::Trajectory::new(&mission.trajectory_config()?)?;
    let vessel = mission.vessel_params()?;
    let scenario = path_name(&mission);
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("out/capability-{scenario}")));
    let pool = worker_pool(args.jobs)?;
    let calm = check_path(
        &trajectory,
        mission.duration,
        &vessel,
        &Surroundings::default(),
    );
    if let Some(first) = calm.first() {
        warn!(
            "the {scenario} path asks more than the vessel can turn even in calm water, in {} \
             stretch(es); the first: {first}. Every limit below is 0.",
            calm.len()
        );
    }
    let started = std::time::Instant::now();
    let judge =
        |push, direction| strongest(push, direction, &trajectory, mission.duration, &vessel);
    let sea = args.sea_state;
    let rows = by_direction(&pool, args.directions as usize, &pushes(sea), judge);
    let own = own_weather(&mission.environment_config()?, &judge);
    let table = table(&rows, sea);
    let summary = summary(&rows, sea) + &own_summary(&mission, &own)?;
    println!("{table}\n{summary}");
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    write_csv(&out.join("capability.csv"), &rows, sea)?;
    std::fs::write(out.join("capability.md"), format!("{table}\n{summary}\n"))?;
    if !args.no_plots {
        let title = format!("{scenario}: the strongest push the path takes, full scale");
        plots::capability(
            &out.join("capability.png"),
            &title,
            &polar_panels(&rows, sea, &own),
        )
        .map_err(|e| anyhow::anyhow!("capability plot: {e}"))?;
    }
    info!(
        "{} directions of {:.0} s of the {scenario} path in {:.1} s wall; results in {}",
        rows.len(),
        mission.duration,
        started.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}

/// Every push from `n` directions evenly spaced from north, on the pool, with a
/// progress bar; a row a direction.
fn by_direction(
    pool: &rayon::ThreadPool,
    n: usize,
    pushes: &[(Push, &str, &str); 4],
    judge: impl Fn(Push, f64) -> Limit + Sync,
) -> Vec<Row> {
    let tasks = n * pushes.len();
    let bar = progress_bar(
        tasks as u64,
        &format!("capability on {} threads", pool.current_num_threads()),
    );
    let done = AtomicUsize::new(0);
    let limits: Vec<Limit> = pool.install(|| {
        (0..tasks)
            .into_par_iter()
            .map(|task| {
                let direction = (360.0 * (task / pushes.len()) as f64 / n as f64).to_radians();
                let limit = judge(pushes[task % pushes.len()].0, direction);
                bar.set_position(done.fetch_add(1, Ordering::Relaxed) as u64 + 1);
                limit
            })
            .collect()
    });
    bar.finish_and_clear();
    limits
        .chunks(pushes.len())
        .enumerate()
        .map(|(k, l)| Row {
            direction_deg: 360.0 * k as f64 / n as f64,
            limits: [l[0], l[1], l[2], l[3]],
        })
        .collect()
}

/// The path's name: its scenario, or a path file's name.
fn path_name(mission: &MissionConfig) -> String {
    let file = mission
        .reference
        .path_file
        .as_deref()
        .and_then(Path::file_stem);
    match (mission.reference.scenario, file) {
        (Scenario::Path, Some(stem)) => stem.to_string_lossy().into_owned(),
        (scenario, _) => format!("{scenario:?}").to_lowercase(),
    }
}

/// A limit at model scale and at full scale, ">=" where nature's limit came first.
fn cell(push: Push, limit: &Limit) -> String {
    let at_least = if limit.beyond_nature { ">= " } else { "" };
    match push {
        Push::Sea(_) => format!("{at_least}{:.2}", limit.value),
        _ => format!(
            "{at_least}{:.4} ({:.2})",
            limit.value,
            push.full_scale(limit.value)
        ),
    }
}

/// One part of the mission's own weather against the path's limit from its direction.
struct OwnPart {
    push: Push,
    value: f64,
    direction: f64,
    limit: Limit,
}

/// The current, wind and waves of the mission's own environment, each with the limit
/// the path takes from its direction; none in calm water.
fn own_weather(
    environment: &EnvironmentConfig,
    judge: &impl Fn(Push, f64) -> Limit,
) -> Vec<OwnPart> {
    [Push::Current, Push::Wind, Push::Waves]
        .into_iter()
        .filter_map(|push| {
            let (value, direction) = push.in_environment(environment)?;
            let limit = judge(push, direction);
            Some(OwnPart {
                push,
                value,
                direction,
                limit,
            })
        })
        .collect()
}

/// Lines on the mission's own weather: each part's share of what the path takes from
/// its direction, then the check of all of it at once (C20). Empty in calm water.
fn own_summary(mission: &MissionConfig, own: &[OwnPart]) -> Result<String> {
    if own.is_empty() {
        return Ok(String::new());
    }
    let mut s = String::from("\n\nThe mission's own weather, each part alone:");
    for part in own {
        let (what, unit) = match part.push {
            Push::Current => ("current towards", "m/s"),
            Push::Wind => ("mean wind from", "m/s"),
            _ => ("waves (H_s) from", "m"),
        };
        let percent = 100.0 * part.value / part.limit.value;
        let limit = &part.limit;
        let share = if limit.value <= 0.0 {
            "the path takes none of it".to_owned()
        } else if limit.beyond_nature {
            let top = cell(
                part.push,
                &Limit {
                    beyond_nature: false,
                    ..*limit
                },
            );
            format!("at most {percent:.0} %: the path takes all nature makes ({top} {unit})")
        } else {
            let top = cell(part.push, limit);
            format!("{percent:.0} % of the {top} {unit} the path takes from there")
        };
        s += &format!(
            "\n  {what} {:.0} deg, {:.4} ({:.2}) {unit}: {share}",
            part.direction.to_degrees().rem_euclid(360.0),
            part.value,
            part.push.full_scale(part.value)
        );
    }
    let stretches = mission.path_feasibility()?;
    s += &match stretches.first() {
        None => "\nAll of it at once: the path is feasible (docs/controller.md C20)".to_owned(),
        Some(first) => format!(
            "\nAll of it at once: the path is infeasible in {} stretch(es); the first: {first}",
            stretches.len()
        ),
    };
    Ok(s)
}

/// The table, markdown: a row per direction.
fn table(rows: &[Row], sea: SeaState) -> String {
    let mut s = format!(
        "| direction [deg] | current towards it [m/s] (full scale) | wind from it [m/s] (full scale) | waves from it, H_s [m] (full scale) | `{sea}` sea from it, times |\n|---|---|---|---|---|\n",
    );
    for row in rows {
        let cells: Vec<String> = pushes(sea)
            .iter()
            .zip(&row.limits)
            .map(|((push, ..), limit)| cell(*push, limit))
            .collect();
        s += &format!("| {:.0} | {} |\n", row.direction_deg, cells.join(" | "));
    }
    s
}

/// The weakest direction of each push, and from how many the scaled sea state's share of
/// it is within reach.
fn summary(rows: &[Row], sea: SeaState) -> String {
    let mut lines = Vec::new();
    for (i, (push, name, unit)) in pushes(sea).iter().enumerate() {
        let weakest = rows
            .iter()
            .min_by(|a, b| a.limits[i].value.total_cmp(&b.limits[i].value))
            .expect("at least one direction");
        let mut line = format!(
            "{name}: weakest at {:.0} deg, {} {unit}",
            weakest.direction_deg,
            cell(*push, &weakest.limits[i]),
        );
        if let Some(own) = push.in_sea_state(sea) {
            let within = rows
                .iter()
                .filter(|r| push.full_scale(r.limits[i].value) >= own)
                .count();
            let what = match push {
                Push::Sea(_) => format!("`{sea}` itself"),
                _ => format!("`{sea}`'s {own} {unit} (full scale)"),
            };
            line += &format!(
                "; {what} is within it from {within} of {} directions",
                rows.len()
            );
        }
        lines.push(line);
    }
    lines.join("\n")
}

fn write_csv(path: &Path, rows: &[Row], sea: SeaState) -> Result<()> {
    let pushes = pushes(sea);
    let mut csv =
        csv::Writer::from_path(path).with_context(|| format!("cannot write {}", path.display()))?;
    let mut header = vec!["direction_deg".to_owned(), "sea_state".to_owned()];
    for (push, name, unit) in pushes {
        let unit = unit.replace('/', "_");
        if matches!(push, Push::Sea(_)) {
            header.push(name.to_owned());
        } else {
            header.push(format!("{name}_{unit}"));
            header.push(format!("{name}_full_scale_{unit}"));
        }
        header.push(format!("{name}_beyond_nature"));
    }
    csv.write_record(&header)?;
    for row in rows {
        let mut record = vec![format!("{}", row.direction_deg), sea.to_string()];
        for ((push, ..), limit) in pushes.iter().zip(&row.limits) {
            record.push(format!("{}", limit.value));
            if !matches!(push, Push::Sea(_)) {
                record.push(format!("{}", push.full_scale(limit.value)));
            }
            record.push(format!("{}", limit.beyond_nature));
        }
        csv.write_record(&record)?;
    }
    csv.flush()?;
    Ok(())
}

/// One polar panel a push, full-scale values, the named sea states' values as rings,
/// the mission's own part of the push as a mark.
fn polar_panels(rows: &[Row], sea: SeaState, own: &[OwnPart]) -> Vec<PolarPanel> {
    let scaled = format!("{sea} sea: wind and waves from [deg], current across; factor on it");
    let labels = [
        "current towards [deg], full-scale speed [m/s]",
        "wind from [deg], full-scale speed [m/s]",
        "waves from [deg], full-scale H_s [m]",
        &scaled,
    ];
    pushes(sea)
        .iter()
        .zip(labels)
        .enumerate()
        .map(|(i, ((push, ..), label))| PolarPanel {
            title: label.to_owned(),
            directions_deg: rows.iter().map(|r| r.direction_deg).collect(),
            values: rows
                .iter()
                .map(|r| push.full_scale(r.limits[i].value))
                .collect(),
            rings: NAMED
                .iter()
                .filter_map(|named| Some((push.in_sea_state(*named)?, named.to_string())))
                .collect(),
            mark: own.iter().find(|part| part.push == *push).map(|part| {
                let deg = part.direction.to_degrees().rem_euclid(360.0);
                (deg, push.full_scale(part.value))
            }),
        })
        .collect()
}
