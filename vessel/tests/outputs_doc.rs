//! docs/outputs.md names every column and field the commands write: `vessel sim` (with
//! sensors, and in a sea whose circle turns infeasible at 196 s, so that every optional
//! part is there), `vessel sweep` and `vessel capability`, run as a user runs them, their
//! files read back.

// Only its TestDir here; the recording checks are for the tests that record.
#[allow(dead_code)]
mod common;

use std::collections::BTreeSet;
use std::path::Path;
use std::process::Command;

use common::TestDir;

fn doc() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/outputs.md");
    std::fs::read_to_string(path).expect("docs/outputs.md")
}

/// The files `vessel <args> --out <its own folder>` wrote; the folder goes with it
/// (kept when the test fails).
struct Run(TestDir);

impl Run {
    fn of(tag: &str, args: &[&str]) -> Self {
        let dir = TestDir::new(&format!("outputs-doc-{tag}"));
        let out = dir.join("out");
        let status = Command::new(env!("CARGO_BIN_EXE_vessel"))
            .args(args)
            .arg("--out")
            .arg(&out)
            .output()
            .expect("vessel runs");
        assert!(
            status.status.success(),
            "{}",
            String::from_utf8_lossy(&status.stderr)
        );
        Self(dir)
    }

    fn text(&self, file: &str) -> String {
        let path = self.0.join("out").join(file);
        std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{file}: {e}"))
    }

    fn csv_header(&self, file: &str) -> Vec<String> {
        let text = self.text(file);
        let header = text.lines().next().unwrap_or_default();
        header.split(',').map(str::to_owned).collect()
    }

    fn json_keys(&self, file: &str) -> BTreeSet<String> {
        let value: serde_json::Value = serde_json::from_str(&self.text(file)).unwrap();
        let mut keys = BTreeSet::new();
        collect_keys(&value, &mut keys);
        keys
    }
}

fn collect_keys(value: &serde_json::Value, keys: &mut BTreeSet<String>) {
    match value {
        serde_json::Value::Object(map) => {
            for (k, v) in map {
                keys.insert(k.clone());
                collect_keys(v, keys);
            }
        }
        serde_json::Value::Array(items) => items.iter().for_each(|v| collect_keys(v, keys)),
        _ => {}
    }
}

fn undocumented<'a>(names: impl IntoIterator<Item = &'a String>, doc: &str) -> Vec<&'a String> {
    names
        .into_iter()
        .filter(|n| !doc.contains(&format!("`{n}`")))
        .collect()
}

/// The backticked names in the first column of the table under `heading`.
fn first_column(doc: &str, heading: &str) -> Vec<String> {
    let section = doc.split(heading).nth(1).expect("the section");
    let section = section.split("\n## ").next().unwrap_or_default();
    section
        .lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split(" |").next())
        .flat_map(|cell| {
            cell.split('`')
                .step_by(2)
                .map(str::to_owned)
                .collect::<Vec<_>>()
        })
        .map(|n| {
            n.trim_matches(|c| c == ',' || c == ' ' || c == '`')
                .to_owned()
        })
        .filter(|n| !n.is_empty())
        .collect()
}

/// Every column the table under `heading` names is in the file's `header`.
fn assert_no_stale_columns(doc: &str, heading: &str, header: &[String], file: &str) {
    let named = first_column(doc, heading);
    let stale: Vec<_> = named.iter().filter(|n| !header.contains(n)).collect();
    assert!(
        stale.is_empty(),
        "docs/outputs.md names {stale:?}, not in {file}"
    );
}

#[test]
fn every_column_and_field_vessel_sim_writes_is_on_the_page() {
    let doc = doc();
    let args = [
        "sim",
        "--scenario",
        "circle",
        "--sea-state",
        "moderate",
        "--sensors",
        "lab",
        "--duration",
        "300",
        "--no-plots",
    ];
    let run = Run::of("sim", &args);
    let header = run.csv_header("trace.csv");
    assert!(header.len() > 40, "{header:?}");
    assert_eq!(undocumented(&header, &doc), Vec::<&String>::new());
    let keys = run.json_keys("metrics.json");
    for part in ["estimation", "path_infeasible", "from_s", "actuators"] {
        assert!(
            keys.contains(part),
            "{part} missing from the run's metrics: {keys:?}"
        );
    }
    assert_eq!(undocumented(&keys, &doc), Vec::<&String>::new());
    // And the page names no column the trace does not have.
    assert_no_stale_columns(&doc, "## `trace.csv`", &header, "trace.csv");
}

#[test]
fn every_column_and_field_vessel_sweep_writes_is_on_the_page() {
    let doc = doc();
    let run = Run::of("sweep", &["sweep", "--draws", "2", "--duration", "5"]);
    let header = run.csv_header("draws.csv");
    assert_eq!(undocumented(&header, &doc), Vec::<&String>::new());
    let keys = run.json_keys("summary.json");
    assert_eq!(undocumented(&keys, &doc), Vec::<&String>::new());
    assert_no_stale_columns(&doc, "## `vessel sweep`", &header, "draws.csv");
}

#[test]
fn every_column_vessel_capability_writes_is_on_the_page() {
    let doc = doc();
    let args = ["capability", "--directions", "4", "--duration", "300"];
    let args = [&args[..], &["--sea-state", "rough"]].concat();
    let run = Run::of("capability", &args);
    let header = run.csv_header("capability.csv");
    assert_eq!(undocumented(&header, &doc), Vec::<&String>::new());
    assert_no_stale_columns(&doc, "## `vessel capability`", &header, "capability.csv");
    let rows = run.text("capability.csv").lines().count();
    assert_eq!(rows, 1 + 4, "a header and a row per direction");
    let first = run
        .text("capability.csv")
        .lines()
        .nth(1)
        .unwrap_or("")
        .to_owned();
    assert!(
        first.starts_with("0,rough,"),
        "the sea scaled is named: {first}"
    );
    for file in ["capability.md", "capability.png"] {
        assert!(run.0.join("out").join(file).is_file(), "{file}");
    }
}
