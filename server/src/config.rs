//! Server configuration: command line, `AEROSPH_*` environment, an optional
//! TOML file (`--config`), then built-in defaults, in that order of precedence.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{Context as _, bail};
use serde::Deserialize;

/// Everything the server needs, fully resolved.
#[derive(Debug, Clone)]
pub struct Config {
    pub listen: SocketAddr,
    pub data_dir: PathBuf,
    /// `sqlite://…` or `postgres://…`; `None` = `<data_dir>/aerosph.db`.
    pub database_url: Option<String>,
    /// Embedded workers to run in-process (0 = none).
    pub workers: usize,
    /// Bearer token for `/v1/models` and `/v1/jobs`; `None` = open (loopback only).
    pub client_token: Option<String>,
    /// Bearer token for `/v1/worker/*`; `None` = generate one at start for the
    /// embedded workers (loopback only).
    pub worker_token: Option<String>,
    /// Length of a job lease; heartbeats renew it.
    pub lease: Duration,
    /// Claims per job before an expired lease or retryable failure fails it.
    pub max_attempts: u32,
    /// Largest STL upload, bytes.
    pub max_upload_bytes: u64,
    /// Largest artifact upload, bytes.
    pub max_artifact_bytes: u64,
    /// Largest JSON request body, bytes.
    pub max_json_bytes: usize,
    /// Deadline of ordinary (non-streaming) requests.
    pub request_timeout: Duration,
    // HTTP edge: slow clients and foreign hosts (issue 20).
    /// Deadline for a request's headers; also how long an idle keep-alive
    /// connection waits for its next request.
    pub header_read_timeout: Duration,
    /// Longest pause between two pieces of a request body (an upload that
    /// keeps sending may take any time).
    pub body_idle_timeout: Duration,
    /// Host names (`name` = any port, or `name:port`) answered besides the
    /// listen address and 127.0.0.1/localhost/[::1] at its port. The Host
    /// check applies on a loopback listen address or when this is set.
    pub allowed_hosts: Vec<String>,
    /// Origins allowed by CORS; empty = same origin only, `*` = any.
    pub cors_origins: Vec<String>,
    /// Queue limits and retention.
    pub queue: QueuePolicy,
    /// Where models and artifacts are stored, and upload bounds.
    pub storage: StorageConfig,
    /// Checkpoints: wall seconds between two, told to workers in the claim
    /// answer; 0 = none.
    pub checkpoint_interval_s: f64,
}

pub const DEFAULT_LISTEN: &str = "127.0.0.1:8080";
pub const DEFAULT_LEASE_S: f64 = 60.0;
pub const DEFAULT_MAX_ATTEMPTS: u32 = 3;
pub const DEFAULT_MAX_UPLOAD_BYTES: u64 = 2 * 1024 * 1024 * 1024;
pub const DEFAULT_MAX_ARTIFACT_BYTES: u64 = 16 * 1024 * 1024 * 1024;
pub const DEFAULT_MAX_JSON_BYTES: usize = 1024 * 1024;
pub const DEFAULT_REQUEST_TIMEOUT_S: f64 = 30.0;
pub const DEFAULT_HEADER_READ_TIMEOUT_S: f64 = 30.0;
pub const DEFAULT_BODY_IDLE_TIMEOUT_S: f64 = 60.0;

// --- queue limits and retention (issue 20) ---

/// Releases per job before the next one fails it: a worker restarted for
/// maintenance hands a job back a few times, one in a loop hundreds.
pub const DEFAULT_MAX_RELEASES: u32 = 20;
/// Worker log lines a job may write per minute (and at once): the runner
/// writes a few per snapshot; 2000-character lines make this ≤ 480 kB a minute.
pub const DEFAULT_LOG_LINES_PER_MINUTE: u32 = 240;

/// What bounds a job's life in the queue: how often workers may hand it
/// back, how many log lines they may write for it, and how long a finished
/// job keeps its artifacts and events.
#[derive(Debug, Clone, PartialEq)]
pub struct QueuePolicy {
    /// A release beyond this many fails the job.
    pub max_releases: u32,
    /// Token bucket of worker log lines per job: this many a minute, and
    /// at most this many at once; the excess is dropped and counted.
    pub log_lines_per_minute: u32,
    /// Finished jobs' artifacts and their progress, artifact and log events
    /// are deleted this long after the job finished; `None` keeps them.
    pub retention: Option<Duration>,
}

