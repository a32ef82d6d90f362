use thiserror::Error;

/// Why a sample was rejected. Names the field so that a log line says what was wrong.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum ValidationError {
    #[error("field `{field}` is not finite ({value})")]
    NonFinite { field: &'static str, value: f64 },
    #[error("field `{field}` = {value} is outside [{min}, {max}]")]
    OutOfRange {
        field: &'static str,
        value: f64,
        min: f64,
        max: f64,
    },
    #[error("field `{field}` has unknown flag bits {flags:#x}")]
    UnknownFlags { field: &'static str, flags: u32 },
    #[error("field `{field}` has unknown value {value}")]
    UnknownEnum { field: &'static str, value: u32 },
}

/// A namespace that cannot be used to build service names.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum NamespaceError {
    #[error("namespace is empty")]
    Empty,
    #[error("namespace `{0}` is longer than {max} characters", max = crate::service_names::MAX_NAMESPACE_LEN)]
    TooLong(String),
    #[error("namespace `{0}` may only contain ASCII letters, digits, '-' and '_'")]
    BadCharacter(String),
}
