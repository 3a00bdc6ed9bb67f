//! The crate's errors: [`InputError`] names where a user's input is wrong
//! (a field path or a line), [`ComfortError`] is everything `run` can fail with.

/// A bad input, naming where: a field path ("climate.sectors[2].weibull_k")
/// or a line ("line 17").
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{at}: {message}")]
pub struct InputError {
    pub at: String,
    pub message: String,
}

impl InputError {
    pub fn new(at: impl Into<String>, message: impl Into<String>) -> InputError {
        InputError {
            at: at.into(),
            message: message.into(),
        }
    }
}

/// Why a study could not be aggregated or its artifacts written.
#[derive(Debug, thiserror::Error)]
pub enum ComfortError {
    /// The inputs are wrong (the service answers 422 naming `at`).
    #[error("{}", join(.0))]
    Input(Vec<InputError>),
    #[error("rendering {artifact}: {source}")]
    Render {
        artifact: &'static str,
        source: aerosph_fields::FieldsError,
    },
    #[error("writing study.mcap: {0}")]
    Mcap(String),
    #[error("writing the report: {0}")]
    Report(String),
}

impl From<InputError> for ComfortError {
    fn from(e: InputError) -> Self {
        ComfortError::Input(vec![e])
    }
}

fn join(errors: &[InputError]) -> String {
    errors
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}