impl Default for QueuePolicy {
    fn default() -> Self {
        QueuePolicy {
            max_releases: DEFAULT_MAX_RELEASES,
            log_lines_per_minute: DEFAULT_LOG_LINES_PER_MINUTE,
            retention: None,
        }
    }
}

impl QueuePolicy {
    fn resolve(a: &Args, f: &FileConfig) -> anyhow::Result<QueuePolicy> {
        let d = QueuePolicy::default();
        let log_lines_per_minute = a
            .log_lines_per_minute
            .or(f.log_lines_per_minute)
            .unwrap_or(d.log_lines_per_minute);
        if log_lines_per_minute == 0 {
            bail!("log_lines_per_minute must be at least 1");
        }
        let retention = match a.retention_days.or(f.retention_days) {
            None => None,
            Some(days) if days.is_finite() && days > 0.0 && days <= 36_500.0 => {
                Some(Duration::from_secs_f64(days * 86_400.0))
            }
            Some(days) => {
                bail!("retention_days must be a number of days in (0, 36500], got {days}")
            }
        };
        Ok(QueuePolicy {
            max_releases: a.max_releases.or(f.max_releases).unwrap_or(d.max_releases),
            log_lines_per_minute,
            retention,
        })
    }
}

// --- end of queue limits and retention ---
pub const DEFAULT_CHECKPOINT_INTERVAL_S: f64 = 600.0;

impl Config {
    /// Defaults for a single-machine run in `data_dir` (used by tests).
    pub fn local(data_dir: impl Into<PathBuf>) -> Config {
        Config {
            listen: DEFAULT_LISTEN.parse().expect("constant address parses"),
            data_dir: data_dir.into(),
            database_url: None,
            workers: 1,
            client_token: None,
            worker_token: None,
            lease: Duration::from_secs_f64(DEFAULT_LEASE_S),
            max_attempts: DEFAULT_MAX_ATTEMPTS,
            max_upload_bytes: DEFAULT_MAX_UPLOAD_BYTES,
            max_artifact_bytes: DEFAULT_MAX_ARTIFACT_BYTES,
            max_json_bytes: DEFAULT_MAX_JSON_BYTES,
            request_timeout: Duration::from_secs_f64(DEFAULT_REQUEST_TIMEOUT_S),
            header_read_timeout: Duration::from_secs_f64(DEFAULT_HEADER_READ_TIMEOUT_S),
            body_idle_timeout: Duration::from_secs_f64(DEFAULT_BODY_IDLE_TIMEOUT_S),
            allowed_hosts: Vec::new(),
            cors_origins: Vec::new(),
            queue: QueuePolicy::default(),
            storage: StorageConfig::default(),
            checkpoint_interval_s: DEFAULT_CHECKPOINT_INTERVAL_S,
        }
    }

    /// Refuses configurations that would expose an unauthenticated service.
    pub fn check(&self) -> anyhow::Result<()> {
        if !self.listen.ip().is_loopback()
            && (self.client_token.is_none() || self.worker_token.is_none())
        {
            bail!(
                "listening on {} (not a loopback address) needs both --client-token and \
                 --worker-token (or AEROSPH_CLIENT_TOKEN / AEROSPH_WORKER_TOKEN)",
                self.listen
            );
        }
        for (what, t) in [
            ("client token", &self.client_token),
            ("worker token", &self.worker_token),
        ] {
            if let Some(t) = t
                && (t.len() < 16 || t.chars().any(|c| c.is_whitespace() || c.is_control()))
            {
                bail!("the {what} must be at least 16 characters with no spaces");
            }
        }
        if self.client_token.is_some() && self.client_token == self.worker_token {
            bail!("the client token and the worker token must differ");
        }
        if self.lease < Duration::from_millis(500) {
            bail!("the lease must be at least 0.5 s");
        }
        if self.max_attempts == 0 {
            bail!("max attempts must be at least 1");
        }
        if let Some(url) = &self.database_url {
            crate::db::Kind::of_url(url)?;
        }
        for h in &self.allowed_hosts {
            let ok = h
                .parse::<axum::http::uri::Authority>()
                .is_ok_and(|a| !a.as_str().contains('@'));
            if !ok {
                bail!("allowed host {h:?} is not a host name, `name:port` or `[v6]:port`");
            }
        }
        let ck = self.checkpoint_interval_s;
        if !(ck.is_finite() && (0.0..1e7).contains(&ck)) {
            bail!(
                "checkpoint_interval_s must be 0 (off) or a positive number of seconds, got {ck}"
            );
        }
        Ok(())
    }
}

