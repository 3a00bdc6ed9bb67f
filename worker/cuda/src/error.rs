//! The backend's error type.

use crate::compile::CompileError;
use crate::probe::CudaUnavailable;
use cudarc::driver::DriverError;

#[derive(Debug, thiserror::Error)]
pub enum CudaError {
    #[error("no usable CUDA device: {0}")]
    Unavailable(#[from] CudaUnavailable),
    #[error(transparent)]
    Compile(#[from] CompileError),
    #[error("CUDA driver error during {context}: {source}")]
    Driver {
        context: String,
        #[source]
        source: DriverError,
    },
    #[error("kernel {0} is not in any loaded module")]
    MissingKernel(String),
    #[error("{0}")]
    Invalid(String),
}

impl CudaError {
    /// `map_err` adapter naming what was being done.
    pub fn driver(context: impl Into<String>) -> impl FnOnce(DriverError) -> CudaError {
        let context = context.into();
        move |source| CudaError::Driver { context, source }
    }
}
