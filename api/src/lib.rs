//! Wire types of the aerosph HTTP API (v1): see shared API.md.