/// Command line of `aerosph-server`; every flag also reads `AEROSPH_<NAME>`.
#[derive(Debug, Clone, Default, clap::Parser)]
#[command(name = "aerosph-server", version, about = "The aerosph job service")]
pub struct Args {
    /// Address to listen on [default: 127.0.0.1:8080].
    #[arg(long, env = "AEROSPH_LISTEN")]
    pub listen: Option<SocketAddr>,
    /// Database, models and artifacts live here [default: ./data].
    #[arg(long, env = "AEROSPH_DATA_DIR")]
    pub data_dir: Option<PathBuf>,
    /// `sqlite://PATH` or `postgres://USER:PASSWORD@HOST/DB` (several
    /// servers may share a Postgres database) [default: sqlite in the data directory].
    #[arg(long, env = "AEROSPH_DATABASE_URL", hide_env_values = true)]
    pub database_url: Option<String>,
    /// Embedded workers (0 = none) [default: 1].
    #[arg(long, env = "AEROSPH_WORKERS")]
    pub workers: Option<usize>,
    /// Bearer token clients must send to /v1/models and /v1/jobs.
    #[arg(long, env = "AEROSPH_CLIENT_TOKEN", hide_env_values = true)]
    pub client_token: Option<String>,
    /// Bearer token workers must send to /v1/worker/*.
    #[arg(long, env = "AEROSPH_WORKER_TOKEN", hide_env_values = true)]
    pub worker_token: Option<String>,
    /// TOML file with any of these settings (flags and environment win).
    #[arg(long, env = "AEROSPH_CONFIG")]
    pub config: Option<PathBuf>,
    /// Job lease length in seconds [default: 60].
    #[arg(long, env = "AEROSPH_LEASE_S")]
    pub lease_s: Option<f64>,
    /// Claims per job before it fails [default: 3].
    #[arg(long, env = "AEROSPH_MAX_ATTEMPTS")]
    pub max_attempts: Option<u32>,
    /// Largest STL upload in bytes [default: 2 GiB].
    #[arg(long, env = "AEROSPH_MAX_UPLOAD_BYTES")]
    pub max_upload_bytes: Option<u64>,
    /// Largest artifact upload in bytes [default: 16 GiB].
    #[arg(long, env = "AEROSPH_MAX_ARTIFACT_BYTES")]
    pub max_artifact_bytes: Option<u64>,
    /// Largest JSON body in bytes [default: 1 MiB].
    #[arg(long, env = "AEROSPH_MAX_JSON_BYTES")]
    pub max_json_bytes: Option<usize>,
    /// Deadline of ordinary requests in seconds [default: 30].
    #[arg(long, env = "AEROSPH_REQUEST_TIMEOUT_S")]
    pub request_timeout_s: Option<f64>,
    /// Deadline for request headers, and idle keep-alive time, in seconds [default: 30].
    #[arg(long, env = "AEROSPH_HEADER_READ_TIMEOUT_S")]
    pub header_read_timeout_s: Option<f64>,
    /// Longest pause inside a request body in seconds [default: 60].
    #[arg(long, env = "AEROSPH_BODY_IDLE_TIMEOUT_S")]
    pub body_idle_timeout_s: Option<f64>,
    /// Host name the server answers to besides its listen address (repeatable;
    /// `name` or `name:port`).
    #[arg(
        long = "allowed-host",
        env = "AEROSPH_ALLOWED_HOSTS",
        value_delimiter = ','
    )]
    pub allowed_hosts: Vec<String>,
    /// Allowed CORS origin (repeatable; none = same origin only, `*` = any).
    #[arg(
        long = "cors-origin",
        env = "AEROSPH_CORS_ORIGINS",
        value_delimiter = ','
    )]
    pub cors_origins: Vec<String>,
    /// Releases per job before the next one fails it [default: 20].
    #[arg(long, env = "AEROSPH_MAX_RELEASES")]
    pub max_releases: Option<u32>,
    /// Worker log lines a job may write per minute; the excess is dropped [default: 240].
    #[arg(long, env = "AEROSPH_LOG_LINES_PER_MINUTE")]
    pub log_lines_per_minute: Option<u32>,
    /// Delete finished jobs' artifacts and events this many days (fractions
    /// allowed) after they finished [default: keep forever].
    #[arg(long, env = "AEROSPH_RETENTION_DAYS")]
    pub retention_days: Option<f64>,
    #[command(flatten)]
    pub storage: StorageArgs,
    /// Wall seconds between a job's checkpoints, 0 = none [default: 600].
    #[arg(long, env = "AEROSPH_CHECKPOINT_INTERVAL_S")]
    pub checkpoint_interval_s: Option<f64>,
}

