//! A mission command from the shore (docs/shore.md), as `shore-link` hands it to the set
//! after the shore authenticated: stop (the plant or bridge holds the actuators in
//! failsafe until resumed), resume, hold position and return to the start (the
//! reference turns to a loiter).

use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

use crate::error::ValidationError;
use crate::samples::Header;

/// What the shore asks for.
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShoreOrder {
    /// Propeller stopped, rudder centred, latched until [`ShoreOrder::Resume`].
    Stop = 1,
    /// Back to the controller's commands after a stop.
    Resume = 2,
    /// Loiter about where the reference is now.
    Hold = 3,
    /// Go back to the mission's start and loiter there.
    ReturnToStart = 4,
}

impl ShoreOrder {
    pub const ALL: [ShoreOrder; 4] = [Self::Stop, Self::Resume, Self::Hold, Self::ReturnToStart];

    pub fn from_u32(value: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|o| *o as u32 == value)
    }

    /// The word the shore sends for it.
    pub fn word(self) -> &'static str {
        match self {
            Self::Stop => "stop",
            Self::Resume => "resume",
            Self::Hold => "hold",
            Self::ReturnToStart => "return",
        }
    }

    /// The order a shore's word names (surrounding white space ignored).
    pub fn parse(word: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|o| o.word() == word.trim())
    }
}

/// An order from the shore, stamped with the mission time the link received it.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("vessel.ShoreCommand.v7")]
pub struct ShoreCommand {
    pub header: Header,
    /// [`ShoreOrder`] as u32.
    pub order: u32,
    pub _reserved: u32,
}

impl ShoreCommand {
    pub fn new(header: Header, order: ShoreOrder) -> Self {
        Self {
            header,
            order: order as u32,
            _reserved: 0,
        }
    }

    pub fn order(&self) -> Option<ShoreOrder> {
        ShoreOrder::from_u32(self.order)
    }

    pub fn validate(&self) -> Result<(), ValidationError> {
        self.header.validate()?;
        self.order()
            .map(|_| ())
            .ok_or(ValidationError::UnknownEnum {
                field: "order",
                value: self.order,
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_round_trip_and_others_are_refused() {
        for order in ShoreOrder::ALL {
            assert_eq!(ShoreOrder::parse(order.word()), Some(order));
            assert_eq!(ShoreOrder::from_u32(order as u32), Some(order));
        }
        for bad in ["", "STOP", "self-destruct", "stop now"] {
            assert_eq!(ShoreOrder::parse(bad), None, "{bad}");
        }
        let mut c = ShoreCommand::new(Header::new(0, 1.0), ShoreOrder::Stop);
        assert!(c.validate().is_ok());
        c.order = 9;
        assert!(c.validate().is_err());
        c.order = 1;
        c.header.mission_time_s = f64::NAN;
        assert!(c.validate().is_err());
        assert_eq!(std::mem::size_of::<ShoreCommand>(), 24);
    }
}
