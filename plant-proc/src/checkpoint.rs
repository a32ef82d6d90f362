//! The plant's checkpoint: the simulated vessel's state, written often, so a restarted
//! plant resumes the boat where it was instead of teleporting it back to the start.
//! A checkpoint belongs to one mission (its clock epoch); another mission's is ignored.

use std::path::Path;

use crate::actuator::ActuatorState;
use crate::PlantState;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Checkpoint {
    pub epoch_ns: u64,
    pub step: u64,
    pub mission_time: f64,
    pub state: PlantState,
}

impl Checkpoint {
    fn to_text(self) -> String {
        let s = self.state;
        // {:?} of f64 prints the shortest text that parses back to the same bits.
        format!(
            "{} {} {:?} {:?} {:?} {:?} {:?} {:?} {:?} {:?} {:?} {:?} {:?}\n",
            self.epoch_ns,
            self.step,
            self.mission_time,
            s.x,
            s.y,
            s.psi,
            s.u,
            s.v,
            s.r,
            s.shaft.position,
            s.shaft.rate,
            s.rudder.position,
            s.rudder.rate
        )
    }

    fn from_text(text: &str) -> Option<Self> {
        let f: Vec<&str> = text.split_whitespace().collect();
        if f.len() != 13 {
            return None;
        }
        let n = |i: usize| f[i].parse::<f64>().ok().filter(|v| v.is_finite());
        let state = PlantState {
            x: n(3)?,
            y: n(4)?,
            psi: n(5)?,
            u: n(6)?,
            v: n(7)?,
            r: n(8)?,
            shaft: ActuatorState {
                position: n(9)?,
                rate: n(10)?,
            },
            rudder: ActuatorState {
                position: n(11)?,
                rate: n(12)?,
            },
        };
        Some(Self {
            epoch_ns: f[0].parse().ok()?,
            step: f[1].parse().ok()?,
            mission_time: n(2)?,
            state,
        })
    }

    /// Writes atomically (temporary file, then rename), so a kill mid-write leaves the
    /// previous checkpoint intact.
    pub fn save(&self, path: &Path) -> std::io::Result<()> {
        let tmp = path.with_extension("tmp");
        std::fs::write(&tmp, self.to_text())?;
        std::fs::rename(tmp, path)
    }

    /// The checkpoint at `path` if it belongs to the mission with this epoch.
    pub fn load(path: &Path, epoch_ns: u64) -> Option<Self> {
        let text = std::fs::read_to_string(path).ok()?;
        Self::from_text(&text).filter(|c| c.epoch_ns == epoch_ns)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_exactly_and_ignores_other_missions() {
        let dir = std::env::temp_dir().join(format!("ckpt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("plant.checkpoint");
        let c = Checkpoint {
            epoch_ns: 42,
            step: 7,
            mission_time: 0.07,
            state: PlantState {
                x: 1.0 / 3.0,
                y: -2.5e-9,
                psi: 0.1,
                u: 0.13,
                v: -0.02,
                r: 0.0118,
                shaft: ActuatorState {
                    position: 6.0,
                    rate: 0.1,
                },
                rudder: ActuatorState {
                    position: -0.03,
                    rate: 0.0,
                },
            },
        };
        c.save(&path).unwrap();
        assert_eq!(Checkpoint::load(&path, 42), Some(c));
        assert_eq!(Checkpoint::load(&path, 43), None);
        std::fs::write(&path, "garbage").unwrap();
        assert_eq!(Checkpoint::load(&path, 42), None);
    }
}