/// The `--config` file: the same settings as the flags, snake_case keys.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileConfig {
    pub listen: Option<SocketAddr>,
    pub data_dir: Option<PathBuf>,
    pub database_url: Option<String>,
    pub workers: Option<usize>,
    pub client_token: Option<String>,
    pub worker_token: Option<String>,
    pub lease_s: Option<f64>,
    pub max_attempts: Option<u32>,
    pub max_upload_bytes: Option<u64>,
    pub max_artifact_bytes: Option<u64>,
    pub max_json_bytes: Option<usize>,
    pub request_timeout_s: Option<f64>,
    pub header_read_timeout_s: Option<f64>,
    pub body_idle_timeout_s: Option<f64>,
    #[serde(default)]
    pub allowed_hosts: Vec<String>,
    #[serde(default)]
    pub cors_origins: Vec<String>,
    pub max_releases: Option<u32>,
    pub log_lines_per_minute: Option<u32>,
    pub retention_days: Option<f64>,
    pub object_store_url: Option<String>,
    pub max_job_artifact_bytes: Option<u64>,
    pub max_concurrent_uploads: Option<usize>,
    pub checkpoint_interval_s: Option<f64>,
}

impl FileConfig {
    pub fn load(path: &Path) -> anyhow::Result<FileConfig> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading the config file {}", path.display()))?;
        toml::from_str(&text).with_context(|| format!("parsing the config file {}", path.display()))
    }
}

fn seconds(what: &str, v: f64) -> anyhow::Result<Duration> {
    if !(v.is_finite() && v > 0.0 && v < 1e7) {
        bail!("{what} must be a positive number of seconds, got {v}");
    }
    Ok(Duration::from_secs_f64(v))
}

impl Args {
    /// Resolve flags/environment over the config file over the defaults.
    pub fn resolve(self) -> anyhow::Result<Config> {
        let file = match &self.config {
            Some(p) => FileConfig::load(p)?,
            None => FileConfig::default(),
        };
        let d = Config::local("./data");
        let queue = QueuePolicy::resolve(&self, &file)?;
        let non_empty = |t: Option<String>| t.filter(|t| !t.is_empty());
        let storage = self.storage.resolve(&file)?;
        let cfg = Config {
            listen: self.listen.or(file.listen).unwrap_or(d.listen),
            data_dir: self.data_dir.or(file.data_dir).unwrap_or(d.data_dir),
            database_url: non_empty(self.database_url).or(non_empty(file.database_url)),
            workers: self.workers.or(file.workers).unwrap_or(d.workers),
            client_token: non_empty(self.client_token).or(non_empty(file.client_token)),
            worker_token: non_empty(self.worker_token).or(non_empty(file.worker_token)),
            lease: seconds(
                "lease_s",
                self.lease_s.or(file.lease_s).unwrap_or(DEFAULT_LEASE_S),
            )?,
            max_attempts: self
                .max_attempts
                .or(file.max_attempts)
                .unwrap_or(d.max_attempts),
            max_upload_bytes: self
                .max_upload_bytes
                .or(file.max_upload_bytes)
                .unwrap_or(d.max_upload_bytes),
            max_artifact_bytes: self
                .max_artifact_bytes
                .or(file.max_artifact_bytes)
                .unwrap_or(d.max_artifact_bytes),
            max_json_bytes: self
                .max_json_bytes
                .or(file.max_json_bytes)
                .unwrap_or(d.max_json_bytes),
            request_timeout: seconds(
                "request_timeout_s",
                self.request_timeout_s
                    .or(file.request_timeout_s)
                    .unwrap_or(DEFAULT_REQUEST_TIMEOUT_S),
            )?,
            header_read_timeout: seconds(
                "header_read_timeout_s",
                self.header_read_timeout_s
                    .or(file.header_read_timeout_s)
                    .unwrap_or(DEFAULT_HEADER_READ_TIMEOUT_S),
            )?,
            body_idle_timeout: seconds(
                "body_idle_timeout_s",
                self.body_idle_timeout_s
                    .or(file.body_idle_timeout_s)
                    .unwrap_or(DEFAULT_BODY_IDLE_TIMEOUT_S),
            )?,
            allowed_hosts: if self.allowed_hosts.is_empty() {
                file.allowed_hosts
            } else {
                self.allowed_hosts
            },
            cors_origins: if self.cors_origins.is_empty() {
                file.cors_origins
            } else {
                self.cors_origins
            },
            queue,
            storage,
            checkpoint_interval_s: self
                .checkpoint_interval_s
                .or(file.checkpoint_interval_s)
                .unwrap_or(d.checkpoint_interval_s),
        };
        cfg.check()?;
        Ok(cfg)
    }
}

