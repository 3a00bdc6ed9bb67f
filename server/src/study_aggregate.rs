//! The aggregation of a study whose jobs all succeeded: each job's
//! `fields/pedestrian.json`, the model's outline at the pedestrian plane,
//! then `aerosph_comfort::run` on a blocking thread; each output is stored
//! as a study artifact (object `studies/<id>/<name>@<version>`) and the
//! study ends `succeeded` with its report, or `failed` with the reason.
//!
//! It runs under the aggregation lease that `study_store::take_aggregation`
//! gave (renewed every [`RENEW_EVERY`]); a lost lease (the study was
//! cancelled, or another server took a lapsed lease) stops it quietly.

use std::convert::Infallible;
use std::time::Duration;

use aerosph_api::{
    ArtifactInfo, ModelRef, PEDESTRIAN_FIELD_ARTIFACT, PedestrianField, content_type_for,
};
use aerosph_comfort::{ReportArea, ReportProbe, StudyInputs, StudyOutputs};
use aerosph_geometry::section::{SectionPlane, section};
use futures::StreamExt;
use uuid::Uuid;

use crate::artifact_store;
use crate::db::{now_ms, to_time};
use crate::routes::jobs::model_mesh;
use crate::state::AppState;
use crate::study_request::StoredRequest;
use crate::study_store::{self, StudyRow};

/// How long an aggregation holds its study without renewing.
pub const LEASE_MS: i64 = 120_000;
const RENEW_EVERY: Duration = Duration::from_secs(20);
/// The largest `fields/pedestrian.json` read (a 2000 × 2000 grid is ~40 MB).
const MAX_FIELD_BYTES: u64 = 256 << 20;

/// Why an aggregation stopped without success.
#[derive(Debug, thiserror::Error)]
pub enum AggregateError {
    /// The study's inputs or the library said no: the study fails with it.
    #[error("{0}")]
    Failed(String),
    /// The lease is gone: someone else owns the study now.
    #[error("the aggregation lease was lost")]
    LeaseLost,
}

fn failed(e: impl std::fmt::Display) -> AggregateError {
    AggregateError::Failed(e.to_string())
}

/// Runs the aggregation of `row` under `token` to its end.
pub async fn run(st: AppState, row: StudyRow, token: String, request: StoredRequest) {
    let Ok(id) = row.uuid() else { return };
    tracing::info!(study = %id, "aggregation started");
    let renew = tokio::spawn(renew_forever(st.clone(), id, token.clone()));
    let result = aggregate(&st, &row, id, &token, &request).await;
    renew.abort();
    let now = now_ms();
    let ended = match result {
        Ok(out) => {
            let report = out.report.to_string();
            let warnings = serde_json::to_string(&out.warnings).unwrap_or_else(|_| "[]".into());
            study_store::succeed(&st.db, id, &token, &report, &warnings, now).await
        }
        Err(AggregateError::LeaseLost) => {
            tracing::info!(study = %id, "aggregation stopped: its lease is gone");
            Ok(None)
        }
        Err(AggregateError::Failed(msg)) => {
            tracing::warn!(study = %id, error = %msg, "aggregation failed");
            study_store::fail_aggregation(&st.db, id, &token, &format!("aggregation: {msg}"), now)
                .await
        }
    };
    match ended {
        Ok(Some(r)) => tracing::info!(study = %id, state = %r.state, "study ended"),
        Ok(None) => {}
        Err(e) => tracing::warn!(study = %id, error = ?e.body.error.message, "ending a study"),
    }
    st.hub.events_changed();
}

async fn renew_forever(st: AppState, id: Uuid, token: String) {
    loop {
        tokio::time::sleep(RENEW_EVERY).await;
        match study_store::renew_aggregation(&st.db, id, &token, now_ms() + LEASE_MS).await {
            Ok(true) => {}
            Ok(false) => return,
            Err(e) => {
                tracing::warn!(study = %id, error = ?e.body.error.message, "renewing an aggregation")
            }
        }
    }
}

