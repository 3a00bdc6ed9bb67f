//! The database: SQLite (one server; WAL, foreign keys, a busy timeout) or
//! Postgres (several servers may share it). [`Db`] is a small enum over the
//! two pools; the stores write each query once and run it on either through
//! [`on_db!`] / [`on_tx!`], which expand the same code for both drivers.
//! Both dialects accept the queries as written (`$n` placeholders, `ON
//! CONFLICT`, `RETURNING`); the few differences are the methods of [`Db`]
//! and [`Tx`] (row locks, which SQLite does not need: it has one writer).
//! Migrations: `migrations/sqlite` and `migrations/postgres`, the same file
//! names in both, applied at start.

use std::path::Path;
use std::str::FromStr;
use std::time::Duration;

use anyhow::Context as _;
use sqlx::postgres::{PgConnectOptions, PgPoolOptions};
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};
use sqlx::{PgPool, Postgres, Sqlite, SqlitePool, Transaction};

pub static SQLITE_MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("../migrations/sqlite");
pub static POSTGRES_MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("../migrations/postgres");

/// A pool of either database.
#[derive(Debug, Clone)]
pub enum Db {
    Sqlite(SqlitePool),
    Postgres(PgPool),
}

/// A transaction of either database.
#[derive(Debug)]
pub enum Tx {
    Sqlite(Transaction<'static, Sqlite>),
    Postgres(Transaction<'static, Postgres>),
}

/// `on_db!(db, p => expr)`: `expr` with `p` the concrete pool (`&SqlitePool`
/// or `&PgPool`); the expression is written once and compiled for both.
macro_rules! on_db {
    ($db:expr, $p:ident => $body:expr) => {
        match $db {
            $crate::db::Db::Sqlite($p) => $body,
            $crate::db::Db::Postgres($p) => $body,
        }
    };
}
pub(crate) use on_db;

/// `on_tx!(tx, c => expr)`: `expr` with `c` the transaction's connection
/// (`&mut SqliteConnection` or `&mut PgConnection`).
macro_rules! on_tx {
    ($tx:expr, $c:ident => $body:expr) => {
        match $tx {
            $crate::db::Tx::Sqlite(t) => {
                let $c = &mut **t;
                $body
            }
            $crate::db::Tx::Postgres(t) => {
                let $c = &mut **t;
                $body
            }
        }
    };
}
pub(crate) use on_tx;

/// Which database a URL names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Sqlite,
    Postgres,
}

impl Kind {
    pub fn of_url(url: &str) -> anyhow::Result<Kind> {
        if url.starts_with("sqlite:") {
            Ok(Kind::Sqlite)
        } else if url.starts_with("postgres://") || url.starts_with("postgresql://") {
            Ok(Kind::Postgres)
        } else {
            anyhow::bail!("the database URL must start with sqlite:// or postgres://")
        }
    }
}

/// Opens the database `url`, or without one `<data_dir>/aerosph.db`
/// (creating a SQLite file if needed), and migrates it.
pub async fn open(url: Option<&str>, data_dir: &Path) -> anyhow::Result<Db> {
    let db = match url {
        None => Db::Sqlite(open_sqlite(sqlite_file(&data_dir.join("aerosph.db"))).await?),
        Some(url) => match Kind::of_url(url)? {
            Kind::Sqlite => Db::Sqlite(
                open_sqlite(
                    SqliteConnectOptions::from_str(url)
                        .context("parsing the sqlite:// database URL")?,
                )
                .await?,
            ),
            Kind::Postgres => Db::Postgres(open_postgres(url).await?),
        },
    };
    // Never the URL itself in messages: it may carry a password.
    let what = db.kind_name();
    match &db {
        Db::Sqlite(p) => SQLITE_MIGRATOR.run(p).await,
        Db::Postgres(p) => POSTGRES_MIGRATOR.run(p).await,
    }
    .with_context(|| format!("migrating the {what} database"))?;
    Ok(db)
}

fn sqlite_file(path: &Path) -> SqliteConnectOptions {
    SqliteConnectOptions::new().filename(path)
}

async fn open_sqlite(opts: SqliteConnectOptions) -> anyhow::Result<SqlitePool> {
    let opts = opts
        .create_if_missing(true)
        .journal_mode(SqliteJournalMode::Wal)
        // FULL: a commit that answered 201 survives a power cut, not only a crash.
        .synchronous(SqliteSynchronous::Full)
        .foreign_keys(true)
        .busy_timeout(Duration::from_secs(10));
    let path = opts.get_filename().display().to_string();
    SqlitePoolOptions::new()
        .max_connections(8)
        .min_connections(1)
        .connect_with(opts)
        .await
        .with_context(|| format!("opening the SQLite database {path}"))
}

async fn open_postgres(url: &str) -> anyhow::Result<PgPool> {
    let opts = PgConnectOptions::from_str(url).context("parsing the postgres:// database URL")?;
    let target = format!(
        "{}:{}/{}",
        opts.get_host(),
        opts.get_port(),
        opts.get_database().unwrap_or("")
    );
    PgPoolOptions::new()
        // One more than SQLite's: the LISTEN connection holds one for good.
        .max_connections(16)
        .min_connections(2)
        .acquire_timeout(Duration::from_secs(10))
        .connect_with(opts)
        .await
        .with_context(|| format!("connecting to Postgres at {target}"))
}

impl Db {
    pub fn kind(&self) -> Kind {
        match self {
            Db::Sqlite(_) => Kind::Sqlite,
            Db::Postgres(_) => Kind::Postgres,
        }
    }