/// Where models and artifacts live, and how much a job or the uploads may take.
#[derive(Debug, Clone)]
pub struct StorageConfig {
    /// `s3://bucket/prefix` (credentials and endpoint from `AWS_*`); `None`
    /// = files under the data directory.
    pub object_store_url: Option<String>,
    /// Bytes of all of one job's artifacts together.
    pub max_job_artifact_bytes: u64,
    /// STL uploads received and validated at once (each validation holds
    /// 24 bytes per triangle); more are answered 503 with `Retry-After`.
    pub max_concurrent_uploads: usize,
}

pub const DEFAULT_MAX_JOB_ARTIFACT_BYTES: u64 = 20 * 1024 * 1024 * 1024;
pub const DEFAULT_MAX_CONCURRENT_UPLOADS: usize = 2;

impl Default for StorageConfig {
    fn default() -> Self {
        StorageConfig {
            object_store_url: None,
            max_job_artifact_bytes: DEFAULT_MAX_JOB_ARTIFACT_BYTES,
            max_concurrent_uploads: DEFAULT_MAX_CONCURRENT_UPLOADS,
        }
    }
}

/// The storage flags of [`Args`].
#[derive(Debug, Clone, Default, clap::Args)]
pub struct StorageArgs {
    /// Object store for models and artifacts, `s3://bucket/prefix`, with the
    /// standard AWS_* variables [default: files under the data directory].
    #[arg(long, env = "AEROSPH_OBJECT_STORE_URL")]
    pub object_store_url: Option<String>,
    /// Largest total of one job's artifacts in bytes [default: 20 GiB].
    #[arg(long, env = "AEROSPH_MAX_JOB_ARTIFACT_BYTES")]
    pub max_job_artifact_bytes: Option<u64>,
    /// STL uploads validated at once; more get 503 [default: 2].
    #[arg(long, env = "AEROSPH_MAX_CONCURRENT_UPLOADS")]
    pub max_concurrent_uploads: Option<usize>,
}