async fn aggregate(
    st: &AppState,
    row: &StudyRow,
    id: Uuid,
    token: &str,
    request: &StoredRequest,
) -> Result<StudyOutputs, AggregateError> {
    let jobs = study_store::jobs(&st.db, id).await.map_err(api_failed)?;
    let mut directions = Vec::with_capacity(jobs.len());
    for job in &jobs {
        directions.push(read_field(st, job).await?);
    }
    let first = jobs
        .first()
        .ok_or_else(|| failed("the study has no jobs"))?;
    let probes = first
        .to_api()
        .map_err(api_failed)?
        .scenario
        .outputs
        .probes
        .iter()
        .map(|p| ReportProbe {
            name: p.name.clone(),
            xy_m: [p.position_m[0], p.position_m[1]],
        })
        .collect();
    let model: Uuid = row.model_id.parse().map_err(failed)?;
    let mesh = model_mesh(st, ModelRef::Id(model))
        .await
        .map_err(api_failed)?;
    let plane_z = directions
        .first()
        .map_or(0.0, |f: &PedestrianField| f.origin_m[2]);
    let inputs = StudyInputs {
        title: row.name.clone().unwrap_or_else(|| format!("study {id}")),
        climate: request.climate.clone(),
        criteria: request.criteria,
        directions,
        probes,
        areas: request
            .areas
            .iter()
            .map(|a| ReportArea {
                name: a.name.clone(),
                min_m: a.min_m,
                max_m: a.max_m,
            })
            .collect(),
        outline: Vec::new(),
    };
    let out = tokio::task::spawn_blocking(move || {
        let inputs = StudyInputs {
            outline: section(&mesh, SectionPlane::Z(plane_z)),
            ..inputs
        };
        aerosph_comfort::run(&inputs)
    })
    .await
    .map_err(failed)?
    .map_err(failed)?;
    for (name, bytes) in &out.artifacts {
        store_artifact(st, id, token, name, bytes.clone()).await?;
    }
    Ok(out)
}

fn api_failed(e: crate::error::ApiError) -> AggregateError {
    AggregateError::Failed(e.body.error.message)
}

/// The job's pedestrian field, read back and checked.
async fn read_field(
    st: &AppState,
    job: &crate::job_store::JobRow,
) -> Result<PedestrianField, AggregateError> {
    let jid: Uuid = job.id.parse().map_err(failed)?;
    let missing = || failed(format!("job {jid} has no {PEDESTRIAN_FIELD_ARTIFACT}"));
    let art = artifact_store::get(&st.db, jid, PEDESTRIAN_FIELD_ARTIFACT)
        .await
        .map_err(api_failed)?
        .ok_or_else(missing)?;
    if art.bytes.max(0) as u64 > MAX_FIELD_BYTES {
        return Err(failed(format!(
            "job {jid}'s {PEDESTRIAN_FIELD_ARTIFACT} is {} bytes, over {MAX_FIELD_BYTES}",
            art.bytes
        )));
    }
    let mut body = st
        .storage
        .store()
        .read(&art.key(jid), 0..art.bytes.max(0) as u64)
        .await
        .map_err(failed)?;
    let mut bytes = Vec::with_capacity(art.bytes.max(0) as usize);
    while let Some(chunk) = body.next().await {
        bytes.extend_from_slice(&chunk.map_err(failed)?);
    }
    let field: PedestrianField = serde_json::from_slice(&bytes)
        .map_err(|e| failed(format!("job {jid}'s {PEDESTRIAN_FIELD_ARTIFACT}: {e}")))?;
    field
        .check()
        .map_err(|e| failed(format!("job {jid}'s {PEDESTRIAN_FIELD_ARTIFACT}: {e}")))?;
    Ok(field)
}

/// Stores one output under the lease: a new object, the row switched to it
/// in one commit, the object it replaced deleted after.
async fn store_artifact(
    st: &AppState,
    id: Uuid,
    token: &str,
    name: &str,
    bytes: Vec<u8>,
) -> Result<(), AggregateError> {
    let once = futures::stream::once(async move { Ok::<_, Infallible>(bytes::Bytes::from(bytes)) });
    let tmp = st.storage.receive(once, u64::MAX).await.map_err(failed)?;
    let now = now_ms();
    let info = ArtifactInfo {
        name: name.to_string(),
        bytes: tmp.bytes,
        sha256: tmp.sha256.clone(),
        content_type: content_type_for(name).to_string(),
        created_at: to_time(now),
    };
    let key = format!("studies/{id}/{name}@{}", Uuid::now_v7().simple());
    st.storage.put_file(&key, tmp).await.map_err(failed)?;
    let recorded = study_store::add_artifact(&st.db, id, token, &info, &key, now).await;
    let old = match recorded {
        Ok(Some(old)) => old,
        Ok(None) | Err(_) => {
            let _ = st.storage.store().delete(&key).await;
            return match recorded {
                Err(e) => Err(api_failed(e)),
                _ => Err(AggregateError::LeaseLost),
            };
        }
    };
    if let Some(old) = old.filter(|o| *o != key)
        && let Err(e) = st.storage.store().delete(&old).await
    {
        tracing::warn!(key = %old, error = %e, "could not remove a replaced study artifact");
    }
    st.hub.events_changed();
    Ok(())
}
