//! Wire types of the aerosph HTTP API (v1): see shared API.md.
//!
//! Everything the server, the workers, the dashboard and the tests exchange is
//! defined here, with its validation and its documented defaults. No I/O.
//! With the `openapi` feature every type also derives `utoipa::ToSchema`, so
//! `/v1/openapi.json` is generated from these same definitions.

pub mod artifact;
pub mod comparison;
pub mod error;
pub mod estimate;
pub mod event;
pub mod job;
pub mod model;
pub mod pedestrian_field;
pub mod scenario;
pub mod study;
pub mod tracers;
pub mod validate;
pub mod ventilation;
pub mod warning;
pub mod worker;

pub use artifact::{ArtifactInfo, ArtifactNameError, content_type_for, validate_artifact_name};
pub use comparison::{Comparison, ComparisonDevice, ComparisonJob, ComparisonList, ComparisonRow};
pub use error::{ErrorBody, ErrorDetail, codes};
pub use estimate::{
    Estimate, LevelEstimate, ModelRef, ParticleEstimate, ParticlesByType, Rate, RateSource,
};
pub use event::{EventKind, LogEvent, StateEvent};
pub use job::{Job, JobList, JobState, Progress};
pub use model::{BBox, Model, ModelList, StlFormat, Units};
pub use pedestrian_field::{
    PEDESTRIAN_FIELD_ARTIFACT, PEDESTRIAN_FIELD_VERSION, PedestrianField, PedestrianFieldError,
};
pub use scenario::{
    Air, Device, DomainSpec, Outputs, Probe, Resolution, Scenario, SliceAxis, VerticalSlice, Wind,
    WindProfile,
};
pub use study::{
    Climate, Criteria, FittedClimate, SectorClimate, Study, StudyArea, StudyJob, StudyList,
    StudyProgress, StudyRequest, StudyState,
};
pub use validate::{FieldError, ValidationErrors};
pub use ventilation::{DeviceBox, VentilationDevice, VentilationKind};
pub use warning::Warning;
pub use worker::{
    BackendCapacity, CHECKPOINT_ARTIFACT, CHECKPOINT_SIM_TIME_HEADER, CHECKPOINT_STEP_HEADER,
    ClaimRequest, ClaimResponse, CompleteRequest, DeviceInfo, FailRequest, HeartbeatRequest,
    HeartbeatResponse, LEASE_TOKEN_HEADER, MeasuredRate, ReleaseRequest, Resume,
};