impl StorageArgs {
    fn resolve(self, file: &FileConfig) -> anyhow::Result<StorageConfig> {
        let d = StorageConfig::default();
        let url = self
            .object_store_url
            .or(file.object_store_url.clone())
            .filter(|u| !u.is_empty());
        if let Some(u) = &url
            && !u.starts_with("s3://")
        {
            bail!("object_store_url must be s3://bucket[/prefix], got {u:?}");
        }
        let uploads = self
            .max_concurrent_uploads
            .or(file.max_concurrent_uploads)
            .unwrap_or(d.max_concurrent_uploads);
        if uploads == 0 {
            bail!("max_concurrent_uploads must be at least 1");
        }
        Ok(StorageConfig {
            object_store_url: url,
            max_job_artifact_bytes: self
                .max_job_artifact_bytes
                .or(file.max_job_artifact_bytes)
                .unwrap_or(d.max_job_artifact_bytes),
            max_concurrent_uploads: uploads,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_win_over_the_file_and_the_file_over_defaults() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("aerosph.toml");
        std::fs::write(
            &path,
            "workers = 4\nlease_s = 5.0\nmax_attempts = 7\ndata_dir = \"/srv/aerosph\"\n",
        )
        .unwrap();
        let args = Args {
            config: Some(path),
            workers: Some(2),
            ..Args::default()
        };
        let cfg = args.resolve().unwrap();
        assert_eq!(cfg.workers, 2);
        assert_eq!(cfg.lease, Duration::from_secs(5));
        assert_eq!(cfg.max_attempts, 7);
        assert_eq!(cfg.data_dir, PathBuf::from("/srv/aerosph"));
        assert_eq!(cfg.listen.to_string(), DEFAULT_LISTEN);
    }

    #[test]
    fn public_address_needs_both_tokens() {
        let mut args = Args {
            listen: Some("0.0.0.0:8080".parse().unwrap()),
            client_token: Some("c".repeat(20)),
            ..Args::default()
        };
        assert!(args.clone().resolve().is_err());
        args.worker_token = Some("w".repeat(20));
        assert!(args.resolve().is_ok());
    }

    #[test]
    fn the_database_url_comes_from_the_flag_or_the_file_and_names_a_database() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("aerosph.toml");
        std::fs::write(&path, "database_url = \"postgres://db.internal/aerosph\"\n").unwrap();
        let from_file = Args {
            config: Some(path.clone()),
            ..Args::default()
        };
        assert_eq!(
            from_file.resolve().unwrap().database_url.as_deref(),
            Some("postgres://db.internal/aerosph")
        );
        let flag = Args {
            config: Some(path),
            database_url: Some("sqlite:///srv/a.db".into()),
            ..Args::default()
        };
        assert_eq!(
            flag.resolve().unwrap().database_url.as_deref(),
            Some("sqlite:///srv/a.db")
        );
        assert_eq!(Args::default().resolve().unwrap().database_url, None);
        let bad = Args {
            database_url: Some("mysql://h/d".into()),
            ..Args::default()
        };
        assert!(bad.resolve().is_err());
    }

    #[test]
    fn queue_policy_reads_flags_over_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("q.toml");
        std::fs::write(
            &path,
            "max_releases = 3\nlog_lines_per_minute = 10\nretention_days = 7.0\n",
        )
        .unwrap();
        let args = Args {
            config: Some(path),
            retention_days: Some(0.5),
            ..Args::default()
        };
        let q = args.resolve().unwrap().queue;
        assert_eq!(q.max_releases, 3);
        assert_eq!(q.log_lines_per_minute, 10);
        assert_eq!(q.retention, Some(Duration::from_secs(43_200)));
        assert_eq!(
            Args::default().resolve().unwrap().queue,
            QueuePolicy::default()
        );
        let zero = Args {
            log_lines_per_minute: Some(0),
            ..Args::default()
        };
        assert!(zero.resolve().is_err());
        let negative = Args {
            retention_days: Some(-1.0),
            ..Args::default()
        };
        assert!(negative.resolve().is_err());
    }

    #[test]
    fn the_checkpoint_interval_defaults_to_600_s_and_0_turns_it_off() {
        assert_eq!(
            Args::default().resolve().unwrap().checkpoint_interval_s,
            600.0
        );
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.toml");
        std::fs::write(&path, "checkpoint_interval_s = 0\n").unwrap();
        let args = Args {
            config: Some(path),
            ..Args::default()
        };
        assert_eq!(args.clone().resolve().unwrap().checkpoint_interval_s, 0.0);
        let negative = Args {
            checkpoint_interval_s: Some(-1.0),
            ..args
        };
        assert!(negative.resolve().is_err());
    }

    #[test]
    fn edge_settings_resolve_and_bad_hosts_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("edge.toml");
        std::fs::write(
            &path,
            "header_read_timeout_s = 5.0\nbody_idle_timeout_s = 7.0\n\
             allowed_hosts = [\"aerosph.example.org\"]\n",
        )
        .unwrap();
        let cfg = Args {
            config: Some(path.clone()),
            body_idle_timeout_s: Some(9.0),
            ..Args::default()
        }
        .resolve()
        .unwrap();
        assert_eq!(cfg.header_read_timeout, Duration::from_secs(5));
        assert_eq!(cfg.body_idle_timeout, Duration::from_secs(9));
        assert_eq!(cfg.allowed_hosts, vec!["aerosph.example.org".to_string()]);
        let defaults = Args::default().resolve().unwrap();
        assert_eq!(defaults.header_read_timeout, Duration::from_secs(30));
        assert_eq!(defaults.body_idle_timeout, Duration::from_secs(60));
        let bad = Args {
            allowed_hosts: vec!["http://evil/".into()],
            ..Args::default()
        };
        assert!(bad.resolve().is_err());
    }

    #[test]
    fn unknown_config_keys_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.toml");
        std::fs::write(&path, "wrokers = 4\n").unwrap();
        assert!(FileConfig::load(&path).is_err());
    }
}
