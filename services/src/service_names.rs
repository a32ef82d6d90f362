//! The one place where service names are made. Every service of a process set lives
//! under a namespace, so two vessels (or two test runs) on one machine never share a
//! service by accident.

use crate::error::NamespaceError;

/// Namespace used when none is configured.
pub const DEFAULT_NAMESPACE: &str = "vessel";
/// Longest namespace accepted; iceoryx2 service names are bounded in length.
pub const MAX_NAMESPACE_LEN: usize = 64;

/// The service names of one process set.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    namespace: String,
}

impl ServiceNames {
    pub fn new(namespace: &str) -> Result<Self, NamespaceError> {
        if namespace.is_empty() {
            return Err(NamespaceError::Empty);
        }
        if namespace.len() > MAX_NAMESPACE_LEN {
            return Err(NamespaceError::TooLong(namespace.to_owned()));
        }
        if !namespace
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(NamespaceError::BadCharacter(namespace.to_owned()));
        }
        Ok(Self {
            namespace: namespace.to_owned(),
        })
    }

    pub fn namespace(&self) -> &str {
        &self.namespace
    }

    /// Nominal trajectory, published by `reference-proc`.
    pub fn reference(&self) -> String {
        self.name("reference")
    }

    /// Measured vessel state, published by `plant-proc`.
    pub fn vessel_state(&self) -> String {
        self.name("vessel_state")
    }

    /// Actuator commands, published by `controller-proc`.
    pub fn actuator_command(&self) -> String {
        self.name("actuator_command")
    }

    /// Controller loop status, published by `controller-proc`.
    pub fn controller_status(&self) -> String {
        self.name("controller_status")
    }

    /// Per-cycle controller telemetry, published by `controller-proc`.
    pub fn controller_telemetry(&self) -> String {
        self.name("controller_telemetry")
    }

    /// Watchdog and command-stream status, published by `plant-proc`.
    pub fn plant_status(&self) -> String {
        self.name("plant_status")
    }

    /// The vessel's true state, published by the simulated plant beside its estimate
    /// (with sensors simulated), so a recording can judge the estimation error.
    pub fn plant_truth(&self) -> String {
        self.name("plant_truth")
    }

    /// The true current and the wind and wave force on the hull, published by the
    /// simulated plant in a mission that is not calm water, for the recording.
    pub fn environment_truth(&self) -> String {
        self.name("environment_truth")
    }

    /// GNSS fixes, published by the plant (simulated) or the bridge.
    pub fn gnss(&self) -> String {
        self.name("sensors/gnss")
    }

    /// Heading and yaw rate, published by the plant (simulated) or the bridge.
    pub fn heading(&self) -> String {
        self.name("sensors/heading")
    }

    /// Speed through the water, published by the bridge when a log is connected.
    pub fn speed_log(&self) -> String {
        self.name("sensors/speed_log")
    }

    /// Orders from the shore (docs/shore.md), published by `shore-link`.
    pub fn shore_command(&self) -> String {
        self.name("shore_command")
    }

    /// Event service that wakes a process when one of its inputs has new data.
    pub fn wakeup(&self, process: crate::ProcessId) -> String {
        self.event(process.name())
    }

    /// An event service of the namespace outside the set (latency-bench's receivers).
    pub fn event(&self, leaf: &str) -> String {
        self.name(&format!("wakeup/{leaf}"))
    }

    /// Every publish-subscribe service of the set, for recorders and clean-up checks.
    pub fn all(&self) -> [String; 6] {
        [
            self.plant_status(),
            self.reference(),
            self.vessel_state(),
            self.actuator_command(),
            self.controller_status(),
            self.controller_telemetry(),
        ]
    }

    fn name(&self, leaf: &str) -> String {
        format!("{}/{}", self.namespace, leaf)
    }
}

impl Default for ServiceNames {
    fn default() -> Self {
        Self::new(DEFAULT_NAMESPACE).expect("the default namespace is valid")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_live_under_their_namespace() {
        let a = ServiceNames::new("boat-a").unwrap();
        let b = ServiceNames::new("boat_b").unwrap();
        assert_eq!(a.vessel_state(), "boat-a/vessel_state");
        for (x, y) in a.all().iter().zip(b.all().iter()) {
            assert_ne!(x, y);
        }
        let all = a.all();
        for (i, x) in all.iter().enumerate() {
            for y in &all[i + 1..] {
                assert_ne!(x, y);
            }
        }
    }

    #[test]
    fn bad_namespaces_are_refused() {
        assert_eq!(ServiceNames::new(""), Err(NamespaceError::Empty));
        assert!(matches!(
            ServiceNames::new("a/b"),
            Err(NamespaceError::BadCharacter(_))
        ));
        assert!(matches!(
            ServiceNames::new(&"x".repeat(65)),
            Err(NamespaceError::TooLong(_))
        ));
    }
}
