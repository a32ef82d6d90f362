//! The mission's `[zenoh]` table (docs/shore.md): where `shore-link` listens for the
//! shore, which services it forwards at what rate, and who may send it commands.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

/// Services forwarded when the table names none, with their rates (Hz of mission time):
/// enough to watch the boat and judge the run, far below what the loop publishes.
pub const DEFAULT_FORWARDED: [(&str, f64); 6] = [
    ("vessel_state", 10.0),
    ("reference", 10.0),
    ("actuator_command", 10.0),
    ("controller_telemetry", 10.0),
    ("controller_status", 1.0),
    ("plant_status", 1.0),
];

/// Services the link can forward (the leaf of the service name).
pub const FORWARDABLE: [&str; 10] = [
    "vessel_state",
    "reference",
    "actuator_command",
    "controller_telemetry",
    "controller_status",
    "plant_status",
    "plant_truth",
    "environment_truth",
    "sensors/gnss",
    "sensors/heading",
];

/// The highest forwarding rate: the shore is a watcher, not part of the loop.
pub const MAX_FORWARD_HZ: f64 = 100.0;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ZenohSection {
    /// Zenoh endpoints the link listens on, e.g. `tcp/0.0.0.0:7447`.
    #[serde(default = "default_listen")]
    pub listen: Vec<String>,
    /// Endpoints the link connects to (a shore router), none by default.
    #[serde(default)]
    pub connect: Vec<String>,
    /// Service leaf -> rate, Hz of mission time; 0: every sample. Absent: the defaults.
    #[serde(default)]
    pub forward: BTreeMap<String, f64>,
    /// User/password file (`user:password` per line) the shore must authenticate
    /// against; without one, no command is accepted from anyone.
    pub credentials: Option<PathBuf>,
}

fn default_listen() -> Vec<String> {
    vec!["tcp/127.0.0.1:7447".into()]
}

impl Default for ZenohSection {
    fn default() -> Self {
        Self {
            listen: default_listen(),
            connect: Vec::new(),
            forward: BTreeMap::new(),
            credentials: None,
        }
    }
}

impl ZenohSection {
    /// The services to forward and their rates, Hz (0: every sample).
    pub fn forwarded(&self) -> Vec<(String, f64)> {
        if self.forward.is_empty() {
            return DEFAULT_FORWARDED
                .iter()
                .map(|(s, r)| (s.to_string(), *r))
                .collect();
        }
        self.forward.iter().map(|(s, r)| (s.clone(), *r)).collect()
    }

    pub(crate) fn check(&self) -> Result<(), (&'static str, String)> {
        if self.listen.is_empty() && self.connect.is_empty() {
            return Err((
                "zenoh.listen",
                "needs an endpoint to listen on or zenoh.connect one to reach".into(),
            ));
        }
        for endpoint in self.listen.iter().chain(&self.connect) {
            check_endpoint(endpoint).map_err(|e| ("zenoh.listen", e))?;
        }
        for (service, rate) in &self.forward {
            if !FORWARDABLE.contains(&service.as_str()) {
                return Err((
                    "zenoh.forward",
                    format!("`{service}` is not a service of the set; one of {FORWARDABLE:?}"),
                ));
            }
            if !(rate.is_finite() && (0.0..=MAX_FORWARD_HZ).contains(rate)) {
                return Err((
                    "zenoh.forward",
                    format!(
                        "`{service}` at {rate} Hz: within [0, {MAX_FORWARD_HZ}] (0: every sample)"
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// `tcp/<host>:<port>` (the transport this build has).
pub fn check_endpoint(endpoint: &str) -> Result<(), String> {
    let Some(address) = endpoint.strip_prefix("tcp/") else {
        return Err(format!(
            "`{endpoint}`: only tcp/<host>:<port> endpoints are built in"
        ));
    };
    match address.rsplit_once(':') {
        Some((host, port)) if !host.is_empty() && port.parse::<u16>().is_ok() => Ok(()),
        _ => Err(format!("`{endpoint}`: expected tcp/<host>:<port>")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_and_rates_are_checked() {
        assert!(check_endpoint("tcp/127.0.0.1:7447").is_ok());
        assert!(check_endpoint("tcp/[::1]:7447").is_ok());
        for bad in ["udp/1.2.3.4:1", "tcp/1.2.3.4", "tcp/:7", "tcp/h:99999"] {
            assert!(check_endpoint(bad).is_err(), "{bad}");
        }
        let mut z = ZenohSection::default();
        assert!(z.check().is_ok());
        assert_eq!(z.forwarded().len(), DEFAULT_FORWARDED.len());
        z.forward.insert("vessel_state".into(), 1000.0);
        assert!(z.check().unwrap_err().1.contains("within"));
        z.forward.clear();
        z.forward.insert("secrets".into(), 1.0);
        assert!(z.check().unwrap_err().1.contains("not a service"));
    }
}
