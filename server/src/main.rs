//! `aerosph-server` — not built yet (issue 4).
fn main() {}
