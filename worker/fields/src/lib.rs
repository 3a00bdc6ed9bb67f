//! Field products from particle snapshots.