    fn kind_name(&self) -> &'static str {
        match self.kind() {
            Kind::Sqlite => "SQLite",
            Kind::Postgres => "Postgres",
        }
    }

    pub async fn begin(&self) -> sqlx::Result<Tx> {
        Ok(match self {
            Db::Sqlite(p) => Tx::Sqlite(p.begin().await?),
            Db::Postgres(p) => Tx::Postgres(p.begin().await?),
        })
    }

    pub async fn close(&self) {
        on_db!(self, p => p.close().await)
    }
}

impl Tx {
    pub async fn commit(self) -> sqlx::Result<()> {
        match self {
            Tx::Sqlite(t) => t.commit().await,
            Tx::Postgres(t) => t.commit().await,
        }
    }

    pub async fn rollback(self) -> sqlx::Result<()> {
        match self {
            Tx::Sqlite(t) => t.rollback().await,
            Tx::Postgres(t) => t.rollback().await,
        }
    }

    /// Whether row locks are taken (Postgres); SQLite has one writer.
    pub fn locks_rows(&self) -> bool {
        matches!(self, Tx::Postgres(_))
    }

    /// Appended to a `SELECT` that picks rows to update: on Postgres the
    /// rows are locked and rows another transaction holds are passed over
    /// (two claims take two jobs, two reapers never wait on each other);
    /// SQLite has one writer at a time, so the plain statement is atomic.
    pub fn skip_locked(&self) -> &'static str {
        match self {
            Tx::Sqlite(_) => "",
            Tx::Postgres(_) => " FOR UPDATE SKIP LOCKED",
        }
    }

    /// Appended to a `SELECT` of a row that must not change until commit
    /// (a job's model while the job is inserted); SQLite's one writer
    /// already guarantees it.
    pub fn for_share(&self) -> &'static str {
        match self {
            Tx::Sqlite(_) => "",
            Tx::Postgres(_) => " FOR SHARE",
        }
    }

    /// The same for a row about to be updated after more reads.
    pub fn for_update(&self) -> &'static str {
        match self {
            Tx::Sqlite(_) => "",
            Tx::Postgres(_) => " FOR UPDATE",
        }
    }
}

/// Unix milliseconds, the only time representation in the database.
pub fn now_ms() -> i64 {
    ms(time::OffsetDateTime::now_utc())
}

pub fn ms(t: time::OffsetDateTime) -> i64 {
    (t.unix_timestamp_nanos() / 1_000_000) as i64
}

pub fn to_time(ms: i64) -> time::OffsetDateTime {
    time::OffsetDateTime::from_unix_timestamp_nanos(i128::from(ms) * 1_000_000)
        .unwrap_or(time::OffsetDateTime::UNIX_EPOCH)
}

/// One round trip to the database (the health check).
pub async fn ping(db: &Db) -> sqlx::Result<()> {
    on_db!(db, p => sqlx::query_scalar::<_, i64>("SELECT CAST(1 AS BIGINT)").fetch_one(p).await)
        .map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn urls_name_their_database() {
        assert_eq!(Kind::of_url("sqlite:///tmp/a.db").unwrap(), Kind::Sqlite);
        assert_eq!(Kind::of_url("sqlite::memory:").unwrap(), Kind::Sqlite);
        assert_eq!(
            Kind::of_url("postgres://u:p@h:5432/d").unwrap(),
            Kind::Postgres
        );
        assert_eq!(Kind::of_url("postgresql://h/d").unwrap(), Kind::Postgres);
        assert!(Kind::of_url("mysql://h/d").is_err());
        assert!(Kind::of_url("/var/lib/aerosph.db").is_err());
    }
}
