//! The database a test server uses.
//! With `AEROSPH_TEST_DATABASE_URL` (a Postgres server's URL, as tests/run.sh
//! sets from tests/pg.sh) every test data directory gets its own fresh
//! Postgres database; without it the server's default SQLite file.

use std::path::Path;

use sqlx::{Connection, Executor, PgConnection};

/// The Postgres server the tests run against, if any.
pub fn postgres_admin_url() -> Option<String> {
    std::env::var("AEROSPH_TEST_DATABASE_URL")
        .ok()
        .filter(|u| !u.is_empty())
}

/// A fresh database on the test Postgres server: its URL.
pub async fn fresh_postgres_database(admin: &str) -> String {
    let name = format!("t_{}", uuid::Uuid::new_v4().simple());
    let mut c = PgConnection::connect(admin)
        .await
        .expect("connecting to AEROSPH_TEST_DATABASE_URL");
    c.execute(sqlx::AssertSqlSafe(format!("CREATE DATABASE {name}")))
        .await
        .expect("creating a test database");
    c.close().await.ok();
    let base = admin
        .rsplit_once('/')
        .map(|(b, _)| b)
        .expect("a database URL ends with /DATABASE");
    format!("{base}/{name}")
}

/// The database URL for a server in `dir`: `None` (SQLite in `dir`), or on
/// Postgres one database per `dir`, the same again when a test restarts the
/// server in that folder.
pub async fn database_url_for(dir: &Path) -> Option<String> {
    let admin = postgres_admin_url()?;
    let marker = dir.join("test-database-url");
    if let Ok(url) = std::fs::read_to_string(&marker) {
        return Some(url);
    }
    let url = fresh_postgres_database(&admin).await;
    std::fs::create_dir_all(dir).expect("creating the test data directory");
    std::fs::write(&marker, &url).expect("remembering the test database");
    Some(url)
}
