//! The two migration folders stay in step: the same file names, and after
//! applying them SQLite and Postgres have the same tables and columns, each
//! column of the same kind and nullability. The Postgres half runs where
//! `AEROSPH_TEST_DATABASE_URL` is set (tests/run.sh's Postgres pass).

mod support;

use std::collections::BTreeSet;
use std::path::Path;

/// (table, column, kind, not null)
type Columns = BTreeSet<(String, String, &'static str, bool)>;

fn migration_names(dialect: &str) -> Vec<String> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../migrations")
        .join(dialect);
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("reading {}: {e}", dir.display()))
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".sql"))
        .collect();
    names.sort();
    names
}

/// One name for each family of column types the server reads.
fn kind(declared: &str) -> &'static str {
    let t = declared.to_ascii_lowercase();
    if t.contains("int") {
        "integer"
    } else if t.contains("double") || t.contains("real") || t.contains("float") {
        "float"
    } else if t.contains("bool") {
        "boolean"
    } else if t.contains("text") || t.contains("char") {
        "text"
    } else {
        panic!("a column type the server does not read: {declared}")
    }
}

#[test]
fn both_folders_hold_the_same_migrations() {
    let sqlite = migration_names("sqlite");
    let postgres = migration_names("postgres");
    assert!(!sqlite.is_empty(), "no migrations found");
    assert_eq!(
        sqlite, postgres,
        "migrations/sqlite and migrations/postgres must hold the same file names"
    );
    // sqlx orders by the number before `_`: each must be unique.
    let versions: BTreeSet<&str> = sqlite
        .iter()
        .map(|n| n.split('_').next().unwrap())
        .collect();
    assert_eq!(
        versions.len(),
        sqlite.len(),
        "two migrations share a version"
    );
}

async fn sqlite_columns(dir: &Path) -> Columns {
    let db = aerosph_server::db::open(None, dir).await.unwrap();
    let aerosph_server::db::Db::Sqlite(pool) = &db else {
        unreachable!("no URL opens SQLite")
    };
    // A non-integer PRIMARY KEY column may hold NULL in SQLite, but the
    // server never writes one: count key columns as NOT NULL, as Postgres does.
    let rows: Vec<(String, String, String, bool, i64)> = sqlx::query_as(
        "SELECT m.name, p.name, p.type, p.\"notnull\", p.pk FROM sqlite_master m \
         JOIN pragma_table_info(m.name) p \
         WHERE m.type = 'table' AND m.name NOT LIKE 'sqlite_%' AND m.name NOT LIKE '_sqlx%'",
    )
    .fetch_all(pool)
    .await
    .unwrap();
    db.close().await;
    rows.into_iter()
        .map(|(t, c, ty, nn, pk)| (t, c, kind(&ty), nn || pk > 0))
        .collect()
}

async fn postgres_columns(url: &str) -> Columns {
    let db = aerosph_server::db::open(Some(url), Path::new("/nonexistent"))
        .await
        .unwrap();
    let aerosph_server::db::Db::Postgres(pool) = &db else {
        unreachable!("a postgres:// URL opens Postgres")
    };
    let rows: Vec<(String, String, String, String)> = sqlx::query_as(
        "SELECT table_name::text, column_name::text, data_type::text, is_nullable::text \
         FROM information_schema.columns \
         WHERE table_schema = 'public' AND table_name NOT LIKE '\\_sqlx%'",
    )
    .fetch_all(pool)
    .await
    .unwrap();
    db.close().await;
    rows.into_iter()
        .map(|(t, c, ty, nullable)| (t, c, kind(&ty), nullable == "NO"))
        .collect()
}

#[tokio::test]
async fn both_databases_end_with_the_same_tables_and_columns() {
    let dir = tempfile::tempdir().unwrap();
    let sqlite = sqlite_columns(dir.path()).await;
    assert!(
        sqlite
            .iter()
            .any(|(t, c, _, _)| t == "jobs" && c == "state"),
        "the SQLite schema was read: {sqlite:?}"
    );
    let Some(admin) = support::db::postgres_admin_url() else {
        println!("SKIPPED the Postgres half: AEROSPH_TEST_DATABASE_URL is not set");
        return;
    };
    let url = support::db::fresh_postgres_database(&admin).await;
    let postgres = postgres_columns(&url).await;
    let only_sqlite: Vec<_> = sqlite.difference(&postgres).collect();
    let only_postgres: Vec<_> = postgres.difference(&sqlite).collect();
    assert!(
        only_sqlite.is_empty() && only_postgres.is_empty(),
        "the schemas differ:\n only in SQLite: {only_sqlite:?}\n only in Postgres: {only_postgres:?}"
    );
}
